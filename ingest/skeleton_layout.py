"""Skeleton messages of one layout, decoded as columns straight from the buffers they lie in.

A skeleton message's layout is fixed up to the lengths of its strings, and messages of one
length almost always share one layout (the same frame id, uuid length and joint names). The
layout is parsed once, from one message, into a numpy structured dtype with a field at the
offset of every value (:func:`layout_of`). All messages of that length are then read through
that dtype where they lie, as strided views of a chunk's buffer or by one gather per buffer
(:func:`decode_layout`): every length field is checked at once, and each value is copied into
a packed column. The loops run over buffers and over the fields of a message, never over
messages.

Both serialisations are handled: ROS 2 CDR (little-endian, XCDR1: every primitive aligned to its
size, relative to the end of the 4-byte encapsulation header; strings carry a trailing NUL) and
ROS 1 (no alignment, a ``seq`` field in the header, strings without NUL).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
from numpy.lib.recfunctions import structured_to_unstructured

from ingest.cursors import CDR_LE, MAX_STRING
from ingest.reader import Payloads, window


@dataclass(frozen=True)
class Layout:
    """Byte offsets of every field in messages that share one layout (same string lengths)."""

    length: int
    stamp: tuple[int, int]  # offsets of sec and nanosec
    frame_id: tuple[int, int]  # offset and length of the text
    uuid: tuple[int, int]
    user_id: int
    joint_names: tuple[tuple[int, int], ...]
    joint_xyz: tuple[int, ...]
    joint_confidence: tuple[int, ...]
    length_fields: tuple[tuple[int, int], ...]  # (offset, expected uint32 value)
    cdr: bool  # the first two bytes must then be the little-endian encapsulation


def layout_of(message: bytes, ros1: bool) -> Layout | None:
    """Parse one message's layout, or None if it is not a well-formed skeleton message."""
    origin = 0 if ros1 else 4
    pos = origin
    lengths: list[tuple[int, int]] = []

    def align(size: int) -> None:
        nonlocal pos
        if not ros1:
            pos = origin + (pos - origin + size - 1) // size * size

    def take(size: int, alignment: int | None = None) -> int:
        nonlocal pos
        align(alignment or size)
        at = pos
        pos += size
        if pos > len(message):
            raise ValueError("past the end")
        return at

    def string() -> tuple[int, int]:
        nonlocal pos
        at = take(4)
        size = int.from_bytes(message[at : at + 4], "little")
        if size > MAX_STRING or (not ros1 and size < 1):
            raise ValueError("bad string length")
        lengths.append((at, size))
        text_at = pos
        pos += size
        if pos > len(message):
            raise ValueError("past the end")
        return text_at, size if ros1 else size - 1

    try:
        if not ros1 and tuple(message[:2]) != CDR_LE:
            return None
        if ros1:
            take(4)  # header.seq
        stamp = (take(4), take(4))
        frame_id = string()
        uuid = string()
        user_id = take(4)
        count_at = take(4)
        count = int.from_bytes(message[count_at : count_at + 4], "little")
        lengths.append((count_at, count))
        names, xyz, conf = [], [], []
        for _ in range(count):
            names.append(string())
            xyz.append(take(24, alignment=8))
            take(32, alignment=8)  # the orientation quaternion
            conf.append(take(4))
    except ValueError:
        return None
    # A CDR message may carry up to 7 bytes of padding after its last field.
    if not 0 <= len(message) - pos <= (0 if ros1 else 7):
        return None
    return Layout(len(message), stamp, frame_id, uuid, user_id, tuple(names), tuple(xyz),
                  tuple(conf), tuple(lengths), cdr=not ros1)


def _fields(layout: Layout) -> tuple[np.dtype, list[list[str]]]:
    """The layout as a structured dtype over a whole message (itemsize = message length), and
    its field names in three groups: joint positions, confidences, the rest."""
    fields: dict[str, tuple[object, int]] = {}
    for j, at in enumerate(layout.joint_xyz):
        fields[f"xyz{j}"] = (("<f8", (3,)), at)
    for j, at in enumerate(layout.joint_confidence):
        fields[f"confidence{j}"] = ("<f4", at)
    for k, (at, _) in enumerate(layout.length_fields):
        fields[f"length{k}"] = ("<u4", at)
    fields["sec"] = ("<i4", layout.stamp[0])
    fields["nanosec"] = ("<u4", layout.stamp[1])
    fields["user_id"] = ("<i4", layout.user_id)
    if layout.cdr:
        fields["encapsulation"] = ("<u2", 0)
    # The texts that are the same in almost every message (frame id, joint names) side by
    # side, so that one comparison of their block can tell (:func:`_same_in_every_row`).
    texts = {"frame_id": layout.frame_id}
    texts.update({f"name{j}": at_size for j, at_size in enumerate(layout.joint_names)})
    texts["uuid"] = layout.uuid
    for name, (at, size) in texts.items():
        if size:  # numpy has no zero-width strings; an empty text needs no bytes
            fields[name] = (f"S{size}", at)
    dtype = np.dtype({"names": list(fields), "formats": [f for f, _ in fields.values()],
                      "offsets": [at for _, at in fields.values()], "itemsize": layout.length})
    positions = [n for n in fields if n.startswith("xyz")]
    confidences = [n for n in fields if n.startswith("confidence")]
    rest = [n for n in fields if n not in positions and n not in confidences]
    return dtype, [positions, confidences, rest]


