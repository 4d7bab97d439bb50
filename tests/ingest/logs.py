"""One small robot log, written by the real writers in every format ``awh ingest`` reads.

The content is the same in every form, so that tests can compare the tables each gives: two
people seen for a few seconds (skeletons, some joints untracked), the transform tree, the robot
pose, the pan-tilt state, one point-cloud sweep and two compressed images.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import numpy as np
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter
from mcap_ros2.writer import Writer as McapRos2Writer
from rosbags.rosbag1 import Writer as Rosbag1Writer
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Rosbag2Writer

from ingest.msgs.definitions import (
    JOINT_NAMES,
    ros1_definition,
    ros1_typestore,
    ros2_schema_text,
    ros2_typestore,
)

T0 = 1_796_000_000 * 10**9  # 2026-11-30T... UTC, well inside one date
SKELETON = "skeleton_tracker/msg/Skeleton"
FRAMES = 40
PEOPLE = ("3b1f1c2e-person-one", "7d2a90aa-person-two")
CUSTOM = "custom_msgs/msg/Blob"
CUSTOM_DEF = "string note\nint32[] values\n"


@dataclass(frozen=True)
class Expected:
    """What the log holds, to check tables against."""

    skeleton_messages: int
    joint_rows: int
    missing_joints: int
    tf_rows: int
    robot_poses: int
    joint_state_rows: int
    cloud_points: int
    images: int


def plain(table):
    """``table`` with dictionary-encoded columns decoded (as a reader of the lake sees them)."""
    import pyarrow as pa

    return table.cast(pa.schema([
        pa.field(f.name, f.type.value_type if pa.types.is_dictionary(f.type) else f.type)
        for f in table.schema]))


def joint_position(person: int, frame: int, joint: int) -> tuple[float, float, float]:
    return (0.1 * joint - 0.5 + 0.01 * frame, -0.3 + 0.05 * joint, 2.0 + person + 0.001 * frame)


def joint_confidence(person: int, frame: int, joint: int) -> float:
    return 0.0 if (frame + joint + person) % 11 == 0 else 0.5 + 0.03 * joint


def messages(store, ros1: bool) -> list[tuple[str, str, int, object]]:
    """(topic, type, log time ns, message object) in log-time order."""
    t = store.types
    Time = t["builtin_interfaces/msg/Time"]

    def header(ns: int, frame_id: str, seq: int = 0):
        stamp = Time(sec=ns // 10**9, nanosec=ns % 10**9)
        if ros1:
            return t["std_msgs/msg/Header"](seq=seq, stamp=stamp, frame_id=frame_id)
        return t["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id)

    Point, Quat = t["geometry_msgs/msg/Point"], t["geometry_msgs/msg/Quaternion"]
    Vector3 = t["geometry_msgs/msg/Vector3"]
    out = []
    for person, uuid in enumerate(PEOPLE):
        for frame in range(FRAMES):
            ns = T0 + frame * 266_666_667 + person * 1_000
            joints = []
            for j, name in enumerate(JOINT_NAMES):
                x, y, z = joint_position(person, frame, j)
                pose = t["geometry_msgs/msg/Pose"](position=Point(x=x, y=y, z=z),
                                                   orientation=Quat(x=0.0, y=0.0, z=0.0, w=1.0))
                joints.append(t["skeleton_tracker/msg/Joint"](
                    name=name, pose=pose, confidence=joint_confidence(person, frame, j)))
            message = t[SKELETON](header=header(ns, "head_xtion_depth_optical_frame", frame),
                                  uuid=uuid, user_id=person + 1, joints=joints)
            out.append(("/skeleton_data/incremental", SKELETON, ns, message))
    static = t["geometry_msgs/msg/TransformStamped"](
        header=header(T0, "base_link"), child_frame_id="head_xtion_depth_optical_frame",
        transform=t["geometry_msgs/msg/Transform"](
            translation=Vector3(x=0.1, y=0.0, z=1.66),
            rotation=Quat(x=-0.5, y=0.5, z=-0.5, w=0.5)))
    out.append(("/tf_static", "tf2_msgs/msg/TFMessage", T0,
                t["tf2_msgs/msg/TFMessage"](transforms=[static])))
    for k in range(5):
        ns = T0 + k * 2 * 10**9
        moving = t["geometry_msgs/msg/TransformStamped"](
            header=header(ns, "map"), child_frame_id="base_link",
            transform=t["geometry_msgs/msg/Transform"](
                translation=Vector3(x=1.0 + k, y=2.0, z=0.0),
                rotation=Quat(x=0.0, y=0.0, z=0.0, w=1.0)))
        out.append(("/tf", "tf2_msgs/msg/TFMessage", ns,
                    t["tf2_msgs/msg/TFMessage"](transforms=[moving])))
        out.append(("/robot_pose", "geometry_msgs/msg/PoseStamped", ns,
                    t["geometry_msgs/msg/PoseStamped"](
                        header=header(ns, "map"),
                        pose=t["geometry_msgs/msg/Pose"](
                            position=Point(x=1.0 + k, y=2.0, z=0.0),
                            orientation=Quat(x=0.0, y=0.0, z=0.0, w=1.0)))))
        out.append(("/ptu/state", "sensor_msgs/msg/JointState", ns,
                    t["sensor_msgs/msg/JointState"](
                        header=header(ns, ""), name=["ptu_pan", "ptu_tilt"],
                        position=np.array([0.1 * k, 0.3]), velocity=np.array([0.0, 0.0]),
                        effort=np.array([], np.float64))))
    points = np.zeros(100, dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("rgb", "<u4")])
    points["x"] = np.arange(100) * 0.01
    points["y"] = 1.5
    points["z"] = np.linspace(0.0, 2.0, 100)
    points["rgb"] = 0x00FF8040
    Field = t["sensor_msgs/msg/PointField"]
    cloud = t["sensor_msgs/msg/PointCloud2"](
        header=header(T0 + 500, "head_xtion_depth_optical_frame"), height=1, width=100,
        fields=[Field(name=n, offset=4 * i, datatype=7 if n != "rgb" else 6, count=1)
                for i, n in enumerate(("x", "y", "z", "rgb"))],
        is_bigendian=False, point_step=16, row_step=1600,
        data=points.view(np.uint8).copy(), is_dense=True)
    out.append(("/head_xtion/depth/points", "sensor_msgs/msg/PointCloud2", T0 + 500, cloud))
    for k in range(2):
        ns = T0 + 3 * 10**9 + k
        out.append(("/head_xtion/rgb/image_color/compressed", "sensor_msgs/msg/CompressedImage",
                    ns, t["sensor_msgs/msg/CompressedImage"](
                        header=header(ns, "head_xtion_rgb_optical_frame"), format="jpeg",
                        data=np.frombuffer(b"\xff\xd8 not really a jpeg" * (k + 1), np.uint8))))
    return sorted(out, key=lambda m: m[2])


def expected() -> Expected:
    missing = sum(joint_confidence(p, f, j) == 0 for p in range(len(PEOPLE))
                  for f in range(FRAMES) for j in range(len(JOINT_NAMES)))
    n = len(PEOPLE) * FRAMES
    return Expected(n, n * len(JOINT_NAMES), missing, 6, 5, 10, 100, 2)


def _plain(value):
    """A rosbags message as plain objects: mcap_ros2 wants lists and bytes, not numpy arrays."""
    if isinstance(value, np.ndarray):
        return value.tobytes() if value.dtype == np.uint8 else value.tolist()
    if hasattr(value, "__dataclass_fields__"):
        return SimpleNamespace(**{k: _plain(getattr(value, k))
                                  for k in value.__dataclass_fields__})
    if isinstance(value, list):
        return [_plain(v) for v in value]
    return value


def write_mcap_ros2(path: Path, chunk_size: int = 4096) -> Path:
    """With mcap_ros2's writer (ros2 profile, CDR)."""
    store = ros2_typestore()
    with open(path, "wb") as stream:
        writer = McapRos2Writer(stream, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        schemas = {}
        for topic, msgtype, ns, message in messages(store, ros1=False):
            if msgtype not in schemas:
                schemas[msgtype] = writer.register_msgdef(msgtype, ros2_schema_text(msgtype))
            writer.write_message(topic, schemas[msgtype], _plain(message), log_time=ns,
                                 publish_time=ns)
        writer.finish()
    return path


def rewrite_mcap(source: Path, path: Path, shift_ns: int = 0, **options) -> Path:
    """``source``'s schemas, channels and messages written again with mcap's writer and
    ``options`` (``use_chunking=False``, ``index_types=IndexType.NONE``, a compression...),
    every log and publish time ``shift_ns`` later."""
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    with open(source, "rb") as stream:
        records = list(StreamReader(stream).records)
    with open(path, "wb") as stream:
        writer = McapWriter(stream, **options)
        writer.start(profile="ros2", library="awh-tests")
        schemas, channels = {}, {}
        for record in records:
            if isinstance(record, Schema) and record.id not in schemas:
                schemas[record.id] = writer.register_schema(record.name, record.encoding,
                                                            record.data)
            elif isinstance(record, Channel) and record.id not in channels:
                channels[record.id] = writer.register_channel(
                    record.topic, record.message_encoding, schemas[record.schema_id])
            elif isinstance(record, Message):
                writer.add_message(channels[record.channel_id],
                                   log_time=record.log_time + shift_ns, data=record.data,
                                   publish_time=record.publish_time + shift_ns)
        writer.finish()
    return path


def _raw_mcap(path: Path, profile: str, encoding: str, schema_encoding: str, items) -> Path:
    with open(path, "wb") as stream:
        writer = McapWriter(stream, chunk_size=4096, compression=CompressionType.LZ4)
        writer.start(profile=profile, library="awh-tests")
        channels = {}
        for topic, msgtype, definition, ns, data in items:
            if topic not in channels:
                schema = writer.register_schema(msgtype, schema_encoding, definition.encode())
                channels[topic] = writer.register_channel(topic, encoding, schema)
            writer.add_message(channels[topic], log_time=ns, data=data, publish_time=ns)
        writer.finish()
    return path


def write_mcap_ros1(path: Path) -> Path:
    """With mcap's writer, ros1 profile, messages serialised by rosbags."""
    store = ros1_typestore()
    items = []
    for topic, msgtype, ns, message in messages(store, ros1=True):
        ros1_name = msgtype.replace("/msg/", "/")
        definition, _ = ros1_definition(ros1_name)
        items.append((topic, ros1_name, definition, ns,
                      bytes(store.serialize_ros1(message, msgtype))))
    return _raw_mcap(path, "ros1", "ros1", "ros1msg", items)


def _as_json(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if hasattr(value, "__dataclass_fields__"):
        return {k: _as_json(getattr(value, k)) for k in value.__dataclass_fields__
                if k != "__msgtype__"}
    if isinstance(value, list):
        return [_as_json(v) for v in value]
    return value


def write_mcap_json(path: Path) -> Path:
    """With mcap's writer, JSON messages with jsonschema schemas (no point clouds or images)."""
    store = ros2_typestore()
    items = []
    for topic, msgtype, ns, message in messages(store, ros1=False):
        if "PointCloud2" in msgtype or "Image" in msgtype:
            continue
        items.append((topic, msgtype, json.dumps({"type": "object"}), ns,
                      json.dumps(_as_json(message)).encode()))
    return _raw_mcap(path, "", "json", "jsonschema", items)


def write_rosbag1(path: Path, custom: bool = False) -> Path:
    """With rosbags' ROS 1 writer; ``custom`` adds a topic of a type no typestore knows."""
    store = ros1_typestore()
    connections = {}
    with Rosbag1Writer(path) as writer:
        for topic, msgtype, ns, message in messages(store, ros1=True):
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, msgtype, typestore=store)
            writer.write(connections[topic], ns, bytes(store.serialize_ros1(message, msgtype)))
        if custom:
            blob = writer.add_connection("/custom/blob", CUSTOM, msgdef=CUSTOM_DEF,
                                         md5sum="0123456789abcdef0123456789abcdef")
            writer.write(blob, T0, b"\x05\x00\x00\x00hello\x00\x00\x00\x00")
    return path


def write_rosbag2(path: Path, storage: str = "sqlite3") -> Path:
    """With rosbags' rosbag2 writer, sqlite3 or mcap storage."""
    store = ros2_typestore()
    plugin = StoragePlugin.SQLITE3 if storage == "sqlite3" else StoragePlugin.MCAP
    connections = {}
    with Rosbag2Writer(path, version=9, storage_plugin=plugin) as writer:
        for topic, msgtype, ns, message in messages(store, ros1=False):
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, msgtype, typestore=store)
            writer.write(connections[topic], ns, bytes(store.serialize_cdr(message, msgtype)))
    return path


