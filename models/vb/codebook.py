"""The codebook of online VB LDA: which codeword id each λ column holds, and the column of an id.

Codeword ids are int64 stable hashes (DESIGN §7), so a batch brings its own ids and never needs
aligning to the model's columns; `Codebook.add` appends the ids it has not seen.
"""

from __future__ import annotations

import numpy as np


class Codebook:
    """The codeword id of each λ column, in column order, with lookups by id.

    Parameters
    ----------
    ids : array-like of shape (n_codewords,), int64, optional
        Unique codeword ids, one per column.
    """

    def __init__(self, ids: np.ndarray | None = None) -> None:
        self.ids = np.zeros(0, dtype=np.int64) if ids is None else np.asarray(ids, np.int64)
        self._index()

    def _index(self) -> None:
        self._order = np.argsort(self.ids, kind="stable")  # the column of each sorted id
        self._sorted = self.ids[self._order]

    def __len__(self) -> int:
        return int(self.ids.shape[0])

    def columns(self, ids: np.ndarray) -> np.ndarray:
        """The column of each of `ids` (int64), -1 where the codebook does not hold it."""
        if not len(self):
            return np.full(ids.shape[0], -1, dtype=np.int64)
        position = np.searchsorted(self._sorted, ids).clip(max=len(self) - 1)
        return np.where(self._sorted[position] == ids, self._order[position], -1)

    def add(self, ids: np.ndarray) -> tuple[np.ndarray, int]:
        """Append the unseen of the unique `ids` as new columns, in their order.

        Returns
        -------
        columns : ndarray of shape (len(ids),), int64
            The column of each id, new or not.
        n_added : int
        """
        columns = self.columns(ids)
        unseen = columns < 0
        n_added = int(unseen.sum())
        if n_added:
            columns[unseen] = np.arange(len(self), len(self) + n_added)
            self.ids = np.concatenate([self.ids, ids[unseen]])
            self._index()
        return columns, n_added
