"""Ground truth per logged frame: ``ground_truth/frames.parquet``, one row per message and joint.

Columns:

============  ==========  ===============================================================
robot         string      ``robot_1`` ...
recording     string      the recording the message is in (daily: the file's stem; Leeds:
                          the observation folder's name)
uuid          string      the track
stamp_ns      int64       header stamp, ns since the epoch
log_time_ns   int64       log time, ns (the simulator logs at the stamp)
date          date32      local date of the stamp in the deployment's time zone
joint         string      one of the 15 joint names, in message order
x, y, z       float64     the logged camera-frame joint carried into the map frame by the
                          simulator's own camera pose (:meth:`simulate.geometry.CameraPose.to_map`),
                          metres; NaN where the joint's confidence is 0 (not tracked)
confidence    float32     the logged confidence (0, 0.5 or 1)
============  ==========  ===============================================================

Rows come robot by robot, each robot's messages in log-time order (the order of the skeleton
topic in the files), joints in message order. One row group is written per robot-day, so
memory holds one day at a time.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ingest.msgs.definitions import JOINT_NAMES
from simulate.clock import local_dates
from simulate.day import DayResult, RobotRecording

SCHEMA = pa.schema([
    ("robot", pa.string()),
    ("recording", pa.string()),
    ("uuid", pa.string()),
    ("stamp_ns", pa.int64()),
    ("log_time_ns", pa.int64()),
    ("date", pa.date32()),
    ("joint", pa.string()),
    ("x", pa.float64()),
    ("y", pa.float64()),
    ("z", pa.float64()),
    ("confidence", pa.float32()),
])

#: Maps a robot-day's tracks to recordings: (robot, uuid) -> recording name.
RecordingOf = dict[tuple[str, str], str]


def frame_table(day: DayResult, rec: RobotRecording, recording_of: RecordingOf) -> pa.Table:
    """The frame rows of one robot-day.

    Parameters
    ----------
    day : DayResult
    rec : RobotRecording
        With its tracks' camera joints and confidences still in memory.
    recording_of : dict of (str, str) to str

    Returns
    -------
    pyarrow.Table
        ``SCHEMA``; ``n_messages * 15`` rows.
    """
    robot = rec.day.name
    n_joints = len(JOINT_NAMES)
    stamps, uuids, xyz, conf = [], [], [], []
    for tr in rec.tracks:
        stamps.append(day.stamp_ns(tr.frame))
        uuids += [tr.uuid] * len(tr.frame)
        # The camera is static during a session: the session's pose is the one tf carries.
        m = rec.day.sessions[tr.session].camera.to_map(tr.cam)
        m[tr.conf == 0] = np.nan
        xyz.append(m)
        conf.append(tr.conf)
    if not stamps:
        return SCHEMA.empty_table()
    ns = np.concatenate(stamps)
    # The skeleton topic's order (simulate.streams.skeleton_stream): by stamp, then track order.
    order = np.argsort(ns, kind="stable")
    ns = ns[order]
    pts = np.concatenate(xyz)[order].reshape(-1, 3)
    names = np.array(uuids, dtype=object)[order]
    recordings = np.array([recording_of[(robot, u)] for u in names], dtype=object)
    rows = np.repeat(ns, n_joints)
    return pa.table({
        "robot": pa.array(np.full(len(rows), robot, dtype=object), pa.string()),
        "recording": pa.array(np.repeat(recordings, n_joints), pa.string()),
        "uuid": pa.array(np.repeat(names, n_joints), pa.string()),
        "stamp_ns": pa.array(rows, pa.int64()),
        "log_time_ns": pa.array(rows, pa.int64()),
        "date": pa.array(local_dates(rows, day.time_zone), pa.date32()),
        "joint": pa.array(np.tile(np.array(JOINT_NAMES, dtype=object), len(ns)), pa.string()),
        "x": pa.array(pts[:, 0], pa.float64()),
        "y": pa.array(pts[:, 1], pa.float64()),
        "z": pa.array(pts[:, 2], pa.float64()),
        "confidence": pa.array(np.concatenate(conf)[order].reshape(-1), pa.float32()),
    }, schema=SCHEMA)


class FramesWriter:
    """Appends each day's frame rows to ``frames.parquet``.

    Parameters
    ----------
    path : Path
        ``<out>/ground_truth/frames.parquet``.
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self._writer = pq.ParquetWriter(path, SCHEMA, compression="zstd")

    def add_day(self, day: DayResult, recording_of: RecordingOf) -> None:
        """Append one day (every robot)."""
        for rec in day.recordings:
            table = frame_table(day, rec, recording_of)
            if table.num_rows:
                self._writer.write_table(table)

    def close(self) -> Path:
        """Finish the file; returns its path."""
        self._writer.close()
        return self.path
