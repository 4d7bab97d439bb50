"""Which candidate objects people use: interaction evidence, stable ids, and the evaluation.

The paper keeps the segmented clusters "where people stop and what locations their body joints
interact with". Here a *hand sample* (one logged frame of a left or right hand, map frame) is
evidence for a candidate when the hand is within ``reach_m`` of one of the candidate's points
and moves slower than ``slow_speed_m_s``; each such sample counts once, for the nearest
candidate only.
A candidate's support is the count accumulated over the nights it was seen; the learned set is
the candidates whose support reaches ``min_support``.

Ids stay stable across nights: tonight's candidates are matched one-to-one to the previous
night's (Hungarian matching of centroids within ``match_radius_m``) and inherit their id and
support; the others get new ids. The same matching, against a manual file, is the evaluation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment
from scipy.spatial import cKDTree

from transforms.errors import LengthMismatchError, ShapeError
from transforms.objects_params import EvidenceParams


def hand_speeds(track: NDArray[np.int64], t_ns: NDArray[np.int64], xyz: NDArray[np.float64],
                max_gap_s: float = 2.0) -> NDArray[np.float64]:
    """Speed of each sample of many hand tracks, from the previous sample of the same track.

    Parameters
    ----------
    track : ndarray of int, shape (n,)
        Track of each sample (an observation and a hand); samples are sorted by track, then time.
    t_ns : ndarray of int64, shape (n,)
        Sample times, nanoseconds.
    xyz : ndarray of float, shape (n, 3)
        Hand positions, metres; NaN where the hand was not seen.
    max_gap_s : float
        No speed across a longer gap.

    Returns
    -------
    ndarray of float64, shape (n,)
        Metres per second; NaN for a track's first sample, after a gap, or next to a NaN.
    """
    track = np.asarray(track)
    t_ns = np.asarray(t_ns, np.int64)
    xyz = np.asarray(xyz, np.float64)
    if xyz.ndim != 2 or xyz.shape[1] != 3:
        raise ShapeError("xyz", xyz.shape, "(n, 3)")
    if not len(track) == len(t_ns) == len(xyz):
        raise LengthMismatchError("hand samples", {"track": len(track), "t_ns": len(t_ns),
                                                   "xyz": len(xyz)})
    speed = np.full(len(xyz), np.nan)
    if len(xyz) < 2:
        return speed
    dt = np.diff(t_ns) / 1e9
    step = np.linalg.norm(np.diff(xyz, axis=0), axis=1)
    valid = (np.diff(track) == 0) & (dt > 0) & (dt <= max_gap_s)
    with np.errstate(invalid="ignore", divide="ignore"):
        speed[1:] = np.where(valid, step / np.where(dt > 0, dt, 1.0), np.nan)
    return speed


def interaction_support(points: NDArray[np.float64], member: NDArray[np.int64],
                        n_candidates: int, hands: NDArray[np.float64],
                        speed: NDArray[np.float64], params: EvidenceParams) -> NDArray[np.int64]:
    """Hand samples that stop within reach of each candidate (each counted for the nearest).

    Distances are to the candidates' points, not to their boxes: a cluster that is not convex
    (two objects joined by a bridge of points) does not claim the space between its parts.

    Parameters
    ----------
    points : ndarray of shape (q, 3)
        The candidates' points, map frame, metres.
    member : ndarray of int, shape (q,)
        The candidate of each point, in ``[0, n_candidates)``.
    n_candidates : int
    hands : ndarray of shape (n, 3)
        Hand positions, map frame, metres (NaN rows are ignored).
    speed : ndarray of shape (n,)
        Hand speeds, metres per second (:func:`hand_speeds`; NaN is not slow).
    params : EvidenceParams

    Returns
    -------
    ndarray of int64, shape (n_candidates,)
    """
    points = np.asarray(points, np.float64).reshape(-1, 3)
    member = np.asarray(member, np.int64)
    hands = np.asarray(hands, np.float64).reshape(-1, 3)
    speed = np.asarray(speed, np.float64)
    if len(member) != len(points):
        raise LengthMismatchError("candidate points", {"points": len(points),
                                                       "member": len(member)})
    if len(speed) != len(hands):
        raise LengthMismatchError("hand samples", {"hands": len(hands), "speed": len(speed)})
    counts = np.zeros(n_candidates, np.int64)
    if not len(points) or not len(hands):
        return counts
    with np.errstate(invalid="ignore"):
        slow = np.isfinite(hands).all(axis=1) & (speed < params.slow_speed_m_s)
    distance, nearest = cKDTree(points).query(hands[slow], k=1,
                                              distance_upper_bound=params.reach_m)
    close = np.isfinite(distance)
    counts += np.bincount(member[nearest[close]], minlength=n_candidates)
    return counts


def merged_candidates(box_min: NDArray[np.float64], box_max: NDArray[np.float64],
                      known: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Which boxes hold one of the ``known`` positions (a merge of known objects).

    Parameters
    ----------
    box_min, box_max : ndarray of shape (k, 3), metres
    known : ndarray of shape (m, 3), metres

    Returns
    -------
    ndarray of bool, shape (k,)
    """
    box_min = np.asarray(box_min, np.float64).reshape(-1, 3)
    box_max = np.asarray(box_max, np.float64).reshape(-1, 3)
    known = np.asarray(known, np.float64).reshape(-1, 3)
    if not len(known) or not len(box_min):
        return np.zeros(len(box_min), bool)
    inside = (known[None] >= box_min[:, None]) & (known[None] <= box_max[:, None])
    return inside.all(axis=2).any(axis=1)


