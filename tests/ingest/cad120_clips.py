"""A small CAD-120-shaped dataset of whole clips whose objects move, for Experiment 1.

Two activities of ``Subject1_annotations``, ``VIDEOS_PER_ACTIVITY`` videos each, FRAMES frames
a video, all on 2011-05-10, each with a rigid (identity) global transform, one cup and 16-bit
depth images (millimetres) with the cup's box at the cup's depth:

- ``reaching``: the cup stands still; the right hand comes from 0.6 m away to it and goes back;
- ``carrying``: the right hand holds the cup and both move sideways across the image.

Each video differs by a seeded offset, so the clips are not copies.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from ingest import cad120_depth as depth

ACTIVITIES = ("reaching", "carrying")
VIDEOS_PER_ACTIVITY = 5
FRAMES = 30
CUP_DEPTH_MM = 1200.0
BODY_MM = {  # OpenNI (x, y up, z depth) of the joints that do not move
    "head": (0, 500, 1600), "neck": (0, 350, 1600), "torso": (0, 100, 1600),
    "left_shoulder": (-200, 350, 1600), "left_elbow": (-300, 100, 1600),
    "right_shoulder": (200, 350, 1600), "right_elbow": (300, 100, 1500),
    "left_hip": (-150, -250, 1600), "left_knee": (-150, -650, 1600),
    "right_hip": (150, -250, 1600), "right_knee": (150, -650, 1600),
    "left_hand": (-300, -100, 1550), "left_foot": (-150, -1050, 1600),
    "right_foot": (150, -1050, 1600),
}
JOINTS = ("head", "neck", "torso", "left_shoulder", "left_elbow", "right_shoulder",
          "right_elbow", "left_hip", "left_knee", "right_hip", "right_knee", "left_hand",
          "right_hand", "left_foot", "right_foot")  # the dataset's order


def video_ids() -> dict[str, list[str]]:
    """Activity -> its video ids (``MMDDhhmmss`` of 2011: 10 May, 17:kk)."""
    return {a: [f"051017{i * VIDEOS_PER_ACTIVITY + k:02d}00" for k in
                range(VIDEOS_PER_ACTIVITY)] for i, a in enumerate(ACTIVITIES)}


def _cup_pixels(activity: str, rng: np.random.Generator) -> np.ndarray:
    """The cup's box centre (u, v) per frame."""
    u0, v0 = 360 + rng.integers(-20, 20), 260 + rng.integers(-10, 10)
    u = np.full(FRAMES, u0) if activity == "reaching" else u0 - 100 + 7 * np.arange(FRAMES)
    return np.stack([u, np.full(FRAMES, v0)], axis=1).astype(int)


def _hand_mm(activity: str, cup_optical: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """The right hand (OpenNI mm) per frame: reaching the cup, or holding it."""
    cup = cup_optical * 1000 * np.array([1, -1, 1])  # optical (x, -y, z) back to OpenNI
    if activity == "carrying":
        return cup + np.array([0, 20, 0])
    t = np.arange(FRAMES)
    reach = np.clip(np.minimum(t, FRAMES - 1 - t) / (FRAMES / 3), 0, 1)[:, None]
    start = cup + np.array([-600 + rng.integers(-50, 50), 0, 300])
    return start + reach * (cup - start)


def _skeleton_line(frame: int, hand: np.ndarray) -> str:
    values: list[float] = [frame]
    for k, joint in enumerate(JOINTS):
        if k < 11:
            values += [1, 0, 0, 0, 1, 0, 0, 0, 1, 1]
        values += [*(hand if joint == "right_hand" else BODY_MM[joint]), 1]
    return ",".join(f"{v:.6g}" for v in values) + ","


def write_clips(root: Path, seed: int = 0) -> Path:
    """Write the dataset under ``root``; return ``root``."""
    rng = np.random.default_rng(seed)
    for activity, videos in video_ids().items():
        folder = root / "Subject1_annotations" / activity
        folder.mkdir(parents=True)
        (folder / "activityLabel.txt").write_text(
            "".join(f"{v},{activity},Subject1,1:cup,\n" for v in videos))
        for video in videos:
            centre = _cup_pixels(activity, rng)
            cup = depth.optical_points(centre[:, 0], centre[:, 1],
                                       np.full(FRAMES, CUP_DEPTH_MM))
            hand = _hand_mm(activity, cup, rng)
            (folder / f"{video}.txt").write_text("\n".join(
                [_skeleton_line(f + 1, hand[f]) for f in range(FRAMES)] + ["END"]) + "\n")
            (folder / f"{video}_globalTransform.txt").write_text(
                "1,0,0,0\n0,1,0,0\n0,0,1,0\n0,0,0,1\n")
            boxes = np.concatenate([centre - 4, centre + 4], axis=1)
            (folder / f"{video}_obj1.txt").write_text("\n".join(
                ",".join(str(v) for v in (f + 1, 1, *boxes[f][[0, 1, 2, 3]])) + ",1,0,0,0,1,0,"
                for f in range(FRAMES)) + "\n")
            images = root / "Subject1_rgbd_images" / activity / video
            images.mkdir(parents=True)
            for f in range(FRAMES):
                image = np.zeros((depth.HEIGHT, depth.WIDTH), np.uint16)
                u1, v1, u2, v2 = boxes[f]
                image[v1:v2 + 1, u1:u2 + 1] = int(CUP_DEPTH_MM)
                assert cv2.imwrite(str(images / f"Depth_{f + 1}.png"), image)
    return root
