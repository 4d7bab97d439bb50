"""What a topic is for, found from its message type (DESIGN §5), and type-name normalisation."""

from __future__ import annotations

from enum import StrEnum


class Role(StrEnum):
    """The bronze table a topic's messages go to."""

    SKELETON = "skeleton"
    TF = "tf"
    ROBOT_POSE = "robot_pose"
    JOINT_STATES = "joint_states"
    POINT_CLOUD = "point_cloud"
    IMAGE = "image"


SKELETON_TYPES = frozenset({
    "skeleton_tracker/msg/Skeleton",
    "skeleton_tracker/msg/skeleton_message",
})

_ROLE_BY_TYPE = {
    **{name: Role.SKELETON for name in SKELETON_TYPES},
    "tf2_msgs/msg/TFMessage": Role.TF,
    "tf/msg/tfMessage": Role.TF,
    "geometry_msgs/msg/PoseStamped": Role.ROBOT_POSE,
    "sensor_msgs/msg/JointState": Role.JOINT_STATES,
    "sensor_msgs/msg/PointCloud2": Role.POINT_CLOUD,
    "sensor_msgs/msg/CompressedImage": Role.IMAGE,
    "sensor_msgs/msg/Image": Role.IMAGE,
    # The Azure Kinect driver's body markers; other MarkerArray topics are told apart by
    # content and only counted (ingest.azure).
    "visualization_msgs/msg/MarkerArray": Role.SKELETON,
}


def normalise_msgtype(name: str) -> str:
    """``pkg/Name`` (ROS 1) and ``pkg/msg/Name`` (ROS 2) both become ``pkg/msg/Name``."""
    parts = name.strip().split("/")
    if len(parts) == 2:
        return f"{parts[0]}/msg/{parts[1]}"
    return name.strip()


def role_of(topic: str, msgtype: str, topic_roles: dict[str, str] | None = None) -> Role | None:
    """The role of a topic: the configured override, else by type; None for a type not read."""
    if topic_roles and topic in topic_roles:
        return Role(topic_roles[topic])
    return _ROLE_BY_TYPE.get(normalise_msgtype(msgtype))
