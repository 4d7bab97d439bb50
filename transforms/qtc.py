"""Qualitative Trajectory Calculus, as QSRlib's "simplified" QTC computes it (DESIGN §8).

QSRlib ``qtcbs``, ``qtccs`` and ``qtcbcs`` with ``validate`` off and ``no_collapse`` on: one value
per pair of consecutive frames, stamped at the later one, in the (x, y) plane. The names ``k`` and
``l`` for the two points are those of the QTC literature and of QSRlib.

The double cross at frame t-1 is built with QSRlib's own sequence of floating-point operations
(translate, rotate, translate), so that a point that lies exactly on a line of the cross gets the
same symbol as in QSRlib. Two differences remain, both at the level of rounding: QSRlib measures
the distance to a line with ``numpy.linalg.det``, this module with the equivalent cross product,
which can differ by an ulp where a point is exactly ``quantisation`` away from a line; and a point
that did not move gets 0 here, as DESIGN §8 says, where QSRlib, with a quantisation of 0, mostly
reads the 1e-17 by which its cross misses the point as motion (only exactly representable
geometry, as in its integer test worlds, gives it 0).
"""

from __future__ import annotations

import itertools
import math
import numbers

import numpy as np
from numpy.typing import ArrayLike, NDArray

from transforms._tracks import (
    MISSING_CODE,
    as_track,
    common_length,
    decode,
    finite_frames,
    zero_filled,
)
from transforms.errors import InvalidParameterError, ShapeError

__all__ = [
    "QTC_BC_RELATIONS",
    "QTC_B_RELATIONS",
    "QTC_C_RELATIONS",
    "QTC_RELATIONS",
    "qtc_b",
    "qtc_bc",
    "qtc_c",
    "qtc_codes",
]

# QTC symbols in QSRlib's text form: -1 -> "-", 0 -> "0", 1 -> "+".
_QTC_SYMBOLS = ("-", "0", "+")

QTC_B_RELATIONS = tuple(",".join(pair) for pair in itertools.product(_QTC_SYMBOLS, repeat=2))
"""The 9 QTC_B relations ``q1,q2``; a tuple's base-3 number (``-`` = 0) is its index."""
QTC_C_RELATIONS = tuple(",".join(four) for four in itertools.product(_QTC_SYMBOLS, repeat=4))
"""The 81 QTC_C relations ``q1,q2,q4,q5``, indexed likewise."""
QTC_BC_RELATIONS = QTC_B_RELATIONS + QTC_C_RELATIONS
"""The 90 QTC_BC relations: the QTC_B pairs, then the QTC_C tuples."""
QTC_RELATIONS = {"qtc_b": QTC_B_RELATIONS, "qtc_c": QTC_C_RELATIONS, "qtc_bc": QTC_BC_RELATIONS}
"""The vocabulary of each QTC variant."""


def _is_distance(value: object) -> bool:
    return (
        isinstance(value, numbers.Real)
        and not isinstance(value, bool)
        and (math.isfinite(value) and value >= 0)
    )


def _side(
    px: NDArray, py: NDArray, x1: NDArray, y1: NDArray, x2: NDArray, y2: NDArray, q: float
) -> NDArray[np.int8]:
    """QSRlib's ``_test_constraint``: -1, 0 or +1 for the side of the line (x1,y1)->(x2,y2).

    -1 where the point lies to the right of the directed line (QSRlib's ``test > 0``) and more
    than ``q`` away from it, +1 to the left, 0 otherwise.
    """
    test = (px - x1) * (y2 - y1) - (x2 - x1) * (py - y1)
    length = np.sqrt(np.square(x2 - x1) + np.square(y2 - y1))
    # QSRlib divides |det| by the line length; where the two points coincide the line has no
    # length, test is 0 and the symbol is 0 whatever the distance, so 0 is a safe stand-in.
    away = np.divide(np.abs(test), length, out=np.zeros_like(test), where=length > 0)
    far_enough = away > q
    symbol = np.zeros(test.shape, dtype=np.int8)
    symbol[(test > 0) & far_enough] = -1
    symbol[(test < 0) & far_enough] = 1
    return symbol


