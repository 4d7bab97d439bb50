"""Decoded messages into bronze rows, one converter per role.

Decoded messages come from rosbags (objects with attributes) or from JSON (dicts); ROS 1 and
ROS 2 name the header time fields differently (``secs``/``nsecs`` against ``sec``/``nanosec``).
The accessors below hide both differences, so each converter is written once.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pyarrow as pa

from ingest.reader import Connection

# sensor_msgs/PointField datatypes -> numpy
_POINT_FIELD_TYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}


def field(message: Any, name: str, *aliases: str, default: Any = None) -> Any:
    """A field of a decoded message by its name or an alias (dict or object)."""
    for key in (name, *aliases):
        if isinstance(message, dict):
            if key in message:
                return message[key]
        elif hasattr(message, key):
            return getattr(message, key)
    return default


def sequence(value: Any) -> list:
    """A decoded array field (list, tuple, numpy array or None) as a list."""
    if value is None:
        return []
    if isinstance(value, np.ndarray):
        return value.tolist()
    return list(value)


def stamp_ns(header: Any) -> int:
    """A std_msgs/Header stamp as nanoseconds since the epoch."""
    stamp = field(header, "stamp", default=None)
    if stamp is None:
        return 0
    sec = field(stamp, "sec", "secs", default=0)
    nsec = field(stamp, "nanosec", "nsec", "nsecs", default=0)
    return int(sec) * 1_000_000_000 + int(nsec)


def _xyz(point: Any) -> tuple[float, float, float]:
    return (float(field(point, "x", default=math.nan)), float(field(point, "y", default=math.nan)),
            float(field(point, "z", default=math.nan)))


def _xyzw(quaternion: Any) -> tuple[float, float, float, float]:
    return (*_xyz(quaternion), float(field(quaternion, "w", default=math.nan)))


def _base(file_id: str, connection: Connection, log_time_ns: int, header: Any) -> dict[str, Any]:
    return {"file_id": file_id, "topic": connection.topic, "log_time_ns": log_time_ns,
            "stamp_ns": stamp_ns(header)}


Stamped = Sequence[tuple[int, Any]]


def skeleton_rows(file_id: str, connection: Connection, messages: Stamped) -> list[dict]:
    """Skeleton messages (any of the three forms) decoded generically; one row per joint."""
    rows = []
    for log_time_ns, message in messages:
        header = field(message, "header")
        base = _base(file_id, connection, log_time_ns, header)
        base |= {"uuid": str(field(message, "uuid", default="")),
                 "user_id": int(field(message, "user_id", default=0)),
                 "frame_id": str(field(header, "frame_id", default=""))}
        for joint in sequence(field(message, "joints")):
            pose = field(joint, "pose")
            x, y, z = _xyz(field(pose, "position"))
            rows.append(base | {"joint": str(field(joint, "name", default="")), "x": x, "y": y,
                                "z": z, "confidence": float(field(joint, "confidence",
                                                                  default=math.nan))})
    return rows


def tf_rows(file_id: str, connection: Connection, messages: Stamped) -> list[dict]:
    is_static = connection.topic.rstrip("/").endswith("tf_static")
    rows = []
    for log_time_ns, message in messages:
        for transform in sequence(field(message, "transforms")):
            header = field(transform, "header")
            t = field(transform, "transform")
            tx, ty, tz = _xyz(field(t, "translation"))
            qx, qy, qz, qw = _xyzw(field(t, "rotation"))
            rows.append(_base(file_id, connection, log_time_ns, header) | {
                "parent": str(field(header, "frame_id", default="")).lstrip("/"),
                "child": str(field(transform, "child_frame_id", default="")).lstrip("/"),
                "tx": tx, "ty": ty, "tz": tz, "qx": qx, "qy": qy, "qz": qz, "qw": qw,
                "is_static": is_static,
            })
    return rows


def robot_pose_rows(file_id: str, connection: Connection, messages: Stamped) -> list[dict]:
    rows = []
    for log_time_ns, message in messages:
        header = field(message, "header")
        pose = field(message, "pose")
        x, y, z = _xyz(field(pose, "position"))
        qx, qy, qz, qw = _xyzw(field(pose, "orientation"))
        rows.append(_base(file_id, connection, log_time_ns, header) | {
            "frame_id": str(field(header, "frame_id", default="")).lstrip("/"),
            "x": x, "y": y, "z": z, "qx": qx, "qy": qy, "qz": qz, "qw": qw})
    return rows


def joint_state_rows(file_id: str, connection: Connection, messages: Stamped) -> list[dict]:
    rows = []
    for log_time_ns, message in messages:
        base = _base(file_id, connection, log_time_ns, field(message, "header"))
        names = sequence(field(message, "name"))
        columns = {key: sequence(field(message, key)) for key in ("position", "velocity", "effort")}
        for i, name in enumerate(names):
            rows.append(base | {"name": str(name)} | {
                key: float(values[i]) if i < len(values) else None
                for key, values in columns.items()})
    return rows


def image_rows(file_id: str, connection: Connection, messages: Stamped) -> list[dict]:
    rows = []
    for log_time_ns, message in messages:
        header = field(message, "header")
        data = field(message, "data", default=b"")
        rows.append(_base(file_id, connection, log_time_ns, header) | {
            "frame_id": str(field(header, "frame_id", default="")).lstrip("/"),
            "format": str(field(message, "format", "encoding", default="")),
            "size_bytes": len(data) if data is not None else 0})
    return rows


def cloud_points(message: Any) -> dict[str, np.ndarray]:
    """x, y, z (float32) and packed rgb (uint32, or absent) of a PointCloud2, by numpy."""
    fields = {str(field(f, "name")): f for f in sequence(field(message, "fields"))}
    step = int(field(message, "point_step"))
    count = int(field(message, "width")) * int(field(message, "height"))
    order = ">" if field(message, "is_bigendian", default=False) else "<"
    raw = field(message, "data")
    data = np.frombuffer(bytes(raw) if not isinstance(raw, np.ndarray) else raw.tobytes(),
                         np.uint8)
    if count * step > len(data) or count == 0:
        raise ValueError(f"cloud of {count} points of {step} bytes has {len(data)} bytes")
    points = data[: count * step].reshape(count, step)
    out = {}
    for name in ("x", "y", "z", "rgb", "rgba"):
        if name not in fields:
            continue
        spec = fields[name]
        offset = int(field(spec, "offset"))
        dtype = np.dtype(order + _POINT_FIELD_TYPES[int(field(spec, "datatype"))])
        column = np.ascontiguousarray(points[:, offset : offset + dtype.itemsize]).view(dtype)[:, 0]
        if name in ("rgb", "rgba"):
            # PCL packs colour into the bits of a float32: reinterpret, do not convert.
            out["rgb"] = column.view(np.uint32) if dtype.itemsize == 4 else column.astype(np.uint32)
        else:
            out[name] = column.astype(np.float32)
    missing = [axis for axis in "xyz" if axis not in out]
    if missing:
        raise ValueError(f"cloud has no {', '.join(missing)} field")
    return out


def point_cloud_tables(file_id: str, connection: Connection, messages: Stamped,
                       first_index: int) -> tuple[list[dict], list[pa.Table], list[tuple]]:
    """Headers, point tables and failures ``(log_time_ns, error)`` of PointCloud2 messages."""
    headers, tables, failures = [], [], []
    for k, (log_time_ns, message) in enumerate(messages):
        header = field(message, "header")
        cloud_id = f"{file_id}-{first_index + k}"
        try:
            points = cloud_points(message)
        except (ValueError, KeyError, TypeError) as err:
            failures.append((log_time_ns, f"bad PointCloud2: {err}"))
            continue
        n = len(points["x"])
        headers.append(_base(file_id, connection, log_time_ns, header) | {
            "cloud_id": cloud_id,
            "frame_id": str(field(header, "frame_id", default="")).lstrip("/"),
            "width": int(field(message, "width")), "height": int(field(message, "height")),
            "n_points": n,
            "fields": ",".join(str(field(f, "name")) for f in sequence(field(message, "fields"))),
            "is_dense": bool(field(message, "is_dense", default=False))})
        tables.append(pa.table({
            "file_id": pa.array([file_id] * n, pa.string()) if n else pa.array([], pa.string()),
            "cloud_id": pa.array([cloud_id] * n, pa.string()) if n else pa.array([], pa.string()),
            "x": points["x"], "y": points["y"], "z": points["z"],
            "rgb": points["rgb"] if "rgb" in points else pa.nulls(n, pa.uint32()),
            "_log_time_ns": np.full(n, log_time_ns, np.int64),
        }))
    return headers, tables, failures
