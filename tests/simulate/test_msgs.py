"""The skeleton message definitions and the vectorised encoders against reference decoders."""

from __future__ import annotations

import numpy as np
from mcap_ros2._dynamic import generate_dynamic
from rosbags.typesys import Stores, get_typestore

from ingest.msgs import (
    JOINT_NAMES,
    SKELETON_MESSAGE_ROS1,
    SKELETON_ROS1,
    SKELETON_ROS2,
    msg_text,
    register_ros1,
    register_ros2,
    ros1_definition,
    ros2_schema_text,
    rosbags_name,
)
from simulate.encoding import encode_skeletons, skeleton_layout


def test_msg_files_have_the_design_fields() -> None:
    sk = msg_text("Skeleton")
    assert "std_msgs/Header header" in sk and "string uuid" in sk and "int32 user_id" in sk
    assert "skeleton_tracker/Joint[] joints" in sk
    assert "skeleton_tracker/joint_message[] joints" in msg_text("skeleton_message")
    for stem in ("Joint", "joint_message"):
        text = msg_text(stem)
        assert "string name" in text and "geometry_msgs/Pose pose" in text
        assert "float32 confidence" in text
    assert len(JOINT_NAMES) == 15


def test_register_into_fresh_typestores() -> None:
    s2 = register_ros2(get_typestore(Stores.ROS2_HUMBLE))
    assert SKELETON_ROS2 in s2.fielddefs
    s1 = register_ros1(get_typestore(Stores.ROS1_NOETIC))
    assert rosbags_name(SKELETON_ROS1) in s1.fielddefs
    assert rosbags_name(SKELETON_MESSAGE_ROS1) in s1.fielddefs
    assert "tf2_msgs/msg/TFMessage" in s1.fielddefs


def test_ros2_schema_text_has_dependencies() -> None:
    text = ros2_schema_text(SKELETON_ROS2)
    assert text.startswith("std_msgs/Header header")
    for dep in ("MSG: skeleton_tracker/Joint", "MSG: geometry_msgs/Pose", "MSG: std_msgs/Header"):
        assert dep in text
    assert "=" * 80 in text
    definition, md5 = ros1_definition(SKELETON_ROS1)
    assert "uint32 seq" in definition and len(md5) == 32


def test_encoders_round_trip_through_reference_decoders() -> None:
    rng = np.random.default_rng(0)
    cam = rng.normal(size=(4, 15, 3))
    conf = rng.choice([0.0, 0.5, 1.0], size=(4, 15)).astype(np.float32)
    stamps = np.array([1, 2, 3, 4], dtype=np.int64) * 1_000_000_007
    uuid = "0123456789abcdef0123456789abcdef"
    rows = encode_skeletons(skeleton_layout(True, "cam", JOINT_NAMES), stamps, uuid, 5, cam, conf)
    decode = generate_dynamic(SKELETON_ROS2, ros2_schema_text(SKELETON_ROS2))[SKELETON_ROS2]
    for i in range(4):
        msg = decode(rows[i].tobytes())
        assert msg.uuid == uuid and msg.user_id == 5 and msg.header.frame_id == "cam"
        assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == stamps[i]
        got = np.array([[j.pose.position.x, j.pose.position.y, j.pose.position.z]
                        for j in msg.joints])
        np.testing.assert_array_equal(got, cam[i])
        assert [j.name for j in msg.joints] == list(JOINT_NAMES)
        np.testing.assert_array_equal([j.confidence for j in msg.joints], conf[i])
    store1 = register_ros1(get_typestore(Stores.ROS1_NOETIC))
    rows1 = encode_skeletons(skeleton_layout(False, "cam", JOINT_NAMES), stamps, uuid, 5, cam,
                             conf)
    for name in (SKELETON_ROS1, SKELETON_MESSAGE_ROS1):
        msg = store1.deserialize_ros1(rows1[2].tobytes(), rosbags_name(name))
        assert msg.uuid == uuid and msg.header.seq == 2
        assert msg.joints[7].pose.position.y == cam[2, 7, 1]
