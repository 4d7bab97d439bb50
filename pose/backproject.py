"""Pinhole projection between the camera's optical frame and its image, and lens undistortion.

The camera is ROS's ``sensor_msgs/CameraInfo``: ``K`` the 3x3 intrinsic matrix, ``D`` and
``distortion_model`` the lens. The optical frame has x right, y down and z forward along the
optical axis, metres; the image has the centre of pixel (0, 0) at (0, 0), u right and v down,
pixels (ROS's and OpenCV's convention, so K's ``cx, cy`` are used as they are).

Depth is the z coordinate, as a depth image stores it, not the distance along the ray.
Refined joints keep the tracker's depth and take the pose ConvNet's pixel: undistort the
ConvNet's pixel (:func:`undistort_points`), then :func:`backproject` it at that depth.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pose.errors import PoseError

__all__ = ["DISTORTION_MODELS", "backproject", "project", "undistort_points"]

DISTORTION_MODELS = ("plumb_bob", "rational_polynomial", "equidistant")
"""The ``CameraInfo.distortion_model`` values :func:`undistort_points` knows (ROS's names)."""


def _intrinsics(k: ArrayLike) -> NDArray[np.float64]:
    matrix = np.asarray(k, dtype=np.float64)
    if matrix.size == 9:  # CameraInfo.k is a flat row-major array of 9
        matrix = matrix.reshape(3, 3)
    if matrix.shape != (3, 3) or not np.isfinite(matrix).all() or matrix[2, 2] == 0:
        raise PoseError(f"K should be a finite 3x3 intrinsic matrix; got {np.asarray(k)!r}")
    return matrix


def project(cam: ArrayLike, k: ArrayLike) -> NDArray[np.float64]:
    """Image positions of points in the camera's optical frame.

    Parameters
    ----------
    cam : array-like of shape (..., 3)
        Points (x, y, z), metres.
    k : array-like of shape (3, 3) or (9,)
        The intrinsic matrix.

    Returns
    -------
    uv : ndarray of shape (..., 2)
        Pixels; NaN for a point not in front of the camera (z <= 0 or not finite).
    """
    points = np.asarray(cam, dtype=np.float64)
    if points.shape[-1:] != (3,):
        raise PoseError(f"points should have shape (..., 3); got {points.shape}")
    homogeneous = points @ _intrinsics(k).T
    z = points[..., 2:3]
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = homogeneous[..., :2] / homogeneous[..., 2:3]
    return np.where(z > 0, uv, np.nan)


def backproject(uv: ArrayLike, depth: ArrayLike, k: ArrayLike) -> NDArray[np.float64]:
    """Points in the camera's optical frame from image positions and their depth.

    Parameters
    ----------
    uv : array-like of shape (..., 2)
        Pixels, undistorted.
    depth : array-like of shape (...)
        The points' z, metres; broadcasts against ``uv``'s leading shape.
    k : array-like of shape (3, 3) or (9,)
        The intrinsic matrix.

    Returns
    -------
    cam : ndarray of shape (..., 3)
        (x, y, z), metres; NaN where the depth is not above 0 (a depth image's "no reading").
    """
    pixels = np.asarray(uv, dtype=np.float64)
    if pixels.shape[-1:] != (2,):
        raise PoseError(f"pixels should have shape (..., 2); got {pixels.shape}")
    z = np.asarray(depth, dtype=np.float64)
    homogeneous = np.concatenate([pixels, np.ones_like(pixels[..., :1])], axis=-1)
    # K's inverse maps a pixel to its ray; the ray's own z is 1 for any K with K[2] = (0, 0, 1).
    ray = np.linalg.solve(_intrinsics(k), homogeneous[..., None])[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        cam = ray * (z / ray[..., 2])[..., None]
    return np.where((z > 0)[..., None], cam, np.nan)


def undistort_points(
    uv: ArrayLike, k: ArrayLike, d: ArrayLike, model: str = "plumb_bob"
) -> NDArray[np.float64]:
    """Where distorted image positions would be through an ideal lens with the same K.

    Parameters
    ----------
    uv : array-like of shape (..., 2)
        Pixels as the camera saw them (a raw, not rectified, image).
    k : array-like of shape (3, 3) or (9,)
        The intrinsic matrix.
    d : array-like of shape (n_coefficients,)
        ``CameraInfo.d``: (k1, k2, p1, p2[, k3]) for plumb_bob, 8 for rational_polynomial,
        (k1, k2, k3, k4) for equidistant. Empty or all zeros: no distortion, ``uv`` comes back.
    model : str
        ``CameraInfo.distortion_model``, one of :data:`DISTORTION_MODELS`.

    Returns
    -------
    uv : ndarray of shape (..., 2)
        Undistorted pixels (OpenCV's ``undistortPoints`` with ``P = K``); NaN stays NaN.
    """
    import cv2

    pixels = np.asarray(uv, dtype=np.float64)
    if pixels.shape[-1:] != (2,):
        raise PoseError(f"pixels should have shape (..., 2); got {pixels.shape}")
    if model not in DISTORTION_MODELS:
        raise PoseError(
            f"unknown distortion model {model!r}; known: {', '.join(DISTORTION_MODELS)}"
        )
    matrix = _intrinsics(k)
    coefficients = np.asarray(d, dtype=np.float64).ravel()
    if not np.any(coefficients):
        return pixels.copy()
    if model == "equidistant" and coefficients.size != 4:
        raise PoseError(f"equidistant distortion has 4 coefficients; got {coefficients.size}")
    flat = pixels.reshape(-1, 2)
    finite = np.isfinite(flat).all(axis=1)
    out = np.full_like(flat, np.nan)
    if finite.any():
        points = flat[finite].reshape(-1, 1, 2)
        if model == "equidistant":
            fixed = cv2.fisheye.undistortPoints(points, matrix, coefficients, P=matrix)
        else:
            fixed = cv2.undistortPoints(points, matrix, coefficients, P=matrix)
        out[finite] = fixed.reshape(-1, 2)
    return out.reshape(pixels.shape)
