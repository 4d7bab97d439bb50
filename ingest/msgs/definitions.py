"""The skeleton tracker's message definitions as text, for rosbags typestores and MCAP schemas.

The ``.msg`` files beside this module are the source of truth (DESIGN §5):

========================  ================================  =====================================
file                      ROS 2 name                        ROS 1 name
========================  ================================  =====================================
``Skeleton.msg``          ``skeleton_tracker/msg/Skeleton``  ``skeleton_tracker/Skeleton``
``Joint.msg``             ``skeleton_tracker/msg/Joint``     ``skeleton_tracker/Joint``
``skeleton_message.msg``  (ROS 1 only)                      ``skeleton_tracker/skeleton_message``
``joint_message.msg``     (ROS 1 only)                      ``skeleton_tracker/joint_message``
========================  ================================  =====================================

Typical use::

    from rosbags.typesys import Stores, get_typestore
    from ingest.msgs.definitions import register_ros2, ros2_schema_text

    store = get_typestore(Stores.ROS2_HUMBLE)
    register_ros2(store)                      # store now knows skeleton_tracker/msg/Skeleton
    text = ros2_schema_text(SKELETON_ROS2)    # for an MCAP Schema record (encoding "ros2msg")
"""

from __future__ import annotations

from functools import cache
from importlib import resources
from typing import TYPE_CHECKING

from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from warehouse.tables import JOINT_NAMES as TABLE_JOINT_NAMES

if TYPE_CHECKING:
    from rosbags.typesys.store import Typestore

PACKAGE = "skeleton_tracker"
SKELETON_ROS2 = "skeleton_tracker/msg/Skeleton"
JOINT_ROS2 = "skeleton_tracker/msg/Joint"
SKELETON_ROS1 = "skeleton_tracker/Skeleton"
JOINT_ROS1 = "skeleton_tracker/Joint"
SKELETON_MESSAGE_ROS1 = "skeleton_tracker/skeleton_message"
JOINT_MESSAGE_ROS1 = "skeleton_tracker/joint_message"

#: The 15 OpenNI joints, in the order the tracker publishes them.
JOINT_NAMES: tuple[str, ...] = TABLE_JOINT_NAMES

# .msg file stem -> the message's base name in the package.
_FILES: dict[str, str] = {
    "Skeleton": "Skeleton",
    "Joint": "Joint",
    "skeleton_message": "skeleton_message",
    "joint_message": "joint_message",
}
_ROS2_STEMS = ("Skeleton", "Joint")
_ROS1_STEMS = ("Skeleton", "Joint", "skeleton_message", "joint_message")
_TF_MESSAGE_ROS1 = "geometry_msgs/TransformStamped[] transforms\n"


@cache
def msg_text(stem: str) -> str:
    """Return the text of one ``.msg`` file of this package.

    Parameters
    ----------
    stem : str
        File name without ``.msg``: ``Skeleton``, ``Joint``, ``skeleton_message`` or
        ``joint_message``.

    Returns
    -------
    str
        The definition, comments included.
    """
    if stem not in _FILES:
        known = ", ".join(sorted(_FILES))
        raise KeyError(f"unknown skeleton_tracker message {stem!r}; known: {known}")
    return resources.files(__package__).joinpath(f"{stem}.msg").read_text(encoding="utf-8")


def _types(stems: tuple[str, ...], ros2: bool) -> dict:
    types: dict = {}
    for stem in stems:
        name = f"{PACKAGE}/msg/{stem}" if ros2 else f"{PACKAGE}/{stem}"
        types.update(get_types_from_msg(msg_text(stem), name))
    return types


def register_ros2(store: Typestore) -> Typestore:
    """Register ``skeleton_tracker/msg/Skeleton`` and ``Joint`` into a ROS 2 typestore.

    Parameters
    ----------
    store : rosbags Typestore
        A ROS 2 store, e.g. ``get_typestore(Stores.ROS2_HUMBLE)``. Modified in place.

    Returns
    -------
    Typestore
        The same store, for chaining.
    """
    store.register(_types(_ROS2_STEMS, ros2=True))
    return store


def register_ros1(store: Typestore) -> Typestore:
    """Register the ROS 1 skeleton types (both forms) into a ROS 1 typestore.

    Also registers ``tf2_msgs/TFMessage`` where the store lacks it (rosbags' Noetic store does).

    The names are ``skeleton_tracker/Skeleton``, ``skeleton_tracker/Joint``,
    ``skeleton_tracker/skeleton_message`` and ``skeleton_tracker/joint_message`` (rosbags
    normalises them internally to ``skeleton_tracker/msg/...``).

    Parameters
    ----------
    store : rosbags Typestore
        A ROS 1 store, e.g. ``get_typestore(Stores.ROS1_NOETIC)``. Modified in place.

    Returns
    -------
    Typestore
        The same store, for chaining.
    """
    store.register(_types(_ROS1_STEMS, ros2=False))
    # rosbags' Noetic store lacks tf2_msgs; robot logs need it beside the skeletons.
    if "tf2_msgs/msg/TFMessage" not in store.fielddefs:
        store.register(get_types_from_msg(_TF_MESSAGE_ROS1, "tf2_msgs/msg/TFMessage"))
    return store


@cache
def ros2_typestore() -> Typestore:
    """A ROS 2 Humble typestore with the skeleton types registered (cached, do not modify)."""
    return register_ros2(get_typestore(Stores.ROS2_HUMBLE))


@cache
def ros1_typestore() -> Typestore:
    """A ROS 1 Noetic typestore with the skeleton types registered (cached, do not modify)."""
    return register_ros1(get_typestore(Stores.ROS1_NOETIC))


@cache
def ros2_schema_text(typename: str) -> str:
    """The full ROS 2 definition of a type with its dependencies, as MCAP's ``ros2msg`` wants it.

    The type's own fields come first, then each dependent type after a line of 80 ``=`` and a
    ``MSG: pkg/Name`` line (the layout ``ros2 bag record`` writes and mcap_ros2 parses).

    Parameters
    ----------
    typename : str
        A ROS 2 type name, e.g. ``skeleton_tracker/msg/Skeleton`` or
        ``tf2_msgs/msg/TFMessage``.

    Returns
    -------
    str
        The schema text.
    """
    text, _ = ros2_typestore().generate_msgdef(typename, ros_version=2)
    return text


@cache
def ros1_definition(typename: str) -> tuple[str, str]:
    """The full ROS 1 definition and its md5sum, as a ROS 1 bag's connection header holds them.

    Parameters
    ----------
    typename : str
        A ROS 1 type name, e.g. ``skeleton_tracker/Skeleton``.

    Returns
    -------
    tuple of (str, str)
        ``(message_definition, md5sum)``.
    """
    return ros1_typestore().generate_msgdef(rosbags_name(typename), ros_version=1)


def rosbags_name(typename: str) -> str:
    """Normalise a ROS 1 type name (``pkg/Name``) to the ``pkg/msg/Name`` form rosbags uses.

    Parameters
    ----------
    typename : str
        ``pkg/Name`` or ``pkg/msg/Name``.

    Returns
    -------
    str
        ``pkg/msg/Name``.
    """
    parts = typename.split("/")
    if len(parts) == 2:
        return f"{parts[0]}/msg/{parts[1]}"
    return typename
