"""The room of a simulated CAD-120 video: a table, a static camera in front of it, the camera model.

Frames (metres unless said):

- *room*: x, y on the floor, z up; the table's centre is over the origin, its top at
  :data:`TABLE_TOP` m; the person stands on the +y side facing -y, the camera on the -y side
  looking +y. The video's global transform maps the camera into this frame, so it is the
  ``map`` every video of the set shares.
- *camera*: the dataset's (x right, y depth, z up) frame of the Kinect, the one the global
  transform acts on (in millimetres there). The skeleton file's OpenNI coordinates are its
  (x, z, y): x right, y up, z depth.

The camera model is the Kinect's as the dataset's code writes it (640x480, fields of view
``2 atan(1.1147 / 2)`` by ``2 atan(0.8336 / 2)``): a point (x, y, z) of the camera frame is
seen at column ``u = 320 + 640 x / (1.1147 y)`` and row ``v = 240 - 480 z / (0.8336 y)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

WIDTH, HEIGHT = 640, 480
X_FACTOR, Z_FACTOR = 1.1147, 0.8336
TABLE_TOP = 0.76
TABLE_HALF = (0.65, 0.40)  # half sizes along x and y, metres
TABLE_THICKNESS = 0.04
BACK_WALL_Y = 2.2
#: Free places on the table (room x, y), metres: 0-2 where objects start, 3-4 where they are
#: put, 5 the microwave's. The near-person half of the table, within reach.
SLOTS = np.array([[-0.30, 0.18], [0.0, 0.12], [0.28, 0.20], [-0.12, 0.26], [0.16, 0.30],
                  [0.42, 0.02]])


@dataclass(frozen=True)
class Camera:
    """A static camera: where it is in the room and which way it looks.

    Parameters
    ----------
    position : tuple of 3 float
        Room coordinates, metres.
    yaw : float
        Turn from +y towards -x (counter-clockwise seen from above), radians.
    tilt : float
        Downward pitch, radians (positive looks down).
    """

    position: tuple[float, float, float]
    yaw: float
    tilt: float

    @property
    def rotation(self) -> np.ndarray:
        """Room-from-camera rotation (3, 3): columns are the camera's x (right), y (depth) and
        z (up) axes in the room."""
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        ct, st = np.cos(self.tilt), np.sin(self.tilt)
        right = np.array([c, s, 0.0])
        ahead = np.array([-s, c, 0.0])
        forward = ct * ahead + np.array([0.0, 0.0, -st])
        up = st * ahead + np.array([0.0, 0.0, ct])
        return np.stack([right, forward, up], axis=1)

    def global_transform(self) -> np.ndarray:
        """The 4x4 matrix M with room_mm = M [x y z 1]^T for camera points in millimetres."""
        m = np.eye(4)
        m[:3, :3] = self.rotation
        m[:3, 3] = np.asarray(self.position) * 1000.0
        return m

    def to_camera(self, points: np.ndarray) -> np.ndarray:
        """Room points (..., 3) into the camera frame (..., 3), metres."""
        return (np.asarray(points) - np.asarray(self.position)) @ self.rotation

    def to_room(self, points: np.ndarray) -> np.ndarray:
        """Camera points (..., 3) into the room (..., 3), metres."""
        return np.asarray(points) @ self.rotation.T + np.asarray(self.position)


def draw_camera(rng: np.random.Generator) -> Camera:
    """A tripod camera on the far side of the table, a little off centre, tilted down at it."""
    position = (float(rng.uniform(-0.2, 0.2)), float(rng.uniform(-1.9, -1.7)),
                float(rng.uniform(1.1, 1.4)))
    # Tilted enough to see the table top, not so much that the head leaves the image.
    return Camera(position, yaw=float(rng.uniform(-0.08, 0.08)),
                  tilt=float(rng.uniform(0.12, 0.22)))


def project(points: np.ndarray) -> np.ndarray:
    """Camera points (..., 3) (x right, y depth, z up) to (u, v) pixels (..., 2); behind the
    camera gives non-finite values."""
    x, y, z = points[..., 0], points[..., 1], points[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = WIDTH / 2 + WIDTH * x / (X_FACTOR * y)
        v = HEIGHT / 2 - HEIGHT * z / (Z_FACTOR * y)
    return np.stack([u, v], axis=-1)


def pixel_rays() -> np.ndarray:
    """Camera-frame direction of every pixel at unit depth, shape (480, 640, 3): depth y = 1."""
    v, u = np.mgrid[0:HEIGHT, 0:WIDTH].astype(np.float64)
    x = (u - WIDTH / 2) * X_FACTOR / WIDTH
    z = (HEIGHT / 2 - v) * Z_FACTOR / HEIGHT
    return np.stack([x, np.ones_like(x), z], axis=-1)


def static_depth(camera: Camera) -> tuple[np.ndarray, np.ndarray]:
    """Depth along the optical axis (480, 640), metres (inf where nothing is hit), and what each
    pixel sees (0 nothing, 1 floor, 2 wall, 3 table) of the empty room: floor, back wall,
    table top and its front face, ray-cast per pixel."""
    rays = pixel_rays() @ camera.rotation.T  # room direction per unit of camera depth
    origin = np.asarray(camera.position)
    depth = np.full((HEIGHT, WIDTH), np.inf)
    kind = np.zeros((HEIGHT, WIDTH), np.uint8)

    def hit(axis: int, value: float, code: int, inside: tuple | None = None) -> None:
        with np.errstate(divide="ignore", invalid="ignore"):
            d = (value - origin[axis]) / rays[..., axis]
        point = origin + rays * d[..., None]
        ok = (d > 0) & np.isfinite(d) & (d < depth)
        if inside is not None:
            for ax, lo, hi in inside:
                ok &= (point[..., ax] >= lo) & (point[..., ax] <= hi)
        depth[ok] = d[ok]
        kind[ok] = code

    hx, hy = TABLE_HALF
    hit(2, 0.0, 1)
    hit(1, BACK_WALL_Y, 2)
    hit(2, TABLE_TOP, 3, ((0, -hx, hx), (1, -hy, hy)))
    hit(1, -hy, 3, ((0, -hx, hx), (2, TABLE_TOP - TABLE_THICKNESS, TABLE_TOP)))
    return depth, kind
