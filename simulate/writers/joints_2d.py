"""2D ground truth of the camera images: ``ground_truth/joints_2d.parquet`` (``--images`` only).

One row per skeleton message and joint, in the skeleton topic's order (the rows of
``frames.parquet``, :mod:`simulate.writers.frames`); the message's camera image has the same
stamp. Columns:

============  ==========  ===============================================================
robot         string      ``robot_1`` ...
recording     string      the recording the message and its image are in
uuid          string      the track
person_id     int64       who it is
stamp_ns      int64       header stamp of the skeleton message and of its image, ns
joint         string      one of the 15 joint names, in message order
u, v          float64     pixel of the *true* joint in the image (x right, y down; the
                          centre of pixel (0, 0) is (0, 0), as in ROS and OpenCV: the
                          image's CameraInfo K applied to the joint); NaN behind the camera
depth_m       float64     the true joint's depth in the camera's optical frame, metres
visible       bool        the pixel is in the image and shows this person's part the joint
                          belongs to (not hidden by furniture, another person or the
                          person's own trunk)
reported_u,   float64     pixel of the joint the tracker reported; NaN where it reported
reported_v                confidence 0
snapped       bool        the tracker put this joint on a key object it touched
                          (``hand_snap``)
swapped       bool        the tracker reported this frame left/right mirrored
                          (``left_right_swap``): the reported ``left_hand`` is the
                          true right hand
============  ==========  ===============================================================

Where ``snapped`` or ``swapped`` is set, (u, v) and (reported_u, reported_v) part: the rows a
refinement of the tracker from the images is judged on.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ingest.msgs.definitions import JOINT_NAMES
from simulate.camera_images import Joints2D
from simulate.day import DayResult
from simulate.writers.frames import RecordingOf

SCHEMA = pa.schema([
    ("robot", pa.string()),
    ("recording", pa.string()),
    ("uuid", pa.string()),
    ("person_id", pa.int64()),
    ("stamp_ns", pa.int64()),
    ("joint", pa.string()),
    ("u", pa.float64()),
    ("v", pa.float64()),
    ("depth_m", pa.float64()),
    ("visible", pa.bool_()),
    ("reported_u", pa.float64()),
    ("reported_v", pa.float64()),
    ("snapped", pa.bool_()),
    ("swapped", pa.bool_()),
])


def joints_2d_table(robot: str, joints: Joints2D, recording_of: RecordingOf) -> pa.Table:
    """The rows of one robot-day.

    Parameters
    ----------
    robot : str
    joints : Joints2D
        Of the robot-day's images (:func:`simulate.camera_images.render_recording`).
    recording_of : dict of (str, str) to str
        (robot, uuid) -> recording name.

    Returns
    -------
    pyarrow.Table
        ``SCHEMA``; ``n_messages * 15`` rows.
    """
    n, k = len(joints.uuid), len(JOINT_NAMES)
    uuids = np.array(joints.uuid, dtype=object)
    recordings = np.array([recording_of[(robot, u)] for u in joints.uuid], dtype=object)

    def flat(values: np.ndarray, kind: pa.DataType) -> pa.Array:
        return pa.array(np.asarray(values).reshape(-1), kind)

    return pa.table({
        "robot": flat(np.full(n * k, robot, dtype=object), pa.string()),
        "recording": flat(np.repeat(recordings, k), pa.string()),
        "uuid": flat(np.repeat(uuids, k), pa.string()),
        "person_id": flat(np.repeat(joints.person_id, k), pa.int64()),
        "stamp_ns": flat(np.repeat(joints.stamp_ns, k), pa.int64()),
        "joint": flat(np.tile(np.array(JOINT_NAMES, dtype=object), n), pa.string()),
        "u": flat(joints.uv[..., 0], pa.float64()),
        "v": flat(joints.uv[..., 1], pa.float64()),
        "depth_m": flat(joints.depth, pa.float64()),
        "visible": flat(joints.visible, pa.bool_()),
        "reported_u": flat(joints.reported_uv[..., 0], pa.float64()),
        "reported_v": flat(joints.reported_uv[..., 1], pa.float64()),
        "snapped": flat(joints.snapped, pa.bool_()),
        "swapped": flat(np.repeat(joints.swapped, k), pa.bool_()),
    }, schema=SCHEMA)


class Joints2DWriter:
    """Appends each day's 2D rows to ``joints_2d.parquet`` (one row group per robot-day).

    Parameters
    ----------
    path : Path
        ``<out>/ground_truth/joints_2d.parquet``.
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self._writer = pq.ParquetWriter(path, SCHEMA, compression="zstd")

    def add_day(self, day: DayResult, recording_of: RecordingOf) -> None:
        """Append one day (every robot whose images were rendered)."""
        for rec in day.recordings:
            if rec.images is not None and rec.images.joints_2d.uuid:
                self._writer.write_table(joints_2d_table(rec.day.name, rec.images.joints_2d,
                                                         recording_of))

    def close(self) -> Path:
        """Finish the file; returns its path."""
        self._writer.close()
        return self.path
