"""One RGB frame of the robot's camera, drawn with numpy and OpenCV (no pixels are read back).

The room is ray-cast once per camera pose (:func:`room_view`: every pixel's first box, in the
box's flat colour, shaded by how its face turns to the light and by distance); per frame the
room is scaled by the light of that moment (:func:`light_gain`) and each person is drawn over
it from their *true* joints as shaded limbs, a torso and a head (a face in front, hair behind:
:data:`HEAD_DISCS`), at the joints' depths, where nearer than the room (:func:`render_frame`).
Alongside the colours a frame carries which person and which body part each pixel shows, so
that 2D ground truth can say whether a joint is seen.

Pixel (u, v) has its centre at (u + 0.5, v + 0.5) in :meth:`CameraModel.project`'s
coordinates; images are (height, width) = (480, 640) for the default camera model.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from simulate.body import J
from simulate.geometry import CameraModel, CameraPose, ray_boxes
from simulate.world import World

#: Body-part codes of :attr:`Frame.part` (0: the room).
ROOM, HEAD, TORSO, LEFT_ARM, RIGHT_ARM, LEFT_HAND, RIGHT_HAND, LEFT_LEG, RIGHT_LEG = range(9)
#: Clothing roles of a person's palette (:func:`person_palette`).
SKIN, SHIRT, TROUSERS, SHOES, HAIR = range(5)
#: Limbs as (joint, joint, radius in metres, part, clothing role).
LIMBS = (
    ("neck", "head", 0.05, HEAD, SKIN),
    ("left_shoulder", "left_elbow", 0.05, LEFT_ARM, SHIRT),
    ("left_elbow", "left_hand", 0.04, LEFT_ARM, SHIRT),
    ("right_shoulder", "right_elbow", 0.05, RIGHT_ARM, SHIRT),
    ("right_elbow", "right_hand", 0.04, RIGHT_ARM, SHIRT),
    ("left_hip", "left_knee", 0.07, LEFT_LEG, TROUSERS),
    ("left_knee", "left_foot", 0.055, LEFT_LEG, TROUSERS),
    ("right_hip", "right_knee", 0.07, RIGHT_LEG, TROUSERS),
    ("right_knee", "right_foot", 0.055, RIGHT_LEG, TROUSERS),
)
#: Discs as (joint, radius in metres, part, clothing role, depth bias in metres): hands and
#: feet. The bias draws a disc over the limb it ends (whose mean depth may be nearer) while a
#: trunk in front still hides it.
DISCS = (
    ("left_hand", 0.05, LEFT_HAND, SKIN, 0.06),
    ("right_hand", 0.05, RIGHT_HAND, SKIN, 0.06),
    ("left_foot", 0.06, LEFT_LEG, SHOES, 0.04),
    ("right_foot", 0.06, RIGHT_LEG, SHOES, 0.04),
)
#: The head as two discs about the head joint, (forward, up offset in metres, radius, role):
#: hair over the back and the crown, the face in front. Seen from behind the hair hides the
#: face; from the front the face shows under a rim of hair; from the side the face is to one
#: side. That is how an image tells a person facing the camera from one facing away (whose
#: left is then on the image's left), which a depth tracker gets wrong.
HEAD_DISCS = ((-0.035, 0.02, 0.105, HAIR), (0.03, -0.01, 0.08, SKIN))
_HEAD_BIAS = 0.06
_HAIR_TONES = np.array([[25, 20, 18], [60, 40, 25], [110, 75, 40], [190, 160, 110],
                        [150, 150, 150]], np.float32)
TORSO_CORNERS = ("left_shoulder", "right_shoulder", "right_hip", "left_hip")
_SKIN_TONES = np.array([[236, 188, 160], [214, 160, 120], [170, 120, 85], [120, 80, 55],
                        [90, 60, 40]], np.float32)
# Where the light comes from (the ceiling, a little from the window side), a unit vector.
_LIGHT = np.array([0.35, -0.45, 0.82]) / np.linalg.norm([0.35, -0.45, 0.82])
_AMBIENT = 0.55  # share of the light that reaches every surface, whichever way it faces
_NEAR_Z = 0.2  # parts nearer the camera than this (metres) are not drawn


@dataclass(frozen=True)
class Room:
    """The empty room as one static camera sees it.

    Attributes
    ----------
    rgb : ndarray of uint8, shape (h, w, 3)
        Shaded colours at full light, RGB.
    depth : ndarray of float32, shape (h, w)
        Optical-frame depth of each pixel's surface, metres (inf: nothing).
    """

    rgb: np.ndarray
    depth: np.ndarray


@dataclass
class Frame:
    """A rendered frame.

    Attributes
    ----------
    rgb : ndarray of uint8, shape (h, w, 3)
        RGB colours.
    owner : ndarray of int16, shape (h, w)
        Index (into the people drawn) of the person each pixel shows, -1 for the room.
    part : ndarray of uint8, shape (h, w)
        Body part each pixel shows (``HEAD`` ... ``RIGHT_LEG``), ``ROOM`` for the room.
    """

    rgb: np.ndarray
    owner: np.ndarray
    part: np.ndarray


def pixel_rays(model: CameraModel) -> np.ndarray:
    """Optical-frame rays through every pixel centre, z = 1, shape (h, w, 3)."""
    u = (np.arange(model.width) + 0.5 - model.width / 2.0) / model.fx
    v = (np.arange(model.height) + 0.5 - model.height / 2.0) / model.fy
    uu, vv = np.meshgrid(u, v)
    return np.stack([uu, vv, np.ones_like(uu)], -1)


@lru_cache(maxsize=16)  # a robot-day revisits a few waypoints: each is cast once
def room_view(world: World, camera: CameraPose, model: CameraModel) -> Room:
    """Ray-cast the empty room from a static camera.

    Parameters
    ----------
    world : World
        Its boxes and their colours.
    camera : CameraPose
    model : CameraModel
        Intrinsics and image size.

    Returns
    -------
    Room
    """
    rays = pixel_rays(model).reshape(-1, 3)
    norm = np.linalg.norm(rays, axis=1)
    dirs = (rays / norm[:, None]) @ camera.rotation.T
    lo, hi = world.box_arrays()
    dist, box = ray_boxes(camera.origin, dirs, lo, hi)
    hit = box >= 0
    colours = np.array([b.rgb for b in world.boxes], np.float32)
    rgb = np.zeros((len(rays), 3), np.float32)
    # The face hit is the one the hit point lies on: the axis with the nearest box side.
    points = camera.origin + dirs[hit] * dist[hit, None]
    gaps = np.stack([np.abs(points - lo[box[hit]]), np.abs(points - hi[box[hit]])], 1)
    side, axis = np.unravel_index(np.argmin(gaps.reshape(len(points), 6), axis=1), (2, 3))
    normal = np.zeros((len(points), 3))
    normal[np.arange(len(points)), axis] = np.where(side == 0, -1.0, 1.0)
    lambert = np.maximum(normal @ _LIGHT, 0.0)
    # Nearer surfaces are lit a little more (the lamps hang over the middle of the room).
    falloff = 1.0 / (1.0 + 0.03 * dist[hit])
    shade = (_AMBIENT + (1 - _AMBIENT) * lambert) * falloff
    rgb[hit] = colours[box[hit]] * shade[:, None].astype(np.float32)
    depth = np.where(hit, dist / norm, np.inf).astype(np.float32)
    shape = (model.height, model.width)
    return Room(np.clip(rgb, 0, 255).astype(np.uint8).reshape(*shape, 3), depth.reshape(shape))


def light_gain(t_s: float | np.ndarray) -> float | np.ndarray:
    """Brightness of the room at a time, a factor about 1 (0.75 to 1.1).

    Daylight through the window rises and falls over the day (brightest at about 13:00); a
    slow drift of a few per cent on top stands for clouds and people passing the lamps.

    Parameters
    ----------
    t_s : float or ndarray
        Seconds after local midnight.
    """
    hours = np.asarray(t_s, dtype=float) / 3600.0
    daylight = np.clip(np.cos((hours - 13.0) / 12.0 * np.pi), 0.0, 1.0)
    drift = 0.03 * np.sin(2 * np.pi * hours * 7.3) + 0.02 * np.sin(2 * np.pi * hours * 31.0)
    return 0.8 + 0.25 * daylight + drift


def person_palette(rng: np.random.Generator) -> np.ndarray:
    """A person's colours (skin, shirt, trousers, shoes, hair), float32 RGB of shape (5, 3)."""
    skin = _SKIN_TONES[rng.integers(len(_SKIN_TONES))]
    # Clothes: any hue, rather saturated for shirts, dark for trousers and shoes.
    hsv = np.array([[[rng.integers(0, 180), rng.integers(90, 230), rng.integers(90, 230)],
                     [rng.integers(0, 180), rng.integers(30, 160), rng.integers(40, 120)]]],
                   np.uint8)
    shirt, trousers = cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB)[0].astype(np.float32)
    shoes = np.full(3, 35.0 + rng.integers(0, 30), np.float32)
    hair = _HAIR_TONES[rng.integers(len(_HAIR_TONES))]
    return np.stack([skin, shirt, trousers, shoes, hair])