def match_within(a: NDArray[np.float64], b: NDArray[np.float64], radius_m: float
                 ) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
    """One-to-one matching of points ``a`` to points ``b`` within a radius (Hungarian).

    Pairs further apart than ``radius_m`` are never matched; among the rest the matching
    maximises the number of pairs, then minimises their total distance.

    Parameters
    ----------
    a : ndarray of shape (n, 3)
    b : ndarray of shape (m, 3)
    radius_m : float

    Returns
    -------
    ia, ib : ndarray of int64, shape (p,)
        Matched indices into ``a`` and ``b``, sorted by ``ia``.
    distance : ndarray of float64, shape (p,)
    """
    a = np.asarray(a, np.float64).reshape(-1, 3)
    b = np.asarray(b, np.float64).reshape(-1, 3)
    if not len(a) or not len(b):
        empty = np.zeros(0, np.int64)
        return empty, empty.copy(), np.zeros(0)
    d = np.linalg.norm(a[:, None] - b[None], axis=2)
    allowed = d <= radius_m
    # A pair within the radius always beats leaving both unmatched: the bonus exceeds any sum
    # of distances, so the number of pairs comes first and the total distance second.
    bonus = radius_m * (min(len(a), len(b)) + 1)
    cost = np.where(allowed, d - bonus, 0.0)
    ia, ib = linear_sum_assignment(cost)
    ok = allowed[ia, ib]
    ia, ib = ia[ok].astype(np.int64), ib[ok].astype(np.int64)
    return ia, ib, d[ia, ib]


@dataclass(frozen=True)
class MapEvaluation:
    """A learned map against a reference (manual) set.

    Attributes
    ----------
    matched : int
        Pairs within the radius.
    n_learned, n_reference : int
    precision, recall : float
        ``matched / n_learned`` and ``matched / n_reference`` (0 when the set is empty).
    position_error_m : float
        Mean distance of the matched pairs, metres (NaN when none matched).
    learned_index, reference_index : ndarray of int64
        The matched pairs.
    distance_m : ndarray of float64
    """

    matched: int
    n_learned: int
    n_reference: int
    precision: float
    recall: float
    position_error_m: float
    learned_index: NDArray[np.int64]
    reference_index: NDArray[np.int64]
    distance_m: NDArray[np.float64]


def evaluate_map(learned: NDArray[np.float64], reference: NDArray[np.float64],
                 radius_m: float = 0.3) -> MapEvaluation:
    """Hungarian matching of learned to reference positions within ``radius_m`` (metres)."""
    learned = np.asarray(learned, np.float64).reshape(-1, 3)
    reference = np.asarray(reference, np.float64).reshape(-1, 3)
    il, ir, dist = match_within(learned, reference, radius_m)
    n = len(il)
    return MapEvaluation(
        matched=n, n_learned=len(learned), n_reference=len(reference),
        precision=n / len(learned) if len(learned) else 0.0,
        recall=n / len(reference) if len(reference) else 0.0,
        position_error_m=float(dist.mean()) if n else float("nan"),
        learned_index=il, reference_index=ir, distance_m=dist)
