"""One frame of a simulated CAD-120 video as the Kinect saw it: an 8-bit depth image, flat-colour
RGB, and each object's box.

The empty room's depth is ray-cast once per video (:func:`simulate.cad120_scene.static_depth`);
per frame the person is drawn over it as thick limbs and a torso at their joints' depths
(far to near), and each object as the rectangle its box projects to, at the depth of its centre
(a flat stand-in: the box's pixels then all carry the centre's depth, which is what the dataset's
readers recover, the centroid of the box's nearest large cluster), over the room behind and
below it. Otherwise what is nearer wins per pixel. Depth images hold 20 m in 255 steps (0: no
reading); RGB colours say what a pixel sees.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from simulate.body import J
from simulate.cad120_scene import HEIGHT, WIDTH, X_FACTOR, Z_FACTOR, Camera, project

MM_PER_STEP = 20_000.0 / 255.0
FAR_READING_M = 8.0  # the Kinect gives no depth beyond this
NOTHING, FLOOR, WALL, TABLE, PERSON, FIRST_OBJECT = 0, 1, 2, 3, 4, 5
_LIMBS = (("neck", "head", 0.06), ("left_shoulder", "left_elbow", 0.05),
          ("left_elbow", "left_hand", 0.04), ("right_shoulder", "right_elbow", 0.05),
          ("right_elbow", "right_hand", 0.04), ("left_hip", "left_knee", 0.07),
          ("left_knee", "left_foot", 0.05), ("right_hip", "right_knee", 0.07),
          ("right_knee", "right_foot", 0.05))
_TORSO = ("left_shoulder", "right_shoulder", "right_hip", "left_hip")
# RGB colours by what a pixel sees; objects from FIRST_OBJECT on.
PALETTE = np.array([[0, 0, 0], [90, 110, 120], [200, 215, 225], [40, 80, 140], [150, 90, 60],
                    [60, 60, 220], [60, 200, 60], [220, 160, 40], [40, 200, 220],
                    [200, 60, 200], [230, 230, 230]], np.uint8)


@dataclass
class Frame:
    """A rendered frame.

    Attributes
    ----------
    depth : ndarray of uint8, shape (480, 640)
        255 = 20 m, 0 = no reading.
    rgb : ndarray of uint8, shape (480, 640)
        What each pixel sees, an index into a palette (:data:`PALETTE`, objects from
        ``FIRST_OBJECT``).
    boxes : ndarray of int64, shape (k, 4)
        Each object's ``x1, y1, x2, y2`` (inclusive pixels; may reach outside the image).
    visible : ndarray of float, shape (k,)
        Share of each box's pixels that show its object (0 where the box leaves the image).
    level : ndarray of int64, shape (k,)
        The 8-bit depth step each object is drawn at (0: too near or too far to be drawn).
    """

    depth: np.ndarray
    rgb: np.ndarray
    boxes: np.ndarray
    visible: np.ndarray
    level: np.ndarray


def object_boxes(camera: Camera, centres: np.ndarray, sizes: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Image boxes (k, 4) of objects with centres (k, 3) (room, metres) and sizes (k, 3)
    (width, depth, height): the rectangle the box spans seen from the camera, about the
    centre's pixel; and each centre's camera depth (k,), metres."""
    cam = camera.to_camera(centres)
    uv = project(cam)
    d = cam[:, 1]
    tilt = camera.tilt
    half_w = sizes[:, 0] / 2
    half_h = (sizes[:, 2] * np.cos(tilt) + sizes[:, 1] * np.sin(tilt)) / 2
    with np.errstate(divide="ignore", invalid="ignore"):
        du = half_w * WIDTH / (X_FACTOR * d)
        dv = half_h * HEIGHT / (Z_FACTOR * d)
    box = np.stack([uv[:, 0] - du, uv[:, 1] - dv, uv[:, 0] + du, uv[:, 1] + dv], -1)
    box = np.where(np.isfinite(box) & (d[:, None] > 0.1), np.round(box), -10_000)
    return np.clip(box, -10_000, 10_000).astype(np.int64), d


