"""rosbag2 (sqlite3 storage, CDR) and ROS 1 ``.bag`` files, written with rosbags' writers.

The split files of a deployment's rosbag2 recording are in :mod:`simulate.writers.rosbag2_split`.
"""

from __future__ import annotations

from pathlib import Path

from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import Writer as Writer2

from ingest.msgs.definitions import ros1_typestore, ros2_typestore
from simulate.day import DayResult, RobotRecording
from simulate.streams import TF_STATIC_TOPIC, merged, robot_streams


def write_rosbag2(day_dir: Path, day: DayResult, rec: RobotRecording, tracker: str = "skeleton"
                  ) -> list[Path]:
    """Write one robot-day as the rosbag2 folder ``<day_dir>/<robot>_<date>/`` (sqlite3);
    ``tracker`` says how people are published (:func:`simulate.streams.robot_streams`).

    Returns
    -------
    list of Path
        The bag folder.
    """
    day_dir.mkdir(parents=True, exist_ok=True)
    path = day_dir / f"{rec.day.name}_{day.date.isoformat()}"
    streams = robot_streams(day, rec, cdr=True, tracker=tracker)
    store = ros2_typestore()
    with Writer2(path, version=Writer2.VERSION_LATEST) as writer:
        conns = [writer.add_connection(s.topic, s.msgtype, typestore=store) for s in streams]
        for i, ns, data in merged(streams):
            writer.write(conns[i], ns, data)
    return [path]


def write_rosbag1(day_dir: Path, day: DayResult, rec: RobotRecording, tracker: str = "skeleton"
                  ) -> list[Path]:
    """Write one robot-day as the ROS 1 bag ``<day_dir>/<robot>_<date>.bag``.

    Skeletons use the current ROS 1 form ``skeleton_tracker/Skeleton``; ``tracker`` says how
    people are published (:func:`simulate.streams.robot_streams`).

    Returns
    -------
    list of Path
        The bag file.
    """
    day_dir.mkdir(parents=True, exist_ok=True)
    path = day_dir / f"{rec.day.name}_{day.date.isoformat()}.bag"
    streams = robot_streams(day, rec, cdr=False, tracker=tracker)
    store = ros1_typestore()
    with Writer1(path) as writer:
        conns = [writer.add_connection(s.topic, s.msgtype, typestore=store,
                                       latching=1 if s.topic == TF_STATIC_TOPIC else None)
                 for s in streams]
        for i, ns, data in merged(streams):
            writer.write(conns[i], ns, data)
    return [path]


class Bag1File:
    """One ROS 1 bag of a split recording (``rosbag record --split`` writes one per split).

    Connections are added as their topic's first message in the file comes; /tf_static is
    latched.

    Parameters
    ----------
    path : Path
        The ``.bag`` file to create.
    metadata : dict of str to str
        Unused: a ROS 1 bag has no place for it (the name says which recording it belongs to).
    """

    suffix = ".bag"

    def __init__(self, path: Path, metadata: dict[str, str]) -> None:
        del metadata
        self.path = path
        self._store = ros1_typestore()
        self._writer = Writer1(path)
        self._writer.open()

    def channel(self, topic: str, msgtype: str) -> object:
        """Add a connection; returns it."""
        return self._writer.add_connection(topic, msgtype, typestore=self._store,
                                           latching=1 if topic == TF_STATIC_TOPIC else None)

    def write(self, channel: object, log_ns: int, sequence: int, data: bytes) -> None:
        """Write one message (``sequence`` is not stored: ROS 1 bags keep none)."""
        del sequence
        self._writer.write(channel, log_ns, data)  # type: ignore[arg-type]

    def close(self) -> None:
        """Write the index and close the bag."""
        self._writer.close()
