"""How far the tracker's and a model's 2D joints are from the truth, on the joints that matter.

A refinement is judged on the *failing* joints (:func:`failing_joints`): where the tracker put a
hand on the object it touched, and every left or right joint of a frame it reported mirrored.
Errors are Euclidean distances in image pixels, averaged over the joints that count: the true
joint is finite and inside the image and the tracker reported one (so the tracker and the
model are measured on the same joints), optionally only the visible ones.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ingest.msgs.definitions import JOINT_NAMES


def lateral_joints(names: Sequence[str] = JOINT_NAMES) -> np.ndarray:
    """Which joints have a side (``left_*``, ``right_*``), bool of shape (k,)."""
    return np.array([n.startswith(("left_", "right_")) for n in names])


def failing_joints(snapped: np.ndarray, swapped: np.ndarray,
                   names: Sequence[str] = JOINT_NAMES) -> np.ndarray:
    """The joints the tracker got wrong on purpose of the simulator's faults.

    Parameters
    ----------
    snapped : ndarray of bool, shape (n, k)
        The joint was put on a touched object.
    swapped : ndarray of bool, shape (n,)
        The frame was reported left/right mirrored.
    names : sequence of str
        The k joints' names.

    Returns
    -------
    ndarray of bool, shape (n, k)
        Snapped, or lateral in a swapped frame.
    """
    return np.asarray(snapped, bool) | (np.asarray(swapped, bool)[:, None]
                                        & lateral_joints(names)[None, :])


def facing_camera(true_uv: np.ndarray, names: Sequence[str] = JOINT_NAMES) -> np.ndarray:
    """Which way each person faces, from the true shoulders' pixels.

    Parameters
    ----------
    true_uv : ndarray of shape (n, k, 2)
        True joints, image pixels.

    Returns
    -------
    ndarray of float64, shape (n,)
        1: towards the camera (the left shoulder on the image's right), 0: away, NaN: a
        shoulder not in front of the camera.
    """
    left, right = names.index("left_shoulder"), names.index("right_shoulder")
    du = true_uv[:, left, 0] - true_uv[:, right, 0]
    return np.where(np.isfinite(du), (du > 0).astype(float), np.nan)


def in_image(uv: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """Whether each pixel is finite and inside an image of ``size`` = (height, width).

    Parameters
    ----------
    uv : ndarray of shape (..., 2)
        Pixels (the centre of pixel (0, 0) at (0, 0)).

    Returns
    -------
    ndarray of bool, shape (...)
    """
    height, width = size
    u, v = uv[..., 0], uv[..., 1]
    with np.errstate(invalid="ignore"):
        return (np.isfinite(uv).all(axis=-1) & (u > -0.5) & (u < width - 0.5) & (v > -0.5)
                & (v < height - 0.5))


def pixel_errors(pred_uv: np.ndarray, true_uv: np.ndarray) -> np.ndarray:
    """Euclidean distance of each joint from the truth, pixels, shape (...)."""
    return np.linalg.norm(np.asarray(pred_uv, float) - np.asarray(true_uv, float), axis=-1)


def joint_errors(pred_uv: np.ndarray, true_uv: np.ndarray, mask: np.ndarray) -> float:
    """Mean Euclidean error of the joints in ``mask``, pixels (NaN where none is).

    Parameters
    ----------
    pred_uv, true_uv : ndarray of shape (n, k, 2)
        Pixels.
    mask : ndarray of bool, shape (n, k)
    """
    mask = np.asarray(mask, bool)
    if not mask.any():
        return float("nan")
    return float(pixel_errors(pred_uv, true_uv)[mask].mean())


@dataclass(frozen=True)
class ErrorComparison:
    """The tracker's and a model's mean 2D error on one group of joints.

    Attributes
    ----------
    joints : int
        Joints counted.
    tracker_px, model_px : float
        Mean errors, pixels (NaN: no joint).
    """

    joints: int
    tracker_px: float
    model_px: float

    @property
    def reduction(self) -> float:
        """The model's error below the tracker's, as a share of the tracker's (0.3: 30 %)."""
        return 1.0 - self.model_px / self.tracker_px if self.tracker_px > 0 else float("nan")


#: The groups :func:`compare_errors` reports, in order.
GROUPS = ("all", "visible", "failing", "failing_visible", "snapped", "swapped", "facing_camera",
          "facing_away")


def compare_errors(reported_uv: np.ndarray, predicted_uv: np.ndarray, true_uv: np.ndarray,
                   inside: np.ndarray, visible: np.ndarray, snapped: np.ndarray,
                   swapped: np.ndarray, names: Sequence[str] = JOINT_NAMES
                   ) -> dict[str, ErrorComparison]:
    """Tracker against model, per group of joints (:data:`GROUPS`).

    Parameters
    ----------
    reported_uv, predicted_uv, true_uv : ndarray of shape (n, k, 2)
        The tracker's, the model's and the true joints, image pixels.
    inside : ndarray of bool, shape (n, k)
        The true joint is finite and in the image (:func:`in_image`).
    visible, snapped : ndarray of bool, shape (n, k)
    swapped : ndarray of bool, shape (n,)
    names : sequence of str

    Returns
    -------
    dict of str to ErrorComparison
        ``all``: every counted joint; ``visible``: the visible ones; ``failing``: the failing
        ones (:func:`failing_joints`), ``failing_visible`` the visible of those; ``snapped``
        and ``swapped``: the failing ones split by fault (lateral joints of swapped frames);
        ``facing_camera`` and ``facing_away``: every counted joint of the people facing each
        way (:func:`facing_camera`), as a model that reads a side from the body's position
        rather than from the face gets one of them wrong.
    """
    counted = np.asarray(inside, bool) & np.isfinite(reported_uv).all(axis=-1)
    visible = counted & np.asarray(visible, bool)
    failing = failing_joints(snapped, swapped, names)
    snapped_only = np.asarray(snapped, bool)
    swapped_only = failing & ~snapped_only
    masks = {"all": counted, "visible": visible, "failing": counted & failing,
             "failing_visible": visible & failing, "snapped": counted & snapped_only,
             "swapped": counted & swapped_only}
    facing = facing_camera(np.asarray(true_uv, float), names)
    masks["facing_camera"] = counted & (facing == 1)[:, None]
    masks["facing_away"] = counted & (facing == 0)[:, None]
    return {name: ErrorComparison(int(mask.sum()), joint_errors(reported_uv, true_uv, mask),
                                  joint_errors(predicted_uv, true_uv, mask))
            for name, mask in masks.items()}
