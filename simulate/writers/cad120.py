"""A simulated CAD-120 set (the Cornell activities dataset) in the dataset's own on-disk layout.

::

    <out>/Subject<N>_annotations/<activity>/activityLabel.txt   id,activity,subject,k:type,...,
                                           /labeling.txt        id,start,end,sub-activity,aff...
                                           /<id>.txt            skeleton, END last
                                           /<id>_obj<k>.txt     object k's boxes
                                           /<id>_globalTransform.txt
    <out>/Subject<N>_rgbd_images/<activity>/<id>/RGB_<f>.png, Depth_<f>.png   f from 1
    <out>/ground_truth/...                 (:mod:`simulate.writers.cad120_truth`)

Skeleton lines are ``f,`` then 11 joints as a 3x3 orientation (row order), its confidence, a
position and its confidence, then 4 joints as a position and its confidence, 171 values and a
trailing comma, millimetres in OpenNI's frame (x right, y up, z depth: the camera frame's
(x, z, y)). Orientations are orthonormal: y along the limb (to the next joint out, or up the
spine), x the body's left-to-right made orthogonal to it. A few joints drop out (confidence 0,
the position still written, as the tracker writes its last guess). Object lines are
``f,k,x1,y1,x2,y2,t1,...,t6,``: the box, then the affine transform of the box to the previous
frame's (``1,0,dx,0,1,dy``); as in the dataset, a few frames have an empty box ``0,0,0,0``
(tracking lost) or one out of the image. Every frame has its depth and RGB image, 640x480
(:mod:`simulate.cad120_render`), PNG-compressed at a low level: flat regions keep them small.
The same seed and options give the same bytes.
"""

from __future__ import annotations

import logging
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ingest.msgs.definitions import JOINT_NAMES
from simulate.cad120_motion import FRAME_RATE_HZ, Video, act
from simulate.cad120_render import FIRST_OBJECT, PALETTE, depth_levels, render
from simulate.cad120_scene import Camera, draw_camera, static_depth
from simulate.cad120_script import ACTIVITIES, OBJECT_SIZES, Script, affordances, draw_script
from simulate.cad120_set import SUBJECTS, PlannedVideo, plan_videos, stream
from simulate.png import grey_png, palette_png
from simulate.tracker_noise import draw_jitter, frame_correlation
from simulate.writers.cad120_truth import Cad120Truth

logger = logging.getLogger(__name__)

#: The dataset's joint order on a skeleton line (the first 11 carry an orientation).
CAD_JOINTS = ("head", "neck", "torso", "left_shoulder", "left_elbow", "right_shoulder",
              "right_elbow", "left_hip", "left_knee", "right_hip", "right_knee",
              "left_hand", "right_hand", "left_foot", "right_foot")
_ORIENTED = 11
# The joint each oriented joint's y axis points to (the spine's joints point up it).
_AXIS_TO = {"head": ("neck", "head"), "neck": ("torso", "neck"), "torso": ("torso", "neck"),
            "left_shoulder": ("left_shoulder", "left_elbow"),
            "left_elbow": ("left_elbow", "left_hand"),
            "right_shoulder": ("right_shoulder", "right_elbow"),
            "right_elbow": ("right_elbow", "right_hand"),
            "left_hip": ("left_hip", "left_knee"), "left_knee": ("left_knee", "left_foot"),
            "right_hip": ("right_hip", "right_knee"), "right_knee": ("right_knee", "right_foot")}
_TYPE_COLOUR = {t: FIRST_OBJECT + i % (len(PALETTE) - FIRST_OBJECT)
                for i, t in enumerate(OBJECT_SIZES)}


@dataclass(frozen=True)
class Cad120Options:
    """What set to write.

    Parameters
    ----------
    videos_per_activity : int
        Videos of each activity per subject (the dataset has about 3).
    subjects : tuple of str
        A subset of :data:`simulate.cad120_set.SUBJECTS` (tests use fewer).
    activities : tuple of str
        A subset of :data:`simulate.cad120_script.ACTIVITIES`.
    png_compression : int
        zlib level of the PNG images, 0-9 (3: fast, and flat images stay small).
    time_scale : float
        Factor on every sub-activity's duration (tests write short videos with it).
    """

    videos_per_activity: int = 3
    subjects: tuple[str, ...] = SUBJECTS
    activities: tuple[str, ...] = ACTIVITIES
    png_compression: int = 3
    time_scale: float = 1.0


@dataclass
class Cad120Written:
    """What :func:`write_cad120` wrote: paths relative to ``out`` (images counted, not listed)
    and the counts of the summary."""

    files: list[str] = field(default_factory=list)
    images: int = 0
    counts: dict = field(default_factory=dict)


