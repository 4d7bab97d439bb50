"""QSRlib's "median" filter, which is a mode filter over qualitative values (DESIGN §8).

QSRlib smooths each relation sequence with ``qsrlib_utils.filters.median_filter``. With window
``n``: a sequence shorter than ``2n + 1`` is returned as it is; the first ``n`` outputs are the
mode of ``data[0:n]`` where that mode is unique, else ``data[n-1]``; for ``i >= n`` the window is
the previous ``n`` *filtered* outputs plus the raw ``data[i:i+n+1]`` (shorter at the tail), and
its mode is appended where it is unique, the previous output where it is tied.

Because the window holds earlier outputs the filter is recursive, so it cannot be one numpy
expression. It is still cheap: while the last ``n`` outputs all equal ``v`` the next output can
only be ``v`` or, where ``data[i:i+n+1]`` is a full run of one other value ``w``, that ``w`` (see
:func:`_next_switch`). The loop therefore jumps from switch to switch over the runs of the input
and does frame-by-frame work, with counts updated incrementally, only in the ``n`` frames or so
after each switch.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from transforms.errors import InvalidParameterError, ShapeError

__all__ = ["mode_filter", "mode_filter_codes"]


def mode_filter(values: ArrayLike, window: int) -> NDArray:
    """Smooth a sequence of qualitative values exactly as QSRlib's ``median_filter``.

    Parameters
    ----------
    values : array_like of shape (T,)
        Relation values of one row in frame order: strings or integer codes.
    window : int
        QSRlib's ``n`` (the paper uses 10): the number of earlier outputs in each window, and one
        less than the number of raw values in it. At least 1.

    Returns
    -------
    ndarray of shape (T,)
        The filtered values, of the input's dtype; a copy of the input if ``T < 2 * window + 1``.
    """
    if isinstance(window, bool) or not isinstance(window, int | np.integer) or window < 1:
        raise InvalidParameterError("window", window, "an integer >= 1")
    data = np.asarray(values)
    if data.ndim != 1:
        raise ShapeError("values", data.shape, "(T,)")
    n = int(window)
    if len(data) < 2 * n + 1:
        return data.copy()
    vocabulary, codes = np.unique(data, return_inverse=True)
    return vocabulary[_mode_filter_codes(codes.astype(np.int64), n, len(vocabulary))]


def mode_filter_codes(codes: ArrayLike, window: int) -> NDArray[np.int64]:
    """:func:`mode_filter` for values that are already small non-negative integer codes.

    Skips the re-coding of the values (``np.unique``), which is most of the cost of filtering
    a short row.

    Parameters
    ----------
    codes : array_like of int, shape (T,)
        Codes in ``[0, V)`` with V not much larger than the number of distinct codes.
    window : int
        As for :func:`mode_filter`.

    Returns
    -------
    ndarray of int64, shape (T,)
    """
    data = np.asarray(codes, dtype=np.int64)
    if data.ndim != 1:
        raise ShapeError("codes", data.shape, "(T,)")
    if data.size and data.min() < 0:
        raise InvalidParameterError("codes", int(data.min()), "codes >= 0")
    if isinstance(window, bool) or not isinstance(window, int | np.integer) or window < 1:
        raise InvalidParameterError("window", window, "an integer >= 1")
    if len(data) < 2 * window + 1 or (data == data[0]).all():
        return data.copy()  # a constant row is its own mode everywhere (e.g. a far object)
    return _mode_filter_codes(data, int(window), int(data.max()) + 1)


def _runs(codes: NDArray[np.int64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Start index and length of each maximal run of equal codes."""
    starts = np.flatnonzero(np.concatenate(([True], codes[1:] != codes[:-1])))
    lengths = np.diff(np.append(starts, len(codes)))
    return starts, lengths


def _next_switch(
    i: int,
    v: int,
    codes: list[int],
    long_starts: list[int],
    long_lasts: list[int],
    cursor: int,
) -> tuple[int, int]:
    """First ``j >= i`` where ``codes[j:j+n+1]`` is one full run of a value other than ``v``.

    That is the only way the output can change while the previous ``n`` outputs are all ``v``:
    with ``a >= 1`` copies of ``v`` among the raw values, ``v`` counts ``n + a`` against at most
    ``n + 1 - a`` for any other value; with none, another value wins only with all ``n + 1`` raw
    slots, and ``n`` of them merely tie (the tie keeps ``v``).

    ``long_starts[r]`` and ``long_lasts[r]`` are, for each run of at least ``n + 1`` equal codes,
    its first index and the last ``j`` from which ``n + 1`` codes of it remain. ``cursor`` is
    where to resume the scan of those runs: the runs before it end before ``i``. Returns ``j``
    (``len(codes)`` if there is none) and the new cursor.
    """
    while cursor < len(long_starts):
        if long_lasts[cursor] < i:
            cursor += 1
            continue
        j = max(i, long_starts[cursor])
        if codes[j] != v:
            return j, cursor
        cursor += 1
    return len(codes), cursor


def _mode_filter_codes(codes: NDArray[np.int64], n: int, n_values: int) -> NDArray[np.int64]:
    """:func:`mode_filter` on integer codes in ``[0, n_values)``, with ``len(codes) >= 2n + 1``."""
    total = len(codes)
    data = codes.tolist()  # Python ints: indexing a list is much cheaper than a numpy array
    out = [0] * total

    first_counts = np.bincount(codes[:n], minlength=n_values)
    top = first_counts.max()
    first = (
        int(np.argmax(first_counts)) if np.count_nonzero(first_counts == top) == 1 else data[n - 1]
    )
    out[:n] = [first] * n

    starts, lengths = _runs(codes)
    long = lengths >= n + 1
    long_starts = starts[long].tolist()
    long_lasts = (starts[long] + lengths[long] - (n + 1)).tolist()
    cursor = 0

    i = n
    tail = n  # how many of the last outputs equal out[i-1]
    counts: list[int] | None = None  # value counts of the window at i, when kept up to date
    while i < total:
        if tail >= n:
            v = out[i - 1]
            j, cursor = _next_switch(i, v, data, long_starts, long_lasts, cursor)
            out[i:j] = [v] * (j - i)
            if j == total:
                break
            out[j] = data[j]
            i, tail, counts = j + 1, 1, None
            continue

        if counts is None:
            # After a jump: count the window at i from scratch (2n + 1 values at most).
            counts = [0] * n_values
            for x in out[i - n : i]:
                counts[x] += 1
            for x in data[i : i + n + 1]:
                counts[x] += 1
        top = max(counts)
        # A unique mode wins; a tie keeps the previous output.
        value = counts.index(top) if counts.count(top) == 1 else out[i - 1]
        out[i] = value
        tail = tail + 1 if value == out[i - 1] else 1

        # Slide the window from i to i + 1: out[i-n] leaves and out[i] joins the filtered half;
        # data[i] leaves and data[i+n+1] (if any) joins the raw half.
        counts[out[i - n]] -= 1
        counts[value] += 1
        counts[data[i]] -= 1
        if i + n + 1 < total:
            counts[data[i + n + 1]] += 1
        i += 1
    return np.asarray(out, dtype=np.int64)
