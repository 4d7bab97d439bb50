"""The skeleton tracker's failure modes near objects and image edges (:mod:`simulate.difficulty`).

A depth-image tracker segments the person from the depth map and fits a skeleton to the blob.
Where a hand touches an object the two are one blob, and the hand joint lands on the object
(``hand_snap``); a person pressed against a large object gets part of it in the blob, which
pulls the trunk joints towards it (``object_merge``); a joint at or over the image edge has no
pixels, and the tracker keeps reporting its last estimate (``edge_loss``). All three act on a
track's reported positions in the camera's optical frame; the true map positions say where the
hands and trunk are.
"""

from __future__ import annotations

import numpy as np

from simulate import difficulty as knobs
from simulate.body import J
from simulate.geometry import CameraModel, CameraPose

_HANDS = (J["left_hand"], J["right_hand"])
_TRUNK = np.array([J["torso"], J["neck"], J["left_shoulder"], J["right_shoulder"],
                   J["left_hip"], J["right_hip"]])
_TRUNK_WEIGHT = np.array([1.0, 0.6, 0.8, 0.8, 0.7, 0.7])  # the torso moves most, the neck least


def box_distance(points: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Euclidean distance from points to boxes, 0 inside; shapes (n, 3), (b, 3) -> (n, b)."""
    gap = np.maximum(np.maximum(lo[None] - points[:, None], points[:, None] - hi[None]), 0.0)
    return np.sqrt(np.sum(gap * gap, axis=-1))


def true_runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Half-open index runs [a, b) where the 1-D ``mask`` is true."""
    edges = np.flatnonzero(np.diff(np.r_[0, mask.astype(np.int8), 0]))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))


def snap_hands(cam: np.ndarray, joints: np.ndarray, camera: CameraPose,
               boxes: tuple[np.ndarray, np.ndarray], log_period: float,
               rng: np.random.Generator) -> np.ndarray:
    """Hands touching a key object reported on the object's centre for the contact and a hold.

    Parameters
    ----------
    cam : ndarray of shape (n, 15, 3)
        Reported positions, optical frame, metres (a modified copy is returned).
    joints : ndarray of shape (n, 15, 3)
        True map positions, metres.
    camera : CameraPose
    boxes : tuple of ndarray of shape (b, 3)
        Key objects' box corners, map frame.
    log_period : float
        Seconds between frames.
    rng : numpy Generator

    Returns
    -------
    ndarray of shape (n, 15, 3)
    """
    lo, hi = boxes
    out = cam.copy()
    centres = camera.to_camera((lo + hi) / 2.0)
    n = len(cam)
    for hand in _HANDS:
        dist = box_distance(joints[:, hand], lo, hi)
        nearest = np.argmin(dist, axis=1)
        touching = dist[np.arange(n), nearest] < knobs.SNAP_DISTANCE_M
        for a, b in true_runs(touching):
            if rng.random() >= knobs.SNAP_PROB:
                continue
            hold = round(rng.uniform(*knobs.SNAP_HOLD_S) / log_period)
            obj = np.bincount(nearest[a:b]).argmax()
            stop = min(n, b + hold)
            out[a:stop, hand] = centres[obj] + rng.normal(0.0, 0.015, (stop - a, 3))
    return out


def merge_objects(cam: np.ndarray, joints: np.ndarray, camera: CameraPose,
                  boxes: tuple[np.ndarray, np.ndarray], rng: np.random.Generator) -> np.ndarray:
    """Trunk joints pulled towards a large key object the person stands against.

    Parameters and return as :func:`snap_hands` (without ``log_period``); only boxes of at
    least :data:`simulate.difficulty.MERGE_MIN_VOLUME_M3` merge.
    """
    lo, hi = boxes
    big = np.prod(hi - lo, axis=1) >= knobs.MERGE_MIN_VOLUME_M3
    if not big.any():
        return cam
    lo, hi = lo[big], hi[big]
    out = cam.copy()
    centres = camera.to_camera((lo + hi) / 2.0)
    dist = box_distance(joints[:, J["torso"]], lo, hi)
    nearest = np.argmin(dist, axis=1)
    close = dist[np.arange(len(cam)), nearest] < knobs.MERGE_DISTANCE_M
    for a, b in true_runs(close):
        if rng.random() >= knobs.MERGE_PROB:
            continue
        obj = np.bincount(nearest[a:b]).argmax()
        pull = rng.uniform(*knobs.MERGE_PULL) * _TRUNK_WEIGHT
        # The blob grows in over a few frames as the person closes in, and shrinks as they go.
        ramp = np.minimum(1.0, np.minimum(np.arange(1, b - a + 1), np.arange(b - a, 0, -1)) / 3)
        w = ramp[:, None, None] * pull[None, :, None]
        out[a:b, _TRUNK] += w * (centres[obj] - out[a:b, _TRUNK])
    return out


def edge_lost(cam: np.ndarray, model: CameraModel) -> np.ndarray:
    """Joints out of the image or within the margin of its border, shape (n, 15)."""
    uv = model.project(cam)
    m = knobs.EDGE_MARGIN_PX
    inside = ((uv[..., 0] >= m) & (uv[..., 0] <= model.width - m)
              & (uv[..., 1] >= m) & (uv[..., 1] <= model.height - m))
    return ~(inside & model.in_view(cam))


def freeze_lost(reported: np.ndarray, lost: np.ndarray) -> np.ndarray:
    """Lost joints reported at their last position before they were lost.

    Parameters
    ----------
    reported : ndarray of shape (n, 15, 3)
    lost : ndarray of bool, shape (n, 15)
        Joints lost at each frame; a joint lost from the first frame keeps its reported value.

    Returns
    -------
    ndarray of shape (n, 15, 3)
    """
    n = len(reported)
    frames = np.arange(n)[:, None]
    last_good = np.maximum.accumulate(np.where(lost, -1, frames), axis=0)
    source = np.where(last_good >= 0, last_good, frames)
    return np.take_along_axis(reported, source[..., None].repeat(3, axis=-1), axis=0)
