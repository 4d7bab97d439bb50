"""The joint sets of 2D pose models, and how each gives our 15 joints.

A pose model outputs K joints in its own order; :class:`JointSet` names them and says which of
them give each of our 15 (:data:`warehouse.tables.JOINT_NAMES`, the OpenNI tracker's joints). A
joint of ours is the mean of its sources' image positions, and its score is the *smallest* of
their scores: a mean of parts is only as sure as its least sure part. A joint a set cannot give
is absent from its ``sources`` and comes out with NaN coordinates and score 0.

The sets (the model's order is the published one, cited on each):

- ``awh15``: ours, in our order; what ``awh pose train`` exports.
- ``coco17``: COCO keypoints, the order of ``person_keypoints_*.json``'s ``keypoints``; most
  top-down models (mmpose, RTMPose body7, ViTPose) output it.
- ``halpe26``: Halpe-FullBody's body: COCO-17, then head, neck, hip (the pelvis centre), the big
  toes, small toes and heels (mmpose ``configs/_base_/datasets/halpe26.py``); RTMPose
  ``body7-halpe26``.
- ``body25``: OpenPose ``BODY_25`` (``doc/02_output.md``, ``POSE_BODY_25_BODY_PARTS``) without
  its 26th map, the background, which a model must not output.
- ``mpii16``: MPII Human Pose (mmpose ``configs/_base_/datasets/mpii.py``), the joints of the
  Convolutional Pose Machine the paper runs (§3.2).

How the joints that are not one model joint are chosen:

- **head**: OpenNI's head joint is the centre of the head. Where a set has ears, it is their
  mean, which lies inside the head near its centre; the nose is on the face's surface, some
  10 cm ahead of the centre, which shows in profile. Halpe's and MPII's own head points mark
  the *top* of the head, so halpe26 uses the ears as well, and mpii16 (no ears) the mean of
  ``upper_neck`` and ``head_top``, the midpoint of the head's vertical extent.
- **neck**: OpenNI's neck is between the shoulders, at their height: the mean of the shoulders,
  or the set's own neck where it marks that point (Halpe's and OpenPose's ``neck``, MPII's
  ``thorax``).
- **torso**: OpenNI's torso joint is the centre of the trunk, halfway from the neck to the hip
  centre: the mean of both shoulders and both hips, or of the set's neck and hip centre.
- **hands** and **feet**: the wrists and ankles. OpenNI's hand and foot joints lie a few
  centimetres past them (the palm, the instep); no set marks the palm, and a set's toes or heels
  would move the foot off the line of the shin, so the joint the leg and arm end in is used.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pose.errors import PoseError
from warehouse.tables import JOINT_NAMES

__all__ = [
    "JOINT_SETS",
    "JointSet",
    "joint_set_for",
    "map_to_awh",
    "mapping_matrix",
]


# eq=False: the sources are a mapping, which would make the generated hash fail; two sets are
# the same set when they are the same object from JOINT_SETS.
@dataclass(frozen=True, eq=False)
class JointSet:
    """A model's joints and how they give ours.

    Parameters
    ----------
    name : str
        The name ``refine.joint_set`` in awh.toml and the model's ``joint_set`` metadata use.
    joints : tuple of str
        The model's joints, in the order of its output channels (K of them).
    sources : mapping of str to tuple of str
        Our joint -> the model joints whose mean gives it. A joint of ours the set cannot give
        is absent.
    """

    name: str
    joints: tuple[str, ...]
    sources: Mapping[str, tuple[str, ...]]

    def __post_init__(self) -> None:
        if len(set(self.joints)) != len(self.joints):
            repeated = sorted({j for j in self.joints if self.joints.count(j) > 1})
            raise PoseError(f"joint set {self.name!r} names {repeated!r} more than once")
        for ours, theirs in self.sources.items():
            if ours not in JOINT_NAMES:
                raise PoseError(f"joint set {self.name!r} maps {ours!r}, not one of ours")
            unknown = [j for j in theirs if j not in self.joints]
            if not theirs or unknown:
                raise PoseError(
                    f"joint set {self.name!r} gives {ours!r} from {theirs!r}: "
                    f"{unknown!r} not among its joints"
                )
        # A read-only copy, so that the table cannot change under a frozen instance.
        object.__setattr__(self, "sources", MappingProxyType(dict(self.sources)))


def _by_name(names: tuple[str, ...], **others: tuple[str, ...]) -> dict[str, tuple[str, ...]]:
    """Sources where each of ours in ``names`` is the model joint of the same name, plus others."""
    return {**{name: (name,) for name in names}, **others}


_LIMBS = (
    "left_shoulder", "left_elbow",
    "right_shoulder", "right_elbow",
    "left_hip", "left_knee",
    "right_hip", "right_knee",
)  # fmt: skip

_COCO17 = (
    "nose", "left_eye", "right_eye", "left_ear", "right_ear",
    "left_shoulder", "right_shoulder", "left_elbow", "right_elbow",
    "left_wrist", "right_wrist", "left_hip", "right_hip",
    "left_knee", "right_knee", "left_ankle", "right_ankle",
)  # fmt: skip

_COCO_SOURCES = _by_name(
    _LIMBS,
    head=("left_ear", "right_ear"),
    neck=("left_shoulder", "right_shoulder"),
    torso=("left_shoulder", "right_shoulder", "left_hip", "right_hip"),
    left_hand=("left_wrist",),
    right_hand=("right_wrist",),
    left_foot=("left_ankle",),
    right_foot=("right_ankle",),
)

_HALPE26 = (
    *_COCO17,
    "head", "neck", "hip",
    "left_big_toe", "right_big_toe", "left_small_toe", "right_small_toe",
    "left_heel", "right_heel",
)  # fmt: skip

_BODY25 = (
    "Nose", "Neck",
    "RShoulder", "RElbow", "RWrist", "LShoulder", "LElbow", "LWrist",
    "MidHip", "RHip", "RKnee", "RAnkle", "LHip", "LKnee", "LAnkle",
    "REye", "LEye", "REar", "LEar",
    "LBigToe", "LSmallToe", "LHeel", "RBigToe", "RSmallToe", "RHeel",
)  # fmt: skip

_MPII16 = (
    "right_ankle", "right_knee", "right_hip", "left_hip", "left_knee", "left_ankle",
    "pelvis", "thorax", "upper_neck", "head_top",
    "right_wrist", "right_elbow", "right_shoulder", "left_shoulder", "left_elbow", "left_wrist",
)  # fmt: skip

JOINT_SETS: Mapping[str, JointSet] = MappingProxyType(
    {
        s.name: s
        for s in (
            JointSet("awh15", JOINT_NAMES, _by_name(JOINT_NAMES)),
            JointSet("coco17", _COCO17, _COCO_SOURCES),
            JointSet(
                "halpe26",
                _HALPE26,
                {**_COCO_SOURCES, "neck": ("neck",), "torso": ("neck", "hip")},
            ),
            JointSet(
                "body25",
                _BODY25,
                {
                    "head": ("LEar", "REar"),
                    "neck": ("Neck",),
                    "torso": ("Neck", "MidHip"),
                    "left_shoulder": ("LShoulder",),
                    "left_elbow": ("LElbow",),
                    "left_hand": ("LWrist",),
                    "right_shoulder": ("RShoulder",),
                    "right_elbow": ("RElbow",),
                    "right_hand": ("RWrist",),
                    "left_hip": ("LHip",),
                    "left_knee": ("LKnee",),
                    "left_foot": ("LAnkle",),
                    "right_hip": ("RHip",),
                    "right_knee": ("RKnee",),
                    "right_foot": ("RAnkle",),
                },
            ),
            JointSet(
                "mpii16",
                _MPII16,
                _by_name(
                    _LIMBS,
                    head=("upper_neck", "head_top"),
                    neck=("thorax",),
                    torso=("thorax", "pelvis"),
                    left_hand=("left_wrist",),
                    right_hand=("right_wrist",),
                    left_foot=("left_ankle",),
                    right_foot=("right_ankle",),
                ),
            ),
        )
    }
)
"""Every known joint set by name."""


def joint_set_for(name: str | None, n_outputs: int) -> JointSet:
    """The joint set called ``name``, or when ``name`` is None the one set of ``n_outputs`` joints.

    Parameters
    ----------
    name : str or None
        A key of :data:`JOINT_SETS`, from awh.toml's ``refine.joint_set`` or the model's metadata.
    n_outputs : int
        K, the model's joint count; only used when ``name`` is None.

    Raises
    ------
    PoseError
        For an unknown name, or a count no set (or more than one) has.
    """
    known = ", ".join(f"{s.name} ({len(s.joints)} joints)" for s in JOINT_SETS.values())
    if name is not None:
        if name not in JOINT_SETS:
            raise PoseError(
                f"unknown joint set {name!r}; known: {known} (refine.joint_set in awh.toml)"
            )
        return JOINT_SETS[name]
    matches = [s for s in JOINT_SETS.values() if len(s.joints) == n_outputs]
    if len(matches) != 1:
        found = "no joint set" if not matches else f"{len(matches)} joint sets"
        raise PoseError(
            f"the model outputs {n_outputs} joints and {found} has that many; name its set "
            f"with refine.joint_set in awh.toml (known: {known})"
        )
    return matches[0]


def mapping_matrix(joint_set: JointSet) -> NDArray[np.float64]:
    """Weights of shape (15, K) that turn the model's joints into ours.

    Row j holds ``1 / len(sources)`` at each source of our j-th joint, so it sums to 1; a row of
    zeros is a joint the set cannot give. ``np.einsum("jk,nkc->njc", M, xy)`` maps positions of
    shape (n, K, 2) to ours, (n, 15, 2), where no source is NaN (:func:`map_to_awh` takes care).
    """
    index = {joint: k for k, joint in enumerate(joint_set.joints)}
    matrix = np.zeros((len(JOINT_NAMES), len(joint_set.joints)))
    for j, ours in enumerate(JOINT_NAMES):
        theirs = joint_set.sources.get(ours, ())
        for joint in theirs:
            matrix[j, index[joint]] += 1.0 / len(theirs)
    return matrix


def map_to_awh(
    xy: ArrayLike, score: ArrayLike, joint_set: JointSet
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A model's joints as our 15.

    Parameters
    ----------
    xy : array-like of shape (n, K, 2)
        The model's joint positions, pixels (any frame: the mean is affine-invariant).
    score : array-like of shape (n, K)
        Their scores, on the model's scale.
    joint_set : JointSet
        The model's set.

    Returns
    -------
    xy : ndarray of shape (n, 15, 2)
        The mean of each of our joints' sources; NaN where the set cannot give the joint or a
        source is not finite.
    score : ndarray of shape (n, 15)
        The smallest of the sources' scores; 0 where the set cannot give the joint.
    """
    xy = np.asarray(xy, dtype=np.float64)
    score = np.asarray(score, dtype=np.float64)
    k = len(joint_set.joints)
    if xy.ndim != 3 or xy.shape[1:] != (k, 2) or score.shape != xy.shape[:2]:
        raise PoseError(
            f"joint set {joint_set.name!r} maps positions (n, {k}, 2) and scores (n, {k}); "
            f"got {xy.shape} and {score.shape}"
        )
    weights = mapping_matrix(joint_set)
    is_source = weights > 0
    finite = np.isfinite(xy).all(axis=2)
    # Zero-filled so that a NaN in a joint that is no source does not leak through the product.
    mapped = np.einsum("jk,nkc->njc", weights, np.where(finite[..., None], xy, 0.0))
    missing = (is_source[None] & ~finite[:, None, :]).any(axis=2) | ~is_source.any(axis=1)
    mapped[missing] = np.nan
    least = np.where(is_source[None], score[:, None, :], np.inf).min(axis=2, initial=np.inf)
    least[:, ~is_source.any(axis=1)] = 0.0
    return mapped, least
