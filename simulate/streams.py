"""A robot-day as serialised message streams: topics, types, stamps and payloads.

The same streams feed every container format (MCAP, rosbag2, rosbag1); only the wire format
(CDR or ROS 1) differs. Topics and frames (DESIGN §5):

==========================================  ===============================  =======================
topic                                       type (ROS 2 name)                rate
==========================================  ===============================  =======================
``/skeleton_data/incremental``              skeleton_tracker/msg/Skeleton    every logged frame
``/tf``                                     tf2_msgs/msg/TFMessage           1 Hz still, 5 Hz moving
``/tf_static``                              tf2_msgs/msg/TFMessage           once, at the start
``/robot_pose``                             geometry_msgs/msg/PoseStamped    as /tf
``/ptu/state``                              sensor_msgs/msg/JointState       as /tf
``/head_xtion/depth_registered/points``     sensor_msgs/msg/PointCloud2      the morning sweep views
``/head_xtion/rgb/image_color/compressed``  sensor_msgs/msg/CompressedImage  skeleton frames, opt-in
``/head_xtion/rgb/camera_info``             sensor_msgs/msg/CameraInfo       with each image
==========================================  ===============================  =======================

The camera images (JPEG, only with ``--images``) are registered to the depth camera (one camera
model, :class:`simulate.geometry.CameraModel`), so they carry the depth optical frame, as the
skeletons do (:mod:`simulate.camera_images`); each image's ``CameraInfo`` has the model's
intrinsics in ROS's convention (the centre of pixel (0, 0) at (0, 0)).

The tf tree is ``map -> base_link -> ptu_base_link -> ptu_pan_link -> ptu_tilt_link ->
head_xtion_link -> head_xtion_depth_optical_frame``; ``base_link -> ptu_base_link`` lifts by
1.66 m and the pan and tilt rotate about z and y at that point, so the tree equals DESIGN §5's
formula ``map = Rz(yaw + pan) Ry(tilt) p + (x, y, 1.66)`` exactly (the floor is flat: no pitch).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ingest.msgs.definitions import JOINT_NAMES, SKELETON_ROS2
from simulate import tracker_streams
from simulate.camera_images import RecordingImages
from simulate.day import DayResult, RobotRecording
from simulate.encoding import (
    camera_info_layout,
    encode_compressed_image,
    encode_point_cloud,
    encode_rows,
    encode_skeletons,
    encode_tf,
    joint_state_layout,
    pose_stamped_layout,
    skeleton_layout,
    tf_layout,
)
from simulate.geometry import CAMERA_HEIGHT, OPTICAL_QUATERNION, quat_y, quat_z
from simulate.sweeps import pack_rgb

MAP, BASE, PTU_BASE = "map", "base_link", "ptu_base_link"
PAN, TILT, CAMERA, OPTICAL = "ptu_pan_link", "ptu_tilt_link", "head_xtion_link", (
    "head_xtion_depth_optical_frame")
SKELETON_TOPIC = "/skeleton_data/incremental"
TF_TOPIC, TF_STATIC_TOPIC = "/tf", "/tf_static"
ROBOT_POSE_TOPIC, PTU_TOPIC = "/robot_pose", "/ptu/state"
CLOUD_TOPIC = "/head_xtion/depth_registered/points"
IMAGE_TOPIC = "/head_xtion/rgb/image_color/compressed"
CAMERA_INFO_TOPIC = "/head_xtion/rgb/camera_info"
PTU_JOINTS = ("ptu_pan", "ptu_tilt")

_DYNAMIC = ((MAP, BASE), (PTU_BASE, PAN), (PAN, TILT))
_STATIC = ((BASE, PTU_BASE), (TILT, CAMERA), (CAMERA, OPTICAL))


@dataclass
class Stream:
    """Serialised messages of one topic.

    Attributes
    ----------
    topic : str
    msgtype : str
        ROS 2 type name (``pkg/msg/Name``; rosbags uses it for ROS 1 as well).
    log_ns : ndarray of int64, shape (n,)
        Log times, nanoseconds since the epoch (equal to the header stamps).
    payloads : list of bytes
        One serialised message each.
    """

    topic: str
    msgtype: str
    log_ns: np.ndarray
    payloads: list[bytes]


def _rows_to_bytes(rows: np.ndarray) -> list[bytes]:
    return [r.tobytes() for r in rows]


def static_transforms() -> np.ndarray:
    """The three static transforms (translation xyz, rotation xyzw), shape (1, 3, 7)."""
    out = np.zeros((1, 3, 7))
    out[0, :, 6] = 1.0
    out[0, 0, 2] = CAMERA_HEIGHT
    out[0, 2, 3:] = OPTICAL_QUATERNION
    return out


def dynamic_transforms(state: np.ndarray) -> np.ndarray:
    """The dynamic transforms from robot states (x, y, yaw, pan, tilt), shape (k, 3, 7)."""
    k = len(state)
    out = np.zeros((k, 3, 7))
    out[:, 0, 0], out[:, 0, 1] = state[:, 0], state[:, 1]
    out[:, 0, 3:] = quat_z(state[:, 2])
    out[:, 1, 3:] = quat_z(state[:, 3])
    out[:, 2, 3:] = quat_y(state[:, 4])
    return out


def _state_ns(day: DayResult, rec: RobotRecording) -> np.ndarray:
    """Log times of the robot-state topics (/tf, /robot_pose, /ptu/state), int64 ns."""
    return day.midnight_ns + np.round(rec.day.state_t * 1e9).astype(np.int64)


def _cloud_ns(day: DayResult, rec: RobotRecording) -> np.ndarray:
    """Log times of the sweep clouds, int64 ns."""
    return day.midnight_ns + np.round(np.array([c.t for c in rec.clouds]) * 1e9).astype(np.int64)


def extent(day: DayResult, rec: RobotRecording) -> tuple[int, int, int]:
    """First and last log time (ns) and message count of :func:`robot_streams`, unencoded."""
    times = [_state_ns(day, rec), *(day.stamp_ns(tr.frame) for tr in rec.tracks)]
    if rec.clouds:
        times.append(_cloud_ns(day, rec))
    if rec.images is not None:  # an image and its CameraInfo
        times += [rec.images.log_ns, rec.images.log_ns]
    t = np.concatenate(times)
    # /tf_static once, plus /tf, /robot_pose and /ptu/state at every state sample.
    count = 1 + 2 * len(rec.day.state_t) + len(t)
    return int(t.min()), int(t.max()), count


def robot_streams(day: DayResult, rec: RobotRecording, cdr: bool, tracker: str = "skeleton"
                  ) -> list[Stream]:
    """Every topic of one robot-day, serialised (CDR when ``cdr``, else ROS 1).

    Parameters
    ----------
    day : DayResult
    rec : RobotRecording
    cdr : bool
    tracker : str
        How people are published: ``skeleton``, ``openni`` (their joints on /tf) or ``azure``
        (:mod:`simulate.tracker_streams`).

    Returns
    -------
    list of Stream
        In a fixed topic order (the tie-break when stamps are equal).
    """
    state_ns = _state_ns(day, rec)
    state = rec.day.state
    streams = []
    lay = tf_layout(cdr, _STATIC)
    streams.append(Stream(TF_STATIC_TOPIC, "tf2_msgs/msg/TFMessage", state_ns[:1],
                          _rows_to_bytes(encode_tf(lay, state_ns[:1], static_transforms()))))
    lay = tf_layout(cdr, _DYNAMIC)
    tf = Stream(TF_TOPIC, "tf2_msgs/msg/TFMessage", state_ns,
                _rows_to_bytes(encode_tf(lay, state_ns, dynamic_transforms(state))))
    if tracker == "openni":
        tf = _joined(tf, *tracker_streams.openni_tf(day, rec, cdr))
    streams.append(tf)
    pose = np.zeros((len(state), 7))
    pose[:, :2] = state[:, :2]
    pose[:, 3:] = quat_z(state[:, 2])
    lay = pose_stamped_layout(cdr, MAP)
    streams.append(Stream(ROBOT_POSE_TOPIC, "geometry_msgs/msg/PoseStamped", state_ns,
                          _rows_to_bytes(encode_rows(lay, state_ns, pose=pose))))
    ptu = state[:, 3:5]
    dt = np.maximum(np.diff(rec.day.state_t), 1e-3)[:, None]
    velocity = np.vstack([np.diff(ptu, axis=0) / dt, np.zeros((1, 2))])
    lay = joint_state_layout(cdr, PTU_JOINTS)
    streams.append(Stream(PTU_TOPIC, "sensor_msgs/msg/JointState", state_ns, _rows_to_bytes(
        encode_rows(lay, state_ns, position=ptu, velocity=velocity))))
    if tracker == "skeleton":
        streams.append(skeleton_stream(day, rec, cdr))
    elif tracker == "azure":
        streams.append(Stream(tracker_streams.AZURE_TOPIC, tracker_streams.MARKER_ARRAY,
                              *tracker_streams.azure_markers(day, rec, cdr, OPTICAL)))
    if rec.images is not None:
        streams += image_streams(rec.images, cdr)
    if rec.clouds:
        cloud_ns = _cloud_ns(day, rec)
        payloads = [encode_point_cloud(cdr, OPTICAL, int(ns), c.xyz, pack_rgb(c.rgb))
                    for ns, c in zip(cloud_ns, rec.clouds, strict=True)]
        streams.append(Stream(CLOUD_TOPIC, "sensor_msgs/msg/PointCloud2", cloud_ns, payloads))
    return streams


def image_streams(images: RecordingImages, cdr: bool) -> list[Stream]:
    """The camera's JPEG images and, with each, its ``CameraInfo``."""
    ns = images.log_ns
    jpegs = [encode_compressed_image(cdr, OPTICAL, int(t), "jpeg", data)
             for t, data in zip(ns, images.jpegs, strict=True)]
    m = images.model
    k = np.array([[m.fx, 0.0, m.width / 2.0 - 0.5], [0.0, m.fy, m.height / 2.0 - 0.5],
                  [0.0, 0.0, 1.0]])
    lay = camera_info_layout(cdr, OPTICAL, m.width, m.height)
    n = len(ns)
    info = encode_rows(lay, ns, k=np.tile(k.reshape(-1), (n, 1)),
                       r=np.tile(np.eye(3).reshape(-1), (n, 1)),
                       p=np.tile(np.hstack([k, np.zeros((3, 1))]).reshape(-1), (n, 1)))
    return [Stream(IMAGE_TOPIC, "sensor_msgs/msg/CompressedImage", ns, jpegs),
            Stream(CAMERA_INFO_TOPIC, "sensor_msgs/msg/CameraInfo", ns, _rows_to_bytes(info))]


