"""People from any other tracker, through a mapping declared in ``awh.toml``.

A tracker that publishes people in a message of its own is read by saying where things are in
that message. Each ``[ingest.trackers.<name>]`` table holds:

===============  ==========================================================================
key              meaning
===============  ==========================================================================
``topic``        the topic (required)
``msgtype``      its message type, ``pkg/msg/Name`` or ``pkg/Name`` (required)
``people``       dotted path, in the message, to the array of people; empty when the joints
                 array lies in the message itself (one joint per entry, each naming its person)
``person_id``    path, in a person (in a joint when ``people`` is empty), to the person's id
``joints``       path, in a person (or in the message), to the array of joints (required)
``joint``        path, in a joint, to its name or index (required)
``position``     path, in a joint, to its position: an object with x, y, z in metres (required)
``confidence``   path, in a joint, to its confidence 0..1; empty: every joint has 1
``frame_id``     path, in the message, to the frame of the positions (``header.frame_id``)
``stamp``        path, in the message, to its stamp (``header.stamp``)
<our joint>      one key per joint of ours that the tracker has (``head``, ``left_hand``...):
                 the tracker's name or index of that joint, as a string
===============  ==========================================================================

A message that does not fit (a path that is not there, a position without x/y/z) is a dead
letter whose error names the topic, the mapping and the path, and the rest of the topic is
read. The messages go through the generic decoder, so the type's definition must be in the
log (MCAP schemas, bag connection headers) or in rosbags' typestore. Ids become tracks and
uuids as :mod:`ingest.people` says. The README has a worked example.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pyarrow as pa

from ingest.convert import sequence, stamp_ns
from ingest.errors import IngestError
from ingest.people import track_uuids
from ingest.roles import normalise_msgtype
from warehouse.tables import JOINT_NAMES, TABLES

_REQUIRED = ("topic", "msgtype", "joints", "joint", "position")
_OPTIONAL = {"people": "", "person_id": "", "confidence": "", "frame_id": "header.frame_id",
             "stamp": "header.stamp"}


class TrackerMappingError(IngestError):
    """A ``[ingest.trackers.<name>]`` table that cannot be used as it is."""

    def __init__(self, name: str, reason: str) -> None:
        self.name = name
        self.reason = reason
        super().__init__(f"[ingest.trackers.{name}]: {reason}")


class _Misfit(Exception):
    """A message that does not fit its mapping (the text says where)."""


@dataclass(frozen=True)
class TrackerMapping:
    """A validated ``[ingest.trackers.<name>]`` table (module docstring)."""

    name: str
    topic: str
    msgtype: str
    joints: str
    joint: str
    position: str
    people: str = ""
    person_id: str = ""
    confidence: str = ""
    frame_id: str = "header.frame_id"
    stamp: str = "header.stamp"
    joint_map: dict[str, str] = field(default_factory=dict)  # their joint -> ours

    @classmethod
    def from_config(cls, name: str, values: Mapping[str, str]) -> TrackerMapping:
        """Check one table of ``awh.toml``; raises :class:`TrackerMappingError`."""
        missing = [key for key in _REQUIRED if not str(values.get(key, "")).strip()]
        if missing:
            raise TrackerMappingError(name, f"needs {', '.join(missing)}")
        unknown = [key for key in values if key not in _REQUIRED and key not in _OPTIONAL
                   and key not in JOINT_NAMES]
        if unknown:
            raise TrackerMappingError(
                name, f"unknown key {unknown[0]!r}: use {', '.join(_REQUIRED)}, "
                f"{', '.join(_OPTIONAL)} or one of our joints ({', '.join(JOINT_NAMES)})")
        joint_map = {str(values[ours]): ours for ours in JOINT_NAMES if ours in values}
        if not joint_map:
            raise TrackerMappingError(name, "maps none of our joints; add e.g. head = \"HEAD\"")
        if len(joint_map) < sum(ours in values for ours in JOINT_NAMES):
            raise TrackerMappingError(name, "maps two of our joints to one of the tracker's")
        options = {key: str(values.get(key, default)) for key, default in _OPTIONAL.items()}
        return cls(name=name, topic=str(values["topic"]),
                   msgtype=normalise_msgtype(str(values["msgtype"])),
                   joints=str(values["joints"]), joint=str(values["joint"]),
                   position=str(values["position"]), joint_map=joint_map, **options)


def mappings_of(config: Mapping[str, Mapping[str, str]]) -> dict[str, TrackerMapping]:
    """The mappings of ``[ingest] trackers``, by topic."""
    out: dict[str, TrackerMapping] = {}
    for name, values in config.items():
        mapping = TrackerMapping.from_config(name, values)
        if mapping.topic in out:
            raise TrackerMappingError(name, f"topic {mapping.topic!r} is mapped already by "
                                      f"[ingest.trackers.{out[mapping.topic].name}]")
        out[mapping.topic] = mapping
    return out


def _get(value: Any, path: str, where: str) -> Any:
    """The field at a dotted ``path`` in a decoded message (object or dict)."""
    for part in path.split("."):
        if isinstance(value, dict):
            if part not in value:
                raise _Misfit(f"no field {path!r} in {where} (it has {', '.join(value)})")
            value = value[part]
        else:
            if not hasattr(value, part):
                names = [n for n in getattr(value, "__dataclass_fields__", {})
                         if not n.isupper()]
                raise _Misfit(f"no field {path!r} in {where}"
                              + (f" (it has {', '.join(names)})" if names else ""))
            value = getattr(value, part)
    return value


def _key(value: Any) -> str:
    """A joint's name or index as the mapping's keys spell it."""
    if isinstance(value, bytes):
        return value.decode("utf-8", "replace")
    if isinstance(value, np.generic):
        return str(value.item())
    return str(value)


def _person(value: Any) -> int | str:
    if isinstance(value, bool | float):
        raise _Misfit(f"a person id of type {type(value).__name__}; use an integer or string")
    if isinstance(value, int | np.integer):
        return int(value)
    return _key(value)


def _message_joints(mapping: TrackerMapping, message: Any) -> list[tuple[Any, str, tuple, float]]:
    """(person, our joint, xyz, confidence) of each mapped joint of one message."""
    out = []
    if mapping.people:
        groups = [(_person(_get(p, mapping.person_id, "a person")) if mapping.person_id else 0,
                   sequence(_get(p, mapping.joints, "a person")))
                  for p in sequence(_get(message, mapping.people, "the message"))]
    else:
        groups = [(None, sequence(_get(message, mapping.joints, "the message")))]
    for person, joints in groups:
        for joint in joints:
            ours = mapping.joint_map.get(_key(_get(joint, mapping.joint, "a joint")))
            if ours is None:
                continue
            who = person if person is not None else (
                _person(_get(joint, mapping.person_id, "a joint")) if mapping.person_id else 0)
            position = _get(joint, mapping.position, "a joint")
            try:
                xyz = tuple(float(_get(position, axis, f"{mapping.position!r}"))
                            for axis in "xyz")
            except (TypeError, ValueError) as err:
                raise _Misfit(f"{mapping.position!r} of a joint is not a position: {err}") from err
            confidence = float(_get(joint, mapping.confidence, "a joint")) \
                if mapping.confidence else 1.0
            out.append((who, ours, xyz, confidence))
    return out


@dataclass(frozen=True)
class MappedRows:
    """``skeleton_joints`` rows (None when none) and (message index, error) failures."""

    table: pa.Table | None
    failures: list[tuple[int, str]]


def mapped_rows(mapping: TrackerMapping, file_id: str, recording: str, log_times: np.ndarray,
                messages: Sequence[Any], gap_ns: int) -> MappedRows:
    """The ``skeleton_joints`` rows of one mapped topic's decoded messages.

    Parameters
    ----------
    mapping : TrackerMapping
    file_id, recording : str
    log_times : ndarray of int64, shape (n,)
        Log time of each message, nanoseconds.
    messages : sequence of decoded messages, length n
    gap_ns : int
        Track break, nanoseconds (:mod:`ingest.people`).
    """
    rows: list[tuple[int, Any, str, tuple, float, int, str]] = []
    failures: list[tuple[int, str]] = []
    for i, message in enumerate(messages):  # a loop over messages and their joints
        try:
            stamp = stamp_ns({"stamp": _get(message, mapping.stamp, "the message")})
            frame_id = _key(_get(message, mapping.frame_id, "the message")).lstrip("/")
            joints = _message_joints(mapping, message)
        except _Misfit as err:
            failures.append((i, f"tracker mapping [ingest.trackers.{mapping.name}] does not fit "
                                f"{mapping.topic}: {err}; fix the mapping in awh.toml"))
            continue
        rows.extend((i, who, ours, xyz, conf, stamp, frame_id)
                    for who, ours, xyz, conf in joints)
    if not rows:
        return MappedRows(None, failures)
    message_index = np.array([r[0] for r in rows], np.int64)
    people = [r[1] for r in rows]
    codes: dict[Any, int] = {}
    person = np.array([codes.setdefault(p, len(codes)) for p in people], np.int64)
    stamp = np.array([r[5] for r in rows], np.int64)
    key = message_index * (1 << 32) + person
    _, first, frame = np.unique(key, return_index=True, return_inverse=True)
    frame = frame.ravel()
    names = list(codes)
    user_number = np.array([p if isinstance(p, int) else k for k, p in enumerate(names)],
                           np.int64)
    uuids = track_uuids(mapping.name, recording, user_number[person[first]], stamp[first], gap_ns)
    xyz = np.array([r[3] for r in rows], np.float64).reshape(-1, 3)
    n = len(rows)
    schema = TABLES["skeleton_joints"].schema
    table = pa.table({
        "file_id": pa.array([file_id] * n, pa.string()),
        "topic": pa.array([mapping.topic] * n, pa.string()),
        "log_time_ns": pa.array(log_times[message_index], pa.int64()),
        "stamp_ns": pa.array(stamp[first][frame], pa.int64()),
        "uuid": pa.array(uuids[frame], pa.string()),
        "user_id": pa.array(np.clip(user_number[person], -2**31, 2**31 - 1).astype(np.int32)),
        "frame_id": pa.array([r[6] for r in rows], pa.string()),
        "joint": pa.array([r[2] for r in rows], pa.string()),
        "x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2],
        "confidence": pa.array(np.array([r[4] for r in rows], np.float32)),
    }, schema=pa.schema([schema.field(name) for name in schema.names]))
    return MappedRows(table, failures)