def _orientations(cam: np.ndarray) -> np.ndarray:
    """Rotation matrices (n, 11, 3, 3) of the oriented joints, OpenNI frame, from OpenNI joint
    positions (n, 15, 3) in ``CAD_JOINTS`` order: columns x (body left to right made orthogonal
    to y), y (along the limb), z = x cross y."""
    idx = {name: i for i, name in enumerate(CAD_JOINTS)}
    a = np.array([idx[_AXIS_TO[n][0]] for n in CAD_JOINTS[:_ORIENTED]])
    b = np.array([idx[_AXIS_TO[n][1]] for n in CAD_JOINTS[:_ORIENTED]])
    y = cam[:, b] - cam[:, a]
    y /= np.maximum(np.linalg.norm(y, axis=-1, keepdims=True), 1e-9)
    across = cam[:, idx["right_shoulder"]] - cam[:, idx["left_shoulder"]]
    x = across[:, None, :] - np.sum(across[:, None, :] * y, -1, keepdims=True) * y
    norm = np.linalg.norm(x, axis=-1, keepdims=True)
    # A limb along the shoulders (never held for long): any axis orthogonal to it.
    fallback = np.cross(y, [0.0, 0.0, 1.0])
    x = np.where(norm > 1e-6, x / np.maximum(norm, 1e-12), fallback)
    x /= np.linalg.norm(x, axis=-1, keepdims=True)
    z = np.cross(x, y)
    return np.stack([x, y, z], axis=-1)


def skeleton_text(openni_mm: np.ndarray, confidence: np.ndarray) -> str:
    """A skeleton file from OpenNI positions (n, 15, 3), millimetres, and confidences (n, 15),
    both in ``CAD_JOINTS`` order."""
    rot = _orientations(openni_mm).reshape(len(openni_mm), _ORIENTED, 9)
    lines = []
    for f in range(len(openni_mm)):
        values = [str(f + 1)]
        for j in range(_ORIENTED):
            c = f"{confidence[f, j]:.0f}"
            values += [f"{v:.4f}" for v in rot[f, j]]
            values += [c, *(f"{v:.2f}" for v in openni_mm[f, j]), c]
        for j in range(_ORIENTED, len(CAD_JOINTS)):
            values += [*(f"{v:.2f}" for v in openni_mm[f, j]), f"{confidence[f, j]:.0f}"]
        lines.append(",".join(values) + ",")
    return "\n".join(lines) + "\nEND\n"


def _box_faults(n: int, rng: np.random.Generator) -> np.ndarray:
    """Per frame (n,): 0 the true box, 1 an empty box (tracking lost), 2 a box out of the
    image. Short runs, as the dataset's tracker loses and misplaces boxes now and then."""
    fault = np.zeros(n, np.int64)
    for code, chance, longest in ((1, 0.6, 6), (2, 0.25, 3)):
        if rng.random() < chance and n > 20:
            start = int(rng.integers(1, n - longest))
            fault[start:start + int(rng.integers(1, longest + 1))] = code
    return fault


def objects_text(k: int, boxes: np.ndarray) -> str:
    """Object k's file from its written boxes (n, 4): per line the box and the shift of its
    centre to the previous frame's box, as an affine ``1,0,dx,0,1,dy``."""
    centre = (boxes[:, :2] + boxes[:, 2:]) / 2.0
    shift = np.zeros_like(centre)
    shift[1:] = centre[:-1] - centre[1:]
    lines = [f"{f + 1},{k},{x1},{y1},{x2},{y2},1,0,{dx:.1f},0,1,{dy:.1f},"
             for f, ((x1, y1, x2, y2), (dx, dy)) in enumerate(zip(boxes.tolist(),
                                                                 shift.tolist(), strict=True))]
    return "\n".join(lines) + "\n"


def _matrix_text(m: np.ndarray) -> str:
    return "\n".join(",".join(f"{v:.6f}" for v in row) for row in m) + "\n"


def _write_images(folder: Path, camera: Camera, video: Video, sizes: np.ndarray,
                  colours: np.ndarray, level: int) -> tuple[np.ndarray, np.ndarray]:
    """Every frame's Depth and RGB image; the true boxes (k, n, 4) and shares visible (k, n).
    ``colours`` (k,) are the objects' rows of :data:`PALETTE`."""
    folder.mkdir(parents=True, exist_ok=True)
    room_depth, room_kind = static_depth(camera)
    room_depth = room_depth.astype(np.float32)
    room_steps = depth_levels(room_depth)
    palette = np.concatenate([PALETTE[:FIRST_OBJECT], PALETTE[colours]])
    n, k = len(video.joints), len(sizes)
    boxes = np.zeros((k, n, 4), np.int64)
    visible = np.zeros((k, n))
    for f in range(n):
        frame = render(camera, room_depth, room_steps, room_kind, video.joints[f],
                       video.objects[:, f], sizes)
        boxes[:, f], visible[:, f] = frame.boxes, frame.visible
        (folder / f"Depth_{f + 1}.png").write_bytes(grey_png(frame.depth, level))
        (folder / f"RGB_{f + 1}.png").write_bytes(palette_png(frame.rgb, palette, level))
    return boxes, visible


# Hands are small, quick blobs next to the objects they hold: NITE's hands wander further from
# the true hand than its trunk joints do (elbows in between).
_JOINT_NOISE = np.array([{"left_hand": 2.0, "right_hand": 2.0, "left_elbow": 1.4,
                          "right_elbow": 1.4}.get(name, 1.0) for name in JOINT_NAMES])


