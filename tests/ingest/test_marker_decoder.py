"""The MarkerArray decoder against rosbags' deserializer, on messages of many layouts.

Messages are serialised by rosbags (Humble CDR and Noetic ROS 1) and decoded both by
``decode_markers`` (layouts, then per-message cursors) and by rosbags; the columns must agree.
"""

from __future__ import annotations

import numpy as np
import pytest

from ingest.azure import columns_of_decoded
from ingest.marker_decoder import decode_markers
from ingest.msgs.definitions import ros1_typestore, ros2_typestore
from ingest.reader import Payloads
from simulate.tracker_streams import _defaults

MARKERS = "visualization_msgs/msg/MarkerArray"


def _messages(store, rng: np.random.Generator, ros1: bool) -> list[bytes]:
    t = store.types
    out = []
    for k in range(60):
        markers = []
        for j in range(int(rng.integers(0, 5))):
            values = _defaults(store, "visualization_msgs/msg/Marker")
            values.update(
                header=t["std_msgs/msg/Header"](**{
                    **_defaults(store, "std_msgs/msg/Header"),
                    "stamp": t["builtin_interfaces/msg/Time"](sec=1_796_000_000 + k,
                                                             nanosec=j * 1000),
                    "frame_id": ["depth_camera_link", "cam", ""][k % 3]}),
                ns="bodies" if k % 4 == 0 else "", id=int(rng.integers(-5, 5000)),
                type=int(rng.integers(0, 12)),
                pose=t["geometry_msgs/msg/Pose"](
                    position=t["geometry_msgs/msg/Point"](*map(float, rng.normal(size=3))),
                    orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)),
                text="hello"[: k % 6],
                points=[t["geometry_msgs/msg/Point"](x=1.0, y=2.0, z=3.0)] * (k % 3))
            markers.append(t["visualization_msgs/msg/Marker"](**values))
        message = t[MARKERS](markers=markers)
        out.append(bytes(store.serialize_ros1(message, MARKERS) if ros1
                         else store.serialize_cdr(message, MARKERS)))
    return out


@pytest.mark.parametrize("ros1", [False, True])
def test_decoded_columns_match_rosbags(ros1: bool) -> None:
    store = ros1_typestore() if ros1 else ros2_typestore()
    raw = _messages(store, np.random.default_rng(1), ros1)
    # Two buffers, as two MCAP chunks would give.
    payloads = Payloads([Payloads.of_bytes(raw[:25])._parts[0],
                         Payloads.of_bytes(raw[25:])._parts[0]])
    got = decode_markers(payloads, ros1=ros1, humble=not ros1)
    decode = store.deserialize_ros1 if ros1 else store.deserialize_cdr
    want = columns_of_decoded([decode(m, MARKERS) for m in raw], list(range(len(raw))))
    assert len(got.failed) == 0
    assert np.array_equal(got.message_index, want.message_index)
    assert np.array_equal(got.marker_id, want.marker_id)
    assert np.array_equal(got.marker_type, want.marker_type)
    assert np.array_equal(got.stamp_ns, want.stamp_ns)
    assert np.array_equal(got.xyz, want.xyz)
    assert got.frame_id.to_pylist() == want.frame_id.to_pylist()


def test_damaged_messages_are_handed_back() -> None:
    store = ros2_typestore()
    raw = _messages(store, np.random.default_rng(2), ros1=False)
    full = [m for m in raw if len(m) > 100]
    # Cut short; a marker count far past the bytes; a whole one.
    bad = [full[0][:-9], b"\x00\x01\x00\x00\xff\xff\xff\x7f", full[1]]
    got = decode_markers(Payloads.of_bytes(bad), ros1=False, humble=True)
    assert got.failed.tolist() == [0, 1]
    assert set(got.message_index.tolist()) == {2}