def _qtc_components(
    k: ArrayLike,
    l: ArrayLike,  # noqa: E741 (QTC's name for the second point)
    quantisation: float,
) -> tuple[NDArray[np.int8], NDArray[np.bool_], NDArray[np.float64]]:
    """The full QTC_C tuple (q1, q2, q4, q5) for each step t-1 -> t, in QSRlib's double cross.

    Returns the components of shape (T-1, 4) in {-1, 0, 1}, the mask of steps where all four
    points are finite, shape (T-1,), and the k-l distance at the later frame, shape (T-1,).
    """
    if not _is_distance(quantisation):
        raise InvalidParameterError("quantisation", quantisation, "a finite distance >= 0")
    kk = as_track("k", k, (2, 3))[:, :2]
    ll = as_track("l", l, (2, 3))[:, :2]
    n_frames = common_length(k=kk, l=ll)
    if n_frames < 2:
        raise ShapeError("k", np.shape(k), "(T, 2) with T >= 2 frames for a motion relation")
    ok = finite_frames(n_frames, kk, ll)
    ok = ok[:-1] & ok[1:]  # a step needs both of its frames
    kk = zero_filled(np.broadcast_to(kk, (n_frames, 2)))
    ll = zero_filled(np.broadcast_to(ll, (n_frames, 2)))
    k0, k1, l0, l1 = kk[:-1], kk[1:], ll[:-1], ll[1:]

    # The double cross at t-1, built with QSRlib's own sequence of operations.
    # The connecting line, extended by half the k-l distance on both sides:
    ext_k = k0 + (k0 - l0) / 2
    ext_l = l0 + (l0 - k0) / 2
    # The perpendicular through k: from k0 to k0 + (-dy, dx), shifted back by half its length...
    d = l0 - k0
    perp_end = np.stack([k0[:, 0] + (-1 * d[:, 1]), k0[:, 1] + d[:, 0]], axis=1)
    shift = (k0 - perp_end) / 2
    perp_k0, perp_k1 = k0 + shift, perp_end + shift
    # ...and the same perpendicular moved onto l.
    perp_l0, perp_l1 = perp_k0 + d, perp_k1 + d

    q = quantisation
    # q1: k towards (-) or away from (+) l; q4: k to the left (-) or right (+) of the k-l line.
    q1 = _side(k1[:, 0], k1[:, 1], perp_k0[:, 0], perp_k0[:, 1], perp_k1[:, 0], perp_k1[:, 1], q)
    q4 = -_side(k1[:, 0], k1[:, 1], ext_k[:, 0], ext_k[:, 1], ext_l[:, 0], ext_l[:, 1], q)
    # q2, q5 likewise for l, with the lines turned around to look from l's side.
    q2 = _side(l1[:, 0], l1[:, 1], perp_l1[:, 0], perp_l1[:, 1], perp_l0[:, 0], perp_l0[:, 1], q)
    q5 = -_side(l1[:, 0], l1[:, 1], ext_l[:, 0], ext_l[:, 1], ext_k[:, 0], ext_k[:, 1], q)

    # A point that did not move at all lies on both lines through its old position, so its
    # symbols are 0. The cross is built in floating point, though, and a line can miss the old
    # position by an ulp, which with a quantisation of 0 would read as motion. Pin them to 0:
    # a static object is always 0 (DESIGN §8).
    k_still = (k1 == k0).all(axis=1)
    l_still = (l1 == l0).all(axis=1)
    q1[k_still], q4[k_still] = 0, 0
    q2[l_still], q5[l_still] = 0, 0

    components = np.stack([q1, q2, q4, q5], axis=1).astype(np.int8)
    distance = np.sqrt(np.power(k1[:, 0] - l1[:, 0], 2) + np.power(k1[:, 1] - l1[:, 1], 2))
    return components, ok, distance


def _index(components: NDArray[np.int8]) -> NDArray[np.int64]:
    """Base-3 index of QTC tuples of shape (N, 2) or (N, 4): their position in the tables."""
    index = np.zeros(len(components), dtype=np.int64)
    for column in range(components.shape[1]):
        index = 3 * index + (components[:, column] + 1)
    return index


