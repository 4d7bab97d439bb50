"""Skeleton messages decoded straight from their serialised bytes into columns, with numpy.

The generic decoders of rosbags and mcap_ros2 build one Python object per message and per joint,
which costs far more than reading the file. A skeleton message's layout is fixed up to the
lengths of its strings, so all messages of a channel can be decoded together: messages of one
length almost always share one layout, which :mod:`ingest.skeleton_layout` reads as columns
where the messages lie. Messages of other layouts are gathered here field by field at a cursor
per message. The loops run over layouts and over the fields of a message (about 60), never over
messages.

Both serialisations are handled: ROS 2 CDR (little-endian, XCDR1: every primitive aligned to its
size, relative to the end of the 4-byte encapsulation header; strings carry a trailing NUL) and
ROS 1 (no alignment, a ``seq`` field in the header, strings without NUL). A message whose layout
does not check out (a size that disagrees with its bytes, big-endian CDR, a joint count that
differs from the rest) is reported back so the caller can decode it with the generic decoder.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pyarrow as pa

from ingest.cursors import Cursors, string_array
from ingest.reader import Payloads
from ingest.skeleton_layout import decode_layout, layout_of

_LAYOUTS_PER_LENGTH = 8
# The fewest bytes a serialised Joint takes: a string's length, a Pose of 7 float64, a float32.
_MIN_JOINT_BYTES = 4 + 56 + 4


@dataclass(frozen=True)
class SkeletonColumns:
    """Decoded skeleton messages, one row per joint per message.

    Attributes
    ----------
    message_index : ndarray of int64, shape (n_rows,)
        Which input message each row comes from.
    stamp_ns : ndarray of int64, shape (n_rows,)
        Header stamp, nanoseconds since the epoch.
    frame_id, uuid, joint : pyarrow.Array of strings (possibly dictionary-encoded), length n_rows
    user_id : ndarray of int32, shape (n_rows,)
    xyz : ndarray of float64, shape (n_rows, 3)
        Joint position in the camera frame, metres.
    confidence : ndarray of float32, shape (n_rows,)
    failed : ndarray of int64
        Indices of input messages that could not be decoded here.
    """

    message_index: np.ndarray
    stamp_ns: np.ndarray
    frame_id: pa.Array
    uuid: pa.Array
    user_id: np.ndarray
    joint: pa.Array
    xyz: np.ndarray
    confidence: np.ndarray
    failed: np.ndarray


def _decode_general(messages: list[bytes], ros1: bool) -> SkeletonColumns:
    """:func:`decode_skeletons` for messages of any layout: every field is gathered at a cursor
    per message, advanced field by field (slower than a shared layout, never wrong).
    """
    n = len(messages)
    buf = Cursors.of_bytes(messages, ros1)
    stamp_ns = buf.header_stamp()
    frame_at, frame_len = buf.string()
    uuid_at, uuid_len = buf.string()
    user_id = buf.scalar("<i4")
    n_joints = buf.count(min_size=_MIN_JOINT_BYTES)

    # The common case: every message has the same number of joints. Messages with another
    # count go to the generic decoder rather than complicating the gather.
    if n and buf.ok.any():
        counts, freq = np.unique(n_joints[buf.ok], return_counts=True)
        joints_per_message = int(counts[np.argmax(freq)])
    else:
        joints_per_message = 0
    buf.ok &= n_joints == joints_per_message

    name_at = np.zeros((n, joints_per_message), np.int64)
    name_len = np.zeros((n, joints_per_message), np.int64)
    xyz = np.zeros((n, joints_per_message, 3))
    confidence = np.zeros((n, joints_per_message), np.float32)
    for j in range(joints_per_message):
        name_at[:, j], name_len[:, j] = buf.string()
        pose = buf.doubles(7)
        xyz[:, j] = pose[:, :3]
        confidence[:, j] = buf.scalar("<f4")
    buf.finished()

    good = np.flatnonzero(buf.ok)
    failed = np.flatnonzero(~buf.ok)
    per = joints_per_message
    rows_of = np.repeat(good, per)
    return SkeletonColumns(
        message_index=rows_of,
        stamp_ns=stamp_ns[rows_of],
        frame_id=string_array(buf.data, frame_at[rows_of], frame_len[rows_of]),
        uuid=string_array(buf.data, uuid_at[rows_of], uuid_len[rows_of]),
        user_id=user_id[rows_of],
        joint=string_array(buf.data, name_at[good].ravel(), name_len[good].ravel()),
        xyz=xyz[good].reshape(-1, 3),
        confidence=confidence[good].ravel(),
        failed=failed,
    )


def decode_skeletons(messages: Payloads | Sequence[bytes], ros1: bool) -> SkeletonColumns:
    """Decode serialised ``skeleton_tracker`` Skeleton (or skeleton_message) messages.

    Messages are grouped by length; within a group, those that share the first message's layout
    (the same string lengths) are read field by field as columns (:func:`decode_layout`). The
    rest go through the per-message cursors of :func:`_decode_general`.

    Parameters
    ----------
    messages : Payloads or sequence of bytes, length n
        The serialised messages of one channel, in log order.
    ros1 : bool
        True for ROS 1 serialisation, False for ROS 2 CDR.

    Returns
    -------
    SkeletonColumns
        One row per joint of every message that decoded, in message order; ``failed`` lists
        the indices of the messages that did not.
    """
    payloads = messages if isinstance(messages, Payloads) else Payloads.of_bytes(messages)
    parts: list[dict[str, object]] = []
    leftovers: list[np.ndarray] = []
    for index in _by_length(payloads.lengths):
        # Different string lengths can pad out to the same total: try a few layouts in turn.
        for _ in range(_LAYOUTS_PER_LENGTH):
            layout = layout_of(payloads[int(index[0])], ros1)
            if layout is None:
                break
            columns, index = decode_layout(payloads, index, layout)
            parts.append(columns)
            if not len(index):
                break
        leftovers.append(index)
    rest = np.sort(np.concatenate(leftovers)) if leftovers else np.zeros(0, np.int64)
    failed = np.zeros(0, np.int64)
    if len(rest):
        general = _decode_general([payloads[int(i)] for i in rest], ros1)
        parts.append({
            "message_index": rest[general.message_index],
            "stamp_ns": general.stamp_ns, "frame_id": general.frame_id, "uuid": general.uuid,
            "user_id": general.user_id, "joint": general.joint, "xyz": general.xyz,
            "confidence": general.confidence,
        })
        failed = rest[general.failed]
    return _assemble(parts, failed)


def _by_length(lengths: np.ndarray) -> list[np.ndarray]:
    """Indices (int64, ascending) of the messages of each length, shortest length first."""
    if not len(lengths):
        return []
    if (lengths == lengths[0]).all():  # the usual case: one layout throughout
        return [np.arange(len(lengths), dtype=np.int64)]
    _, inverse, counts = np.unique(lengths, return_inverse=True, return_counts=True)
    order = np.argsort(inverse, kind="stable").astype(np.int64)
    return np.split(order, np.cumsum(counts)[:-1])


def _assemble(parts: list[dict[str, object]], failed: np.ndarray) -> SkeletonColumns:
    if not parts:
        empty = pa.array([], pa.string())
        return SkeletonColumns(np.zeros(0, np.int64), np.zeros(0, np.int64), empty, empty,
                               np.zeros(0, np.int32), empty, np.zeros((0, 3)),
                               np.zeros(0, np.float32), failed)
    # One part (one layout throughout) is the usual case: its columns are taken as they are.
    message_index = (parts[0]["message_index"] if len(parts) == 1 else
                     np.concatenate([p["message_index"] for p in parts]))
    in_order = len(parts) == 1 or bool(np.all(np.diff(message_index) >= 0))
    order = None if in_order else np.argsort(message_index, kind="stable")

    def strings(name: str) -> pa.Array:
        if len(parts) == 1:
            return parts[0][name]
        joined = pa.concat_arrays([p[name].cast(pa.string()) for p in parts])
        return joined if order is None else joined.take(pa.array(order))

    def numbers(name: str, dtype: type) -> np.ndarray:
        joined = parts[0][name] if len(parts) == 1 else np.concatenate([p[name] for p in parts])
        return (joined if order is None else joined[order]).astype(dtype, copy=False)

    return SkeletonColumns(
        message_index=numbers("message_index", np.int64),
        stamp_ns=numbers("stamp_ns", np.int64),
        frame_id=strings("frame_id"),
        uuid=strings("uuid"),
        user_id=numbers("user_id", np.int32),
        joint=strings("joint"),
        xyz=numbers("xyz", np.float64),
        confidence=numbers("confidence", np.float32),
        failed=failed,
    )