def _gather(payloads: Payloads, index: np.ndarray, source: np.dtype,
            groups: list[list[str]]) -> list[np.ndarray]:
    """The fields of messages ``index`` (ascending; all of ``source.itemsize`` bytes), copied
    into one packed structured array of shape (len(index),) per group of field names.

    The messages of one buffer that lie evenly spaced (a chunk of one topic) are read through a
    strided view of it; others through one gather at their offsets. Either way each group is
    one structured assignment per buffer.
    """
    outs = [np.empty(len(index), np.dtype([(n, source.fields[n][0]) for n in names]))
            for names in groups]
    for data, starts, where in payloads.parts(index):
        stride = int(starts[1] - starts[0]) if len(starts) > 1 else source.itemsize
        if stride > 0 and bool(np.all(np.diff(starts) == stride)):
            rows = np.ndarray((len(starts),), source, buffer=data, offset=int(starts[0]),
                              strides=(stride,))
        else:
            rows = window(data, source)[starts]
        for out, names in zip(outs, groups, strict=True):
            if names:
                out[where] = rows[names]
    return outs


def _same_in_every_row(table: np.ndarray, names: list[str]) -> bool:
    """Whether the fields ``names``, adjacent in the packed structured array ``table`` (shape
    (n,)), hold the same bytes in every row: one comparison of the block they make."""
    if not names or len(table) < 2:
        return True
    fields = table.dtype.fields
    start = fields[names[0]][1]
    stop = fields[names[-1]][1] + fields[names[-1]][0].itemsize
    block = table.view(np.uint8).reshape(len(table), table.dtype.itemsize)[:, start:stop]
    return bool((block == block[0]).all())


def _codes(values: np.ndarray | None, n: int, same: bool = False) -> tuple[
        np.ndarray, list[bytes]]:
    """Dictionary codes (int32, shape (n,)) of n fixed-width byte strings (dtype S<width>,
    compared as raw bytes; None for width 0), and the distinct strings, first seen first.
    ``same``: they are known to be all alike."""
    if values is None or n == 0:
        return np.zeros(n, np.int32), [b""] if n else []
    raw = values[:, None].view(np.uint8)  # (n, width), strided like ``values``: no copy
    if same or (raw == raw[0]).all():
        return np.zeros(n, np.int32), [raw[0].tobytes()]
    packed = np.ascontiguousarray(raw)
    strings = pa.Array.from_buffers(pa.binary(raw.shape[1]), n, [None, pa.py_buffer(packed)])
    encoded = pc.dictionary_encode(strings)
    return encoded.indices.to_numpy().astype(np.int32), encoded.dictionary.to_pylist()


def _dictionary(codes: np.ndarray, words: list[bytes]) -> pa.Array:
    """A dictionary array of strings: ``codes`` (int32) into ``words`` (UTF-8 bytes; invalid
    bytes replaced), so that the string of each row is never built."""
    # safe=False: the codes index ``words`` by construction; checking 1.5M of them costs.
    return pa.DictionaryArray.from_arrays(
        pa.array(codes, pa.int32()), pa.array([w.decode("utf-8", "replace") for w in words],
                                               pa.string()), safe=False)


def decode_layout(payloads: Payloads, index: np.ndarray, layout: Layout) -> tuple[
        dict[str, object], np.ndarray]:
    """Decode messages ``index`` (int64, ascending) of ``payloads`` whose length is
    ``layout.length``. Returns the columns of those that fit the layout (keys and shapes as
    :class:`ingest.skeleton_decoder.SkeletonColumns`, rows message-major, joint-minor) and the
    indices of the misfits."""
    source, groups = _fields(layout)
    positions, confidences, rest = _gather(payloads, index, source, groups)
    expected = np.array([value for _, value in layout.length_fields], np.uint32)
    lengths = structured_to_unstructured(rest[[f"length{k}" for k in range(len(expected))]])
    ok = (lengths == expected).all(axis=1)
    if layout.cdr:
        ok &= rest["encapsulation"] == CDR_LE[0] | CDR_LE[1] << 8
    every = bool(ok.all())
    good = rest if every else rest[ok]
    n, k = len(good), len(layout.joint_names)
    if k:
        xyz = positions.view("<f8").reshape(len(index), k, 3)
        confidence = confidences.view("<f4").reshape(len(index), k)
        xyz = (xyz if every else xyz[ok]).reshape(-1, 3)
        confidence = (confidence if every else confidence[ok]).ravel()
    else:
        xyz, confidence = np.zeros((0, 3)), np.zeros(0, np.float32)

    usual = [name for name in ("frame_id", *(f"name{j}" for j in range(k)))
             if name in good.dtype.names]
    same = _same_in_every_row(good, usual)

    def text(name: str) -> pa.Array:
        codes, words = _codes(good[name] if name in good.dtype.names else None, n,
                              same and name in usual)
        return _dictionary(np.repeat(codes, k), words)

    # Joint names: one dictionary across the slots, so a name seen in two slots is one word.
    words: dict[bytes, int] = {}
    joint_codes = np.empty((n, k), np.int32)
    for j in range(k):
        name = f"name{j}"
        codes, slot_words = _codes(good[name] if name in good.dtype.names else None, n, same)
        lookup = np.array([words.setdefault(w, len(words)) for w in slot_words], np.int32)
        joint_codes[:, j] = lookup[codes] if n else codes
    stamp_ns = good["sec"].astype(np.int64) * 1_000_000_000 + good["nanosec"]
    columns = {
        "message_index": np.repeat(index[ok], k),
        "stamp_ns": np.repeat(stamp_ns, k),
        "frame_id": text("frame_id"),
        "uuid": text("uuid"),
        "user_id": np.repeat(good["user_id"], k),
        "joint": _dictionary(joint_codes.ravel(), list(words)),
        "xyz": xyz,
        "confidence": confidence,
    }
    return columns, index[~ok]
