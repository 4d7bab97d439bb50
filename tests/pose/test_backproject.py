"""Pinhole projection, back-projection at a depth, and undistortion."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from pose.backproject import backproject, project, undistort_points
from pose.errors import PoseError

# A Kinect-like camera at 640x480 (the centre of pixel (0, 0) at (0, 0)).
K = np.array([[525.0, 0.0, 319.5], [0.0, 525.0, 239.5], [0.0, 0.0, 1.0]])


def test_hand_computed_point() -> None:
    cam = np.array([0.5, -0.25, 2.0])
    uv = project(cam, K)
    np.testing.assert_allclose(uv, (525.0 * 0.25 + 319.5, 525.0 * -0.125 + 239.5))
    np.testing.assert_allclose(backproject(uv, 2.0, K), cam)
    # The principal point is on the optical axis.
    np.testing.assert_allclose(backproject([319.5, 239.5], 3.0, K), (0.0, 0.0, 3.0))


def test_round_trip_over_a_batch_and_a_flat_k() -> None:
    rng = np.random.default_rng(1)
    uv = rng.uniform((0, 0), (639, 479), size=(5, 15, 2))
    depth = rng.uniform(0.5, 6.0, size=(5, 15))
    cam = backproject(uv, depth, K.ravel())
    assert cam.shape == (5, 15, 3)
    np.testing.assert_allclose(cam[..., 2], depth)
    np.testing.assert_allclose(project(cam, K), uv, atol=1e-9)


def test_no_depth_and_points_behind_give_nan() -> None:
    cam = backproject(np.array([[10.0, 20.0], [30.0, 40.0], [50.0, 60.0]]), [0.0, np.nan, 1.0], K)
    assert np.isnan(cam[:2]).all() and np.isfinite(cam[2]).all()
    uv = project(np.array([[0.0, 0.0, -1.0], [0.0, 0.0, 0.0], [0.1, 0.1, 1.0]]), K)
    assert np.isnan(uv[:2]).all() and np.isfinite(uv[2]).all()


def test_skewed_k_round_trips() -> None:
    skewed = K.copy()
    skewed[0, 1] = 3.0
    cam = np.array([[0.3, 0.2, 1.5], [-0.4, 0.1, 4.0]])
    np.testing.assert_allclose(backproject(project(cam, skewed), cam[:, 2], skewed), cam)


def test_bad_arguments() -> None:
    with pytest.raises(PoseError, match="3x3"):
        project([0.0, 0.0, 1.0], np.eye(2))
    with pytest.raises(PoseError, match=r"\(\.\.\., 2\)"):
        backproject(np.zeros((4, 3)), 1.0, K)
    with pytest.raises(PoseError, match="unknown distortion model 'kannala'"):
        undistort_points(np.zeros((1, 2)), K, [0.1, 0, 0, 0], "kannala")


def _distorted(cam: np.ndarray, d: np.ndarray, fisheye: bool = False) -> np.ndarray:
    points = cam.reshape(-1, 1, 3)
    zero = np.zeros(3)
    if fisheye:
        uv, _ = cv2.fisheye.projectPoints(points, zero, zero, K, d)
    else:
        uv, _ = cv2.projectPoints(points, zero, zero, K, d)
    return uv.reshape(-1, 2)


CAM = np.array([[0.4, 0.3, 1.5], [-0.6, 0.2, 2.0], [0.0, 0.0, 3.0], [0.7, -0.5, 2.5]])


@pytest.mark.parametrize(
    ("model", "d"),
    [
        ("plumb_bob", np.array([0.12, -0.25, 0.001, -0.002, 0.05])),
        ("rational_polynomial", np.array([0.1, -0.2, 0.001, 0.001, 0.02, 0.01, -0.01, 0.005])),
        ("equidistant", np.array([0.05, -0.01, 0.002, -0.001])),
    ],
)
def test_undistort_inverts_opencv_distortion(model: str, d: np.ndarray) -> None:
    raw = _distorted(CAM, d, fisheye=model == "equidistant")
    ideal = project(CAM, K)
    assert np.abs(raw - ideal).max() > 1.0  # the lens does move them
    np.testing.assert_allclose(undistort_points(raw, K, d, model), ideal, atol=1e-3)


def test_zero_or_empty_distortion_is_the_identity_and_nan_stays() -> None:
    uv = np.array([[[100.0, 200.0], [np.nan, np.nan]]])
    np.testing.assert_array_equal(undistort_points(uv, K, [], "plumb_bob"), uv)
    np.testing.assert_array_equal(undistort_points(uv, K, np.zeros(5), "plumb_bob"), uv)
    fixed = undistort_points(uv, K, [0.1, 0.0, 0.0, 0.0, 0.0], "plumb_bob")
    assert fixed.shape == uv.shape and np.isnan(fixed[0, 1]).all()
    assert np.isfinite(fixed[0, 0]).all()
    assert undistort_points(np.zeros((0, 2)), K, [0.1, 0, 0, 0], "plumb_bob").shape == (0, 2)
