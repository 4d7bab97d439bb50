"""Folders of the Leeds mobile-robot dataset (DESIGN §5) into the same bronze tables as logs.

One observation folder ``<date>_<HH:MM:SS>_<uuid>/`` is one source:

- ``skeleton/skl_00001.txt``: ``time:<secs>.<nsecs>``, then ``name,x2d,y2d,x,y,z,confidence`` per
  joint (camera optical frame, metres) -> ``skeleton_joints``;
- ``robot/robot_00001.txt``: ``position``/``x:``/``y:``/``z:``, ``orientation``/``x:``..``w:``,
  ``ptu_state``/``ptu_pan:``/``ptu_tilt:`` -> ``robot_poses`` and ``joint_states``;
- ``labels.txt``: ``<n>:<label>:<start_frame>,<end_frame>`` -> ``annotations``.

Frame numbers in file names and labels count from 1; the tables count frames from 0, in the
order of the uuid's skeleton files.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pyarrow as pa

from ingest.results import IngestOptions, SourceResult, TopicCount, finish, local_dates
from warehouse.tables import TABLES

SKELETON_TOPIC = "leeds/skeleton"
ROBOT_TOPIC = "leeds/robot"
CAMERA_FRAME = "leeds/camera_optical"
_FRAME_NUMBER = re.compile(r"_(\d+)\.txt$")
_INT64 = (-(2**63), 2**63 - 1)
_INT32 = (-(2**31), 2**31 - 1)


class LeedsFormatError(ValueError):
    """A Leeds file that does not follow the documented layout."""


def _frame_number(path: Path) -> int:
    match = _FRAME_NUMBER.search(path.name)
    if match is None:
        raise LeedsFormatError(f"{path.name}: no frame number in the name")
    return int(match.group(1))


def _read_text(path: Path) -> str:
    """The text of a Leeds file, which is ASCII: bytes that are not UTF-8 are a format error."""
    try:
        return path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as err:
        raise LeedsFormatError(f"{path.name}: not text (byte {err.start} is not UTF-8)") from None


def parse_time(line: str, where: str) -> int:
    """``time:<secs>.<nsecs>`` -> nanoseconds; nsecs is the integer after the dot, below 10**9.
    A time that int64 nanoseconds cannot hold is a format error."""
    if not line.startswith("time:"):
        raise LeedsFormatError(f"{where}: first line is {line!r}, expected 'time:<secs>.<nsecs>'")
    secs, _, nsecs = line[5:].strip().partition(".")
    try:
        sub = int(nsecs) if nsecs else 0
        time_ns = int(secs) * 1_000_000_000 + sub
    except ValueError:
        raise LeedsFormatError(f"{where}: bad time {line!r}") from None
    if not 0 <= sub < 1_000_000_000 or not _INT64[0] <= time_ns <= _INT64[1]:
        raise LeedsFormatError(f"{where}: time {line[:40]!r} out of range")
    return time_ns


def parse_skeleton_file(path: Path) -> tuple[int, list[str], np.ndarray]:
    """(time in ns, joint names, array (n_joints, 4) of x, y, z, confidence) of one file."""
    lines = [line.strip() for line in _read_text(path).splitlines() if line.strip()]
    if not lines:
        raise LeedsFormatError(f"{path.name}: empty file")
    time_ns = parse_time(lines[0], path.name)
    names, values = [], []
    for line in lines[1:]:
        parts = line.split(",")
        if len(parts) != 7:
            raise LeedsFormatError(f"{path.name}: {line!r} is not name,x2d,y2d,x,y,z,confidence")
        names.append(parts[0])
        values.append(parts[3:7])
    try:
        return time_ns, names, np.array(values, dtype=np.float64).reshape(-1, 4)
    except ValueError:
        raise LeedsFormatError(f"{path.name}: a joint value is not a number") from None


def parse_robot_file(path: Path) -> dict[str, float]:
    """``position.x`` ... ``orientation.w``, ``ptu_state.ptu_pan`` ... of one robot file."""
    values, section = {}, ""
    for line in _read_text(path).splitlines():
        key, colon, value = line.strip().partition(":")
        if not key:
            continue
        if not colon or not value.strip():
            section = key
            continue
        try:
            values[f"{section}.{key}"] = float(value)
        except ValueError:
            raise LeedsFormatError(f"{path.name}: {line.strip()!r} is not 'key: number'") from None
    return values


def read_leeds(result: SourceResult, options: IngestOptions) -> SourceResult:
    """Read one Leeds observation folder into ``result``'s tables."""
    folder = result.source.path
    result.format, result.profile = "leeds", "leeds"
    uuid = folder.name.split("_", 2)[-1]
    rows: dict[str, list] = {"skeleton_joints": [], "robot_poses": [], "joint_states": []}
    times: dict[int, int] = {}
    problems: list[str] = []
    skeleton_count = TopicCount(SKELETON_TOPIC, "leeds/skeleton_txt", "skeleton")
    robot_count = TopicCount(ROBOT_TOPIC, "leeds/robot_txt", "robot_pose")
    for path in sorted((folder / "skeleton").glob("skl_*.txt"), key=_frame_number):
        try:
            time_ns, names, joints = parse_skeleton_file(path)
        except (LeedsFormatError, OSError) as err:
            problems.append(str(err))
            skeleton_count.dead_letters += 1
            continue
        skeleton_count.messages += 1
        times[_frame_number(path)] = time_ns
        for name, (x, y, z, confidence) in zip(names, joints, strict=True):
            rows["skeleton_joints"].append({
                "file_id": result.file_id, "topic": SKELETON_TOPIC, "log_time_ns": time_ns,
                "stamp_ns": time_ns, "uuid": uuid, "user_id": 0, "frame_id": CAMERA_FRAME,
                "joint": name, "x": x, "y": y, "z": z, "confidence": confidence})
    for path in sorted((folder / "robot").glob("robot_*.txt"), key=_frame_number):
        number = _frame_number(path)
        if number not in times:
            continue  # no skeleton frame to take the time from
        try:
            v = parse_robot_file(path)
            pose = [v[f"position.{k}"] for k in "xyz"] + [v[f"orientation.{k}"] for k in "xyzw"]
            ptu = [v["ptu_state.ptu_pan"], v["ptu_state.ptu_tilt"]]
        except (LeedsFormatError, KeyError, OSError) as err:
            problems.append(f"{path.name}: {err}")
            robot_count.dead_letters += 1
            continue
        robot_count.messages += 1
        base = {"file_id": result.file_id, "log_time_ns": times[number],
                "stamp_ns": times[number]}
        rows["robot_poses"].append(base | {"topic": ROBOT_TOPIC, "frame_id": "map"} | dict(
            zip(("x", "y", "z", "qx", "qy", "qz", "qw"), pose, strict=True)))
        for name, position in zip(("ptu_pan", "ptu_tilt"), ptu, strict=True):
            rows["joint_states"].append(base | {"topic": ROBOT_TOPIC, "name": name,
                                                "position": position, "velocity": None,
                                                "effort": None})
    result.topics = {SKELETON_TOPIC: skeleton_count, ROBOT_TOPIC: robot_count}
    if times:
        result.first_time_ns, result.last_time_ns = min(times.values()), max(times.values())
    dated = {}
    labels = folder / "labels.txt"
    if labels.is_file() and times:
        try:
            dated["annotations"] = _annotations(result, labels, uuid, times, options)
        except LeedsFormatError as err:
            problems.append(str(err))
    if problems:
        result.status = "partial" if times else "failed"
        result.error = "; ".join(problems[:3]) + (f" (+{len(problems) - 3} more)"
                                                   if len(problems) > 3 else "")
    if not times and not problems:
        result.status, result.error = "failed", "no skeleton files"
    return finish(result, rows, [], options, dated)


