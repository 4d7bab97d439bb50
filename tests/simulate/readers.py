"""Test helpers: read a simulated MCAP with the reference reader, carry joints to the map."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from scipy.spatial.transform import Rotation, Slerp


def read_mcap(path: Path) -> dict[str, list]:
    """Decoded messages by topic, each as (log_time_ns, message)."""
    out: dict[str, list] = {}
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages():
            out.setdefault(channel.topic, []).append((message.log_time, decoded))
    return out


def _stamp(header: object) -> int:
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec  # type: ignore[attr-defined]


class TfBuffer:
    """A minimal tf buffer: static edges plus time-interpolated dynamic edges (lerp + slerp)."""

    def __init__(self, tf: list, tf_static: list) -> None:
        self.parent: dict[str, str] = {}
        self.static: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        samples: dict[str, list] = {}
        for _, msg in tf_static:
            for t in msg.transforms:
                self.parent[t.child_frame_id] = t.header.frame_id
                self.static[t.child_frame_id] = self._tq(t)
        for _, msg in tf:
            for t in msg.transforms:
                self.parent[t.child_frame_id] = t.header.frame_id
                samples.setdefault(t.child_frame_id, []).append((_stamp(t.header), *self._tq(t)))
        self.dynamic = {}
        for child, rows in samples.items():
            times = np.array([r[0] for r in rows], dtype=np.int64)
            trans = np.array([r[1] for r in rows])
            rots = Rotation.from_quat(np.array([r[2] for r in rows]))
            self.dynamic[child] = (times, trans, Slerp(times.astype(float), rots))

    @staticmethod
    def _tq(t: object) -> tuple[np.ndarray, np.ndarray]:
        tr, q = t.transform.translation, t.transform.rotation  # type: ignore[attr-defined]
        return np.array([tr.x, tr.y, tr.z]), np.array([q.x, q.y, q.z, q.w])

    def _edge(self, child: str, stamp: int) -> tuple[np.ndarray, Rotation]:
        if child in self.static:
            trans, quat = self.static[child]
            return trans, Rotation.from_quat(quat)
        times, trans, slerp = self.dynamic[child]
        if stamp < times[0] or stamp > times[-1]:
            raise ValueError(f"lookup of {child!r} at {stamp} outside the buffer")
        t = np.array([np.interp(stamp, times, trans[:, i]) for i in range(3)])
        return t, slerp([float(stamp)])[0]

    def to_map(self, frame: str, stamp: int, points: np.ndarray) -> np.ndarray:
        """Carry points (n, 3) from ``frame`` to ``map`` at ``stamp``."""
        p = points
        while frame != "map":
            trans, rot = self._edge(frame, stamp)
            p = rot.apply(p) + trans
            frame = self.parent[frame]
        return p


def skeleton_arrays(messages: list) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Per uuid: stamps (n,), camera joints (n, 15, 3), confidences (n, 15)."""
    per: dict[str, list] = {}
    for _, m in messages:
        xyz = [[j.pose.position.x, j.pose.position.y, j.pose.position.z] for j in m.joints]
        per.setdefault(m.uuid, []).append((_stamp(m.header), xyz, [j.confidence for j in m.joints],
                                           m.header.frame_id))
    return {
        u: (np.array([r[0] for r in rows]), np.array([r[1] for r in rows]),
            np.array([r[2] for r in rows]))
        for u, rows in per.items()
    }
