"""The columnar state decoders agree with rosbags' own deserialiser on any message."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ingest import convert
from ingest.msgs.definitions import ros1_typestore, ros2_typestore
from ingest.reader import Connection
from ingest.roles import Role
from ingest.state_decoder import decode_state

names = st.text(alphabet="abc_/xyz0", min_size=0, max_size=12)
floats = st.floats(allow_nan=True, allow_infinity=True, width=64)
stamps = st.tuples(st.integers(0, 2**31 - 1), st.integers(0, 999_999_999))
transform = st.tuples(stamps, names, names, st.lists(floats, min_size=7, max_size=7))
tf_message = st.lists(transform, min_size=0, max_size=5)
pose_message = st.tuples(stamps, names, st.lists(floats, min_size=7, max_size=7))
joint_message = st.tuples(stamps, names, st.lists(names, min_size=0, max_size=4),
                          *[st.lists(floats, min_size=0, max_size=5)] * 3)

TYPES = {Role.TF: "tf2_msgs/msg/TFMessage", Role.ROBOT_POSE: "geometry_msgs/msg/PoseStamped",
         Role.JOINT_STATES: "sensor_msgs/msg/JointState"}
CONVERTERS = {Role.TF: convert.tf_rows, Role.ROBOT_POSE: convert.robot_pose_rows,
              Role.JOINT_STATES: convert.joint_state_rows}


def _header(t, ros1: bool, stamp, frame_id):
    time = t["builtin_interfaces/msg/Time"](sec=stamp[0], nanosec=stamp[1])
    if ros1:
        return t["std_msgs/msg/Header"](seq=7, stamp=time, frame_id=frame_id)
    return t["std_msgs/msg/Header"](stamp=time, frame_id=frame_id)


def _build(role: Role, t, ros1: bool, spec):
    if role is Role.TF:
        return t["tf2_msgs/msg/TFMessage"](transforms=[
            t["geometry_msgs/msg/TransformStamped"](
                header=_header(t, ros1, stamp, parent), child_frame_id=child,
                transform=t["geometry_msgs/msg/Transform"](
                    translation=t["geometry_msgs/msg/Vector3"](x=v[0], y=v[1], z=v[2]),
                    rotation=t["geometry_msgs/msg/Quaternion"](x=v[3], y=v[4], z=v[5], w=v[6])))
            for stamp, parent, child, v in spec])
    if role is Role.ROBOT_POSE:
        stamp, frame, v = spec
        return t["geometry_msgs/msg/PoseStamped"](
            header=_header(t, ros1, stamp, frame),
            pose=t["geometry_msgs/msg/Pose"](
                position=t["geometry_msgs/msg/Point"](x=v[0], y=v[1], z=v[2]),
                orientation=t["geometry_msgs/msg/Quaternion"](x=v[3], y=v[4], z=v[5], w=v[6])))
    stamp, frame, joint_names, position, velocity, effort = spec
    return t["sensor_msgs/msg/JointState"](
        header=_header(t, ros1, stamp, frame), name=joint_names,
        position=np.array(position, np.float64), velocity=np.array(velocity, np.float64),
        effort=np.array(effort, np.float64))


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return (math.isnan(a) and math.isnan(b)) or a == b
    return a == b


def _check(role: Role, ros1: bool, specs: list) -> None:
    store = ros1_typestore() if ros1 else ros2_typestore()
    msgtype = TYPES[role]
    serialise = store.serialize_ros1 if ros1 else store.serialize_cdr
    deserialise = store.deserialize_ros1 if ros1 else store.deserialize_cdr
    payloads = [bytes(serialise(_build(role, store.types, ros1, s), msgtype)) for s in specs]
    fast = decode_state(role, payloads, ros1=ros1)
    assert fast.failed.tolist() == []
    topic = "/tf_static" if role is Role.TF else "/x"
    connection = Connection(0, topic, msgtype, "ros1" if ros1 else "cdr", "")
    expected = CONVERTERS[role]("f", connection, [(i, deserialise(p, msgtype))
                                                  for i, p in enumerate(payloads)])
    assert fast.message_index.tolist() == [row["log_time_ns"] for row in expected]
    for name, column in fast.columns.items():
        got = column.to_pylist()
        want = [row[name] for row in expected]
        assert all(_same(g, w) for g, w in zip(got, want, strict=True)), name


@settings(max_examples=40, deadline=None)
@given(st.lists(tf_message, min_size=1, max_size=8), st.booleans())
def test_tf_matches_rosbags(specs, ros1: bool) -> None:
    _check(Role.TF, ros1, specs)


@settings(max_examples=30, deadline=None)
@given(st.lists(pose_message, min_size=1, max_size=8), st.booleans())
def test_robot_pose_matches_rosbags(specs, ros1: bool) -> None:
    _check(Role.ROBOT_POSE, ros1, specs)


@settings(max_examples=40, deadline=None)
@given(st.lists(joint_message, min_size=1, max_size=8), st.booleans())
def test_joint_states_match_rosbags(specs, ros1: bool) -> None:
    _check(Role.JOINT_STATES, ros1, specs)


@pytest.mark.parametrize("role", list(TYPES))
def test_damaged_messages_are_handed_back(role: Role) -> None:
    store = ros2_typestore()
    spec = {Role.TF: [((1, 2), "map", "base", [1.0] * 7)],
            Role.ROBOT_POSE: ((1, 2), "map", [1.0] * 7),
            Role.JOINT_STATES: ((1, 2), "", ["pan", "tilt"], [0.1, 0.2], [], [])}[role]
    good = bytes(store.serialize_cdr(_build(role, store.types, False, spec), TYPES[role]))
    big_endian = b"\x00\x00" + good[2:]
    fast = decode_state(role, [good, good[:-9], big_endian, b"", good + b"\0" * 16, good],
                        ros1=False)
    assert fast.failed.tolist() == [1, 2, 3, 4]
    assert sorted(set(fast.message_index.tolist())) == [0, 5]
