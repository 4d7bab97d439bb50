"""Which joints take the pose model's pixel, and which keep the tracker's position (§3.2).

A refined joint keeps the depth tracker's depth (its z) and takes the 2D model's pixel: the
pixel back-projected at that depth (:func:`pose.backproject.backproject`). A joint keeps the
tracker's position where the model has nothing better to say:

- ``no_image``: the skeleton message has no image within the tolerance (or its image could not
  be read, or its camera has no intrinsics);
- ``weak``: the model's score for it is under ``min_score``, or the model's joint set cannot
  give it, or the model found it nowhere;
- ``untracked``: the tracker did not track it (confidence 0, or no finite position in front of
  the camera): there is no depth to keep.

A refined joint keeps the depth of the *same body joint*: where the model sees a person's sides
the other way round from the tracker (:func:`mirrored_people`: the tracker reported them
mirrored, as a depth tracker does when a person turns their back), the model's left hand takes
the depth of what the tracker called the right hand, which is where that hand is
(:func:`same_joint_depths`).

Everything here works on (messages, 15) arrays at once, whatever the message count.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ingest.msgs.definitions import JOINT_NAMES

__all__ = ["MIRROR", "JointChoice", "choose_joints", "mirrored_people", "nearest_stamps",
           "same_joint_depths", "tracked_joints"]


def _mirror_name(name: str) -> str:
    if name.startswith("left_"):
        return "right_" + name.removeprefix("left_")
    if name.startswith("right_"):
        return "left_" + name.removeprefix("right_")
    return name


MIRROR = np.array([JOINT_NAMES.index(_mirror_name(n)) for n in JOINT_NAMES])
"""Each of our joints' counterpart on the other side (itself for head, neck and torso)."""
_LEFT = np.array([i for i, n in enumerate(JOINT_NAMES) if n.startswith("left_")])
_RIGHT = MIRROR[_LEFT]


def nearest_stamps(stamps_ns: NDArray[np.int64], candidates_ns: NDArray[np.int64],
                   tolerance_ns: int) -> NDArray[np.intp]:
    """For each stamp, the candidate nearest to it in time, if within the tolerance.

    Parameters
    ----------
    stamps_ns : ndarray of int64, shape (m,)
        The skeleton messages' header stamps, nanoseconds.
    candidates_ns : ndarray of int64, shape (k,)
        The images' header stamps, nanoseconds, sorted ascending.
    tolerance_ns : int
        The largest difference accepted, nanoseconds (inclusive).

    Returns
    -------
    ndarray of intp, shape (m,)
        Index into ``candidates_ns``; -1 where none is within the tolerance. Of two candidates
        equally near, the earlier.
    """
    stamps = np.asarray(stamps_ns, np.int64)
    out = np.full(len(stamps), -1, np.intp)
    if not len(candidates_ns) or not len(stamps):
        return out
    after = np.searchsorted(candidates_ns, stamps, side="left").clip(0, len(candidates_ns) - 1)
    before = (after - 1).clip(0)
    gap_after = np.abs(candidates_ns[after] - stamps)
    gap_before = np.abs(candidates_ns[before] - stamps)
    best = np.where(gap_before <= gap_after, before, after)
    gap = np.minimum(gap_before, gap_after)
    return np.where(gap <= tolerance_ns, best, out)


def tracked_joints(xyz: NDArray[np.float64], confidence: NDArray[np.floating]) -> NDArray[np.bool_]:
    """Joints the tracker tracked: confidence above 0, finite, in front of the camera.

    Parameters
    ----------
    xyz : ndarray of shape (m, 15, 3)
        Camera optical frame, metres; NaN where missing.
    confidence : ndarray of shape (m, 15)
        0..1; 0 = not tracked.

    Returns
    -------
    ndarray of bool, shape (m, 15)
    """
    with np.errstate(invalid="ignore"):
        return (confidence > 0) & np.isfinite(xyz).all(axis=-1) & (xyz[..., 2] > 0)


