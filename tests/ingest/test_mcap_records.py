"""The strided record walk and the payload buffers agree with the plain one-step-at-a-time way."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ingest.mcap_records import RecordsError, message_offsets
from ingest.msgs.definitions import ros2_typestore
from ingest.reader import Payloads
from ingest.skeleton_decoder import decode_skeletons

MESSAGE, SCHEMA, CHANNEL = 0x05, 0x03, 0x04

# A record: (opcode, body length); messages come in a few sizes, so runs of one size occur.
record = st.one_of(
    st.tuples(st.just(MESSAGE), st.sampled_from([22, 22, 22, 30, 41])),
    st.tuples(st.sampled_from([SCHEMA, CHANNEL, 0x0A]), st.integers(0, 30)),
)


def _records(spec: list[tuple[int, int]]) -> bytes:
    out = bytearray()
    for k, (opcode, length) in enumerate(spec):
        body = bytes((k + i) % 251 for i in range(length))
        if opcode == MESSAGE and length >= 22:
            body = struct.pack("<HIQQ", k % 3, k, 1000 + k, 0) + body[22:]
        out += struct.pack("<BQ", opcode, length) + body
    return bytes(out)


def _reference(data: bytes) -> tuple[list[int], list[tuple[int, int, int]]]:
    """Message offsets and the other records, one record at a time."""
    messages, others, pos = [], [], 0
    while pos < len(data):
        if pos + 9 > len(data):
            raise RecordsError("header")
        opcode, length = struct.unpack_from("<BQ", data, pos)
        stop = pos + 9 + length
        if stop > len(data):
            raise RecordsError("record")
        if opcode == MESSAGE:
            if length < 22:
                raise RecordsError("short")
            messages.append(pos)
        else:
            others.append((opcode, pos + 9, stop))
        pos = stop
    return messages, others


def _walk(data: bytes, hints: list[int]) -> tuple[list[int], list[tuple[int, int, int]]]:
    others: list[tuple[int, int, int]] = []
    offsets = message_offsets(np.frombuffer(data, np.uint8), np.array(hints, np.int64),
                              lambda *record: others.append(record))
    return offsets.tolist(), others


@settings(max_examples=300, deadline=None)
@given(st.lists(record, max_size=40), st.data())
def test_walk_matches_one_record_at_a_time_whatever_the_hints(spec, data) -> None:
    damage = data.draw(st.sampled_from(["none", "none", "cut", "short message"]))
    if damage == "short message" and spec:
        spec[data.draw(st.integers(0, len(spec) - 1))] = (MESSAGE, data.draw(st.integers(0, 21)))
    raw = _records(spec)
    if damage == "cut":
        raw = raw[: data.draw(st.integers(0, len(raw)))]
    try:
        expected = _reference(raw)
    except RecordsError:
        expected = None
    true = _reference(raw)[0] if expected else []
    hints = data.draw(st.lists(st.sampled_from(true), unique=True)) if true else []
    hints += data.draw(st.lists(st.integers(-3, len(raw) + 3), max_size=8))  # wrong hints
    for given_hints in ([], hints, true):
        if expected is None:
            with pytest.raises(RecordsError):
                _walk(raw, given_hints)
        else:
            assert _walk(raw, given_hints) == expected


def test_payloads_slice_their_buffers() -> None:
    first = np.frombuffer(b"..abc..de", np.uint8)
    second = np.frombuffer(b"fghij", np.uint8)
    payloads = Payloads([(first, np.array([2, 7]), np.array([3, 2])),
                         (second, np.array([0, 3]), np.array([3, 2]))])
    assert len(payloads) == 4
    assert [payloads[i] for i in range(4)] == [b"abc", b"de", b"fgh", b"ij"]
    parts = [(d.tobytes(), s.tolist(), w) for d, s, w in payloads.parts(np.array([1, 2, 3]))]
    assert parts == [(b"..abc..de", [7], slice(0, 1)), (b"fghij", [0, 3], slice(1, 3))]


def test_decoding_from_scattered_buffers_equals_decoding_bytes() -> None:
    """Skeletons spread over buffers, evenly spaced in one and not in the other."""
    from .test_skeleton_decoder import SKELETON, _build

    store = ros2_typestore()
    messages = [bytes(store.serialize_cdr(_build(store, False, (k, 5, "cam", f"u{k % 3}", k, [
        ("head", 1.0 * k, 2.0, 3.0, 0.5), ("neck", 4.0, 5.0, 6.0, 0.0)])), SKELETON))
        for k in range(6)]
    size = len(messages[0])
    even = np.frombuffer(b"".join(b"\0" * 7 + m for m in messages[:3]), np.uint8)
    uneven = np.frombuffer(b"\1" + messages[3] + b"\2" * 5 + messages[4] + messages[5],
                           np.uint8)
    payloads = Payloads([
        (even, np.arange(3) * (size + 7) + 7, np.full(3, size)),
        (uneven, np.array([1, 6 + size, 6 + 2 * size]), np.full(3, size)),
    ])
    scattered, joined = decode_skeletons(payloads, ros1=False), decode_skeletons(
        messages, ros1=False)
    assert scattered.failed.tolist() == joined.failed.tolist() == []
    for name in ("message_index", "stamp_ns", "user_id", "xyz", "confidence"):
        np.testing.assert_array_equal(getattr(scattered, name), getattr(joined, name))
    for name in ("frame_id", "uuid", "joint"):
        assert getattr(scattered, name).to_pylist() == getattr(joined, name).to_pylist()
    assert scattered.uuid.to_pylist()[::2] == [f"u{k % 3}" for k in range(6)]
