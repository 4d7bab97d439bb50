"""Map-frame poses of observations: through the tf buffer, or the robot pose and pan-tilt (§7).

Each observation is transformed as a whole: if any of its frames falls outside what the source
logged, the observation fails with the reason and gets no map poses; nothing is extrapolated.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from transforms.errors import TransformError
from transforms.observations import Frames, ObservationSpans
from transforms.tf_buffer import TransformBuffer, robot_camera_to_map

MAP_FRAME = "map"


@dataclass(frozen=True)
class RobotTrack:
    """Robot pose and pan-tilt of one source without tf, as time series.

    Attributes
    ----------
    stamp_ns : ndarray of int64, shape (n,), increasing
    xyz : ndarray of shape (n, 3), metres
    quaternion : ndarray of shape (n, 4), (x, y, z, w)
    pan_stamp_ns : ndarray of int64, shape (m,), increasing
    pan, tilt : ndarray of shape (m,), radians
    """

    stamp_ns: NDArray[np.int64]
    xyz: NDArray[np.float64]
    quaternion: NDArray[np.float64]
    pan_stamp_ns: NDArray[np.int64]
    pan: NDArray[np.float64]
    tilt: NDArray[np.float64]

    def camera_to_map(self, stamps_ns: NDArray[np.int64], camera: NDArray[np.float64],
                      camera_height_m: float) -> NDArray[np.float64]:
        """Frames of joints (n, k, 3) to the map at the given stamps; no extrapolation."""
        for name, knots in (("robot pose", self.stamp_ns), ("pan-tilt", self.pan_stamp_ns)):
            if len(knots) == 0:
                raise TransformError(f"the source has no {name} for camera-to-map")
            if stamps_ns.min() < knots[0] or stamps_ns.max() > knots[-1]:
                raise TransformError(f"{name} is known from {knots[0]} to {knots[-1]} ns, not "
                                     f"over {stamps_ns.min()}..{stamps_ns.max()} ns")
        t = stamps_ns.astype(np.float64)
        xyz = np.stack([np.interp(t, self.stamp_ns, self.xyz[:, k]) for k in range(3)], axis=1)
        # Nearest orientation: the robot stands still while it records (DESIGN §7).
        nearest = np.clip(np.searchsorted(self.stamp_ns, stamps_ns), 0, len(self.stamp_ns) - 1)
        pan = np.interp(t, self.pan_stamp_ns, self.pan)
        tilt = np.interp(t, self.pan_stamp_ns, self.tilt)
        return robot_camera_to_map(camera, xyz, self.quaternion[nearest], pan, tilt,
                                   camera_height_m)


@dataclass(frozen=True)
class MapPoses:
    """Map-frame joints of every frame, and which observations could not be placed.

    Attributes
    ----------
    xyz : ndarray of shape (F, 15, 3), metres; NaN for missing joints and failed observations
    error : list of (str or None), one per observation
    robot_xy : ndarray of shape (n_obs, 2)
        Where the camera stood (map x, y) at the observation's first frame; NaN if failed.
    """

    xyz: NDArray[np.float64]
    error: list[str | None]
    robot_xy: NDArray[np.float64]


def points_to_map(recording: str, frame_id: str, stamps_ns: NDArray[np.int64],
                  points: NDArray[np.float64], buffers: dict[str, TransformBuffer],
                  robots: dict[str, RobotTrack], camera_height_m: float
                  ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Points of one recording's camera frame to the map, as :func:`map_poses` places joints.

    Parameters
    ----------
    recording, frame_id : str
        The recording and the frame the points are in.
    stamps_ns : ndarray of int64, shape (n,)
    points : ndarray of shape (n, k, 3), metres, NaN where unknown
    buffers, robots, camera_height_m
        As for :func:`map_poses`: the tf tree where it links ``frame_id`` to ``map``, else
        the robot pose and pan-tilt.

    Returns
    -------
    xyz : ndarray of shape (n, k, 3)
        The points in the map, metres.
    origin_xy : ndarray of shape (2,)
        Where the camera stood (map x, y) at the first stamp.

    Raises
    ------
    TransformError
        No path to the map, or a stamp outside what the recording logged.
    """
    buffer = buffers.get(recording)
    if buffer is not None and frame_id in buffer.frames() and MAP_FRAME in buffer.frames():
        rigid = buffer.lookup(MAP_FRAME, frame_id, stamps_ns)
        return rigid.apply(points), rigid.translation[0, :2]
    if recording in robots:
        robot = robots[recording]
        origin = robot.camera_to_map(stamps_ns[:1], np.zeros((1, 1, 3)), camera_height_m)
        return robot.camera_to_map(stamps_ns, points, camera_height_m), origin[0, 0, :2]
    raise TransformError(f"no tf from {frame_id!r} to {MAP_FRAME!r} and no robot pose in the "
                         "recording")


def map_poses(frames: Frames, spans: ObservationSpans, buffers: dict[str, TransformBuffer],
              robots: dict[str, RobotTrack], camera_height_m: float) -> MapPoses:
    """Place every observation in the map.

    Parameters
    ----------
    frames : Frames
    spans : ObservationSpans
    buffers : dict of recording -> TransformBuffer
        Recordings with tf; an observation's camera frame must connect to ``map``.
    robots : dict of recording -> RobotTrack
        Recordings without tf (or whose camera frame is not in their tf tree).
    camera_height_m : float
        For the robot-pose formula.
    """
    xyz = np.full(frames.camera.shape, np.nan)
    errors: list[str | None] = []
    robot_xy = np.full((len(spans), 2), np.nan)
    for k, (start, stop) in enumerate(zip(spans.start, spans.stop, strict=True)):
        try:
            xyz[start:stop], robot_xy[k] = points_to_map(
                frames.recording[start], frames.frame_id[start], frames.stamp_ns[start:stop],
                frames.camera[start:stop], buffers, robots, camera_height_m)
            errors.append(None)
        except TransformError as err:
            errors.append(str(err))
    return MapPoses(xyz, errors, robot_xy)


def waypoint_name(robot_xy: NDArray[np.float64], grid_m: float = 0.5) -> list[str | None]:
    """A readable name for where the robot stood: its position rounded to ``grid_m``."""
    names: list[str | None] = []
    for x, y in robot_xy:
        if not (np.isfinite(x) and np.isfinite(y)):
            names.append(None)
            continue
        gx, gy = (round(v / grid_m) * grid_m + 0.0 for v in (x, y))
        names.append(f"({gx:.1f}, {gy:.1f})")
    return names
