"""``visualization_msgs/MarkerArray`` messages decoded from their bytes into columns, with numpy.

The generic decoder builds a Python object for every marker and every field of it (a marker
has about 25, most of them empty), which reads an Azure Kinect body-tracking topic at a few
hundred messages a second. Messages of one length almost always share one layout, which
:mod:`ingest.marker_layout` reads as columns where they lie. The others are walked here by
:class:`ingest.cursors.Cursors`, every message at once: the loop runs over the marker index (up
to the most markers a message has) and the fields of a marker, with a mask of the messages
that still have a marker there.

Two layouts of ``visualization_msgs/Marker`` exist in the logs we read: ROS 1 (Noetic) and
ROS 2 from Humble on, which added ``texture_resource``, ``texture``, ``uv_coordinates`` and
``mesh_file``. The connection's own definition says which (a ROS 2 connection without one is
taken to be Humble's); a message that does not fit is handed back for the generic decoder.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pyarrow as pa

from ingest.cursors import Cursors, string_array
from ingest.marker_layout import layout_of, read_layout
from ingest.reader import Payloads

# The fewest bytes a serialised Marker takes (header stamp and frame id length, ns length,
# three int32, pose and scale, colour, lifetime): a bound on a corrupt marker count.
_MIN_MARKER_BYTES = 8 + 4 + 4 + 12 + 80 + 16 + 8


@dataclass(frozen=True)
class MarkerColumns:
    """The markers of decoded messages, one row per marker.

    Attributes
    ----------
    message_index : ndarray of int64, shape (n_markers,)
        Which input message each marker is in.
    marker_id, marker_type : ndarray of int64, shape (n_markers,)
    stamp_ns : ndarray of int64, shape (n_markers,)
        The marker's header stamp, nanoseconds since the epoch.
    frame_id : pyarrow.Array of strings, length n_markers
    xyz : ndarray of float64, shape (n_markers, 3)
        ``pose.position``, metres.
    failed : ndarray of int64
        Input messages that could not be decoded here.
    """

    message_index: np.ndarray
    marker_id: np.ndarray
    marker_type: np.ndarray
    stamp_ns: np.ndarray
    frame_id: pa.Array
    xyz: np.ndarray
    failed: np.ndarray

    @classmethod
    def empty(cls, failed: np.ndarray) -> MarkerColumns:
        """No markers; ``failed`` the messages left to decode otherwise."""
        none = np.zeros(0, np.int64)
        return cls(none, none, none, none, pa.array([], pa.string()), np.zeros((0, 3)), failed)

    def merged(self, other: MarkerColumns) -> MarkerColumns:
        """These markers and ``other``'s, in message order; ``failed`` is ``other``'s."""
        order = np.argsort(np.concatenate([self.message_index, other.message_index]),
                           kind="stable")
        frames = pa.concat_arrays([self.frame_id.cast(pa.string()),
                                   other.frame_id.cast(pa.string())])
        return MarkerColumns(
            np.concatenate([self.message_index, other.message_index])[order],
            np.concatenate([self.marker_id, other.marker_id])[order],
            np.concatenate([self.marker_type, other.marker_type])[order],
            np.concatenate([self.stamp_ns, other.stamp_ns])[order],
            frames.take(pa.array(order)),
            np.concatenate([self.xyz, other.xyz])[order], other.failed)


def has_humble_fields(definition: str, ros1: bool) -> bool:
    """Whether a connection's Marker has the fields ROS 2 Humble added (module docstring)."""
    if ros1:
        return False
    return not definition.strip() or "texture_resource" in definition


def decode_markers(payloads: Payloads, ros1: bool, humble: bool) -> MarkerColumns:
    """Decode serialised MarkerArray messages (all of one channel).

    Messages are grouped by length; within a group, those that share the first one's layout
    are read as columns (:mod:`ingest.marker_layout`); the rest are walked field by field with
    per-message cursors.

    Parameters
    ----------
    payloads : Payloads, length n
    ros1 : bool
        ROS 1 serialisation, else ROS 2 CDR.
    humble : bool
        The Marker layout has Humble's extra fields (:func:`has_humble_fields`).
    """
    pieces: list[MarkerColumns] = []
    rest: list[np.ndarray] = []
    for index in _by_length(payloads.lengths):
        layout = layout_of(payloads[int(index[0])], ros1, humble)
        if layout is None:
            rest.append(index)
            continue
        for data, starts, where in payloads.parts(index):
            fits, columns = read_layout(data, starts, layout, ros1)
            pieces.append(_layout_columns(data, index[where][fits], columns))
            rest.append(index[where][~fits])
    leftover = np.sort(np.concatenate(rest)) if rest else np.zeros(0, np.int64)
    if len(leftover):
        walked = _decode(Cursors.of_bytes([payloads[int(i)] for i in leftover], ros1),
                         humble).columns
        pieces.append(MarkerColumns(
            leftover[walked.message_index], walked.marker_id, walked.marker_type,
            walked.stamp_ns, walked.frame_id, walked.xyz, leftover[walked.failed]))
    return _joined(pieces)