def _annotations(result: SourceResult, path: Path, uuid: str, times: dict[int, int],
                 options: IngestOptions) -> pa.Table:
    numbers = sorted(times)
    rows = []
    for line in _read_text(path).splitlines():
        if not line.strip():
            continue
        try:
            index, label, span = line.strip().split(":", 2)
            start, end = (int(v) for v in span.split(","))
        except ValueError:
            raise LeedsFormatError(f"labels.txt: {line!r} is not '<n>:<label>:<start>,<end>'")\
                from None
        if not all(_INT32[0] <= frame - 1 <= _INT32[1] for frame in (start, end)):
            raise LeedsFormatError(f"labels.txt: {line[:60]!r} has a frame out of range")
        first = min(max(start, numbers[0]), numbers[-1])
        last = min(max(end, numbers[0]), numbers[-1])
        rows.append({"annotation_id": f"{result.file_id}-{index}", "file_id": result.file_id,
                     "uuid": uuid, "label": label, "start_frame": start - 1,
                     "end_frame": end - 1, "start_ns": times.get(first),
                     "end_ns": times.get(last)})
    table = pa.Table.from_pylist(rows, schema=TABLES["annotations"].schema)
    # A clip that starts at a frame whose file did not parse is dated by the first frame's time.
    when = [r["start_ns"] if r["start_ns"] is not None else times[numbers[0]] for r in rows]
    return table.append_column("date", local_dates(np.array(when, np.int64), options.time_zone))
