"""Training samples as a network sees them: jittered crops, their target heatmaps, weights.

Targets are Gaussians of peak 1 centred at the true joint's crop pixel divided by the stride
(:data:`pose.net.STRIDE`, mmpose's convention, as :func:`pose.decode.decode_heatmaps` reads
them). Each sample's box is jittered in scale and position, its light in brightness and
contrast, and half the crops are mirrored with their left and right joints exchanged, so that a
side is read from the person, not from where it lies in the crop.
"""

from __future__ import annotations

import cv2
import numpy as np

from ingest.msgs.definitions import JOINT_NAMES
from pose.crops import normalise
from pose.net import STRIDE
from pose.training_data import PoseSamples

#: Target Gaussian's standard deviation, heatmap pixels.
SIGMA = 2.0
#: Jitter of the box: scale factor range, and shift as a share of the box's size.
SCALE_RANGE = (0.85, 1.15)
SHIFT = 0.08
#: Light jitter: contrast factor range and brightness offset (0..255 pixels).
CONTRAST_RANGE = (0.7, 1.3)
BRIGHTNESS = 25.0
#: Loss weight of a joint inside the crop that is hidden.
HIDDEN_WEIGHT = 0.25

#: Where each joint goes when a crop is mirrored: left and right exchanged.
FLIP_ORDER = np.array([JOINT_NAMES.index(n.replace("left_", "right_") if n.startswith("left_")
                                         else n.replace("right_", "left_"))
                       for n in JOINT_NAMES])


def render_targets(uv: np.ndarray, size: tuple[int, int], sigma: float = SIGMA) -> np.ndarray:
    """Gaussian heatmaps, float32 of shape (n, k, h, w), peak 1 at ``uv`` (heatmap pixels).

    Parameters
    ----------
    uv : ndarray of shape (n, k, 2)
        Joint positions in heatmap pixels (crop pixels / stride); NaN gives an empty map.
    size : (int, int)
        (h, w) of the heatmaps.
    """
    h, w = size
    xs = np.arange(w, dtype=np.float32)
    ys = np.arange(h, dtype=np.float32)
    gx = np.exp(-(xs - uv[..., :1].astype(np.float32)) ** 2 / (2 * sigma**2))
    gy = np.exp(-(ys - uv[..., 1:].astype(np.float32)) ** 2 / (2 * sigma**2))
    maps = gy[..., :, None] * gx[..., None, :]
    return np.nan_to_num(maps, nan=0.0)


def _to_crop(uv: np.ndarray, to_image: np.ndarray) -> np.ndarray:
    a = np.linalg.inv(to_image[:, :, :2])
    return np.einsum("nij,nkj->nki", a, uv - to_image[:, None, :, 2])


def make_batch(samples: PoseSamples, index: np.ndarray, rng: np.random.Generator | None
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Model inputs, targets and joint weights of ``samples[index]``.

    Parameters
    ----------
    samples : PoseSamples
    index : ndarray of int, shape (b,)
    rng : numpy Generator, optional
        Draws the augmentation; None: the inference crop as it is.

    Returns
    -------
    inputs : ndarray of float32, shape (b, 3, H, W)
    targets : ndarray of float32, shape (b, 15, H / 4, W / 4)
    weights : ndarray of float32, shape (b, 15)
    """
    (height, width), (mh, mw) = samples.input_size, samples.margin
    b = len(index)
    uv = _to_crop(samples.true_uv[index], samples.to_image[index])
    centre = np.array([(width - 1) / 2.0, (height - 1) / 2.0])
    if rng is None:
        scale, shift, flip = np.ones(b), np.zeros((b, 2)), np.zeros(b, bool)
    else:
        scale = rng.uniform(*SCALE_RANGE, b)
        shift = rng.uniform(-SHIFT, SHIFT, (b, 2)) * np.array([width, height])
        flip = rng.random(b) < 0.5
    crops = np.empty((b, height, width, 3), np.uint8)
    for i, k in enumerate(index.tolist()):
        sx = -scale[i] if flip[i] else scale[i]
        # Training crop pixel q -> stored crop pixel: centre + scale * (q - centre) + shift,
        # mirrored in x, then moved by the margin.
        m = np.array([[sx, 0.0, centre[0] * (1 - sx) + shift[i, 0] + mw],
                      [0.0, scale[i], centre[1] * (1 - scale[i]) + shift[i, 1] + mh]])
        cv2.warpAffine(samples.crops[k], m, (width, height), dst=crops[i],
                       flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                       borderMode=cv2.BORDER_CONSTANT, borderValue=(0, 0, 0))
    q = (uv - centre - shift[:, None, :]) / scale[:, None, None] + centre
    q[flip, :, 0] = width - 1 - q[flip, :, 0]
    visible, inside = samples.visible[index].copy(), samples.inside[index].copy()
    q[flip], visible[flip], inside[flip] = (q[flip][:, FLIP_ORDER], visible[flip][:, FLIP_ORDER],
                                            inside[flip][:, FLIP_ORDER])
    with np.errstate(invalid="ignore"):
        in_crop = inside & (q[..., 0] > -0.5) & (q[..., 0] < width - 0.5) \
            & (q[..., 1] > -0.5) & (q[..., 1] < height - 0.5)
    weights = np.where(in_crop, np.where(visible, 1.0, HIDDEN_WEIGHT), 0.0).astype(np.float32)
    targets = render_targets(np.where(in_crop[..., None], q / STRIDE, np.nan),
                             (height // STRIDE, width // STRIDE))
    pixels = crops.astype(np.float32)
    if rng is not None:
        contrast = rng.uniform(*CONTRAST_RANGE, (b, 1, 1, 1)).astype(np.float32)
        brightness = rng.uniform(-BRIGHTNESS, BRIGHTNESS, (b, 1, 1, 1)).astype(np.float32)
        mean = pixels.mean(axis=(1, 2, 3), keepdims=True)
        pixels = np.clip((pixels - mean) * contrast + mean + brightness, 0, 255)
    return normalise(pixels), targets, weights
