"""Person crops for a 2D pose model: a box around the projected skeleton, warped to its size.

Pixel coordinates follow ROS and OpenCV: the centre of pixel (0, 0) is at (0, 0), u to the
right, v down; pixel i covers [i - 0.5, i + 0.5]. A box is (centre u, centre v, width, height)
in those coordinates, and a crop of size (H, W) samples the box so that its pixel (0, 0) covers
the box's top-left corner and its pixel (W - 1, H - 1) the bottom-right one (the affine that
:func:`cv2.warpAffine` applies, with pixel centres at integers on both sides).

Training and inference crop the same way, so a model trained by ``awh pose train`` sees at run
time what it saw in training.
"""

from __future__ import annotations

import warnings

import cv2
import numpy as np

#: mmpose's (and RTMPose's) input normalisation, RGB order, on 0..255 pixels.
IMAGENET_MEAN = np.array([123.675, 116.28, 103.53], np.float32)
IMAGENET_STD = np.array([58.395, 57.12, 57.375], np.float32)
#: A box grows by this factor around the joints (the head joint is the head's centre, the hand
#: joints the wrists: the body reaches beyond them).
PADDING = 1.25


def person_boxes(uv: np.ndarray, valid: np.ndarray, aspect: float,
                 padding: float = PADDING) -> np.ndarray:
    """Boxes of the model's aspect ratio around each skeleton's joints.

    Parameters
    ----------
    uv : ndarray of shape (n, k, 2)
        Joints' pixels.
    valid : ndarray of bool, shape (n, k)
        The joints to frame (tracked, in front of the camera).
    aspect : float
        Width over height of the model's input.
    padding : float
        Growth of the joints' bounding box, as a factor of its size.

    Returns
    -------
    ndarray of float64, shape (n, 4)
        (centre u, centre v, width, height), pixels; NaN for a skeleton without valid joints.
        The smaller side is widened to the aspect ratio, so the person is not stretched.
    """
    pts = np.where(valid[..., None], uv, np.nan)
    with warnings.catch_warnings():  # a skeleton without valid joints: its box is NaN
        warnings.simplefilter("ignore", RuntimeWarning)
        lo, hi = np.nanmin(pts, axis=1), np.nanmax(pts, axis=1)
    centre = (lo + hi) / 2.0
    size = np.maximum((hi - lo) * padding, 1.0)
    width = np.maximum(size[:, 0], size[:, 1] * aspect)
    return np.column_stack([centre, width, width / aspect])


def crop_to_image_affines(boxes: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """The affines that take crop pixels to image pixels, shape (n, 2, 3).

    Parameters
    ----------
    boxes : ndarray of shape (n, 4)
        From :func:`person_boxes`.
    size : (int, int)
        The crops' (height, width), pixels.
    """
    height, width = size
    cu, cv, bw, bh = boxes.T
    su, sv = bw / width, bh / height
    out = np.zeros((len(boxes), 2, 3))
    # Crop pixel x covers [x - 0.5, x + 0.5]: x = -0.5 is the box's left edge cu - bw / 2.
    out[:, 0, 0], out[:, 0, 2] = su, cu + (0.5 - width / 2.0) * su
    out[:, 1, 1], out[:, 1, 2] = sv, cv + (0.5 - height / 2.0) * sv
    return out


def invert_affines(affines: np.ndarray) -> np.ndarray:
    """The inverse of each 2x3 affine, shape (n, 2, 3)."""
    a = affines[:, :, :2]
    inv = np.linalg.inv(a)
    return np.concatenate([inv, -inv @ affines[:, :, 2:]], axis=2)


def crop_people(images: list[np.ndarray], image_index: np.ndarray, boxes: np.ndarray,
                size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Cut each box out of its image and resize it to the model's input (bilinear).

    Parameters
    ----------
    images : list of ndarray of uint8, shape (h, w, 3)
        RGB images.
    image_index : ndarray of int, shape (n,)
        The image each box is in.
    boxes : ndarray of shape (n, 4)
        :func:`person_boxes`; all finite.
    size : (int, int)
        (height, width) of the crops.

    Returns
    -------
    crops : ndarray of uint8, shape (n, H, W, 3)
        Outside the image is black, as mmpose pads.
    to_image : ndarray of float64, shape (n, 2, 3)
        Crop pixels to image pixels (:func:`crop_to_image_affines`).
    """
    height, width = size
    to_image = crop_to_image_affines(boxes, size)
    to_crop = invert_affines(to_image)
    crops = np.zeros((len(boxes), height, width, 3), np.uint8)
    for i, (k, m) in enumerate(zip(image_index.tolist(), to_crop, strict=True)):
        # One OpenCV call per crop: the warp itself is C, the loop is over people, not pixels.
        cv2.warpAffine(images[k], m, (width, height), dst=crops[i], flags=cv2.INTER_LINEAR,
                       borderMode=cv2.BORDER_CONSTANT, borderValue=(0, 0, 0))
    return crops, to_image


def normalise(crops: np.ndarray, mean: np.ndarray = IMAGENET_MEAN,
              std: np.ndarray = IMAGENET_STD) -> np.ndarray:
    """Crops as a model's input: float32 of shape (n, 3, H, W), ``(pixel - mean) / std``.

    Parameters
    ----------
    crops : ndarray of uint8, shape (n, H, W, 3)
        RGB.
    mean, std : ndarray of shape (3,)
        Per channel, on 0..255 pixels.
    """
    scaled = (crops.astype(np.float32) - np.asarray(mean, np.float32)) \
        / np.asarray(std, np.float32)
    return np.ascontiguousarray(scaled.transpose(0, 3, 1, 2))