def head_points(cam: np.ndarray) -> np.ndarray:
    """Centres of :data:`HEAD_DISCS` for optical-frame joints ``cam`` (15, 3): shape (2, 3).

    Forward is the shoulders' left-to-right line crossed with the trunk's up (a rotation keeps
    cross products, so this holds in any frame the joints are in).
    """
    left = cam[J["left_shoulder"]] - cam[J["right_shoulder"]]
    up = cam[J["neck"]] - cam[J["torso"]]
    forward = np.cross(left, up)
    forward /= max(float(np.linalg.norm(forward)), 1e-9)
    up = up / max(float(np.linalg.norm(up)), 1e-9)
    head = cam[J["head"]]
    return np.stack([head + f * forward + u * up for f, u, _, _ in HEAD_DISCS])


def _colour(base: tuple[float, float, float], shade: float) -> tuple[float, float, float]:
    r, g, b = base
    return min(r * shade, 255.0), min(g * shade, 255.0), min(b * shade, 255.0)


def _draw_person(frame: Frame, depth: np.ndarray, model: CameraModel, cam: np.ndarray,
                 palette: np.ndarray, gain: float, index: int) -> None:
    """Draw one person (optical-frame joints ``cam`` (15, 3), metres) into ``frame`` where
    nearer than ``depth`` (updated): parts far to near, each a dark rim with a lit core, the
    shading of a cylinder lit from above."""
    if cam[J["torso"], 2] < _NEAR_Z or not np.isfinite(cam).all():
        return
    cam = np.vstack([cam, head_points(cam)])  # rows 15, 16: the hair's and the face's centres
    uv = model.project(cam) - 0.5  # OpenCV draws at integer pixel centres
    z = cam[:, 2]
    reach = 0.15 * model.fx / max(float(z.min()), _NEAR_Z)
    x1, y1 = np.floor(uv.min(axis=0) - reach).astype(int)
    x2, y2 = np.ceil(uv.max(axis=0) + reach).astype(int) + 1
    x1, y1, x2, y2 = max(x1, 0), max(y1, 0), min(x2, model.width), min(y2, model.height)
    if x1 >= x2 or y1 >= y2:
        return
    # Drawn in the person's region only, shifted to its corner; fixed-point coordinates.
    shift = 4
    local = np.round((uv - [x1, y1]) * (1 << shift)).astype(np.int64)
    h, w = y2 - y1, x2 - x1
    layer_d = np.full((h, w), np.inf, np.float32)
    layer_c = np.zeros((h, w, 3), np.uint8)
    layer_p = np.zeros((h, w), np.uint8)
    lit = [tuple(float(c) for c in colour * gain) for colour in palette]
    parts = []
    for a, b, radius, part, role in LIMBS:
        parts.append((float(z[[J[a], J[b]]].mean()), "line", (J[a], J[b]), radius, part, role))
    for joint, radius, part, role, bias in DISCS:
        parts.append((float(z[J[joint]]) - bias, "disc", (J[joint],), radius, part, role))
    for k, (_, _, radius, role) in enumerate(HEAD_DISCS):
        row = len(J) + k
        parts.append((float(z[row]) - _HEAD_BIAS, "disc", (row,), radius, HEAD, role))
    corners = [J[n] for n in TORSO_CORNERS]
    parts.append((float(z[corners].mean()) + 0.02, "torso", tuple(corners), 0.0, TORSO, SHIRT))
    for d, kind, joints, radius, part, role in sorted(parts, key=lambda p: -p[0]):
        if min(float(z[j]) for j in joints) < _NEAR_Z:
            continue
        px = max(1, round(radius * model.fx / d))
        base = lit[role]
        for layer, value in ((layer_d, d), (layer_p, part), (layer_c, _colour(base, 0.7))):
            _shape(layer, kind, local, joints, px, value, shift)
        # The lit core: narrower, brighter, a little up (the light is overhead).
        core = local - [0, max(1, px // 3) << shift]
        _shape(layer_c, kind, core, joints, max(1, (2 * px) // 3), _colour(base, 1.0), shift)
    region = depth[y1:y2, x1:x2]
    nearer = layer_d < region
    # copyto with a mask: much cheaper than boolean indexing on these small regions.
    np.copyto(region, layer_d, where=nearer)
    np.copyto(frame.rgb[y1:y2, x1:x2], layer_c, where=nearer[..., None])
    np.copyto(frame.part[y1:y2, x1:x2], layer_p, where=nearer)
    np.copyto(frame.owner[y1:y2, x1:x2], np.int16(index), where=nearer)


def _shape(layer: np.ndarray, kind: str, pts: np.ndarray, joints: tuple[int, ...], px: int,
           value: float | int | tuple[float, float, float], shift: int) -> None:
    """One part into one layer: a thick line, a disc or a filled polygon."""
    colour = value if isinstance(value, tuple) else (float(value),) * 3
    if kind == "line":
        p, q = (tuple(int(c) for c in pts[j]) for j in joints)
        cv2.line(layer, p, q, colour, thickness=2 * px, lineType=cv2.LINE_8, shift=shift)
    elif kind == "disc":
        centre = tuple(int(c) for c in pts[joints[0]])
        cv2.circle(layer, centre, px << shift, colour, thickness=-1, shift=shift)
    else:
        poly = pts[list(joints)].astype(np.int32)
        cv2.fillConvexPoly(layer, poly, colour, shift=shift)


def render_frame(room: Room, camera: CameraPose, model: CameraModel, people: np.ndarray,
                 palettes: np.ndarray, gain: float) -> Frame:
    """Render one frame: the room in the light of the moment, people over it.

    Parameters
    ----------
    room : Room
        :func:`room_view` of ``camera``.
    camera : CameraPose
    model : CameraModel
    people : ndarray of shape (p, 15, 3)
        True map positions of everyone in the room, metres (``JOINT_NAMES`` order).
    palettes : ndarray of float32, shape (p, 5, 3)
        Their colours (:func:`person_palette`).
    gain : float
        Light level (:func:`light_gain`).

    Returns
    -------
    Frame
        ``owner`` indexes ``people``.
    """
    rgb = cv2.convertScaleAbs(room.rgb, alpha=float(gain))
    shape = room.depth.shape
    frame = Frame(rgb, np.full(shape, -1, np.int16), np.zeros(shape, np.uint8))
    if len(people) == 0:
        return frame
    depth = room.depth.copy()
    cams = camera.to_camera(people)
    # Far to near, so that a nearer person's parts win over a farther one's.
    for i in np.argsort(-cams[:, J["torso"], 2], kind="stable"):
        _draw_person(frame, depth, model, cams[i], palettes[i], gain, int(i))
    return frame


def encode_jpeg(rgb: np.ndarray, quality: int = 85) -> bytes:
    """An RGB image as JPEG bytes (OpenCV's encoder, which expects BGR)."""
    ok, buf = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR),
                           [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        raise ValueError(f"OpenCV could not encode an image of shape {rgb.shape!r} as JPEG")
    return buf.tobytes()
