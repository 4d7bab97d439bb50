"""Leeds mobile-robot dataset folders (the source paper's public layout, DESIGN §5).

One folder per observation (track), ``<day_dir>/<YYYY-MM-DD>_<HH:MM:SS>_<uuid>/`` (the local
date and the local time of its first frame), holding

- ``skeleton/skl_00001.txt`` ...: first line ``time:<secs>.<nsecs>`` (nanoseconds with 9
  digits), then one line per joint ``name,x2d,y2d,x,y,z,confidence`` (pixels; camera optical
  frame, metres);
- ``cpm_skeleton/cpm_skl_00001.txt`` ...: the same with the 2D joints refined (a CPM-like 2D
  estimate: closer to the truth) and x, y re-projected from them at the same depth;
- ``robot/robot_00001.txt`` ...: lines ``position``, ``x:``, ``y:``, ``z:``, ``orientation``,
  ``x:``, ``y:``, ``z:``, ``w:``, ``ptu_state``, ``ptu_pan:``, ``ptu_tilt:`` (map frame,
  metres, quaternion; radians);
- ``labels.txt`` where the observation has annotated clips: lines
  ``<n>:<label>:<start_frame>,<end_frame>`` with n from 1 and frames numbered as the files
  (from 1, inclusive);
- ``meta.txt``: ``key: value`` lines (uuid, robot, waypoint, frame count, start and end stamps).

Frame numbers in the file names count the observation's logged frames from 1.
"""

from __future__ import annotations

import datetime as dt
from pathlib import Path

import numpy as np

from ingest.msgs.definitions import JOINT_NAMES
from simulate.clock import zone
from simulate.day import STREAM_WRITER, DayResult, RobotRecording, rng_for
from simulate.geometry import CameraModel, CameraPose
from simulate.sensing import Track

_MODEL = CameraModel()


def _skeleton_text(stamp_ns: int, uv: np.ndarray, xyz: np.ndarray, conf: np.ndarray) -> str:
    secs, nsecs = divmod(int(stamp_ns), 1_000_000_000)
    lines = [f"time:{secs}.{nsecs:09d}"]
    for j, name in enumerate(JOINT_NAMES):
        x2, y2 = uv[j]
        x, y, z = xyz[j]
        lines.append(f"{name},{x2:.3f},{y2:.3f},{x:.6f},{y:.6f},{z:.6f},{conf[j]:.1f}")
    return "\n".join(lines) + "\n"


def _robot_text(state: np.ndarray) -> str:
    x, y, yaw, pan, tilt = state
    return (
        f"position\nx: {x:.6f}\ny: {y:.6f}\nz: 0.000000\n"
        "orientation\nx: 0.000000\ny: 0.000000\n"
        f"z: {np.sin(yaw / 2):.6f}\nw: {np.cos(yaw / 2):.6f}\n"
        f"ptu_state\nptu_pan: {pan:.6f}\nptu_tilt: {tilt:.6f}\n"
    )


def _cpm(track: Track, camera: CameraPose, rng: np.random.Generator
         ) -> tuple[np.ndarray, np.ndarray]:
    """CPM-refined 2D joints (the true projection plus 2 px of noise) and 3D re-projected
    from them at the reported depth, shapes (n, 15, 2) and (n, 15, 3)."""
    depth = track.cam[..., 2:3]
    uv = _MODEL.project(camera.to_camera(track.truth))
    uv += rng.normal(0.0, 2.0, uv.shape)
    x = (uv[..., 0:1] - _MODEL.width / 2.0) / _MODEL.fx * depth
    y = (uv[..., 1:2] - _MODEL.height / 2.0) / _MODEL.fy * depth
    return uv, np.concatenate([x, y, depth], -1)


def write_leeds(day_dir: Path, day: DayResult, rec: RobotRecording) -> list[Path]:
    """Write one robot-day as Leeds observation folders under ``day_dir``.

    Returns
    -------
    list of Path
        The observation folders written.
    """
    day_dir.mkdir(parents=True, exist_ok=True)
    rng = rng_for(day.seed, day.date, STREAM_WRITER, day.recordings.index(rec))
    labels: dict[str, list[str]] = {}
    for ann in rec.annotations:
        lines = labels.setdefault(ann.uuid, [])
        lines.append(f"{len(lines) + 1}:{ann.label}:{ann.start_frame + 1},{ann.end_frame + 1}")
    written = []
    for tr in rec.tracks:
        ns = day.stamp_ns(tr.frame)
        start = dt.datetime.fromtimestamp(ns[0] / 1e9, tz=zone(day.time_zone))
        folder = day_dir / f"{day.date.isoformat()}_{start:%H:%M:%S}_{tr.uuid}"
        for sub in ("skeleton", "cpm_skeleton", "robot"):
            (folder / sub).mkdir(parents=True, exist_ok=True)
        uv = _MODEL.project(tr.cam)
        cpm_uv, cpm_xyz = _cpm(tr, rec.day.sessions[tr.session].camera, rng)
        t = tr.frame * day.log_period
        state = np.stack([np.interp(t, rec.day.state_t, rec.day.state[:, i]) for i in range(5)],
                         -1)
        for k in range(len(tr.frame)):
            name = f"{k + 1:05d}.txt"
            (folder / "skeleton" / f"skl_{name}").write_text(
                _skeleton_text(ns[k], uv[k], tr.cam[k], tr.conf[k]))
            (folder / "cpm_skeleton" / f"cpm_skl_{name}").write_text(
                _skeleton_text(ns[k], cpm_uv[k], cpm_xyz[k], tr.conf[k]))
            (folder / "robot" / f"robot_{name}").write_text(_robot_text(state[k]))
        if tr.uuid in labels:
            (folder / "labels.txt").write_text("\n".join(labels[tr.uuid]) + "\n")
        waypoint = rec.day.sessions[tr.session].waypoint.name
        (folder / "meta.txt").write_text(
            f"uuid: {tr.uuid}\nrobot: {rec.day.name}\nwaypoint: {waypoint}\n"
            f"frames: {len(tr.frame)}\nstart_ns: {ns[0]}\nend_ns: {ns[-1]}\n")
        written.append(folder)
    return written
