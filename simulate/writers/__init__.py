"""Writers of a simulated robot-day: MCAP, rosbag2, rosbag1 and Leeds folders, and ground truth.

Each writer takes a :class:`simulate.day.DayResult` and one of its recordings and writes one
robot-day; :data:`WRITERS` picks one by the ``--format`` name.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from simulate.writers.leeds import write_leeds
from simulate.writers.mcap import write_mcap
from simulate.writers.rosbag import write_rosbag1, write_rosbag2

Writer = Callable[..., list[Path]]

#: Format name -> writer(day_dir, day, recording) returning the paths written; the robot-log
#: writers also take ``tracker=`` (:func:`simulate.streams.robot_streams`).
WRITERS: dict[str, Writer] = {
    "mcap": write_mcap,
    "rosbag2": write_rosbag2,
    "rosbag1": write_rosbag1,
    "leeds": write_leeds,
}

__all__ = ["WRITERS", "Writer", "write_leeds", "write_mcap", "write_rosbag1", "write_rosbag2"]
