"""Relation sequences to intervals: QSRlib's "episodes" (DESIGN §8).

A *row* is one relation sequence of a document: one (graph, subject, object) triple, e.g.
(camera, left_hand, head-torso) for TPCC or (map, right_hand, sink) for QDC+QTC. The rows of a
document are held as one matrix of integer value codes of shape (R, T), one column per frame,
with :data:`MISSING_CODE` where a row has no value at a frame (a joint was not tracked, or a QDC
value is the "ignore" region). Codes index a vocabulary of value strings, so the work is done on
integers and the strings are looked up once at the end.

An *interval* is a maximal run of consecutive frames where a row is present with one value;
its frames are inclusive, ``[start, end]``. Unlike QSRlib's ``compute_episodes``, which joins
the frames a row is present on, a frame where the row is missing ends the interval: there is
no relation to hold over it.

The pipeline per document (see :mod:`transforms.encoding`): the relation codes of each calculus
(``tpcc_codes``, ``qdc_codes``, ``qtc_codes``), one row per sequence -> :func:`filter_rows`
(QSRlib filters each calculus on its own) -> for map rows, :func:`combine_map_codes` ->
:func:`episodes`. The ``*_values`` and ``*_strings`` functions do the same on relation strings.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from transforms._tracks import MISSING, MISSING_CODE, decode
from transforms.errors import ShapeError
from transforms.filters import mode_filter_codes

__all__ = [
    "MISSING_CODE",
    "Episodes",
    "combine_map_codes",
    "combine_map_values",
    "decode_values",
    "encode_values",
    "episodes",
    "filter_rows",
    "filter_strings",
    "filter_values",
]


@dataclass(frozen=True)
class Episodes:
    """Intervals of a set of rows, as columns (one entry per interval).

    Attributes
    ----------
    row : ndarray of int64, shape (N,)
        The row (index into the caller's rows) the interval belongs to.
    value : ndarray of int64, shape (N,)
        The value code; the caller's vocabulary turns it into the relation string.
    start, end : ndarray of int64, shape (N,)
        First and last frame of the interval, inclusive, as column indices of the input.

    Intervals are ordered by row, then by start.
    """

    row: NDArray[np.int64]
    value: NDArray[np.int64]
    start: NDArray[np.int64]
    end: NDArray[np.int64]

    def __len__(self) -> int:
        return len(self.row)


def _matrix(name: str, values: ArrayLike) -> NDArray:
    array = np.asarray(values)
    if array.ndim == 1:
        array = array[np.newaxis, :]
    if array.ndim != 2:
        raise ShapeError(name, array.shape, "(R, T): one row per relation sequence")
    return array


def encode_values(
    values: ArrayLike, missing: str = MISSING
) -> tuple[NDArray[np.int64], NDArray[np.str_]]:
    """Turn relation strings into integer codes.

    Parameters
    ----------
    values : array_like of str, shape (R, T) or (T,)
        The relation of each row at each frame, ``missing`` where there is none.
    missing : str, default ""
        The string that marks a frame without a value.

    Returns
    -------
    codes : ndarray of int64, shape (R, T)
        Index into ``vocabulary``, or :data:`MISSING_CODE`.
    vocabulary : ndarray of str, shape (V,)
        The distinct values, sorted; ``missing`` is not among them.
    """
    array = _matrix("values", values).astype(str)
    vocabulary, codes = np.unique(array, return_inverse=True)
    codes = codes.reshape(array.shape).astype(np.int64)
    gap = np.searchsorted(vocabulary, missing)
    if gap < len(vocabulary) and vocabulary[gap] == missing:
        # Drop `missing` from the vocabulary and shift the codes above it down by one.
        codes = np.where(codes == gap, MISSING_CODE, codes - (codes > gap))
        vocabulary = np.delete(vocabulary, gap)
    return codes, vocabulary


def decode_values(codes: ArrayLike, vocabulary: ArrayLike) -> NDArray[np.str_]:
    """The inverse of :func:`encode_values`: codes of any shape to strings, ``MISSING`` for -1."""
    return decode(vocabulary, codes)


def filter_values(codes: ArrayLike, window: int) -> NDArray[np.int64]:
    """QSRlib's mode filter on one row, over the frames where the row is present.

    QSRlib filters the list of the relations a row has, wherever they are, and writes each
    filtered value back at its frame: missing frames are skipped, not treated as a value, and
    stay missing.

    Parameters
    ----------
    codes : array_like of int, shape (T,)
        Value codes of one row, :data:`MISSING_CODE` where missing.
    window : int
        The filter window ``n`` (see :func:`transforms.filters.mode_filter`).

    Returns
    -------
    ndarray of int64, shape (T,)
    """
    row = np.asarray(codes, dtype=np.int64)
    present = row != MISSING_CODE
    out = row.copy()
    out[present] = mode_filter_codes(row[present], window)
    return out


def filter_rows(codes: ArrayLike, window: int) -> NDArray[np.int64]:
    """:func:`filter_values` on each row of a code matrix of shape (R, T)."""
    matrix = _matrix("codes", codes).astype(np.int64)
    return np.stack([filter_values(row, window) for row in matrix]) if len(matrix) else matrix


def filter_strings(values: ArrayLike, window: int) -> NDArray[np.str_]:
    """:func:`filter_values` on each row of a matrix of relation strings of shape (R, T).

    ``MISSING`` marks the frames a row is absent from; they stay missing.
    """
    codes, vocabulary = encode_values(values)
    return decode_values(filter_rows(codes, window), vocabulary)


def episodes(codes: ArrayLike) -> Episodes:
    """Maximal runs of equal, present values in each row.

    Parameters
    ----------
    codes : array_like of int, shape (R, T) or (T,)
        Value codes, :data:`MISSING_CODE` where a row has no value.

    Returns
    -------
    Episodes
        One entry per run, ordered by row then start; frames are column indices.
    """
    matrix = _matrix("codes", codes).astype(np.int64)
    n_rows, n_frames = matrix.shape
    # A missing column on each side makes every run start after a change and end before one.
    padded = np.full((n_rows, n_frames + 2), MISSING_CODE, dtype=np.int64)
    padded[:, 1:-1] = matrix
    changes = padded[:, 1:] != padded[:, :-1]  # changes[:, t]: between column t-1 and t
    present = matrix != MISSING_CODE
    starts = changes[:, :-1] & present  # a run starts at t where t differs from t-1
    ends = changes[:, 1:] & present  # ... and ends at t where t+1 differs from t
    # np.nonzero walks the matrix row by row, so starts and ends pair up in order.
    start_rows, start_frames = np.nonzero(starts)
    _, end_frames = np.nonzero(ends)
    return Episodes(
        row=start_rows.astype(np.int64),
        value=matrix[start_rows, start_frames],
        start=start_frames.astype(np.int64),
        end=end_frames.astype(np.int64),
    )


def combine_map_codes(
    qdc: ArrayLike,
    qdc_vocabulary: ArrayLike,
    qtc: ArrayLike,
    qtc_vocabulary: ArrayLike,
    ignore: str,
) -> tuple[NDArray[np.int64], NDArray[np.str_]]:
    """Join the QDC and QTC relations of map rows into one value per frame, e.g. ``near|-,0``.

    QTC has a value per step from frame t-1 to t, stamped at t; the map sequence therefore
    starts at frame 1 and the QDC value at frame 0 is unused. Frames whose QDC value is the
    ``ignore`` region are missing: their intervals would be dropped anyway, and marking the
    frames missing drops them without splitting or joining any other interval.

    Parameters
    ----------
    qdc : array_like of int, shape (R, T)
        QDC codes of each map row (subject, object) per frame, :data:`MISSING_CODE` where none.
    qdc_vocabulary : array_like of str, shape (Vd,)
        The QDC label of each code.
    qtc : array_like of int, shape (R, T-1)
        QTC codes per step, the step ending at frame t in column t-1.
    qtc_vocabulary : array_like of str, shape (Vq,)
        The QTC relation of each code.
    ignore : str
        The QDC label of the region beyond the last boundary.

    Returns
    -------
    codes : ndarray of int64, shape (R, T)
        Code ``d * Vq + q`` for QDC code d and QTC code q; column 0, and frames where either
        part is missing or QDC is ``ignore``, hold :data:`MISSING_CODE`.
    vocabulary : ndarray of str, shape (Vd * Vq,)
        ``"<qdc>|<qtc>"`` for each code.
    """
    distance = _matrix("qdc", qdc).astype(np.int64)
    motion = _matrix("qtc", qtc).astype(np.int64)
    expected = (distance.shape[0], distance.shape[1] - 1)
    if motion.shape != expected:
        raise ShapeError("qtc", motion.shape, f"(R, T-1) = {expected!r}")
    distance_labels = np.asarray(qdc_vocabulary, dtype=str)
    motion_labels = np.asarray(qtc_vocabulary, dtype=str)
    vocabulary = np.char.add(
        np.char.add(np.repeat(distance_labels, len(motion_labels)), "|"),
        np.tile(motion_labels, len(distance_labels)),
    )
    later = distance[:, 1:]
    ignored = np.isin(later, np.flatnonzero(distance_labels == ignore))
    valid = (later != MISSING_CODE) & ~ignored & (motion != MISSING_CODE)
    codes = np.full(distance.shape, MISSING_CODE, dtype=np.int64)
    codes[:, 1:] = np.where(valid, later * len(motion_labels) + motion, MISSING_CODE)
    return codes, vocabulary


def combine_map_values(qdc: ArrayLike, qtc: ArrayLike, ignore: str) -> NDArray[np.str_]:
    """:func:`combine_map_codes` on relation strings.

    Parameters
    ----------
    qdc : array_like of str, shape (R, T)
        QDC relation of each map row per frame, :data:`MISSING` where none.
    qtc : array_like of str, shape (R, T-1)
        QTC relation per step, the step ending at frame t in column t-1.
    ignore : str
        The QDC label of the region beyond the last boundary.

    Returns
    -------
    ndarray of str, shape (R, T)
        ``"<qdc>|<qtc>"`` per frame, :data:`MISSING` where :func:`combine_map_codes` has none.
    """
    distance, distance_labels = encode_values(qdc)
    motion, motion_labels = encode_values(qtc)
    codes, vocabulary = combine_map_codes(distance, distance_labels, motion, motion_labels, ignore)
    return decode(vocabulary, codes)
