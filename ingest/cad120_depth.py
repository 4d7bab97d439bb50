"""3D object positions from CAD-120's image boxes and depth images (pure numpy).

The camera model is the one the dataset's own code uses (OpenNI's projective-to-real-world
conversion of the Kinect, 640x480, fields of view 2 atan(1.1147 / 2) by 2 atan(0.8336 / 2)):
a pixel at column u, row v with depth d (mm) is at

    x = (u - 320) d 1.1147 / 640,   y = d,   z = (240 - v) d 0.8336 / 480

in the frame (x right, y depth, z up) that ``<id>_globalTransform.txt`` applies to. Positions
here are returned in the camera's *optical* frame instead, the one every ``skeleton_joints``
row uses (x right, y down, z depth, metres): ``(x, -z, y) / 1000``.

An object's position in a frame is the centroid of the largest depth cluster of the pixels in
its box whose depth lies in [0.5, 2.5] m: the depths are binned at 0.1 m, a cluster is a run
of non-empty bins (two surfaces more than a bin apart in depth are two clusters), and the
cluster with the most pixels wins (the nearer on a tie). It separates an object from the wall
or floor behind it, which a box around a hand-held object mostly holds; it cannot separate an
object from the table top it stands on, which is at the same depth.

Depth images: 8-bit PNGs are read as 255 = 20 m (a step of 78.4 mm); 16-bit ones as
millimetres. 0 is no depth.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

WIDTH, HEIGHT = 640, 480
X_FACTOR, Z_FACTOR = 1.1147, 0.8336
NEAR_MM, FAR_MM = 500.0, 2500.0
CLUSTER_BIN_MM = 100.0
MM_PER_8BIT_STEP = 20_000.0 / 255.0


def depth_mm(image: NDArray) -> NDArray[np.float64]:
    """A depth image, or a part of one, as millimetres, NaN where it has no depth.

    Parameters
    ----------
    image : ndarray of uint8 or uint16, shape (h, w)
        8-bit: 255 = 20 m; 16-bit: millimetres.
    """
    if image.dtype == np.uint8:
        depth = image.astype(np.float64) * MM_PER_8BIT_STEP
    elif image.dtype == np.uint16:
        depth = image.astype(np.float64)
    else:
        raise ValueError(f"depth image of type {image.dtype}, expected uint8 or uint16")
    depth[image == 0] = np.nan
    return depth


def boxes_in_image(boxes: NDArray[np.int64]) -> NDArray[np.bool_]:
    """Which boxes (n, 4) of ``x1, y1, x2, y2`` (inclusive pixels) are non-empty and inside
    the image; the dataset writes zeros for an object not seen."""
    x1, y1, x2, y2 = np.asarray(boxes, np.int64).reshape(-1, 4).T
    seen = (x1 != 0) | (y1 != 0) | (x2 != 0) | (y2 != 0)
    inside_x = (x1 >= 0) & (x1 <= x2) & (x2 < WIDTH)
    return seen & inside_x & (y1 >= 0) & (y1 <= y2) & (y2 < HEIGHT)


def last_valid(boxes: NDArray[np.int64]) -> NDArray[np.int64]:
    """For each of a track's boxes (n, 4), in frame order, the index of the box to use: its
    own where valid (:func:`boxes_in_image`), else the last valid one before it; -1 before
    the first valid one."""
    index = np.where(boxes_in_image(boxes), np.arange(len(boxes)), -1)
    return np.maximum.accumulate(index) if len(index) else index


def optical_points(u: NDArray, v: NDArray, d_mm: NDArray) -> NDArray[np.float64]:
    """Pixels (column u, row v, depth mm), each shape (n,), as optical-frame points (n, 3),
    metres."""
    d = np.asarray(d_mm, np.float64)
    x = (np.asarray(u, np.float64) - WIDTH / 2) * d * X_FACTOR / WIDTH
    up = (HEIGHT / 2 - np.asarray(v, np.float64)) * d * Z_FACTOR / HEIGHT
    return np.stack([x, -up, d], axis=-1) / 1000.0


def largest_cluster(d_mm: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Which of the depths (n,) (mm, all in range) belong to the largest cluster (see the
    module docstring)."""
    bins = np.floor(d_mm / CLUSTER_BIN_MM).astype(np.int64)
    bins -= bins.min()
    counts = np.bincount(bins)
    occupied = counts > 0
    # Runs of occupied bins: a run starts where a bin is occupied and the one before is not.
    starts = np.flatnonzero(occupied & ~np.concatenate([[False], occupied[:-1]]))
    ends = np.flatnonzero(occupied & ~np.concatenate([occupied[1:], [False]]))
    sizes = np.add.reduceat(counts, starts)
    best = int(np.argmax(sizes))  # argmax keeps the first, the nearest, on a tie
    return (bins >= starts[best]) & (bins <= ends[best])


def box_position(image: NDArray, box: NDArray[np.int64]
                 ) -> tuple[NDArray[np.float64] | None, int]:
    """(optical-frame position (3,) in metres or None, pixels used) of an object in a box.

    Parameters
    ----------
    image : ndarray of uint8 or uint16, shape (480, 640)
        A depth image as stored (:func:`depth_mm`).
    box : ndarray of int, shape (4,)
        ``x1, y1, x2, y2``, inclusive pixels, inside the image.
    """
    x1, y1, x2, y2 = (int(v) for v in box)
    # Only the box is converted: a frame's boxes cover a small part of the image.
    crop = depth_mm(image[y1:y2 + 1, x1:x2 + 1])
    rows, columns = np.nonzero((crop >= NEAR_MM) & (crop <= FAR_MM))
    if len(rows) == 0:
        return None, 0
    d = crop[rows, columns]
    keep = largest_cluster(d)
    points = optical_points(columns[keep] + x1, rows[keep] + y1, d[keep])
    return points.mean(axis=0), int(keep.sum())
