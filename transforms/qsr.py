"""Qualitative spatial relations, computed as QSRlib computes them (DESIGN §8).

The calculi are the ones of the source paper: TPCC between body joints in the camera frame, QDC
between a joint and a key object in the map frame, and QTC_B (or QTC_C, QTC_BC) for the motion of
a joint relative to a key object. Each function takes whole tracks, one row per frame, and
returns one relation string per frame (per pair of consecutive frames for QTC), vectorised with
numpy. The arithmetic follows QSRlib's step by step, so that the relations agree with QSRlib's own
test vectors bit for bit, including at sector and threshold boundaries.

A frame where an input coordinate is not finite (a joint that was not tracked) has no relation:
its value is :data:`MISSING`, the empty string.

QTC lives in :mod:`transforms.qtc`, the mode filter that smooths each relation sequence in
:mod:`transforms.filters`, and the parameters of the whole encoding are
:class:`transforms.params.QSRParams`; all are re-exported here, so that
``from transforms.qsr import qtc_b, mode_filter, QSRParams`` works. Each calculus also has a
``*_codes`` form that returns integer codes into its vocabulary (-1 where missing), which is
what the encoder works on.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from transforms._tracks import (
    MISSING,
    MISSING_CODE,
    as_track,
    common_length,
    decode,
    finite_frames,
    zero_filled,
)
from transforms.errors import InvalidParameterError, ShapeError
from transforms.filters import mode_filter
from transforms.params import QSRParams
from transforms.qtc import qtc_b, qtc_bc, qtc_c, qtc_codes

__all__ = [
    "MISSING",
    "TPCC_RELATIONS",
    "QSRParams",
    "mode_filter",
    "qdc",
    "qdc_codes",
    "qtc_b",
    "qtc_bc",
    "qtc_c",
    "qtc_codes",
    "tpcc",
    "tpcc_codes",
]

TPCC_RELATIONS = (
    "dlf", "dfl", "dsl", "dbl", "dlb", "dsb", "drb", "dbr", "dsr", "dfr", "drf", "dsf",
    "clf", "cfl", "csl", "cbl", "clb", "csb", "crb", "cbr", "csr", "cfr", "crf", "csf",
    "sam",
)  # fmt: skip
"""The 25 TPCC relations, in QSRlib's order."""

# QSRlib's eight sectors of the relative angle, counter-clockwise from the origin-to-relatum ray
# continued beyond the relatum ("back").
_TPCC_SECTORS = ("lb", "bl", "fl", "lf", "rf", "fr", "br", "rb")
# QSRlib computes the sector size as a Python float; dividing by the very same float keeps the
# sector of an angle that lies on a boundary identical to QSRlib's.
_TPCC_SECTOR_SIZE = 2 * math.pi / len(_TPCC_SECTORS)
_TWO_PI = 2 * math.pi
# Lookup table of the 32 non-"sam" relations: index = 16 * close + 8 * straight + sector. In a
# straight case QSRlib keeps the distance letter and the second letter of the sector name.
_TPCC_TABLE = np.array(
    [
        distance + (sector[0] if not straight else "s") + sector[1]
        for distance in ("d", "c")
        for straight in (False, True)
        for sector in _TPCC_SECTORS
    ]
)
# The same table as codes into TPCC_RELATIONS (a straight relation sits in two sectors).
_TPCC_TABLE_CODES = np.array([TPCC_RELATIONS.index(r) for r in _TPCC_TABLE], dtype=np.int64)
_SAM = TPCC_RELATIONS.index("sam")


# Within these margins of a sector boundary (in sectors) or of a "straight" threshold (in sine),
# the relative angle and its sine are recomputed with the math module (see _relative_angle).
_SECTOR_MARGIN = 1e-9
_SINE_MARGIN = 1e-12


