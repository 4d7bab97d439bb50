"""MarkerArray messages of one layout, read as columns where they lie.

A body-tracking MarkerArray holds SPHERE markers whose strings (frame id, empty ns, text...)
are the same in every message, so all messages of one length almost always share one byte
layout: the markers' fields sit at the same offsets. The layout is parsed once, from one
message, by :func:`layout_of` (a walk over its fields, with CDR alignment where it applies);
every message of that length is then checked at once (each string length and sequence count
where the layout expects it) and read with one gather per field (:func:`read_layout`). The
messages that do not fit go back to the per-field cursors of :mod:`ingest.marker_decoder`.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

from ingest.cursors import CDR_LE, MAX_STRING
from ingest.reader import window


@dataclass(frozen=True)
class MarkerLayout:
    """Byte offsets (from a message's start) of the fields read, per marker.

    Attributes
    ----------
    length : int
        The message's size, bytes.
    sec, nanosec, marker_id, marker_type, position : ndarray of int64, shape (k,)
        Offsets of the header stamp, id, type and ``pose.position.x`` of each of k markers.
    frame_at, frame_len : ndarray of int64, shape (k,)
        Offset and length (without NUL) of each marker's frame id text.
    checks : ndarray of int64, shape (m, 2)
        (offset, uint32 value) of every length and count field.
    """

    length: int
    sec: np.ndarray
    nanosec: np.ndarray
    marker_id: np.ndarray
    marker_type: np.ndarray
    position: np.ndarray
    frame_at: np.ndarray
    frame_len: np.ndarray
    checks: np.ndarray


class _Walk:
    """A read position in one serialised message, with CDR alignment."""

    def __init__(self, message: bytes, ros1: bool) -> None:
        self.message, self.ros1 = message, ros1
        self.origin = 0 if ros1 else 4
        self.pos = self.origin
        self.checks: list[tuple[int, int]] = []

    def take(self, size: int, alignment: int | None = None) -> int:
        if not self.ros1:
            step = alignment or size
            self.pos = self.origin + (self.pos - self.origin + step - 1) // step * step
        at = self.pos
        self.pos += size
        if self.pos > len(self.message):
            raise ValueError("past the end")
        return at

    def u32(self) -> tuple[int, int]:
        at = self.take(4)
        return at, struct.unpack_from("<I", self.message, at)[0]

    def string(self) -> tuple[int, int]:
        at, size = self.u32()
        if size > MAX_STRING or (not self.ros1 and size < 1):
            raise ValueError("bad string length")
        self.checks.append((at, size))
        text = self.pos
        self.pos += size
        if self.pos > len(self.message):
            raise ValueError("past the end")
        return text, size if self.ros1 else size - 1

    def sequence(self, element: int, alignment: int) -> None:
        at, count = self.u32()
        self.checks.append((at, count))
        if count:
            self.take(element * count, alignment)


def layout_of(message: bytes, ros1: bool, humble: bool) -> MarkerLayout | None:
    """The layout of one MarkerArray message, or None if it does not parse."""
    if not ros1 and tuple(message[:2]) != CDR_LE:
        return None
    walk = _Walk(message, ros1)
    fields: dict[str, list[int]] = {k: [] for k in (
        "sec", "nanosec", "marker_id", "marker_type", "position", "frame_at", "frame_len")}
    try:
        at, count = walk.u32()
        walk.checks.append((at, count))
        for _ in range(count):
            if ros1:
                walk.take(4)  # header.seq
            fields["sec"].append(walk.take(4))
            fields["nanosec"].append(walk.take(4))
            text, size = walk.string()
            fields["frame_at"].append(text)
            fields["frame_len"].append(size)
            walk.string()  # ns
            fields["marker_id"].append(walk.take(4))
            fields["marker_type"].append(walk.take(4))
            walk.take(4)  # action
            fields["position"].append(walk.take(56, 8))  # pose
            walk.take(24, 8)  # scale
            walk.take(16, 4)  # colour
            walk.take(8, 4)  # lifetime
            walk.take(1)  # frame_locked
            walk.sequence(24, 8)  # points
            walk.sequence(16, 4)  # colors
            if humble:
                walk.string()  # texture_resource
                walk.take(8, 4)  # texture.header.stamp
                walk.string()  # texture.header.frame_id
                walk.string()  # texture.format
                walk.sequence(1, 1)  # texture.data
                walk.sequence(8, 4)  # uv_coordinates
            walk.string()  # text
            walk.string()  # mesh_resource
            if humble:
                walk.string()  # mesh_file.filename
                walk.sequence(1, 1)  # mesh_file.data
            walk.take(1)  # mesh_use_embedded_materials
    except (ValueError, struct.error):
        return None
    if not 0 <= len(message) - walk.pos <= (0 if ros1 else 7):
        return None
    arrays = {k: np.asarray(v, np.int64) for k, v in fields.items()}
    return MarkerLayout(len(message), checks=np.asarray(walk.checks, np.int64).reshape(-1, 2),
                        **arrays)


def _u32(data: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """The little-endian uint32 at each byte offset (any shape) of ``data``."""
    return window(data, np.dtype("<u4"))[offsets]


def read_layout(data: np.ndarray, starts: np.ndarray, layout: MarkerLayout, ros1: bool
                ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Read the messages at ``starts`` (int64, shape (n,); all ``layout.length`` bytes long).

    Returns
    -------
    fits : ndarray of bool, shape (n,)
        The messages whose length and count fields are where the layout has them.
    columns : dict of str to ndarray, each shape (n_fitting, k)
        ``sec``, ``nanosec``, ``marker_id``, ``marker_type`` (int64), ``xyz`` (float64,
        shape (n_fitting, k, 3)), ``frame_at`` (absolute offsets into ``data``) and
        ``frame_len``.
    """
    base = starts[:, None]
    fits = (_u32(data, base + layout.checks[:, 0]) == layout.checks[:, 1]).all(axis=1)
    if not ros1:
        fits &= (data[starts] == CDR_LE[0]) & (data[starts + 1] == CDR_LE[1])
    base = base[fits]

    def int32(offsets: np.ndarray) -> np.ndarray:
        return _u32(data, base + offsets).astype(np.int64)

    signed = int32(layout.marker_id)
    signed = np.where(signed >= 2**31, signed - 2**32, signed)
    position = base[:, :, None] + layout.position[None, :, None] + 8 * np.arange(3)
    xyz = window(data, np.dtype("<f8"))[position]  # (n, k, 3)
    columns = {"sec": int32(layout.sec), "nanosec": int32(layout.nanosec),
               "marker_id": signed, "marker_type": int32(layout.marker_type), "xyz": xyz,
               "frame_at": base + layout.frame_at, "frame_len": np.broadcast_to(
                   layout.frame_len, (len(base), len(layout.frame_len)))}
    if not ros1:  # a CDR sec is int32
        columns["sec"] = np.where(columns["sec"] >= 2**31, columns["sec"] - 2**32,
                                  columns["sec"])
    return fits, columns
