"""The joint sets: names, published orders, the mean and min-score rules."""

from __future__ import annotations

import numpy as np
import pytest

from pose.errors import PoseError
from pose.joint_sets import JOINT_SETS, JointSet, joint_set_for, map_to_awh, mapping_matrix
from warehouse.tables import JOINT_NAMES

# Written out from the COCO keypoint annotations' "keypoints" list, not from the module.
COCO_PUBLISHED = [
    "nose",
    "left_eye",
    "right_eye",
    "left_ear",
    "right_ear",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_hip",
    "right_hip",
    "left_knee",
    "right_knee",
    "left_ankle",
    "right_ankle",
]

# OpenPose doc/02_output.md, POSE_BODY_25_BODY_PARTS 0..24.
BODY25_PUBLISHED = [
    "Nose",
    "Neck",
    "RShoulder",
    "RElbow",
    "RWrist",
    "LShoulder",
    "LElbow",
    "LWrist",
    "MidHip",
    "RHip",
    "RKnee",
    "RAnkle",
    "LHip",
    "LKnee",
    "LAnkle",
    "REye",
    "LEye",
    "REar",
    "LEar",
    "LBigToe",
    "LSmallToe",
    "LHeel",
    "RBigToe",
    "RSmallToe",
    "RHeel",
]

# mmpose configs/_base_/datasets/mpii.py, ids 0..15.
MPII_PUBLISHED = [
    "right_ankle",
    "right_knee",
    "right_hip",
    "left_hip",
    "left_knee",
    "left_ankle",
    "pelvis",
    "thorax",
    "upper_neck",
    "head_top",
    "right_wrist",
    "right_elbow",
    "right_shoulder",
    "left_shoulder",
    "left_elbow",
    "left_wrist",
]


@pytest.mark.parametrize("joint_set", JOINT_SETS.values(), ids=lambda s: s.name)
def test_names_are_unique_and_sources_exist(joint_set: JointSet) -> None:
    assert len(set(joint_set.joints)) == len(joint_set.joints)
    assert set(joint_set.sources) <= set(JOINT_NAMES)
    for theirs in joint_set.sources.values():
        assert theirs and set(theirs) <= set(joint_set.joints)


@pytest.mark.parametrize("joint_set", JOINT_SETS.values(), ids=lambda s: s.name)
def test_rows_of_the_mapping_sum_to_one(joint_set: JointSet) -> None:
    matrix = mapping_matrix(joint_set)
    assert matrix.shape == (15, len(joint_set.joints))
    np.testing.assert_allclose(matrix.sum(axis=1), 1.0)


def test_published_orders() -> None:
    assert list(JOINT_SETS["coco17"].joints) == COCO_PUBLISHED
    assert list(JOINT_SETS["halpe26"].joints[:17]) == COCO_PUBLISHED
    assert JOINT_SETS["halpe26"].joints[17:20] == ("head", "neck", "hip")
    assert list(JOINT_SETS["body25"].joints) == BODY25_PUBLISHED
    assert list(JOINT_SETS["mpii16"].joints) == MPII_PUBLISHED
    assert JOINT_SETS["awh15"].joints == JOINT_NAMES


def test_awh15_is_the_identity() -> None:
    np.testing.assert_array_equal(mapping_matrix(JOINT_SETS["awh15"]), np.eye(15))


def _coco_example() -> tuple[np.ndarray, np.ndarray]:
    xy = np.zeros((1, 17, 2))
    score = np.full((1, 17), 0.9)
    at = {name: k for k, name in enumerate(COCO_PUBLISHED)}
    xy[0, at["left_shoulder"]] = (100.0, 50.0)
    xy[0, at["right_shoulder"]] = (60.0, 54.0)
    xy[0, at["left_hip"]] = (96.0, 150.0)
    xy[0, at["right_hip"]] = (64.0, 146.0)
    xy[0, at["left_ear"]] = (84.0, 10.0)
    xy[0, at["right_ear"]] = (76.0, 12.0)
    xy[0, at["left_wrist"]] = (120.0, 140.0)
    score[0, at["right_shoulder"]] = 0.3
    score[0, at["left_hip"]] = 0.2
    return xy, score


