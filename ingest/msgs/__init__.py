"""Message definitions of the skeleton tracker (ROS 1 and ROS 2 forms), for rosbags and MCAP."""

from ingest.msgs.definitions import (
    JOINT_NAMES,
    JOINT_ROS1,
    JOINT_ROS2,
    SKELETON_MESSAGE_ROS1,
    SKELETON_ROS1,
    SKELETON_ROS2,
    msg_text,
    register_ros1,
    register_ros2,
    ros1_definition,
    ros1_typestore,
    ros2_schema_text,
    ros2_typestore,
    rosbags_name,
)

__all__ = [
    "JOINT_NAMES",
    "JOINT_ROS1",
    "JOINT_ROS2",
    "SKELETON_MESSAGE_ROS1",
    "SKELETON_ROS1",
    "SKELETON_ROS2",
    "msg_text",
    "register_ros1",
    "register_ros2",
    "ros1_definition",
    "ros1_typestore",
    "ros2_schema_text",
    "ros2_typestore",
    "rosbags_name",
]
