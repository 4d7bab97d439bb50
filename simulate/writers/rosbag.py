"""rosbag2 (sqlite3 storage, CDR) and ROS 1 ``.bag`` files, written with rosbags' writers."""

from __future__ import annotations

from pathlib import Path

from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import Writer as Writer2

from ingest.msgs.definitions import ros1_typestore, ros2_typestore
from simulate.day import DayResult, RobotRecording
from simulate.streams import merged, robot_streams


def write_rosbag2(day_dir: Path, day: DayResult, rec: RobotRecording) -> list[Path]:
    """Write one robot-day as the rosbag2 folder ``<day_dir>/<robot>_<date>/`` (sqlite3).

    Returns
    -------
    list of Path
        The bag folder.
    """
    day_dir.mkdir(parents=True, exist_ok=True)
    path = day_dir / f"{rec.day.name}_{day.date.isoformat()}"
    streams = robot_streams(day, rec, cdr=True)
    store = ros2_typestore()
    with Writer2(path, version=Writer2.VERSION_LATEST) as writer:
        conns = [writer.add_connection(s.topic, s.msgtype, typestore=store) for s in streams]
        for i, ns, data in merged(streams):
            writer.write(conns[i], ns, data)
    return [path]


def write_rosbag1(day_dir: Path, day: DayResult, rec: RobotRecording) -> list[Path]:
    """Write one robot-day as the ROS 1 bag ``<day_dir>/<robot>_<date>.bag``.

    Skeletons use the current ROS 1 form ``skeleton_tracker/Skeleton``.

    Returns
    -------
    list of Path
        The bag file.
    """
    day_dir.mkdir(parents=True, exist_ok=True)
    path = day_dir / f"{rec.day.name}_{day.date.isoformat()}.bag"
    streams = robot_streams(day, rec, cdr=False)
    store = ros1_typestore()
    with Writer1(path) as writer:
        conns = [writer.add_connection(s.topic, s.msgtype, typestore=store,
                                       latching=1 if s.topic == "/tf_static" else None)
                 for s in streams]
        for i, ns, data in merged(streams):
            writer.write(conns[i], ns, data)
    return [path]