def _joined(stream: Stream, log_ns: np.ndarray, payloads: list[bytes]) -> Stream:
    """``stream`` with more messages of its topic, in log-time order (its own first on ties:
    one topic, two publishers)."""
    times = np.concatenate([stream.log_ns, log_ns])
    order = np.argsort(times, kind="stable")
    everything = stream.payloads + payloads
    return Stream(stream.topic, stream.msgtype, times[order], [everything[i] for i in order])


def skeleton_stream(day: DayResult, rec: RobotRecording, cdr: bool) -> Stream:
    """The skeleton topic of a robot-day: every track's frames, in time order."""
    lay = skeleton_layout(cdr, OPTICAL, JOINT_NAMES)
    times, payloads = [], []
    for tr in rec.tracks:
        ns = day.stamp_ns(tr.frame)
        times.append(ns)
        payloads.extend(_rows_to_bytes(encode_skeletons(lay, ns, tr.uuid, tr.user_id, tr.cam,
                                                        tr.conf)))
    log_ns = np.concatenate(times) if times else np.zeros(0, dtype=np.int64)
    order = np.argsort(log_ns, kind="stable")
    return Stream(SKELETON_TOPIC, SKELETON_ROS2, log_ns[order], [payloads[i] for i in order])


def merged(streams: list[Stream]) -> list[tuple[int, int, bytes]]:
    """All messages in log-time order as (stream index, log_ns, payload); ties by stream."""
    idx = np.concatenate([np.full(len(s.log_ns), i) for i, s in enumerate(streams)])
    t = np.concatenate([s.log_ns for s in streams])
    pos = np.concatenate([np.arange(len(s.log_ns)) for s in streams])
    order = np.lexsort((pos, idx, t))
    return [(int(idx[o]), int(t[o]), streams[idx[o]].payloads[pos[o]]) for o in order]
