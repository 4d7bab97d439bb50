"""A tiny CAD-120-shaped dataset with known numbers, for the reader's tests.

Two videos of ``Subject1_annotations/arranging_objects``:

- ``VIDEO_A`` (an id with a leading 0): FRAMES_A frames, a rigid global transform, two objects
  (a bowl and a cup) and depth images;
- ``VIDEO_B``: FRAMES_B frames, a transform that is not rigid (a scale), two plates, no depth
  images.

Joint j of the dataset's order (head = 0 ... right_foot = 14) at frame f is at OpenNI
(x, y, z) = (100 (j + 1) + f, 1000 + 10 j, 2000 + j) mm; the left elbow (j = 4) of frame 2 has
confidence 0. Depth images are 640x480 8-bit (255 = 20 m), zero but for the objects' boxes.
Tests derive what the reader should give from these numbers, by hand.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

ACTIVITY = "arranging_objects"
VIDEO_A, VIDEO_B = "0510175411", "1130151154"
FRAMES_A, FRAMES_B = 4, 3
UNTRACKED = (2, 4)  # (frame, dataset joint index) with confidence 0
M_A = np.array([[0.0, -1.0, 0.0, 100.0],
                [1.0, 0.0, 0.0, 200.0],
                [0.0, 0.0, 1.0, 300.0],
                [0.0, 0.0, 0.0, 1.0]])
M_B = np.diag([2.0, 2.0, 2.0, 1.0])

# Video A's boxes per frame (x1, y1, x2, y2): the bowl's frame 2 is empty, frame 3 out of range;
# the cup is not seen in frame 1.
BOWL_BOX = (100, 200, 109, 209)
BOWL_BOXES = [BOWL_BOX, (0, 0, 0, 0), (600, 470, 700, 500), (100, 200, 109, 209)]
CUP_BOX = (300, 100, 303, 103)
CUP_BOXES = [(0, 0, 0, 0), CUP_BOX, CUP_BOX, CUP_BOX]
# Depth levels (8-bit) inside the bowl's box: rows 200-206 at 19 (1.49 m), the largest cluster;
# rows 207-208 at 28 (2.20 m), a smaller one; row 209 at 40 (3.14 m), out of range. The cup: 13.
BOWL_LEVELS = ((200, 206, 19), (207, 208, 28), (209, 209, 40))
CUP_LEVEL = 13


def joint_mm(frame: int, joint: int) -> tuple[float, float, float]:
    """OpenNI position (mm) of the dataset's joint ``joint`` at ``frame``."""
    return 100.0 * (joint + 1) + frame, 1000.0 + 10 * joint, 2000.0 + joint


def skeleton_line(frame: int) -> str:
    values: list[float] = [frame]
    for joint in range(15):
        confidence = 0.0 if (frame, joint) == UNTRACKED else 1.0
        if joint < 11:
            values += [1, 0, 0, 0, 1, 0, 0, 0, 1, 1]  # orientation (identity), its confidence
        values += [*joint_mm(frame, joint), confidence]
    return ",".join(f"{v:g}" for v in values) + ","


def object_line(frame: int, k: int, box: tuple[int, int, int, int]) -> str:
    return ",".join(str(v) for v in (frame, k, *box)) + ",1,0,0,0,1,0,"


def _matrix(m: np.ndarray) -> str:
    return "\n".join(",".join(f"{v:g}" for v in row) for row in m) + "\n"


def _depth(boxes: list[tuple[tuple[int, int, int, int], list[tuple[int, int, int]]]]
           ) -> np.ndarray:
    image = np.zeros((480, 640), np.uint8)
    for (x1, _, x2, _), levels in boxes:
        for r1, r2, level in levels:
            image[r1:r2 + 1, x1:x2 + 1] = level
    return image


def write_dataset(root: Path) -> Path:
    """Write the two videos under ``root``; return ``root``."""
    folder = root / "Subject1_annotations" / ACTIVITY
    folder.mkdir(parents=True)
    # The file's activity field differs from the folder's name: the folder's is the label.
    (folder / "activityLabel.txt").write_text(
        f"{VIDEO_A},arrangingobjects,Subject1,1:bowl,2:cup,\n"
        f"{VIDEO_B},arrangingobjects,Subject1,1:plate,2:plate,\n")
    (folder / "labeling.txt").write_text(
        f"{VIDEO_A},1,2,reaching,reachable,stationary\n"
        f"{VIDEO_A},3,4,moving,movable,stationary\n"
        f"{VIDEO_B},1,3,null,stationary,stationary\n")
    for video, frames, matrix in ((VIDEO_A, FRAMES_A, M_A), (VIDEO_B, FRAMES_B, M_B)):
        lines = [skeleton_line(f) for f in range(1, frames + 1)] + ["END"]
        (folder / f"{video}.txt").write_text("\n".join(lines) + "\n")
        (folder / f"{video}_globalTransform.txt").write_text(_matrix(matrix))
    for k, boxes in ((1, BOWL_BOXES), (2, CUP_BOXES)):
        (folder / f"{VIDEO_A}_obj{k}.txt").write_text("\n".join(
            object_line(f, k, box) for f, box in enumerate(boxes, start=1)) + "\n")
    for k in (1, 2):
        (folder / f"{VIDEO_B}_obj{k}.txt").write_text("\n".join(
            object_line(f, k, (10 * k, 10, 10 * k + 5, 15)) for f in range(1, FRAMES_B + 1))
            + "\n")
    images = root / "Subject1_rgbd_images" / ACTIVITY / VIDEO_A
    images.mkdir(parents=True)
    depth = _depth([(BOWL_BOX, list(BOWL_LEVELS)), (CUP_BOX, [(100, 103, CUP_LEVEL)])])
    for f in range(1, FRAMES_A + 1):
        assert cv2.imwrite(str(images / f"Depth_{f}.png"), depth)
        cv2.imwrite(str(images / f"RGB_{f}.png"), np.zeros((4, 4, 3), np.uint8))
    return root
