"""People from the Azure Kinect ROS driver: ``visualization_msgs/MarkerArray`` body markers.

The driver (``Azure_Kinect_ROS_Driver``, ROS 1 and ROS 2, ``getBodyMarker`` in
``k4a_ros_device.cpp``) publishes each body-tracking capture as one MarkerArray on
``body_tracking_data``: for every body and each of the SDK's 32 joints a marker with
``id = body_id * 100 + joint`` (joint numbers of ``k4abt_joint_id_t``, :mod:`ingest.k4abt`),
``type`` SPHERE, ``header.frame_id`` ``<tf_prefix>depth_camera_link`` (the depth camera's
frame, x right, y down, z forward), ``header.stamp`` the capture time, ``lifetime`` 0.25 s,
``pose.position`` the joint in metres (the SDK's millimetres / 1000), ``pose.orientation``
the joint's orientation, a 5 cm sphere coloured by body. The markers carry no confidence: a
joint read here has confidence 1.

Detection is by content: a MarkerArray topic is body tracking when its first non-empty
messages hold only SPHERE markers whose ``id % 100`` is a joint number (0-31), or when its
name ends in ``body_tracking_data``. Once a topic is, a later message that breaks the
convention (another marker type, a joint number past 31) is a dead letter with the reason,
and the rest of the topic is read. Joints map to ours by :func:`ingest.k4abt.joint_slots`;
the other SDK joints are dropped. A body's captures become tracks and uuids as
:mod:`ingest.people` says (the SDK does not reuse body ids within a session, but a restarted
driver does).

Messages are decoded from their bytes by :mod:`ingest.marker_decoder` (the generic decoder
takes the few it cannot place); everything here works on its columns.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from ingest.convert import field, sequence, stamp_ns
from ingest.k4abt import K4ABT_JOINT_COUNT
from ingest.marker_decoder import MarkerColumns
from ingest.people import track_uuids
from ingest.results import repeated_text
from warehouse.tables import JOINT_NAMES, TABLES

SOURCE = "azure"
MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"
SPHERE = 2  # visualization_msgs/Marker SPHERE
_ID_BASE = 100  # id = body_id * 100 + joint
_SNIFF = 5  # non-empty messages looked at to tell a body-tracking topic


def columns_of_decoded(messages: Sequence[Any], index: Sequence[int]) -> MarkerColumns:
    """The markers of generically decoded MarkerArray messages (``messages[k]`` is input
    message ``index[k]``), as :func:`ingest.marker_decoder.decode_markers` gives them."""
    message_index, ids, types, stamps, frames, xyz = [], [], [], [], [], []
    for k, message in zip(index, messages, strict=True):  # a loop over markers
        for marker in sequence(field(message, "markers")):
            header = field(marker, "header")
            position = field(field(marker, "pose"), "position")
            message_index.append(k)
            ids.append(int(field(marker, "id", default=-1)))
            types.append(int(field(marker, "type", default=-1)))
            stamps.append(stamp_ns(header))
            frames.append(str(field(header, "frame_id", default="")))
            xyz.append(tuple(float(field(position, a, default=np.nan)) for a in "xyz"))
    return MarkerColumns(np.asarray(message_index, np.int64), np.asarray(ids, np.int64),
                         np.asarray(types, np.int64), np.asarray(stamps, np.int64),
                         pa.array(frames, pa.string()),
                         np.asarray(xyz, np.float64).reshape(-1, 3), np.zeros(0, np.int64))


def _joint_markers(columns: MarkerColumns) -> np.ndarray:
    """Which markers follow the driver's convention (bool, shape (n_markers,))."""
    return ((columns.marker_type == SPHERE) & (columns.marker_id >= 0)
            & (columns.marker_id % _ID_BASE < K4ABT_JOINT_COUNT))


