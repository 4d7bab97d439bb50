"""The robot's state topics decoded straight from their serialised bytes into columns.

A deployed robot logs transforms, its pose and its pan-tilt joints many times a second, so these
topics hold most of a log's messages; a generic decoder builds Python objects for each of them
and runs at a few tens of thousands of messages a second. Their types are fixed up to string and
sequence lengths, so :class:`ingest.cursors.Cursors` reads every message of a channel at once,
field by field:

- ``tf2_msgs/TFMessage`` (and ROS 1 ``tf/tfMessage``): ``geometry_msgs/TransformStamped[]``;
- ``geometry_msgs/PoseStamped``;
- ``sensor_msgs/JointState``: ``string[] name``, ``float64[] position, velocity, effort``.

Each decoder returns the columns of its bronze table (without ``file_id``, ``topic`` and
``log_time_ns``, which the caller adds) and the indices of the messages it could not decode,
which the caller hands to the generic decoder. Frame names lose a leading ``/`` (ROS 1 style),
as the generic path does.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from ingest.cursors import Cursors, string_array
from ingest.reader import Payloads
from ingest.roles import Role

TYPES_BY_ROLE = {
    Role.TF: frozenset({"tf2_msgs/msg/TFMessage", "tf/msg/tfMessage"}),
    Role.ROBOT_POSE: frozenset({"geometry_msgs/msg/PoseStamped"}),
    Role.JOINT_STATES: frozenset({"sensor_msgs/msg/JointState"}),
}
# The fewest bytes a serialised TransformStamped takes: a header's stamp and frame id length, a
# child frame id length, a Transform of 7 float64.
_MIN_TRANSFORM_BYTES = 8 + 4 + 4 + 56


@dataclass(frozen=True)
class StateColumns:
    """Decoded messages of one channel, one row per table row, in message order.

    Attributes
    ----------
    message_index : ndarray of int64, shape (n_rows,)
        Which input message each row comes from.
    columns : dict of str to pyarrow.Array, each of length n_rows
        The table's own columns (``stamp_ns`` and the rest).
    failed : ndarray of int64
        Indices of input messages that could not be decoded here.
    """

    message_index: np.ndarray
    columns: dict[str, pa.Array]
    failed: np.ndarray


def _frame_names(c: Cursors, offsets: np.ndarray, lengths: np.ndarray) -> pa.Array:
    return pc.utf8_ltrim(string_array(c.data, offsets, lengths), characters="/")


def _per_element(count: np.ndarray, ok: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows of a sequence field: (message, element) of every element of every good message,
    message-major, as two int64 arrays."""
    count = np.where(ok, count, 0)
    message = np.repeat(np.arange(len(count), dtype=np.int64), count)
    first = np.zeros(len(count), np.int64)
    np.cumsum(count[:-1], out=first[1:])
    element = np.arange(len(message), dtype=np.int64) - first[message]
    return message, element


def _tf(c: Cursors) -> tuple[np.ndarray, dict[str, pa.Array]]:
    count = c.count(min_size=_MIN_TRANSFORM_BYTES)
    width = int(count[c.ok].max()) if c.ok.any() else 0
    n = len(c)
    stamp = np.zeros((n, width), np.int64)
    parent = np.zeros((n, width, 2), np.int64)
    child = np.zeros((n, width, 2), np.int64)
    pose = np.zeros((n, width, 7))
    # The loop is over the element index of the sequence, never over messages.
    for k in range(width):
        live = count > k
        stamp[:, k] = c.header_stamp(live)
        parent[:, k, 0], parent[:, k, 1] = c.string(live)
        child[:, k, 0], child[:, k, 1] = c.string(live)
        pose[:, k] = c.doubles(7, live)
    c.finished()
    message, element = _per_element(count, c.ok)
    at = (message, element)
    p = pose[at]
    columns = {
        "stamp_ns": pa.array(stamp[at]),
        "parent": _frame_names(c, parent[at][:, 0], parent[at][:, 1]),
        "child": _frame_names(c, child[at][:, 0], child[at][:, 1]),
        **{name: pa.array(p[:, i]) for i, name in enumerate(("tx", "ty", "tz",
                                                              "qx", "qy", "qz", "qw"))},
    }
    return message, columns


def _robot_pose(c: Cursors) -> tuple[np.ndarray, dict[str, pa.Array]]:
    stamp = c.header_stamp()
    frame_at, frame_len = c.string()
    pose = c.doubles(7)
    c.finished()
    good = np.flatnonzero(c.ok)
    p = pose[good]
    columns = {
        "stamp_ns": pa.array(stamp[good]),
        "frame_id": _frame_names(c, frame_at[good], frame_len[good]),
        **{name: pa.array(p[:, i]) for i, name in enumerate(("x", "y", "z",
                                                              "qx", "qy", "qz", "qw"))},
    }
    return good, columns


def _joint_states(c: Cursors) -> tuple[np.ndarray, dict[str, pa.Array]]:
    stamp = c.header_stamp()
    c.string()  # frame_id: not kept
    count = c.count(min_size=4)  # each name at least its string's length
    width = int(count[c.ok].max()) if c.ok.any() else 0
    names = np.zeros((len(c), width, 2), np.int64)
    for k in range(width):
        names[:, k, 0], names[:, k, 1] = c.string(count > k)
    arrays = {key: c.doubles_sequence() for key in ("position", "velocity", "effort")}
    c.finished()
    message, element = _per_element(count, c.ok)
    name = names[message, element]
    columns = {"stamp_ns": pa.array(stamp[message]),
               "name": string_array(c.data, name[:, 0], name[:, 1])}
    for key, (first, length) in arrays.items():
        # The generic path's rule: a value the array lacks is NULL.
        present = element < length[message]
        offsets = np.where(present, first[message] + 8 * element, 0)
        columns[key] = pa.array(c.float64_at(offsets), pa.float64(), mask=~present)
    return message, columns


_DECODERS: dict[Role, Callable[[Cursors], tuple[np.ndarray, dict[str, pa.Array]]]] = {
    Role.TF: _tf, Role.ROBOT_POSE: _robot_pose, Role.JOINT_STATES: _joint_states,
}


def decode_state(role: Role, messages: Payloads | Sequence[bytes], ros1: bool) -> StateColumns:
    """Decode the serialised messages of one state channel (a role of :data:`TYPES_BY_ROLE`).

    Parameters
    ----------
    role : Role
        TF, ROBOT_POSE or JOINT_STATES.
    messages : Payloads or sequence of bytes, length n
        The serialised messages of one channel, in log order.
    ros1 : bool
        True for ROS 1 serialisation, False for ROS 2 CDR.
    """
    payloads = messages if isinstance(messages, Payloads) else Payloads.of_bytes(messages)
    index = np.arange(len(payloads), dtype=np.int64)
    rows: list[np.ndarray] = []
    parts: list[dict[str, pa.Array]] = []
    failed: list[np.ndarray] = []
    for data, starts, where in payloads.parts(index):
        cursors = Cursors(data, starts, payloads.lengths[where], ros1)
        message, columns = _DECODERS[role](cursors)
        rows.append(index[where][message])
        parts.append(columns)
        failed.append(index[where][~cursors.ok])
    if not parts:
        return StateColumns(np.zeros(0, np.int64), {}, np.zeros(0, np.int64))
    columns = {name: pa.concat_arrays([part[name] for part in parts]) for name in parts[0]}
    return StateColumns(np.concatenate(rows), columns, np.concatenate(failed))
