"""The 2D error figures a pose refinement is judged by: which joints fail, which count."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ingest.msgs.definitions import JOINT_NAMES
from pose.evaluation import (
    ErrorComparison,
    compare_errors,
    facing_camera,
    failing_joints,
    in_image,
    joint_errors,
    lateral_joints,
)

HEAD, LEFT_HAND, RIGHT_HAND = (JOINT_NAMES.index(n) for n in ("head", "left_hand", "right_hand"))


def test_failing_joints_are_snapped_ones_and_every_side_of_a_mirrored_frame() -> None:
    snapped = np.zeros((2, 15), bool)
    snapped[0, RIGHT_HAND] = True
    failing = failing_joints(snapped, np.array([False, True]))
    assert np.flatnonzero(failing[0]).tolist() == [RIGHT_HAND]
    assert np.array_equal(failing[1], lateral_joints())
    assert lateral_joints().sum() == 12 and not lateral_joints()[HEAD]


def test_in_image_uses_pixel_centres() -> None:
    uv = np.array([[-0.4, 0.0], [-0.6, 0.0], [639.4, 479.4], [639.6, 10.0], [np.nan, 1.0]])
    assert in_image(uv, (480, 640)).tolist() == [True, False, True, False, False]


def test_joint_errors_average_euclidean_pixels_of_the_mask() -> None:
    true = np.zeros((1, 2, 2))
    pred = np.array([[[3.0, 4.0], [100.0, 0.0]]])
    assert joint_errors(pred, true, np.array([[True, False]])) == 5.0
    assert math.isnan(joint_errors(pred, true, np.zeros((1, 2), bool)))


def test_compare_errors_counts_joints_the_tracker_reported_inside_the_image() -> None:
    n = 2
    true = np.zeros((n, 15, 2))
    reported = true + np.array([10.0, 0.0])
    reported[0, HEAD] = np.nan  # not tracked: counted for neither
    predicted = true + np.array([0.0, 2.0])
    inside = np.ones((n, 15), bool)
    inside[1, HEAD] = False
    visible = np.ones((n, 15), bool)
    visible[:, LEFT_HAND] = False
    snapped = np.zeros((n, 15), bool)
    snapped[0, LEFT_HAND] = True
    errors = compare_errors(reported, predicted, true, inside, visible, snapped,
                            np.array([False, True]))
    assert errors["all"] == ErrorComparison(28, 10.0, 2.0)
    assert errors["all"].reduction == pytest.approx(0.8)
    assert errors["visible"].joints == 26
    assert errors["failing"].joints == 1 + 12 and errors["snapped"].joints == 1
    assert errors["swapped"].joints == 12 and errors["failing_visible"].joints == 11


def test_facing_is_read_from_which_side_the_left_shoulder_is_on() -> None:
    uv = np.zeros((3, 15, 2))
    left, right = JOINT_NAMES.index("left_shoulder"), JOINT_NAMES.index("right_shoulder")
    uv[:, left, 0], uv[:, right, 0] = [300.0, 200.0, np.nan], [200.0, 300.0, 250.0]
    facing = facing_camera(uv)
    assert facing[:2].tolist() == [1.0, 0.0] and math.isnan(facing[2])
    errors = compare_errors(uv, uv, uv, np.ones((3, 15), bool), np.ones((3, 15), bool),
                            np.zeros((3, 15), bool), np.zeros(3, bool))
    assert errors["facing_camera"].joints == errors["facing_away"].joints == 15  # not frame 2
