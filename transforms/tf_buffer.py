"""Camera to map: a transform buffer over the logged tf tree, and the robot-pose formula (§7).

A tf message says where a child frame is in its parent: ``p_parent = R p_child + t``. The
buffer keeps each (parent, child) edge as a time series and answers lookups at many times at
once: translations are interpolated linearly, rotations by slerp (scipy's ``Slerp``), static
edges hold for all time. A lookup outside an edge's recorded span is an error, not an
extrapolation: the caller records the observation as failed with the reason.

Sources without tf (the Leeds dataset) carry the robot pose and the pan-tilt state instead;
:func:`robot_camera_to_map` applies DESIGN §5's formula for them.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation, Slerp

from transforms.errors import TransformError


class TransformLookupError(TransformError):
    """Base of the buffer's lookup failures."""


class NoTransformPathError(TransformLookupError):
    def __init__(self, target: str, source: str) -> None:
        self.target, self.source = target, source
        super().__init__(f"no tf path from {source!r} to {target!r} in the logged transforms")


class OutsideBufferError(TransformLookupError):
    def __init__(self, parent: str, child: str, first_ns: int, last_ns: int, at_ns: int) -> None:
        self.parent, self.child = parent, child
        super().__init__(
            f"tf {parent!r} -> {child!r} is known from {first_ns} to {last_ns} ns, "
            f"not at {at_ns} ns (no extrapolation)")