def qtc_codes(
    k: ArrayLike,
    l: ArrayLike,  # noqa: E741
    variant: str = "qtc_b",
    quantisation: float = 0.0,
    distance_threshold: float = 1.22,
) -> NDArray[np.int64]:
    """QTC relations as integer codes: indices into ``QTC_RELATIONS[variant]``, -1 where missing.

    Parameters
    ----------
    k, l, quantisation
        As for :func:`qtc_b`.
    variant : {"qtc_b", "qtc_c", "qtc_bc"}
        Which QTC.
    distance_threshold : float, default 1.22
        For ``qtc_bc`` only, as for :func:`qtc_bc`.

    Returns
    -------
    ndarray of int64, shape (T-1,)
    """
    if variant not in QTC_RELATIONS:
        raise InvalidParameterError("variant", variant, f"one of {', '.join(QTC_RELATIONS)}")
    if not _is_distance(distance_threshold):
        raise InvalidParameterError("distance_threshold", distance_threshold, "a distance >= 0")
    components, ok, distance = _qtc_components(k, l, quantisation)
    if variant == "qtc_b":
        codes = _index(components[:, :2])
    elif variant == "qtc_c":
        codes = _index(components)
    else:  # the QTC_B pairs come first in QTC_BC_RELATIONS, then the QTC_C tuples
        codes = np.where(
            distance > distance_threshold,
            _index(components[:, :2]),
            len(QTC_B_RELATIONS) + _index(components),
        )
    return np.where(ok, codes, MISSING_CODE)


def qtc_b(
    k: ArrayLike,
    l: ArrayLike,  # noqa: E741
    quantisation: float = 0.0,
) -> NDArray[np.str_]:
    """QTC_B (QSRlib ``qtcbs``, validate off, no collapse) of k relative to l, per step.

    For each step from frame t-1 to t, ``q1`` is ``-`` if k moved towards l's position at t-1,
    ``+`` if it moved away and ``0`` if it ended within ``quantisation`` of the line through
    k(t-1) perpendicular to k(t-1)-l(t-1); ``q2`` is the same for l (``0`` for a static object).

    Parameters
    ----------
    k, l : array_like of shape (T, 2) or (T, 3), or one point
        Positions per frame (for the paper: a joint and a key object in the map frame), metres.
        Only x and y are used, as in QSRlib. A single point is static.
    quantisation : float, default 0.0
        The distance (same unit, per frame) a point must move off the perpendicular line before
        the motion counts.

    Returns
    -------
    ndarray of str, shape (T-1,)
        ``"q1,q2"`` (one of :data:`QTC_B_RELATIONS`) for the step ending at frame t, at index
        t-1; :data:`MISSING` where a point of the step is not finite. Where k and l coincide at
        t-1 the value is ``"0,0"``.
    """
    return decode(QTC_B_RELATIONS, qtc_codes(k, l, "qtc_b", quantisation))


def qtc_c(
    k: ArrayLike,
    l: ArrayLike,  # noqa: E741
    quantisation: float = 0.0,
) -> NDArray[np.str_]:
    """QTC_C (QSRlib ``qtccs``, validate off, no collapse) of k relative to l, per step.

    As :func:`qtc_b`, plus ``q4`` and ``q5``: whether k (then l) moved to the left (``-``) or the
    right (``+``) of the directed line from k(t-1) to l(t-1) (from l(t-1) to k(t-1) for l).

    Returns
    -------
    ndarray of str, shape (T-1,)
        ``"q1,q2,q4,q5"`` per step, :data:`MISSING` where a point of the step is not finite.
    """
    return decode(QTC_C_RELATIONS, qtc_codes(k, l, "qtc_c", quantisation))


def qtc_bc(
    k: ArrayLike,
    l: ArrayLike,  # noqa: E741
    quantisation: float = 0.0,
    distance_threshold: float = 1.22,
) -> NDArray[np.str_]:
    """QTC_BC (QSRlib ``qtcbcs``, validate off, no collapse) of k relative to l, per step.

    The QTC_C tuple where k and l are at most ``distance_threshold`` apart at the later frame of
    the step, the QTC_B pair where they are farther apart.

    Returns
    -------
    ndarray of str, shape (T-1,)
        ``"q1,q2,q4,q5"`` or ``"q1,q2"`` per step, :data:`MISSING` where a point is not finite.
    """
    codes = qtc_codes(k, l, "qtc_bc", quantisation, distance_threshold)
    return decode(QTC_BC_RELATIONS, codes)