@dataclass(frozen=True)
class JointChoice:
    """Per message and joint, which position is kept and why.

    Attributes
    ----------
    refined : ndarray of bool, shape (m, 15)
        The joint takes the model's pixel.
    no_image, weak, untracked : ndarray of bool, shape (m, 15)
        Why a joint keeps the tracker's position (see the module); exactly one of the four
        masks is true for each joint.
    """

    refined: NDArray[np.bool_]
    no_image: NDArray[np.bool_]
    weak: NDArray[np.bool_]
    untracked: NDArray[np.bool_]


def choose_joints(tracked: NDArray[np.bool_], has_image: NDArray[np.bool_],
                  model_xyz: NDArray[np.float64], score: NDArray[np.float64],
                  min_score: float) -> JointChoice:
    """Which joints are refined.

    Parameters
    ----------
    tracked : ndarray of bool, shape (m, 15)
        :func:`tracked_joints`.
    has_image : ndarray of bool, shape (m,)
        The model ran on the message's person.
    model_xyz : ndarray of shape (m, 15, 3)
        The model's pixels back-projected at the tracker's depth, metres; NaN where the model
        gave no pixel (its set cannot give the joint, it found it nowhere, or it did not run).
    score : ndarray of shape (m, 15)
        The model's scores (0 where it cannot give the joint; anything where it did not run).
    min_score : float
        A score under this is weak.

    Returns
    -------
    JointChoice
    """
    seen = tracked & np.asarray(has_image, bool)[:, None]
    with np.errstate(invalid="ignore"):
        strong = (score >= min_score) & np.isfinite(model_xyz).all(axis=-1)
    refined = seen & strong
    return JointChoice(refined, tracked & ~seen, seen & ~strong, ~tracked)


def mirrored_people(model_uv: NDArray[np.float64], tracker_uv: NDArray[np.float64]
                    ) -> NDArray[np.bool_]:
    """Whether the model sees each person's left and right the other way round from the tracker.

    Over the left/right pairs whose four pixels are known, the model's joints are compared with
    the tracker's as they are and exchanged: mirrored where the exchanged ones lie nearer in
    all (summed pixel distances).

    Parameters
    ----------
    model_uv, tracker_uv : ndarray of shape (m, 15, 2)
        The model's pixels and the tracker's joints projected, in one image's pixels (NaN where
        unknown).

    Returns
    -------
    ndarray of bool, shape (m,)
        False where no pair is known.
    """
    ml, mr = model_uv[:, _LEFT], model_uv[:, _RIGHT]
    tl, tr = tracker_uv[:, _LEFT], tracker_uv[:, _RIGHT]
    known = np.isfinite(ml).all(-1) & np.isfinite(mr).all(-1) & np.isfinite(tl).all(-1) \
        & np.isfinite(tr).all(-1)

    def gap(a: NDArray, b: NDArray) -> NDArray:
        return np.where(known, np.linalg.norm(np.nan_to_num(a - b), axis=-1), 0.0)

    same = (gap(ml, tl) + gap(mr, tr)).sum(axis=1)
    exchanged = (gap(ml, tr) + gap(mr, tl)).sum(axis=1)
    return known.any(axis=1) & (exchanged < same)


def same_joint_depths(depth: NDArray[np.float64], mirrored: NDArray[np.bool_]
                      ) -> NDArray[np.float64]:
    """The tracker's depth of each joint as the model names it: of the counterpart joint for the
    people the tracker mirrored (:func:`mirrored_people`) where the tracker has that depth, else
    of the joint itself.

    Parameters
    ----------
    depth : ndarray of shape (m, 15)
        The tracker's depths (z, metres).
    mirrored : ndarray of bool, shape (m,)

    Returns
    -------
    ndarray of shape (m, 15)
    """
    counterpart = depth[:, MIRROR]
    return np.where(np.asarray(mirrored, bool)[:, None] & np.isfinite(counterpart), counterpart,
                    depth)

