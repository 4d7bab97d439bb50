"""The fast skeleton decoder agrees with rosbags' generic decoder, whatever the strings."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from ingest.msgs.definitions import ros1_typestore, ros2_typestore
from ingest.skeleton_decoder import decode_skeletons

SKELETON = "skeleton_tracker/msg/Skeleton"
names = st.text(alphabet="abcdefghij_", min_size=0, max_size=14)
floats = st.floats(allow_nan=True, allow_infinity=True, width=64)
joint = st.tuples(names, floats, floats, floats, st.floats(0, 1, width=32))
message = st.tuples(st.integers(0, 2**31 - 1), st.integers(0, 999_999_999), names, names,
                    st.integers(-5, 5), st.lists(joint, min_size=0, max_size=4))


def _build(store, ros1: bool, spec) -> object:
    t = store.types
    sec, nsec, frame_id, uuid, user_id, joints = spec
    stamp = t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec)
    header = (t["std_msgs/msg/Header"](seq=0, stamp=stamp, frame_id=frame_id) if ros1
              else t["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id))
    return t[SKELETON](header=header, uuid=uuid, user_id=user_id, joints=[
        t["skeleton_tracker/msg/Joint"](
            name=name, confidence=conf,
            pose=t["geometry_msgs/msg/Pose"](
                position=t["geometry_msgs/msg/Point"](x=x, y=y, z=z),
                orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)))
        for name, x, y, z, conf in joints])


@settings(max_examples=60, deadline=None)
@given(st.lists(message, min_size=1, max_size=12), st.booleans())
def test_fast_decoder_matches_generic(specs, ros1: bool) -> None:
    store = ros1_typestore() if ros1 else ros2_typestore()
    built = [_build(store, ros1, spec) for spec in specs]
    serialise = store.serialize_ros1 if ros1 else store.serialize_cdr
    payloads = [bytes(serialise(m, SKELETON)) for m in built]
    columns = decode_skeletons(payloads, ros1=ros1)
    decoded = set(range(len(payloads))) - set(columns.failed.tolist())
    # Messages whose joint count differs from the most common one may go to the generic path.
    counts = [len(m.joints) for m in built]
    common = max(set(counts), key=counts.count)
    assert {i for i in range(len(built)) if counts[i] == common} <= decoded
    rows = [(i, j) for i in sorted(decoded) for j in range(len(built[i].joints))]
    assert columns.message_index.tolist() == [i for i, _ in rows]
    for row, (i, j) in enumerate(rows):
        m, jm = built[i], built[i].joints[j]
        assert columns.uuid[row].as_py() == m.uuid
        assert columns.frame_id[row].as_py() == m.header.frame_id
        assert columns.joint[row].as_py() == jm.name
        assert columns.user_id[row] == m.user_id
        assert columns.stamp_ns[row] == m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
        np.testing.assert_array_equal(columns.xyz[row], [jm.pose.position.x, jm.pose.position.y,
                                                         jm.pose.position.z])
        assert columns.confidence[row] == np.float32(jm.confidence)


def test_truncated_and_foreign_messages_fail_cleanly() -> None:
    store = ros2_typestore()
    good = bytes(store.serialize_cdr(_build(store, False, (1, 2, "cam", "u", 0, [
        ("head", 1.0, 2.0, 3.0, 0.5)])), SKELETON))
    big_endian = b"\x00\x00" + good[2:]
    columns = decode_skeletons([good, good[:-9], big_endian, b"", good], ros1=False)
    assert columns.failed.tolist() == [1, 2, 3]
    assert columns.message_index.tolist() == [0, 4]
