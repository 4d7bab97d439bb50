"""The Azure Kinect Body Tracking SDK's 32 joints, and which of them stand for our 15.

The joint numbers are the SDK's ``k4abt_joint_id_t`` (``k4abttypes.h``): a body's joints are
numbered 0 to 31 in the order below, and the Azure Kinect ROS driver publishes joint ``j`` of
body ``b`` as the marker with id ``b * 100 + j`` (:mod:`ingest.azure`).

Our 15 joints (DESIGN §5, the OpenNI/NITE set) have no one-to-one counterpart for three of
them; the defaults in :data:`DEFAULT_JOINTS` pick the SDK joint nearest in place:

- ``torso`` is SPINE_NAVEL (1): NITE's torso joint is the centre of the trunk, between the
  chest and the pelvis; SPINE_CHEST (2) is higher, PELVIS (0) lower;
- ``left_hand``/``right_hand`` are HAND_LEFT/HAND_RIGHT (8, 15), the centre of the hand (NITE's
  hand joint is the palm, not the wrist or the finger tips);
- ``left_foot``/``right_foot`` are FOOT_LEFT/FOOT_RIGHT (21, 25).

Left and right are the person's own in both (the SDK's, and openni_tracker's after its
mirror-image swap). ``[ingest] azure_joints`` in ``awh.toml`` overrides any entry.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ingest.errors import IngestError
from warehouse.tables import JOINT_NAMES

#: ``k4abt_joint_id_t`` without the ``K4ABT_JOINT_`` prefix, by joint number.
K4ABT_JOINTS: tuple[str, ...] = (
    "PELVIS", "SPINE_NAVEL", "SPINE_CHEST", "NECK", "CLAVICLE_LEFT", "SHOULDER_LEFT",
    "ELBOW_LEFT", "WRIST_LEFT", "HAND_LEFT", "HANDTIP_LEFT", "THUMB_LEFT", "CLAVICLE_RIGHT",
    "SHOULDER_RIGHT", "ELBOW_RIGHT", "WRIST_RIGHT", "HAND_RIGHT", "HANDTIP_RIGHT",
    "THUMB_RIGHT", "HIP_LEFT", "KNEE_LEFT", "ANKLE_LEFT", "FOOT_LEFT", "HIP_RIGHT",
    "KNEE_RIGHT", "ANKLE_RIGHT", "FOOT_RIGHT", "HEAD", "NOSE", "EYE_LEFT", "EAR_LEFT",
    "EYE_RIGHT", "EAR_RIGHT",
)
K4ABT_JOINT_COUNT = len(K4ABT_JOINTS)  # 32

#: Our joint -> the SDK joint that stands for it (module docstring).
DEFAULT_JOINTS: dict[str, str] = {
    "head": "HEAD", "neck": "NECK", "torso": "SPINE_NAVEL",
    "left_shoulder": "SHOULDER_LEFT", "left_elbow": "ELBOW_LEFT", "left_hand": "HAND_LEFT",
    "right_shoulder": "SHOULDER_RIGHT", "right_elbow": "ELBOW_RIGHT", "right_hand": "HAND_RIGHT",
    "left_hip": "HIP_LEFT", "left_knee": "KNEE_LEFT", "left_foot": "FOOT_LEFT",
    "right_hip": "HIP_RIGHT", "right_knee": "KNEE_RIGHT", "right_foot": "FOOT_RIGHT",
}


class JointMapError(IngestError):
    """A joint mapping that names a joint that does not exist on either side."""


def joint_slots(overrides: Mapping[str, str] | None = None) -> np.ndarray:
    """For each SDK joint number, the index of our joint it stands for, or -1.

    Parameters
    ----------
    overrides : mapping of str to str, optional
        Our joint name -> SDK joint name (``HAND_LEFT``, with or without ``K4ABT_JOINT_``), or
        its number as text; replaces those entries of :data:`DEFAULT_JOINTS`.

    Returns
    -------
    ndarray of int64, shape (32,)
        Index into :data:`warehouse.tables.JOINT_NAMES` per SDK joint.
    """
    chosen = dict(DEFAULT_JOINTS)
    for ours, theirs in (overrides or {}).items():
        if ours not in JOINT_NAMES:
            raise JointMapError(f"azure_joints has {ours!r}, which is not one of our joints "
                                f"({', '.join(JOINT_NAMES)})")
        chosen[ours] = theirs
    slots = np.full(K4ABT_JOINT_COUNT, -1, np.int64)
    for ours, theirs in chosen.items():
        number = sdk_joint_number(theirs)
        if slots[number] >= 0:
            raise JointMapError(f"azure_joints maps both {JOINT_NAMES[slots[number]]!r} and "
                                f"{ours!r} to {K4ABT_JOINTS[number]}; give each its own")
        slots[number] = JOINT_NAMES.index(ours)
    return slots


def sdk_joint_number(name: str) -> int:
    """The number of an SDK joint given by name (``HAND_LEFT``, ``K4ABT_JOINT_HAND_LEFT``,
    any case) or as a number in text (``"8"``)."""
    text = name.strip().upper().removeprefix("K4ABT_JOINT_")
    if text.isdigit() and int(text) < K4ABT_JOINT_COUNT:
        return int(text)
    if text not in K4ABT_JOINTS:
        raise JointMapError(f"{name!r} is not an Azure Kinect body-tracking joint; use one of "
                            f"{', '.join(K4ABT_JOINTS)} or its number 0-31")
    return K4ABT_JOINTS.index(text)
