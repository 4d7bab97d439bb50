"""The people of a robot-day as each tracker publishes them (``awh simulate --tracker``).

- ``skeleton``: the STRANDS ``skeleton_tracker/Skeleton`` topic (:func:`simulate.streams.
  skeleton_stream`), the default.
- ``openni``: openni_tracker's tf frames. Every logged frame of a track becomes one
  ``tf2_msgs/TFMessage`` per joint on ``/tf`` (the tracker's broadcaster sends one transform
  per call), child ``<joint>_<user>``, parent :data:`OPENNI_PARENT` (the tracker's
  ``camera_frame_id`` set to the camera link, whose axes are x forward, y left, z up, as the
  tracker's are), translation the joint in that frame, rotation identity (the simulated
  tracker gives no joint orientations). The user number is the track's (NITE-like: small and
  reused, :mod:`simulate.sensing`).
- ``azure``: the Azure Kinect driver's ``visualization_msgs/MarkerArray`` on
  :data:`AZURE_TOPIC`, one message per captured frame holding every body seen then: 32 SPHERE
  markers per body, ``id = body * 100 + joint``, frame the camera's optical frame (x right,
  y down, z forward, the depth camera's axes), lifetime 0.25 s, 5 cm spheres. The 15 joints we
  read sit where the skeleton topic has them (:data:`ingest.k4abt.DEFAULT_JOINTS`); the other
  17 are placed between them (:func:`k4abt_joints`). Bodies are numbered from 1 in the order
  the day's tracks start, as the body-tracking SDK numbers bodies.

Both real trackers publish every joint of every tracked person in every frame, a lost one
too (at a stale or guessed place: neither has a confidence to say so). The simulated ones
publish a joint the simulated tracker lost (confidence 0 on the skeleton topic) at NaN, which
the readers take as missing, as they take confidence 0 on the skeleton topic: the same day
read from each form gives the same frames and the same joints. A joint at confidence 0.5 is
published like any other. Both forms are
serialised with rosbags' own serialisers from the typestores' definitions (Humble for CDR,
Noetic for ROS 1), and written by the same writers as the skeleton topic.
"""

from __future__ import annotations

from functools import cache
from typing import Any

import numpy as np

from ingest.k4abt import DEFAULT_JOINTS, K4ABT_JOINTS
from ingest.msgs.definitions import JOINT_NAMES, ros1_typestore, ros2_typestore
from simulate.day import DayResult, RobotRecording
from simulate.encoding import encode_tf, tf_layout

TRACKERS = ("skeleton", "openni", "azure")
OPENNI_PARENT = "head_xtion_link"
AZURE_TOPIC = "/body_tracking_data"
MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
_LIFETIME_NS = 250_000_000
_J = {name: k for k, name in enumerate(JOINT_NAMES)}


def optical_to_link(cam: np.ndarray) -> np.ndarray:
    """Optical-frame points (x right, y down, z forward) in the camera link's axes (x forward,
    y left, z up): ``(z, -x, -y)``. Shape (..., 3), metres."""
    return np.stack([cam[..., 2], -cam[..., 0], -cam[..., 1]], axis=-1)


def _lost_at_nan(cam: np.ndarray, conf: np.ndarray) -> np.ndarray:
    """Joint positions (n, 15, 3) with those at confidence 0 (n, 15) set to NaN."""
    out = np.array(cam, np.float64)
    out[conf == 0] = np.nan
    return out


def openni_tf(day: DayResult, rec: RobotRecording, cdr: bool) -> tuple[np.ndarray, list[bytes]]:
    """openni_tracker's joint transforms of a robot-day: log times (int64 ns, sorted) and one
    serialised TFMessage each."""
    times, payloads = [], []
    for tr in rec.tracks:
        ns = day.stamp_ns(tr.frame)
        link = optical_to_link(_lost_at_nan(tr.cam, tr.conf))
        for j, name in enumerate(JOINT_NAMES):
            lay = tf_layout(cdr, ((OPENNI_PARENT, f"{name}_{tr.user_id}"),))
            transform = np.zeros((len(ns), 1, 7))
            transform[:, 0, :3] = link[:, j]
            transform[:, 0, 6] = 1.0
            times.append(ns)
            payloads.extend(r.tobytes() for r in encode_tf(lay, ns, transform))
    if not times:
        return np.zeros(0, np.int64), []
    log_ns = np.concatenate(times)
    order = np.argsort(log_ns, kind="stable")
    return log_ns[order], [payloads[i] for i in order]