def write_leeds(root: Path, uuid: str = PEOPLE[0]) -> Path:
    """One Leeds observation folder of the first person, with robot files and labels."""
    folder = root / "2026-11-30" / f"2026-11-30_09:13:20_{uuid}"
    (folder / "skeleton").mkdir(parents=True)
    (folder / "robot").mkdir()
    for frame in range(FRAMES):
        ns = T0 + frame * 266_666_667
        lines = [f"time:{ns // 10**9}.{ns % 10**9:09d}"]
        for j, name in enumerate(JOINT_NAMES):
            x, y, z = joint_position(0, frame, j)
            lines.append(f"{name},320,240,{x!r},{y!r},{z!r},{joint_confidence(0, frame, j)!r}")
        (folder / "skeleton" / f"skl_{frame + 1:05d}.txt").write_text("\n".join(lines) + "\n")
        (folder / "robot" / f"robot_{frame + 1:05d}.txt").write_text(
            "position\nx: 1.0\ny: 2.0\nz: 0.0\norientation\nx: 0.0\ny: 0.0\nz: 0.0\nw: 1.0\n"
            f"ptu_state\nptu_pan: {0.01 * frame!r}\nptu_tilt: 0.3\n")
    (folder / "labels.txt").write_text("1:wash cup:5,20\n2:take paper towel:25,33\n")
    return folder
