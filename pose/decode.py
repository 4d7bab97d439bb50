"""Model outputs to joint positions: heatmap and SimCC decoding, and crop to image pixels.

Coordinates follow ROS and OpenCV: the centre of pixel (0, 0) is at (0, 0), u (x) right and
v (y) down, in pixels of the model's input (the crop) until :func:`crop_to_image`.

**Heatmaps** (Simple Baselines, mmpose's ``MSRAHeatmap``): heatmap cell (i, j) stands for input
pixel ``(j * W / w, i * H / h)``: a plain scale by input size over heatmap size, as mmpose
decodes (``keypoints * scale_factor``, ``scale_factor = input_size / heatmap_size``) and
encodes (``keypoints / scale_factor``). It is not the exact area mapping of pixel centres
(``(j + 0.5) * W / w - 0.5``), which would put the joints 1.5 px further right and down at a
stride of 4: a model must be decoded the way it was trained, and the models users bring were
trained so; ``awh pose train`` must encode its targets the same way. The peak is refined by a
quarter of a heatmap cell towards the higher of its two neighbours on each axis (mmpose's
``refine_keypoints``), wherever it has both: a peak on the border is not moved. (mmpose's test
is ``1 < x < W - 1``, which also leaves column 1 and row 1 unrefined; here only the border is.)

**SimCC** (RTMPose): bin b of the x vector stands for input x = ``b / split_ratio``; mmpose's
``SimCCLabel`` puts a joint at ``round(x * split_ratio)``. The score is the *smaller* of the two
axes' maxima, as mmpose's ``get_simcc_maximum`` (``max_val_x[max_val_x > max_val_y] =
max_val_y``). RTMPose exports output logits with no softmax, and mmpose decodes them so: the
score's scale is the model's (often 0..1 for RTMPose but not bounded), and ``refine.min_score``
must suit the model.

Both decoders mark a joint whose score is not above 0 as found nowhere: NaN position (mmpose
writes -1). Values that are not finite are ignored; a joint with no finite value has score 0.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pose.errors import PoseError

__all__ = ["crop_to_image", "decode_heatmaps", "decode_simcc"]

QUARTER = 0.25
"""The sub-cell shift of a heatmap peak towards its higher neighbour, heatmap cells."""


def _peaks(values: NDArray[np.floating]) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
    """Argmax and max along the last axis of rows of shape (m, L), ignoring non-finite values.

    Rows without a finite value get index 0 and value 0 (and so NaN positions later).
    """
    finite = np.isfinite(values)
    clean = np.where(finite, values, -np.inf)
    index = clean.argmax(axis=-1)
    peak = np.take_along_axis(clean, index[..., None], axis=-1)[..., 0].astype(np.float64)
    peak[~finite.any(axis=-1)] = 0.0
    return index, peak


def decode_heatmaps(
    heatmaps: ArrayLike, input_size: tuple[int, int]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Joint positions from heatmaps: the peak, moved a quarter cell towards its higher side.

    Parameters
    ----------
    heatmaps : array-like of shape (n, K, h, w)
        One map per joint, as the model outputs them (any float dtype).
    input_size : (int, int)
        The model's input (H, W), pixels.

    Returns
    -------
    xy : ndarray of shape (n, K, 2)
        (x, y) in pixels of the model's input; NaN where the peak is not above 0.
    score : ndarray of shape (n, K)
        The peak's value (0..1 for maps trained as Gaussians of peak 1); 0 for a map with no
        finite value.
    """
    maps = np.asarray(heatmaps)
    if maps.ndim != 4 or maps.shape[2] == 0 or maps.shape[3] == 0:
        raise PoseError(f"heatmaps should have shape (n, K, h, w); got {maps.shape}")
    n, k, h, w = maps.shape
    rows = maps.reshape(n * k, h * w)
    index, score = _peaks(rows)
    y, x = np.divmod(index, w)

    grid = np.where(np.isfinite(rows), rows, -np.inf).reshape(n * k, h, w)
    cell = np.arange(n * k)

    def towards_higher(before: NDArray, after: NDArray, inside: NDArray) -> NDArray:
        # -inf - -inf is NaN: two missing neighbours do not move the peak.
        with np.errstate(invalid="ignore"):
            side = np.nan_to_num(np.sign(after - before), nan=0.0)
        return np.where(inside, QUARTER * side, 0.0)

    left = grid[cell, y, np.maximum(x - 1, 0)]
    right = grid[cell, y, np.minimum(x + 1, w - 1)]
    up = grid[cell, np.maximum(y - 1, 0), x]
    down = grid[cell, np.minimum(y + 1, h - 1), x]
    fx = x + towards_higher(left, right, (x > 0) & (x < w - 1))
    fy = y + towards_higher(up, down, (y > 0) & (y < h - 1))

    height, width = input_size
    xy = np.stack((fx * (width / w), fy * (height / h)), axis=-1)
    xy[score <= 0] = np.nan
    return xy.reshape(n, k, 2), score.reshape(n, k)