def k4abt_joints(cam: np.ndarray) -> np.ndarray:
    """All 32 body-tracking joints from our 15: shape (n, 15, 3) -> (n, 32, 3), metres.

    The 15 sit at their :data:`ingest.k4abt.DEFAULT_JOINTS` places; the others are put
    between them (the pelvis between the hips, a wrist 80 % of the way from elbow to hand...),
    which only needs to look like a body: nothing downstream reads them by default.
    """
    out = np.zeros((len(cam), len(K4ABT_JOINTS), 3))

    def put(sdk: str, value: np.ndarray) -> None:
        out[:, K4ABT_JOINTS.index(sdk)] = value

    def joint(name: str) -> np.ndarray:
        return cam[:, _J[name]]

    for ours, sdk in DEFAULT_JOINTS.items():
        put(sdk, joint(ours))
    head, neck = joint("head"), joint("neck")
    put("PELVIS", (joint("left_hip") + joint("right_hip")) / 2)
    put("SPINE_CHEST", (neck + joint("torso")) / 2)
    put("NOSE", head + 0.4 * (head - neck))
    for side, other in (("LEFT", "left"), ("RIGHT", "right")):
        elbow, hand = joint(f"{other}_elbow"), joint(f"{other}_hand")
        put(f"CLAVICLE_{side}", (neck + joint(f"{other}_shoulder")) / 2)
        put(f"WRIST_{side}", elbow + 0.8 * (hand - elbow))
        put(f"HANDTIP_{side}", hand + 0.3 * (hand - elbow))
        put(f"THUMB_{side}", hand + 0.2 * (hand - elbow))
        knee, foot = joint(f"{other}_knee"), joint(f"{other}_foot")
        put(f"ANKLE_{side}", knee + 0.9 * (foot - knee))
        shoulder = joint(f"{other}_shoulder")
        put(f"EYE_{side}", head + 0.15 * (shoulder - neck))
        put(f"EAR_{side}", head + 0.35 * (shoulder - neck))
    return out


def _defaults(store: Any, typename: str) -> dict[str, Any]:
    """Zero values of every field of a message type (keyword arguments of its class)."""
    from rosbags.typesys.store import Nodetype

    values: dict[str, Any] = {}
    for name, (kind, detail) in store.fielddefs[typename][1]:
        if kind == Nodetype.BASE:
            base = detail[0]
            values[name] = "" if base == "string" else False if base == "bool" else 0
        elif kind == Nodetype.NAME:
            values[name] = store.types[detail](**_defaults(store, detail))
        elif kind == Nodetype.SEQUENCE:
            element = detail[0]
            values[name] = [] if element[0] == Nodetype.NAME else np.zeros(
                0, np.uint8 if element[1][0] in ("uint8", "octet") else np.float64)
        else:  # a fixed-size array
            element, size = detail
            values[name] = np.zeros(size, np.float64)
    return values


@cache
def _marker_template(cdr: bool) -> tuple[Any, Any]:
    """(typestore, a SPHERE marker with the driver's constant fields) for one wire format."""
    store = ros2_typestore() if cdr else ros1_typestore()
    t = store.types
    marker = t["visualization_msgs/msg/Marker"](**{
        **_defaults(store, "visualization_msgs/msg/Marker"),
        "type": 2, "action": 0,
        "scale": t["geometry_msgs/msg/Vector3"](x=0.05, y=0.05, z=0.05),
        "color": t["std_msgs/msg/ColorRGBA"](r=0.0, g=0.5, b=1.0, a=1.0),
        "lifetime": t["builtin_interfaces/msg/Duration"](sec=0, nanosec=_LIFETIME_NS),
    })
    return store, marker


def azure_markers(day: DayResult, rec: RobotRecording, cdr: bool, frame_id: str
                  ) -> tuple[np.ndarray, list[bytes]]:
    """The Azure Kinect driver's body markers of a robot-day: log times (int64 ns, sorted) and
    one serialised MarkerArray per captured frame with a body in it."""
    import dataclasses

    store, template = _marker_template(cdr)
    t = store.types
    by_stamp: dict[int, list] = {}
    for body, tr in enumerate(rec.tracks, start=1):
        ns = day.stamp_ns(tr.frame)
        # A joint the tracker lost is at NaN, and so is what is placed from it (docstring).
        joints = k4abt_joints(_lost_at_nan(tr.cam, tr.conf))
        for k, stamp in enumerate(ns.tolist()):
            by_stamp.setdefault(stamp, []).append((body, joints[k]))
    Header, Time = t["std_msgs/msg/Header"], t["builtin_interfaces/msg/Time"]
    Pose, Point = t["geometry_msgs/msg/Pose"], t["geometry_msgs/msg/Point"]
    Quaternion = t["geometry_msgs/msg/Quaternion"]
    identity = Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)
    times = sorted(by_stamp)
    payloads = []
    for stamp in times:  # a loop over frames and markers: rosbags builds an object for each
        header = Header(**{**_defaults(store, "std_msgs/msg/Header"),
                           "stamp": Time(sec=stamp // 10**9, nanosec=stamp % 10**9),
                           "frame_id": frame_id})
        markers = []
        for body, joints in by_stamp[stamp]:
            for j, (x, y, z) in enumerate(joints.tolist()):
                markers.append(dataclasses.replace(
                    template, header=header, id=body * 100 + j,
                    pose=Pose(position=Point(x=x, y=y, z=z), orientation=identity)))
        message = t[MARKER_ARRAY](markers=markers)
        data = (store.serialize_cdr(message, MARKER_ARRAY) if cdr
                else store.serialize_ros1(message, MARKER_ARRAY))
        payloads.append(bytes(data))
    return np.asarray(times, np.int64), payloads