def _write_video(out: Path, planned: PlannedVideo, seed: int, options: Cad120Options,
                 truth: Cad120Truth) -> tuple[Script, Video, list[str]]:
    """One video's skeleton, object, transform and image files; its rows of ground truth."""
    rng = stream(seed, *planned.key)
    script = draw_script(planned.activity, rng)
    camera = draw_camera(rng)
    video = act(script, planned.subject, rng, options.time_scale)
    folder = out / f"{planned.subject.name}_annotations" / planned.activity
    folder.mkdir(parents=True, exist_ok=True)
    vid = planned.video
    n = len(video.joints)
    confidence = np.ones((n, len(CAD_JOINTS)))
    drops = rng.random(n) < 0.02
    confidence[drops, rng.integers(0, len(CAD_JOINTS), int(drops.sum()))] = 0.0
    by_name = confidence[:, [CAD_JOINTS.index(name) for name in JOINT_NAMES]]
    # The dataset's skeletons are NITE's, fitted to the depth image: they carry its noise.
    true_cam = camera.to_camera(video.joints)  # x right, y depth, z up, metres
    jitter = draw_jitter(true_cam[..., 1], by_name, frame_correlation(1 / FRAME_RATE_HZ), rng,
                         joint_scale=_JOINT_NOISE)
    cam = jitter.apply(true_cam, depth_axis=1)
    order = [JOINT_NAMES.index(name) for name in CAD_JOINTS]
    openni = cam[:, order][..., [0, 2, 1]] * 1000.0
    (folder / f"{vid}.txt").write_text(skeleton_text(openni, confidence))
    (folder / f"{vid}_globalTransform.txt").write_text(_matrix_text(camera.global_transform()))
    sizes = np.array([OBJECT_SIZES[o] for o in script.objects])
    colours = np.array([_TYPE_COLOUR[o] for o in script.objects])
    images = out / f"{planned.subject.name}_rgbd_images" / planned.activity / vid
    boxes, visible = _write_images(images, camera, video, sizes, colours,
                                   options.png_compression)
    written = np.zeros_like(boxes)
    box_ok = np.zeros(boxes.shape[:2], bool)
    files = [f"{vid}.txt", f"{vid}_globalTransform.txt"]
    for i in range(len(sizes)):
        fault = _box_faults(n, rng)
        written[i] = np.where((fault == 1)[:, None], 0, boxes[i])
        written[i, fault == 2] = boxes[i, fault == 2] + [600, 0, 600, 0]
        x1, y1, x2, y2 = written[i].T
        box_ok[i] = (x1 >= 0) & (y1 >= 0) & (x2 < 640) & (y2 < 480) & (x1 <= x2) & \
            (y1 <= y2) & (fault == 0)
        (folder / f"{vid}_obj{i + 1}.txt").write_text(objects_text(i + 1, written[i]))
        files.append(f"{vid}_obj{i + 1}.txt")
    truth.add_video(planned, script, video, camera, camera.to_room(cam), by_name, written,
                    box_ok, visible)
    rel = folder.relative_to(out)
    return script, video, [str(rel / f) for f in files]


def write_cad120(out: Path, seed: int, options: Cad120Options) -> Cad120Written:
    """Write the set under ``out`` (which exists and is empty).

    Returns
    -------
    Cad120Written
    """
    result = Cad120Written()
    truth = Cad120Truth(out / "ground_truth")
    labels: dict[Path, list[str]] = defaultdict(list)
    segments: dict[Path, list[tuple[str, list[str]]]] = defaultdict(list)
    planned = plan_videos(seed, options.videos_per_activity, options.subjects,
                          options.activities)
    for p in planned:
        script, video, files = _write_video(out, p, seed, options, truth)
        result.files += files
        result.images += 2 * len(video.joints)
        folder = out / f"{p.subject.name}_annotations" / p.activity
        types = ",".join(f"{k + 1}:{t}" for k, t in enumerate(script.objects))
        labels[folder].append(f"{p.video},{p.activity},{p.subject.name},{types},")
        segments[folder].append((p.video, [
            f"{p.video},{first + 1},{last + 1},{step.label},"
            + ",".join(affordances(step, len(script.objects)))
            for step, first, last in video.segments]))
        logger.info("simulated CAD-120 video %s (%s, %s): %d frames", p.video, p.subject.name,
                    p.activity, len(video.joints))
    for folder in sorted(labels):
        # Lines in id order, as the dataset lists its videos.
        (folder / "activityLabel.txt").write_text("\n".join(sorted(labels[folder])) + "\n")
        lines = [line for _, own in sorted(segments[folder]) for line in own]
        (folder / "labeling.txt").write_text("\n".join(lines) + "\n")
        rel = folder.relative_to(out)
        result.files += [str(rel / "activityLabel.txt"), str(rel / "labeling.txt")]
    result.counts = truth.summary(seed, FRAME_RATE_HZ, result.images)
    result.files += [str(p.relative_to(out)) for p in truth.finish(result.counts)]
    return result