@dataclass(frozen=True)
class Rigid:
    """Rigid transforms, one per lookup time: ``p_target = rotation.apply(p_source) + translation``.

    Attributes
    ----------
    rotation : scipy Rotation of length n
    translation : ndarray of shape (n, 3), metres
    """

    rotation: Rotation
    translation: NDArray[np.float64]

    def then(self, inner: Rigid) -> Rigid:
        """``self ∘ inner``: first ``inner``, then ``self``."""
        return Rigid(self.rotation * inner.rotation,
                     self.rotation.apply(inner.translation) + self.translation)

    def inverse(self) -> Rigid:
        inverse = self.rotation.inv()
        return Rigid(inverse, -inverse.apply(self.translation))

    def apply(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """Points of shape (n, k, 3) (k points per time) into the target frame."""
        matrices = self.rotation.as_matrix()  # (n, 3, 3)
        return np.einsum("nij,nkj->nki", matrices, points) + self.translation[:, None, :]


@dataclass(frozen=True)
class _Edge:
    parent: str
    child: str
    stamps: NDArray[np.int64]  # strictly increasing
    translations: NDArray[np.float64]  # (n, 3)
    rotations: Rotation  # n
    static: bool

    def at(self, stamps_ns: NDArray[np.int64]) -> Rigid:
        """This edge at each time; a static edge holds at all times."""
        n = len(stamps_ns)
        if self.static:
            return _constant(self.rotations[-1], self.translations[-1], n)
        lo, hi = int(stamps_ns.min()), int(stamps_ns.max())
        if lo < self.stamps[0] or hi > self.stamps[-1]:
            bad = lo if lo < self.stamps[0] else hi
            raise OutsideBufferError(self.parent, self.child, int(self.stamps[0]),
                                     int(self.stamps[-1]), bad)
        if len(self.stamps) == 1:  # every time equals the one stamp
            return _constant(self.rotations[0], self.translations[0], n)
        t = stamps_ns.astype(np.float64)
        knots = self.stamps.astype(np.float64)
        translation = np.stack([np.interp(t, knots, self.translations[:, k]) for k in range(3)],
                               axis=1)
        return Rigid(self._slerp(t), translation)

    @functools.cached_property
    def _slerp(self) -> Slerp:
        # Built once per edge: a day's edge has tens of thousands of knots.
        return Slerp(self.stamps.astype(np.float64), self.rotations)


def _constant(rotation: Rotation, translation: NDArray[np.float64], n: int) -> Rigid:
    return Rigid(Rotation.from_quat(np.tile(rotation.as_quat(), (n, 1))),
                 np.tile(translation, (n, 1)))


class TransformBuffer:
    """The logged transforms of one source, queried at many times at once.

    Parameters
    ----------
    parent, child : array_like of str, shape (n,)
        Frame names of each logged transform (leading ``/`` removed).
    stamp_ns : array_like of int64, shape (n,)
        Header stamps, nanoseconds.
    translation : array_like of shape (n, 3), metres
    quaternion : array_like of shape (n, 4)
        Rotations as (x, y, z, w).
    is_static : array_like of bool, shape (n,)
        True for /tf_static transforms, which hold at all times.
    """

    def __init__(self, parent: ArrayLike, child: ArrayLike, stamp_ns: ArrayLike,
                 translation: ArrayLike, quaternion: ArrayLike, is_static: ArrayLike) -> None:
        parent = np.asarray(parent, dtype=object)
        child = np.asarray(child, dtype=object)
        stamp = np.asarray(stamp_ns, dtype=np.int64)
        translation = np.asarray(translation, dtype=np.float64).reshape(-1, 3)
        quaternion = np.asarray(quaternion, dtype=np.float64).reshape(-1, 4)
        static = np.asarray(is_static, dtype=bool)
        self._edges: dict[str, _Edge] = {}  # keyed by child: a tree has one parent per frame
        for key in sorted({(p, c) for p, c in zip(parent, child, strict=True)}):
            rows = np.flatnonzero((parent == key[0]) & (child == key[1]))
            rows = rows[np.argsort(stamp[rows], kind="stable")]
            # Keep the last of equal stamps so that Slerp sees strictly increasing knots.
            keep = np.append(stamp[rows][1:] != stamp[rows][:-1], True)
            rows = rows[keep]
            quats = quaternion[rows]
            norms = np.linalg.norm(quats, axis=1, keepdims=True)
            if not np.all(np.isfinite(quats)) or np.any(norms < 1e-9):
                continue  # a broken rotation makes the edge unusable, not the buffer
            self._edges[key[1]] = _Edge(key[0], key[1], stamp[rows], translation[rows],
                                        Rotation.from_quat(quats / norms),
                                        bool(static[rows].all()))

    def frames(self) -> set[str]:
        return set(self._edges) | {e.parent for e in self._edges.values()}

    def _chain(self, frame: str) -> list[_Edge]:
        """Edges from ``frame`` up to its root."""
        chain, seen = [], set()
        while frame in self._edges and frame not in seen:
            seen.add(frame)
            edge = self._edges[frame]
            chain.append(edge)
            frame = edge.parent
        return chain

    def _to_root(self, chain: list[_Edge], stamps_ns: NDArray[np.int64]) -> Rigid:
        total = _constant(Rotation.identity(), np.zeros(3), len(stamps_ns))
        for edge in chain:  # innermost first: total = edge ∘ total
            total = edge.at(stamps_ns).then(total)
        return total

    def lookup(self, target: str, source: str, stamps_ns: ArrayLike) -> Rigid:
        """The transform taking points in ``source`` to ``target`` at each time (ns, n >= 1)."""
        stamps = np.asarray(stamps_ns, dtype=np.int64)
        if stamps.ndim != 1 or len(stamps) == 0:
            raise TransformError(f"lookup needs a non-empty 1-d array of times, got shape "
                                 f"{stamps.shape}")
        source_chain, target_chain = self._chain(source), self._chain(target)
        source_frames = [source] + [e.parent for e in source_chain]
        target_frames = [target] + [e.parent for e in target_chain]
        common = next((f for f in source_frames if f in target_frames), None)
        if common is None:
            raise NoTransformPathError(target, source)
        source_to_common = self._to_root(source_chain[: source_frames.index(common)], stamps)
        target_to_common = self._to_root(target_chain[: target_frames.index(common)], stamps)
        return target_to_common.inverse().then(source_to_common)


def optical_to_body(camera_xyz: NDArray[np.float64]) -> NDArray[np.float64]:
    """Optical (x right, y down, z depth) to body (forward, left, up): ``[z, -x, -y]``."""
    return np.stack([camera_xyz[..., 2], -camera_xyz[..., 0], -camera_xyz[..., 1]], axis=-1)


def robot_camera_to_map(camera_xyz: ArrayLike, robot_xyz: ArrayLike, robot_quaternion: ArrayLike,
                        pan: ArrayLike, tilt: ArrayLike, camera_height_m: float
                        ) -> NDArray[np.float64]:
    """DESIGN §5's camera-to-map formula for sources without tf.

    ``map = Rz(yaw + pan) · Ry(pitch + tilt) · [cz, -cx, -cy] + (x, y, z + camera_height)``,
    with yaw and pitch from the robot's orientation and a positive tilt looking down.

    Parameters
    ----------
    camera_xyz : array_like of shape (n, k, 3)
        k joints per frame in the optical frame, metres.
    robot_xyz : array_like of shape (n, 3)
        Robot position in the map per frame, metres.
    robot_quaternion : array_like of shape (n, 4)
        Robot orientation (x, y, z, w) per frame.
    pan, tilt : array_like of shape (n,)
        Pan-tilt angles per frame, radians.
    camera_height_m : float

    Returns
    -------
    ndarray of shape (n, k, 3)
        Map-frame positions, metres.
    """
    camera = np.asarray(camera_xyz, dtype=np.float64)
    robot = np.asarray(robot_xyz, dtype=np.float64).reshape(-1, 3)
    yaw, pitch, _ = Rotation.from_quat(np.asarray(robot_quaternion, np.float64).reshape(-1, 4)
                                       ).as_euler("ZYX").T
    a = yaw + np.asarray(pan, np.float64)
    b = pitch + np.asarray(tilt, np.float64)
    rz = np.zeros((len(a), 3, 3))
    rz[:, 0, 0], rz[:, 0, 1], rz[:, 1, 0], rz[:, 1, 1], rz[:, 2, 2] = (
        np.cos(a), -np.sin(a), np.sin(a), np.cos(a), 1.0)
    ry = np.zeros((len(b), 3, 3))
    ry[:, 0, 0], ry[:, 0, 2], ry[:, 1, 1], ry[:, 2, 0], ry[:, 2, 2] = (
        np.cos(b), np.sin(b), 1.0, -np.sin(b), np.cos(b))
    body = optical_to_body(camera)
    offset = robot + np.array([0.0, 0.0, camera_height_m])
    return np.einsum("nij,njk,nmk->nmi", rz, ry, body) + offset[:, None, :]