def _relative_angle(
    o: NDArray[np.float64], r: NDArray[np.float64], c: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """QSRlib's TPCC angle at the relatum, in [0, 2π], and the absolute value of its sine.

    numpy's SIMD ``arctan2`` and ``sin`` may differ from the C library's (which QSRlib calls
    through ``math``) by an ulp or two. That only matters where an angle lies on a sector
    boundary, which integer coordinates hit often (an angle of exactly π/4), or where the sine
    lies on a "straight" threshold; those few frames are recomputed with ``math``, the others
    keep the vectorised result.
    """
    ray = np.arctan2(r[:, 1] - o[:, 1], r[:, 0] - o[:, 0])
    ray = np.where(ray < 0, ray + _TWO_PI, ray)
    towards = np.arctan2(c[:, 1] - r[:, 1], c[:, 0] - r[:, 0])
    towards = np.where(towards < 0, towards + _TWO_PI, towards)
    angle = towards - ray
    angle = np.where(angle < 0, angle + _TWO_PI, angle)
    sine = np.abs(np.sin(angle))

    in_sectors = angle / _TPCC_SECTOR_SIZE
    doubtful = (np.abs(in_sectors - np.rint(in_sectors)) < _SECTOR_MARGIN) | (
        (np.abs(sine - 0.00001) < _SINE_MARGIN) | (np.abs(sine - 0.99999) < _SINE_MARGIN)
    )
    o, r, c = (np.broadcast_to(p, (len(angle), 2)) for p in (o, r, c))
    for t in np.flatnonzero(doubtful).tolist():
        exact_ray = math.atan2(r[t, 1] - o[t, 1], r[t, 0] - o[t, 0])
        exact_ray += _TWO_PI if exact_ray < 0 else 0.0
        exact_towards = math.atan2(c[t, 1] - r[t, 1], c[t, 0] - r[t, 0])
        exact_towards += _TWO_PI if exact_towards < 0 else 0.0
        exact = exact_towards - exact_ray
        exact += _TWO_PI if exact < 0 else 0.0
        angle[t] = exact
        sine[t] = math.fabs(math.sin(exact))
    return angle, sine


def tpcc(origin: ArrayLike, relatum: ArrayLike, referent: ArrayLike) -> NDArray[np.str_]:
    """Ternary Point Configuration Calculus relation of a referent, per frame.

    The origin-to-relatum ray sets the point of view. The first letter says whether the referent
    is farther from the relatum than the origin is (``d``) or not (``c``); the next two name the
    sector of the angle at the relatum between the ray and the referent (``lb bl fl lf rf fr br
    rb``, counter-clockwise from "straight back"), or ``s`` + ``b``/``l``/``f``/``r`` where the
    angle is within 1e-5 (in sine) of a multiple of π/2. A referent on the relatum is ``sam``.

    Parameters
    ----------
    origin, relatum, referent : array_like of shape (T, 2) or (2,)
        Points in a plane (for the paper: head, torso and a hand or shoulder in the camera's
        x, y), any unit. A (2,) point is used at every frame.

    Returns
    -------
    ndarray of str, shape (T,)
        One of :data:`TPCC_RELATIONS` per frame, or :data:`MISSING` where a point is not finite.
        Where origin and relatum coincide the relation is undefined; like QSRlib, a value is
        still returned.
    """
    return decode(TPCC_RELATIONS, tpcc_codes(origin, relatum, referent))


def tpcc_codes(origin: ArrayLike, relatum: ArrayLike, referent: ArrayLike) -> NDArray[np.int64]:
    """:func:`tpcc` as integer codes: indices into :data:`TPCC_RELATIONS`, -1 where missing.

    Same parameters as :func:`tpcc`; returns an int64 array of shape (T,).
    """
    o = as_track("origin", origin, (2,))
    r = as_track("relatum", relatum, (2,))
    c = as_track("referent", referent, (2,))
    n_frames = common_length(origin=o, relatum=r, referent=c)
    ok = finite_frames(n_frames, o, r, c)
    o, r, c = (zero_filled(p) for p in (o, r, c))

    # Squares by multiplication and a plain square root, as QSRlib's math.sqrt(dx**2 + dy**2):
    # np.hypot rounds differently and would move the d/c boundary by an ulp.
    base = np.sqrt((o[:, 0] - r[:, 0]) ** 2 + (o[:, 1] - r[:, 1]) ** 2)
    dist = np.sqrt((c[:, 0] - r[:, 0]) ** 2 + (c[:, 1] - r[:, 1]) ** 2)
    angle, sine = _relative_angle(o, r, c)

    # An angle of -1e-17 wraps to exactly 2π in floating point, one past the last sector; it is
    # "straight back" either way, and sector 7 ("rb") turns into "sb" below like sector 0 would.
    sector = np.minimum((angle / _TPCC_SECTOR_SIZE).astype(np.int64), len(_TPCC_SECTORS) - 1)
    straight = (sine < 0.00001) | (sine > 0.99999)
    close = ~(dist > base)
    codes = _TPCC_TABLE_CODES[16 * close + 8 * straight + sector]
    codes = np.where(dist == 0, _SAM, codes)
    return np.where(ok, np.broadcast_to(codes, (n_frames,)), MISSING_CODE)


def qdc(
    subject: ArrayLike,
    obj: ArrayLike,
    boundaries: ArrayLike,
    labels: tuple[str, ...] | list[str],
) -> NDArray[np.str_]:
    """Qualitative Distance Calculus relation between a subject and an object, per frame.

    Label ``i`` covers distances in ``(boundaries[i-1], boundaries[i]]`` (upper bound inclusive,
    the first from 0); a distance beyond the last boundary gets the last label. With one label
    more than boundaries (the paper's ``touch near medium ignore`` for Δ = 0.25, 0.5, 1.0 m) the
    last label is exactly the region beyond Δ[-1]; with as many labels as boundaries (QSRlib's
    ``argd``) the last label also covers everything beyond.

    Parameters
    ----------
    subject : array_like of shape (T, 3), (T, 2), (3,) or (2,)
        The subject's positions (for the paper: a hand or the torso in the map frame), metres.
    obj : array_like of the same width
        The object's position, fixed (one point) or one per frame.
    boundaries : array_like of float, shape (B,)
        Strictly increasing distance thresholds Δ, same unit as the points.
    labels : sequence of str, length B or B + 1
        The label of each region, nearest first.

    Returns
    -------
    ndarray of str, shape (T,)
        A label per frame, or :data:`MISSING` where an x or y coordinate is not finite. Where
        either z is NaN, the distance is taken in the (x, y) plane, as QSRlib does.
    """
    return decode(labels, qdc_codes(subject, obj, boundaries, labels))


def qdc_codes(
    subject: ArrayLike,
    obj: ArrayLike,
    boundaries: ArrayLike,
    labels: tuple[str, ...] | list[str],
) -> NDArray[np.int64]:
    """:func:`qdc` as integer codes: indices into ``labels``, -1 where missing.

    Same parameters as :func:`qdc`; returns an int64 array of shape (T,).
    """
    bounds = np.asarray(boundaries, dtype=np.float64)
    if bounds.ndim != 1 or bounds.size == 0 or np.any(np.diff(bounds) <= 0):
        raise InvalidParameterError("boundaries", boundaries, "a strictly increasing sequence")
    if len(labels) not in (bounds.size, bounds.size + 1):
        raise InvalidParameterError(
            "labels", labels, f"{bounds.size} or {bounds.size + 1} labels for the boundaries"
        )
    s = as_track("subject", subject, (2, 3))
    o = as_track("obj", obj, (2, 3))
    if s.shape[1] != o.shape[1]:
        raise ShapeError("obj", np.shape(obj), f"(T, {s.shape[1]}) or ({s.shape[1]},) like subject")
    n_frames = common_length(subject=s, obj=o)
    ok = finite_frames(n_frames, s[:, :2], o[:, :2])
    s, o = s.copy(), o.copy()
    s[:, :2], o[:, :2] = zero_filled(s[:, :2]), zero_filled(o[:, :2])

    planar = np.square(s[:, 0] - o[:, 0]) + np.square(s[:, 1] - o[:, 1])
    if s.shape[1] == 3:
        dz = np.square(s[:, 2] - o[:, 2])
        with np.errstate(invalid="ignore"):  # an infinite z on both sides is NaN, so planar
            squared = np.where(np.isnan(dz), planar, planar + dz)
    else:
        squared = planar
    distance = np.broadcast_to(np.sqrt(squared), (n_frames,))
    # searchsorted "left" finds the first boundary >= d, which is QSRlib's `if d <= threshold`.
    region = np.minimum(np.searchsorted(bounds, distance), len(labels) - 1)
    return np.where(ok, region, MISSING_CODE)
