"""Shared input handling of the calculi: tracks of points, one row per frame.

A track is an array of shape (T, D); a single point of shape (D,) stands for a static object
and broadcasts to every frame. A frame where a coordinate is not finite has no relation.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from transforms.errors import LengthMismatchError, ShapeError

MISSING = ""
"""The value of a frame without a relation (an input point was NaN or infinite)."""

MISSING_CODE = -1
"""The same, where relations are integer codes into a vocabulary."""


def decode(vocabulary: ArrayLike, codes: ArrayLike) -> NDArray[np.str_]:
    """Relation strings from codes into ``vocabulary``: :data:`MISSING` where a code is -1."""
    table = np.append(np.asarray(vocabulary, dtype=str), MISSING)  # code -1 picks the last
    return table[np.asarray(codes, dtype=np.int64)]


def as_track(name: str, points: ArrayLike, dims: tuple[int, ...]) -> NDArray[np.float64]:
    """Return ``points`` as a float64 array of shape (T, D) or (1, D), with D in ``dims``.

    Raises :class:`~transforms.errors.ShapeError` naming the argument ``name`` otherwise.
    """
    array = np.asarray(points, dtype=np.float64)
    if array.ndim == 1:
        array = array[np.newaxis, :]
    if array.ndim != 2 or array.shape[1] not in dims:
        expected = " or ".join(f"(T, {d}) or ({d},)" for d in dims)
        raise ShapeError(name, np.shape(points), expected)
    return array


def common_length(**tracks: NDArray[np.float64]) -> int:
    """The frame count T shared by tracks of shape (T, D) or (1, D); (1, D) tracks broadcast."""
    lengths = {name: len(track) for name, track in tracks.items() if len(track) != 1}
    if len(set(lengths.values())) > 1:
        raise LengthMismatchError("tracks", lengths)
    return next(iter(lengths.values()), 1)


def finite_frames(n_frames: int, *tracks: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Boolean mask of shape (n_frames,): True where every coordinate of every track is finite."""
    ok = np.ones(n_frames, dtype=bool)
    for track in tracks:
        ok &= np.isfinite(track).all(axis=1)
    return ok


def zero_filled(track: NDArray[np.float64]) -> NDArray[np.float64]:
    """``track`` with non-finite coordinates set to 0, so that masked frames raise no warnings."""
    return np.where(np.isfinite(track), track, 0.0)
