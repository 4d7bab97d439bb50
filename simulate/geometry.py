"""Small vectorised geometry: rotations, quaternions, the camera model, ray-box casting.

Conventions (DESIGN §5): the map frame is x east, y north, z up (metres). The camera's optical
frame is x right, y down, z forward (depth). ``p = [cz, -cx, -cy]`` turns optical coordinates
into the camera *link* frame (forward, left, up), and the camera link is rotated from the map by
``Rz(yaw + pan) @ Ry(tilt)`` (a positive tilt looks down), at 1.66 m above the robot's base.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Height of the camera above the floor, metres (the Xtion on the robot's pan-tilt head).
CAMERA_HEIGHT = 1.66

#: Rotation of the optical frame in the camera link frame: p_link = OPTICAL_TO_LINK @ p_optical.
OPTICAL_TO_LINK = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])

#: The same rotation as a quaternion (x, y, z, w): the standard ROS optical rotation.
OPTICAL_QUATERNION = (-0.5, 0.5, -0.5, 0.5)

_RAY_CHUNK = 4096


def rot_z(angle: np.ndarray | float) -> np.ndarray:
    """Rotation matrices about z.

    Parameters
    ----------
    angle : float or array of shape (n,)
        Radians.

    Returns
    -------
    ndarray of shape (3, 3) or (n, 3, 3)
    """
    a = np.asarray(angle, dtype=float)
    c, s = np.cos(a), np.sin(a)
    z, o = np.zeros_like(a), np.ones_like(a)
    rows = (np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1))
    return np.stack(rows, -2)


def rot_y(angle: np.ndarray | float) -> np.ndarray:
    """Rotation matrices about y; a positive angle turns +x towards -z (looks down).

    Parameters
    ----------
    angle : float or array of shape (n,)
        Radians.

    Returns
    -------
    ndarray of shape (3, 3) or (n, 3, 3)
    """
    a = np.asarray(angle, dtype=float)
    c, s = np.cos(a), np.sin(a)
    z, o = np.zeros_like(a), np.ones_like(a)
    rows = (np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1))
    return np.stack(rows, -2)


def quat_z(angle: np.ndarray | float) -> np.ndarray:
    """Quaternions (x, y, z, w) of rotations about z, shape (..., 4)."""
    a = np.asarray(angle, dtype=float) / 2.0
    z = np.zeros_like(a)
    return np.stack([z, z, np.sin(a), np.cos(a)], -1)


def quat_y(angle: np.ndarray | float) -> np.ndarray:
    """Quaternions (x, y, z, w) of rotations about y, shape (..., 4)."""
    a = np.asarray(angle, dtype=float) / 2.0
    z = np.zeros_like(a)
    return np.stack([z, np.sin(a), z, np.cos(a)], -1)


@dataclass(frozen=True)
class CameraPose:
    """Where a static camera is and where it looks, in the map frame.

    Parameters
    ----------
    x, y : float
        Robot base position, metres.
    yaw : float
        Robot heading, radians (0 = east, counter-clockwise).
    pan, tilt : float
        Pan-tilt angles, radians (a positive tilt looks down).
    """

    x: float
    y: float
    yaw: float
    pan: float
    tilt: float

    @property
    def rotation(self) -> np.ndarray:
        """Map-from-optical rotation, shape (3, 3): map = R @ p_optical + origin."""
        return rot_z(self.yaw + self.pan) @ rot_y(self.tilt) @ OPTICAL_TO_LINK

    @property
    def origin(self) -> np.ndarray:
        """Camera origin in the map, shape (3,), metres."""
        return np.array([self.x, self.y, CAMERA_HEIGHT])

    def to_camera(self, points: np.ndarray) -> np.ndarray:
        """Map points into the optical frame.

        Parameters
        ----------
        points : ndarray of shape (..., 3)
            Map coordinates, metres.

        Returns
        -------
        ndarray of shape (..., 3)
            Optical coordinates (x right, y down, z depth), metres.
        """
        return (points - self.origin) @ self.rotation

    def to_map(self, points: np.ndarray) -> np.ndarray:
        """Optical-frame points into the map, shape (..., 3), metres."""
        return points @ self.rotation.T + self.origin


@dataclass(frozen=True)
class CameraModel:
    """An Xtion-like depth camera: field of view, range, image size and depth noise.

    Parameters
    ----------
    h_fov, v_fov : float
        Full horizontal and vertical field of view, radians.
    min_range, max_range : float
        Depth range the tracker works in, metres.
    width, height : int
        Image size in pixels (for the 2D joint coordinates of Leeds folders).
    """

    h_fov: float = np.deg2rad(58.0)
    v_fov: float = np.deg2rad(45.0)
    min_range: float = 0.5
    max_range: float = 4.5
    width: int = 640
    height: int = 480

    @property
    def fx(self) -> float:
        """Focal length in pixels along x."""
        return (self.width / 2.0) / np.tan(self.h_fov / 2.0)

    @property
    def fy(self) -> float:
        """Focal length in pixels along y."""
        return (self.height / 2.0) / np.tan(self.v_fov / 2.0)

    def in_view(self, cam: np.ndarray) -> np.ndarray:
        """Whether optical-frame points are inside the frustum and depth range.

        Parameters
        ----------
        cam : ndarray of shape (..., 3)

        Returns
        -------
        ndarray of bool, shape (...)
        """
        z = cam[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            ok_x = np.abs(cam[..., 0]) <= z * np.tan(self.h_fov / 2.0)
            ok_y = np.abs(cam[..., 1]) <= z * np.tan(self.v_fov / 2.0)
        return (z >= self.min_range) & (z <= self.max_range) & ok_x & ok_y

    def project(self, cam: np.ndarray) -> np.ndarray:
        """Pixel coordinates (u, v) of optical-frame points, shape (..., 2)."""
        z = np.maximum(cam[..., 2], 1e-6)
        u = self.fx * cam[..., 0] / z + self.width / 2.0
        v = self.fy * cam[..., 1] / z + self.height / 2.0
        return np.stack([u, v], -1)

    @staticmethod
    def depth_sigma(z: np.ndarray) -> np.ndarray:
        """Standard deviation of a depth reading, metres (Nguyen et al. 2012, Kinect-like).

        Parameters
        ----------
        z : ndarray
            Depth, metres.
        """
        return 0.0012 + 0.0019 * (np.asarray(z) - 0.4) ** 2


def ray_boxes(
    origin: np.ndarray, directions: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """First hit of rays against axis-aligned boxes (slab method).

    Parameters
    ----------
    origin : ndarray of shape (3,)
        Common origin of the rays, map frame.
    directions : ndarray of shape (n, 3)
        Unit ray directions.
    lo, hi : ndarray of shape (b, 3)
        Box corners.

    Returns
    -------
    distance : ndarray of shape (n,)
        Distance to the first hit, ``inf`` where nothing is hit.
    box : ndarray of int, shape (n,)
        Index of the box hit, -1 where nothing is hit.
    """
    n = len(directions)
    dist = np.full(n, np.inf)
    box = np.full(n, -1)
    # A zero direction component would give 0 * inf = NaN; a tiny one gives the same answer.
    d = np.where(np.abs(directions) < 1e-12, 1e-12, directions)
    inv = 1.0 / d
    for start in range(0, n, _RAY_CHUNK):  # chunks keep the (rays, boxes) arrays in cache
        sl = slice(start, start + _RAY_CHUNK)
        t_near = np.full((len(inv[sl]), len(lo)), -np.inf)
        t_far = np.full_like(t_near, np.inf)
        for axis in range(3):
            t0 = (lo[None, :, axis] - origin[axis]) * inv[sl, axis, None]
            t1 = (hi[None, :, axis] - origin[axis]) * inv[sl, axis, None]
            np.maximum(t_near, np.minimum(t0, t1), out=t_near)
            np.minimum(t_far, np.maximum(t0, t1), out=t_far)
        hit = (t_far >= t_near) & (t_far > 1e-6)
        # A ray starting inside a box hits that box's far side.
        t_enter = np.where(hit, np.where(t_near > 1e-6, t_near, t_far), np.inf)
        k = np.argmin(t_enter, axis=1)
        dk = t_enter[np.arange(len(k)), k]
        dist[sl] = dk
        box[sl] = np.where(np.isfinite(dk), k, -1)
    return dist, box


def segment_hits_boxes(
    start: np.ndarray, end: np.ndarray, lo: np.ndarray, hi: np.ndarray, margin: float = 0.05
) -> np.ndarray:
    """Whether segments cross any of the boxes before reaching their end (occlusion test).

    Parameters
    ----------
    start : ndarray of shape (3,)
        Common start (the camera), map frame.
    end : ndarray of shape (n, 3)
        Segment ends (the joints).
    lo, hi : ndarray of shape (b, 3)
        Occluding boxes.
    margin : float
        Hits closer than this to the end do not count, metres (a hand resting on a counter
        is not hidden by it).

    Returns
    -------
    ndarray of bool, shape (n,)
    """
    if len(lo) == 0 or len(end) == 0:
        return np.zeros(len(end), dtype=bool)
    d = end - start
    length = np.linalg.norm(d, axis=1)
    dist, _ = ray_boxes(start, d / length[:, None], lo, hi)
    return dist < length - margin