def _by_length(lengths: np.ndarray) -> list[np.ndarray]:
    """Indices (int64, ascending) of the messages of each length."""
    if not len(lengths):
        return []
    _, inverse = np.unique(lengths, return_inverse=True)
    order = np.argsort(inverse, kind="stable").astype(np.int64)
    return np.split(order, np.flatnonzero(np.diff(inverse[order])) + 1)


def _layout_columns(data: np.ndarray, messages: np.ndarray, columns: dict[str, np.ndarray]
                    ) -> MarkerColumns:
    """The markers of messages read through a layout (:func:`read_layout`'s columns)."""
    k = columns["marker_id"].shape[1] if columns["marker_id"].ndim == 2 else 0
    return MarkerColumns(
        message_index=np.repeat(messages, k),
        marker_id=columns["marker_id"].ravel(), marker_type=columns["marker_type"].ravel(),
        stamp_ns=(columns["sec"] * 1_000_000_000 + columns["nanosec"]).ravel(),
        frame_id=string_array(data, columns["frame_at"].ravel(),
                              np.ascontiguousarray(columns["frame_len"]).ravel()),
        xyz=columns["xyz"].reshape(-1, 3), failed=np.zeros(0, np.int64))


def _joined(pieces: list[MarkerColumns]) -> MarkerColumns:
    """Pieces of one channel's markers as one, in message order."""
    if not pieces:
        return MarkerColumns.empty(np.zeros(0, np.int64))
    if len(pieces) == 1:
        return pieces[0]
    message_index = np.concatenate([p.message_index for p in pieces])
    order = np.argsort(message_index, kind="stable")
    frames = pa.concat_arrays([p.frame_id.cast(pa.string()) for p in pieces])
    return MarkerColumns(
        message_index[order],
        np.concatenate([p.marker_id for p in pieces])[order],
        np.concatenate([p.marker_type for p in pieces])[order],
        np.concatenate([p.stamp_ns for p in pieces])[order],
        frames.take(pa.array(order)),
        np.concatenate([p.xyz for p in pieces])[order],
        np.sort(np.concatenate([p.failed for p in pieces])))


@dataclass(frozen=True)
class _Piece:
    columns: MarkerColumns
    size: int  # messages


def _decode(buf: Cursors, humble: bool) -> _Piece:
    """:func:`decode_markers` of the messages of one buffer."""
    n = len(buf)
    ros1 = buf.ros1
    count = buf.count(min_size=_MIN_MARKER_BYTES)
    width = int(count.max()) if n else 0
    shape = (n, width)
    stamp = np.zeros(shape, np.int64)
    frame_at = np.zeros(shape, np.int64)
    frame_len = np.zeros(shape, np.int64)
    marker_id = np.zeros(shape, np.int64)
    marker_type = np.zeros(shape, np.int64)
    xyz = np.zeros((n, width, 3))
    present = np.zeros(shape, bool)
    for m in range(width):  # a loop over the marker slots and their fields, not messages
        live = buf.ok & (count > m)
        present[:, m] = live
        stamp[:, m] = buf.header_stamp(live)
        frame_at[:, m], frame_len[:, m] = buf.string(live)
        buf.string(live)  # ns
        marker_id[:, m] = buf.scalar("<i4", live)
        marker_type[:, m] = buf.scalar("<i4", live)
        buf.scalar("<i4", live)  # action
        xyz[:, m] = buf.doubles(7, live)[:, :3]  # position, orientation
        buf.doubles(3, live)  # scale
        for _ in range(4):
            buf.scalar("<f4", live)  # colour
        buf.scalar("<i4", live)  # lifetime seconds
        buf.scalar("<i4" if ros1 else "<u4", live)  # lifetime nanoseconds
        buf.scalar("<u1", live)  # frame_locked
        buf.skip_sequence(24, 8, live)  # points
        buf.skip_sequence(16, 4, live)  # colors
        if humble:
            buf.string(live)  # texture_resource
            buf.header_stamp(live)  # texture: sensor_msgs/CompressedImage
            buf.string(live)
            buf.string(live)  # texture.format
            buf.skip_sequence(1, 1, live)  # texture.data
            buf.skip_sequence(8, 4, live)  # uv_coordinates
        buf.string(live)  # text
        buf.string(live)  # mesh_resource
        if humble:
            buf.string(live)  # mesh_file.filename
            buf.skip_sequence(1, 1, live)  # mesh_file.data
        buf.scalar("<u1", live)  # mesh_use_embedded_materials
    buf.finished()
    good = buf.ok
    keep = present & good[:, None]
    rows_message = np.nonzero(keep)[0]
    return _Piece(MarkerColumns(
        message_index=rows_message.astype(np.int64),
        marker_id=marker_id[keep], marker_type=marker_type[keep], stamp_ns=stamp[keep],
        frame_id=string_array(buf.data, frame_at[keep], frame_len[keep]),
        xyz=xyz[keep].reshape(-1, 3),
        failed=np.flatnonzero(~good).astype(np.int64),
    ), n)