def test_hand_computed_coco_example() -> None:
    xy, score = _coco_example()
    ours, ours_score = map_to_awh(xy, score, JOINT_SETS["coco17"])
    joint = {name: j for j, name in enumerate(JOINT_NAMES)}
    np.testing.assert_allclose(ours[0, joint["neck"]], (80.0, 52.0))
    np.testing.assert_allclose(ours[0, joint["torso"]], (80.0, 100.0))
    np.testing.assert_allclose(ours[0, joint["head"]], (80.0, 11.0))
    np.testing.assert_allclose(ours[0, joint["left_hand"]], (120.0, 140.0))
    # The min-score rule: a mean joint is as sure as its least sure source.
    assert ours_score[0, joint["neck"]] == pytest.approx(0.3)
    assert ours_score[0, joint["torso"]] == pytest.approx(0.2)
    assert ours_score[0, joint["head"]] == pytest.approx(0.9)


def test_a_nan_source_makes_only_its_joints_nan() -> None:
    xy, score = _coco_example()
    xy[0, COCO_PUBLISHED.index("nose")] = np.nan  # no source of any joint of ours
    xy[0, COCO_PUBLISHED.index("right_hip")] = np.nan
    ours, _ = map_to_awh(xy, score, JOINT_SETS["coco17"])
    bad = {JOINT_NAMES.index(j) for j in ("torso", "right_hip")}
    for j in range(15):
        assert np.isnan(ours[0, j]).all() == (j in bad), JOINT_NAMES[j]


def test_absent_joints_are_nan_with_score_zero() -> None:
    partial = JointSet("upper", ("a", "b"), {"left_hand": ("a",), "neck": ("a", "b")})
    xy = np.array([[[1.0, 2.0], [3.0, 4.0]]])
    ours, score = map_to_awh(xy, np.array([[0.5, 0.7]]), partial)
    assert ours.shape == (1, 15, 2) and score.shape == (1, 15)
    given = [JOINT_NAMES.index("neck"), JOINT_NAMES.index("left_hand")]
    np.testing.assert_allclose(ours[0, given], [[2.0, 3.0], [1.0, 2.0]])
    np.testing.assert_allclose(score[0, given], [0.5, 0.5])
    rest = np.setdiff1d(np.arange(15), given)
    assert np.isnan(ours[0, rest]).all()
    assert (score[0, rest] == 0).all()
    assert not mapping_matrix(partial)[rest].any()


def test_empty_batch() -> None:
    ours, score = map_to_awh(np.zeros((0, 17, 2)), np.zeros((0, 17)), JOINT_SETS["coco17"])
    assert ours.shape == (0, 15, 2) and score.shape == (0, 15)


def test_wrong_shapes_are_refused() -> None:
    with pytest.raises(PoseError, match="coco17"):
        map_to_awh(np.zeros((1, 15, 2)), np.zeros((1, 15)), JOINT_SETS["coco17"])


def test_bad_tables_are_refused() -> None:
    with pytest.raises(PoseError, match="more than once"):
        JointSet("x", ("a", "a"), {})
    with pytest.raises(PoseError, match="not among its joints"):
        JointSet("x", ("a",), {"neck": ("b",)})
    with pytest.raises(PoseError, match="not one of ours"):
        JointSet("x", ("a",), {"nose": ("a",)})


@pytest.mark.parametrize(
    ("count", "name"),
    [(15, "awh15"), (17, "coco17"), (26, "halpe26"), (25, "body25"), (16, "mpii16")],
)
def test_joint_set_by_count(count: int, name: str) -> None:
    assert joint_set_for(None, count) is JOINT_SETS[name]


def test_joint_set_by_name_wins_over_count() -> None:
    assert joint_set_for("mpii16", 17) is JOINT_SETS["mpii16"]


def test_unknown_name_or_count_says_what_exists() -> None:
    with pytest.raises(PoseError, match=r"unknown joint set 'h36m'.*coco17.*refine\.joint_set"):
        joint_set_for("h36m", 17)
    with pytest.raises(PoseError, match=r"outputs 133 joints.*refine\.joint_set.*halpe26"):
        joint_set_for(None, 133)