def is_body_tracking(topic: str, columns: MarkerColumns) -> bool:
    """Whether a MarkerArray topic is the driver's body tracking (module docstring)."""
    if topic.rstrip("/").endswith("body_tracking_data"):
        return True
    if not len(columns.message_index):
        return False
    first = np.unique(columns.message_index)[:_SNIFF]
    sniffed = np.isin(columns.message_index, first)
    return bool(_joint_markers(columns)[sniffed].all())


@dataclass(frozen=True)
class MarkerRows:
    """What :func:`marker_rows` made of a topic's markers.

    Attributes
    ----------
    table : pyarrow.Table or None
        ``skeleton_joints`` rows (schema without ``date``); None when none.
    failures : list of (int, str)
        (message index, reason) of each message that broke the convention.
    """

    table: pa.Table | None
    failures: list[tuple[int, str]]


def marker_rows(file_id: str, topic: str, recording: str, log_times: np.ndarray,
                columns: MarkerColumns, slots: np.ndarray, gap_ns: int) -> MarkerRows:
    """The ``skeleton_joints`` rows of a body-tracking topic's markers.

    Parameters
    ----------
    file_id, topic, recording : str
    log_times : ndarray of int64, shape (n,)
        Log time of each input message, nanoseconds.
    columns : MarkerColumns
        The topic's markers (``message_index`` into ``log_times``).
    slots : ndarray of int64, shape (32,)
        Our joint index per SDK joint, -1 for none (:func:`ingest.k4abt.joint_slots`).
    gap_ns : int
        Track break, nanoseconds.
    """
    fits = _joint_markers(columns)
    failures: list[tuple[int, str]] = []
    bad_messages = np.unique(columns.message_index[~fits])
    for k in bad_messages.tolist():  # a loop over the messages that break the convention
        first = int(np.flatnonzero((columns.message_index == k) & ~fits)[0])
        failures.append((k, f"marker id {int(columns.marker_id[first])} of type "
                            f"{int(columns.marker_type[first])} is not an Azure Kinect body "
                            "joint (a SPHERE with id = body * 100 + joint, joint "
                            f"0-{K4ABT_JOINT_COUNT - 1}); the message is skipped"))
    joint = np.where(fits, slots[np.where(fits, columns.marker_id % _ID_BASE, 0)], -1)
    keep = (joint >= 0) & ~np.isin(columns.message_index, bad_messages)
    if not keep.any():
        return MarkerRows(None, failures)
    message_index = columns.message_index[keep]
    bodies = columns.marker_id[keep] // _ID_BASE
    stamp = columns.stamp_ns[keep]
    # One frame per (message, body): its stamp is the capture's.
    key = message_index * (1 << 32) + bodies
    _, first, frame = np.unique(key, return_index=True, return_inverse=True)
    frame = frame.ravel()
    uuids = track_uuids(SOURCE, recording, bodies[first], stamp[first], gap_ns)
    points = columns.xyz[keep]
    n = len(message_index)
    frame_id = pc.utf8_ltrim(columns.frame_id.filter(pa.array(keep)), characters="/")
    schema = TABLES["skeleton_joints"].schema
    table = pa.table({
        "file_id": repeated_text(file_id, n),
        "topic": repeated_text(topic, n),
        "log_time_ns": pa.array(log_times[message_index], pa.int64()),
        "stamp_ns": pa.array(stamp[first][frame], pa.int64()),
        "uuid": pa.array(uuids[frame], pa.string()),
        "user_id": pa.array(bodies.astype(np.int32), pa.int32()),
        "frame_id": frame_id,
        "joint": pa.DictionaryArray.from_arrays(pa.array(joint[keep].astype(np.int32)),
                                                pa.array(JOINT_NAMES)),
        "x": points[:, 0], "y": points[:, 1], "z": points[:, 2],
        "confidence": pa.array(np.ones(n, np.float32), pa.float32()),
    })
    return MarkerRows(table.cast(pa.schema([schema.field(c) for c in table.column_names])),
                      failures)
