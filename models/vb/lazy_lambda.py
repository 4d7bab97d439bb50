"""λ, the topic-word variational Dirichlet, stored so that a mini-batch touches only its columns.

Every online update decays all of λ towards the prior, λ ← (1 - ρ) λ + ρ η, then adds the
mini-batch's statistics to the columns of its codewords. Done directly, each update reads and
writes the whole (n_topics, n_codewords) array, and a year of nights with a growing vocabulary
makes every mini-batch slower than the last. Here λ is kept as

    λ = c · A + b

with two scalars shared by every entry: the decay is c ← (1 - ρ) c, b ← (1 - ρ) b + ρ η,
and a statistic s added to λ is added to A as s / c. The row sums Σ_w λ_kw, which normalise
E[log β], are kept as Σ_w A_kw beside A and updated with each addition, so nothing is summed
over all columns either. When c underflows towards the smallest floats, A is folded (A ← c A
+ b, c = 1, b = 0), and the row sums are summed afresh whenever columns or rows leave; both
touch A whole, once in many nights.

A, c and b are what a snapshot saves (`models.vb.state`), so a reloaded model goes on exactly
as the one that saved it; a column no mini-batch has touched keeps the same bytes of A from
night to night.
"""

from __future__ import annotations

import numpy as np
import torch

from models.vb.numerics import DTYPE

FOLD_BELOW = 1e-150
"""c under which A is folded (float64 reaches 1e-308; A's entries grow as 1 / c)."""


class LazyLambda:
    """λ of shape (n_topics, n_codewords) as c · A + b (see the module docstring).

    Parameters
    ----------
    scaled : tensor of shape (n_topics, n_codewords), float64
        A; λ itself when ``scale`` is 1 and ``offset`` 0.
    scale, offset : float
        c and b.
    scaled_row_sums : tensor of shape (n_topics,), float64, optional
        Σ_w A_kw as kept so far (summed afresh when not given); a snapshot saves them so that
        a reloaded model rounds as the one that saved it.
    """

    def __init__(self, scaled: torch.Tensor, scale: float = 1.0, offset: float = 0.0,
                 scaled_row_sums: torch.Tensor | None = None) -> None:
        self.scaled = scaled
        self.scale = float(scale)
        self.offset = float(offset)
        self._scaled_row_sums = scaled.sum(1) if scaled_row_sums is None else scaled_row_sums

    @property
    def shape(self) -> tuple[int, int]:
        return int(self.scaled.shape[0]), int(self.scaled.shape[1])

    @property
    def device(self) -> torch.device:
        return self.scaled.device

    def dense(self) -> torch.Tensor:
        """λ whole: shape (n_topics, n_codewords), float64 (a new tensor)."""
        return self.scaled * self.scale + self.offset

    def row_sums(self) -> torch.Tensor:
        """Σ_w λ_kw: shape (n_topics,), float64."""
        return self._scaled_row_sums * self.scale + self.offset * self.shape[1]

    def column_excess(self, eta: float) -> torch.Tensor:
        """Σ_k (λ_kw - η), each column's mass over the prior: shape (n_codewords,)."""
        return self.scaled.sum(0) * self.scale + self.shape[0] * (self.offset - eta)

    def columns(self, columns: np.ndarray, eta: float) -> torch.Tensor:
        """λ at some columns: shape (n_topics, len(columns)); a column of -1 (a codeword λ does
        not hold) reads as the prior η."""
        unseen = columns < 0
        index = torch.as_tensor(np.where(unseen, 0, columns), device=self.device)
        gathered = self.scaled[:, index] * self.scale + self.offset
        if unseen.any():
            gathered[:, torch.as_tensor(unseen, device=self.device)] = eta
        return gathered

    def decay(self, rho: float, eta: float) -> None:
        """λ ← (1 - ρ) λ + ρ η, in O(1)."""
        self.scale *= 1.0 - rho
        self.offset = (1.0 - rho) * self.offset + rho * eta
        if self.scale < FOLD_BELOW:
            self.fold()

    def add(self, columns: torch.Tensor, values: torch.Tensor, weight: float) -> None:
        """λ[:, columns] += weight · values (values of shape (n_topics, len(columns)); the
        columns distinct)."""
        scaled = values * (weight / self.scale)
        self.scaled.index_add_(1, columns, scaled)
        self._scaled_row_sums += scaled.sum(1)

    def append_columns(self, values: torch.Tensor) -> None:
        """New columns at the end whose λ is ``values``, shape (n_topics, n)."""
        scaled = (values - self.offset) / self.scale
        self.scaled = torch.cat([self.scaled, scaled], dim=1)
        self._scaled_row_sums = self._scaled_row_sums + scaled.sum(1)

    def append_rows(self, values: torch.Tensor) -> None:
        """New rows at the end whose λ is ``values``, shape (n, n_codewords)."""
        scaled = (values - self.offset) / self.scale
        self.scaled = torch.cat([self.scaled, scaled], dim=0)
        self._scaled_row_sums = torch.cat([self._scaled_row_sums, scaled.sum(1)])

    def keep_rows(self, keep: torch.Tensor) -> None:
        """Only the rows where the boolean ``keep`` is true."""
        self.scaled = self.scaled[keep]
        self._scaled_row_sums = self._scaled_row_sums[keep]

    def keep_columns(self, keep: torch.Tensor) -> None:
        """Only the columns where the boolean ``keep`` is true; the row sums summed afresh."""
        self.scaled = self.scaled[:, keep]
        self._scaled_row_sums = self.scaled.sum(1)

    def fold(self) -> None:
        """A ← c A + b, c = 1, b = 0: λ unchanged up to rounding, the row sums afresh."""
        self.scaled = self.dense()
        self.scale, self.offset = 1.0, 0.0
        self._scaled_row_sums = self.scaled.sum(1)

    def to_numpy(self) -> tuple[np.ndarray, np.ndarray, float, float]:
        """(A, Σ_w A_kw, c, b) as float64 arrays and floats: what a snapshot saves."""
        return (self.scaled.cpu().numpy().copy(), self._scaled_row_sums.cpu().numpy().copy(),
                self.scale, self.offset)

    @classmethod
    def from_numpy(cls, scaled: np.ndarray, scaled_row_sums: np.ndarray | None, scale: float,
                   offset: float, device: torch.device) -> LazyLambda:
        """The inverse of `to_numpy` (row sums None: summed afresh)."""
        def tensor(a: np.ndarray) -> torch.Tensor:
            return torch.as_tensor(np.asarray(a, dtype=np.float64).copy(), dtype=DTYPE,
                                   device=device)

        return cls(tensor(scaled), scale, offset,
                   None if scaled_row_sums is None else tensor(scaled_row_sums))