def decode_simcc(
    simcc_x: ArrayLike, simcc_y: ArrayLike, split_ratio: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Joint positions from SimCC vectors, as mmpose's ``SimCCLabel.decode``.

    Parameters
    ----------
    simcc_x : array-like of shape (n, K, Wx)
        Per joint, a score for each x bin; ``Wx = W * split_ratio``.
    simcc_y : array-like of shape (n, K, Hy)
        The same for y; ``Hy = H * split_ratio``.
    split_ratio : float
        Bins per input pixel (2.0 for RTMPose).

    Returns
    -------
    xy : ndarray of shape (n, K, 2)
        (x, y) in pixels of the model's input: the best bins over ``split_ratio``; NaN where
        the score is not above 0.
    score : ndarray of shape (n, K)
        The smaller of the two axes' best values, on the model's scale.
    """
    sx = np.asarray(simcc_x)
    sy = np.asarray(simcc_y)
    if sx.ndim != 3 or sy.ndim != 3 or sx.shape[:2] != sy.shape[:2] or 0 in sx.shape[2:]:
        raise PoseError(f"SimCC should be (n, K, Wx) and (n, K, Hy); got {sx.shape}, {sy.shape}")
    if 0 in sy.shape[2:] or not split_ratio > 0:
        raise PoseError(f"SimCC needs bins and a split ratio > 0; got {sy.shape}, {split_ratio}")
    bx, score_x = _peaks(sx)
    by, score_y = _peaks(sy)
    score = np.minimum(score_x, score_y)
    xy = np.stack((bx, by), axis=-1) / float(split_ratio)
    xy[score <= 0] = np.nan
    return xy, score


def crop_to_image(xy_crop: ArrayLike, affine: ArrayLike) -> NDArray[np.float64]:
    """Crop pixels to image pixels with each crop's 2x3 affine transform.

    Parameters
    ----------
    xy_crop : array-like of shape (n, K, 2)
        Positions in the crops (the model's input), pixels.
    affine : array-like of shape (n, 2, 3)
        Per crop, the crop-to-image transform ``[u, v] = A[:, :2] @ [x, y] + A[:, 2]``, both in
        the pixel-centre convention above. Where the crop was cut with ``cv2.warpAffine(image,
        M, ...)``, it is ``cv2.invertAffineTransform(M)``.

    Returns
    -------
    uv : ndarray of shape (n, K, 2)
        Positions in the image, pixels; NaN stays NaN.
    """
    xy = np.asarray(xy_crop, dtype=np.float64)
    a = np.asarray(affine, dtype=np.float64)
    if xy.ndim != 3 or xy.shape[2] != 2 or a.shape != (len(xy), 2, 3):
        raise PoseError(
            f"crop_to_image takes positions (n, K, 2) and affines (n, 2, 3); "
            f"got {xy.shape} and {a.shape}"
        )
    return np.einsum("nij,nkj->nki", a[:, :, :2], xy) + a[:, None, :, 2]
