"""Which joints take the model's pixel: nearest stamps within a tolerance, and the reasons a
joint keeps the tracker's position."""

from __future__ import annotations

import numpy as np

from pose.merge import choose_joints, nearest_stamps, tracked_joints


def test_nearest_stamps_within_the_tolerance() -> None:
    images = np.array([100, 200, 300], np.int64)
    stamps = np.array([100, 149, 150, 151, 260, 279, 281, 0, 400], np.int64)
    got = nearest_stamps(stamps, images, tolerance_ns=20)
    assert got.tolist() == [0, -1, -1, -1, -1, -1, 2, -1, -1]
    assert nearest_stamps(stamps, images, tolerance_ns=50).tolist() == \
        [0, 0, 0, 1, 2, 2, 2, -1, -1]  # 150: equally near 100 and 200, the earlier
    assert nearest_stamps(stamps, images[:0], 50).tolist() == [-1] * len(stamps)
    assert nearest_stamps(stamps[:0], images, 50).tolist() == []
    assert nearest_stamps(np.array([200]), images, 0).tolist() == [1]  # inclusive


def test_each_joint_has_one_reason() -> None:
    xyz = np.ones((3, 15, 3))
    confidence = np.ones((3, 15))
    confidence[:, 0] = 0  # not tracked
    xyz[:, 1, 2] = -1.0  # behind the camera
    xyz[:, 2, 0] = np.nan
    tracked = tracked_joints(xyz, confidence)
    assert not tracked[:, :3].any() and tracked[:, 3:].all()
    model = np.full((3, 15, 3), 2.0)
    model[:, 4] = np.nan  # the set cannot give it
    score = np.full((3, 15), 0.5)
    score[:, 5] = 0.1
    has_image = np.array([True, False, True])
    choice = choose_joints(tracked, has_image, model, score, min_score=0.3)
    masks = np.stack([choice.refined, choice.no_image, choice.weak, choice.untracked])
    assert (masks.sum(axis=0) == 1).all()
    assert choice.untracked[:, :3].all()
    assert choice.no_image[1, 3:].all() and not choice.refined[1].any()
    assert choice.weak[[0, 2]][:, [4, 5]].all()
    assert choice.refined[[0, 2]][:, 6:].all() and choice.refined[0, 3]


def test_a_person_the_tracker_mirrored_is_told_from_their_pixels() -> None:
    from ingest.msgs.definitions import JOINT_NAMES
    from pose.merge import MIRROR, mirrored_people

    left, right = JOINT_NAMES.index("left_hand"), JOINT_NAMES.index("right_hand")
    assert MIRROR[left] == right and MIRROR[right] == left
    assert MIRROR[JOINT_NAMES.index("head")] == JOINT_NAMES.index("head")
    tracker = np.full((3, 15, 2), np.nan)
    tracker[:, left], tracker[:, right] = (100.0, 50.0), (200.0, 50.0)
    model = tracker.copy()
    model[1, left], model[1, right] = (195.0, 52.0), (104.0, 49.0)  # the other way round
    model[2] = np.nan  # the model found nothing: no evidence either way
    assert mirrored_people(model, tracker).tolist() == [False, True, False]


def test_a_refined_joint_keeps_the_depth_of_the_same_body_joint() -> None:
    from ingest.msgs.definitions import JOINT_NAMES
    from pose.merge import same_joint_depths

    depth = np.tile(np.arange(15, dtype=float), (2, 1))
    got = same_joint_depths(depth, np.array([False, True]))
    assert got[0].tolist() == list(range(15))
    hand = JOINT_NAMES.index("left_hand")
    assert got[1, hand] == JOINT_NAMES.index("right_hand")  # the tracker's "right" hand
    assert got[1, JOINT_NAMES.index("torso")] == JOINT_NAMES.index("torso")
    depth[1, JOINT_NAMES.index("right_foot")] = np.nan  # no counterpart depth: its own
    assert same_joint_depths(depth, np.array([False, True]))[1, JOINT_NAMES.index("left_foot")] \
        == JOINT_NAMES.index("left_foot")