def _draw_person(depth: np.ndarray, kind: np.ndarray, camera: Camera, joints: np.ndarray
                 ) -> tuple[int, int, int, int] | None:
    """Limbs and torso at their depths over ``depth`` (metres) where nearer; returns the
    region drawn in (x1, y1, x2, y2, exclusive ends), None when nothing is."""
    cam = camera.to_camera(joints)
    if np.any(cam[:, 1] < 0.3):
        return None  # too near to draw (never in a simulated video)
    uv = project(cam)
    parts = []
    for a, b, radius in _LIMBS:
        parts.append((float(cam[[J[a], J[b]], 1].mean()), "limb", (J[a], J[b]), radius))
    parts.append((float(cam[[J[n] for n in _TORSO], 1].mean()), "torso", None, 0.0))
    parts.append((float(cam[J["head"], 1]), "head", None, 0.1))
    margin = int(0.1 * WIDTH / (X_FACTOR * float(cam[:, 1].min()))) + 2
    x1, y1 = np.floor(uv.min(axis=0)).astype(int) - margin
    x2, y2 = np.ceil(uv.max(axis=0)).astype(int) + margin
    x1, y1, x2, y2 = max(x1, 0), max(y1, 0), min(x2, WIDTH), min(y2, HEIGHT)
    if x1 >= x2 or y1 >= y2:
        return None
    # Drawn in the person's region only, shifted to its corner.
    layer = np.full((y2 - y1, x2 - x1), np.inf, np.float32)
    local = uv - [x1, y1]
    for d, what, pair, radius in sorted(parts, key=lambda p: -p[0]):
        px = max(1, round(radius * WIDTH / (X_FACTOR * d)))
        if what == "limb":
            p, q = (tuple(round(float(c)) for c in local[j]) for j in pair)
            cv2.line(layer, p, q, float(d), thickness=2 * px, lineType=cv2.LINE_8)
        elif what == "torso":
            poly = np.round(local[[J[n] for n in _TORSO]]).astype(np.int32)
            cv2.fillConvexPoly(layer, poly, float(d))
        else:
            centre = tuple(round(float(c)) for c in local[J["head"]])
            cv2.circle(layer, centre, px, float(d), thickness=-1)
    region = depth[y1:y2, x1:x2]
    nearer = layer < region
    region[nearer] = layer[nearer]
    kind[y1:y2, x1:x2][nearer] = PERSON
    return x1, y1, x2, y2


def depth_levels(depth: np.ndarray) -> np.ndarray:
    """Depth (metres, inf: nothing) as the 8-bit steps of a depth image (0: no reading)."""
    with np.errstate(invalid="ignore"):
        steps = np.round(depth * (1000.0 / MM_PER_STEP))
    reading = np.isfinite(depth) & (depth < FAR_READING_M) & (steps >= 1)
    return np.where(reading, np.minimum(steps, 255), 0).astype(np.uint8)


def render(camera: Camera, room_depth: np.ndarray, room_levels: np.ndarray,
           room_kind: np.ndarray, joints: np.ndarray, centres: np.ndarray, sizes: np.ndarray
           ) -> Frame:
    """Render one frame; only the person's region and the objects' boxes are recomputed.

    Parameters
    ----------
    camera : Camera
    room_depth, room_levels, room_kind : ndarray of shape (480, 640)
        The empty room's camera depth (float32 metres, inf: nothing), its 8-bit steps
        (:func:`depth_levels`) and what each pixel is (codes above).
    joints : ndarray of shape (15, 3)
        Room frame, metres, ``JOINT_NAMES`` order.
    centres, sizes : ndarray of shape (k, 3)
        Objects' box centres (room, metres) and sizes (width, depth, height).

    Returns
    -------
    Frame
        ``rgb`` holds the codes of what each pixel sees (object i: ``FIRST_OBJECT + i``), an
        index image for a palette.
    """
    depth = room_depth.copy()
    kind = room_kind.copy()
    image = room_levels.copy()
    regions = []
    person = _draw_person(depth, kind, camera, joints)
    if person is not None:
        regions.append(person)
    boxes, d = object_boxes(camera, centres, sizes)
    level = np.where((d > 0.3) & (d < FAR_READING_M), np.round(d * 1000 / MM_PER_STEP), 0)
    level = level.astype(np.int64)
    for i in np.argsort(-d):
        if level[i] == 0:
            continue
        x1, y1, x2, y2 = (int(v) for v in boxes[i])
        xa, ya, xb, yb = max(x1, 0), max(y1, 0), min(x2 + 1, WIDTH), min(y2 + 1, HEIGHT)
        if xa >= xb or ya >= yb:
            continue
        region = depth[ya:yb, xa:xb]
        # An object hides the room behind and below it (its box is its silhouette); only the
        # person and nearer objects hide it.
        nearer = (kind[ya:yb, xa:xb] < PERSON) | (region > d[i])
        region[nearer] = d[i]
        kind[ya:yb, xa:xb][nearer] = FIRST_OBJECT + i
        regions.append((xa, ya, xb, yb))
    for xa, ya, xb, yb in regions:
        image[ya:yb, xa:xb] = depth_levels(depth[ya:yb, xa:xb])
    visible = np.zeros(len(boxes))
    for i, (x1, y1, x2, y2) in enumerate(boxes.tolist()):
        inside = x1 >= 0 and y1 >= 0 and x2 < WIDTH and y2 < HEIGHT and x1 <= x2 and y1 <= y2
        if inside and level[i]:
            area = (x2 - x1 + 1) * (y2 - y1 + 1)
            visible[i] = np.count_nonzero(kind[y1:y2 + 1, x1:x2 + 1] == FIRST_OBJECT + i) / area
    return Frame(image, kind, boxes, visible, level)

