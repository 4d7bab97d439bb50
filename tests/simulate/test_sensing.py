"""The skeleton tracker model: what is reported, at what rate, and its known failures."""

from __future__ import annotations

import numpy as np

from simulate.behaviour import Plan
from simulate.body import Dimensions, J, pose_sequence
from simulate.day import DayResult
from simulate.geometry import CameraModel, CameraPose
from simulate.sensing import PersonFrames, sense_session

PERIOD = 8 / 30


def test_joints_out_of_view_have_confidence_zero(day_in_memory: DayResult) -> None:
    rec = day_in_memory.recordings[0]
    model = CameraModel()
    hidden = total = 0
    for tr in rec.tracks:
        cam = rec.day.sessions[tr.session].camera.to_camera(tr.truth)
        out = ~model.in_view(cam)
        assert (tr.conf[out] == 0).all()
        hidden += int((tr.conf == 0).sum())
        total += tr.conf.size
    assert 0 < hidden < total


def test_logger_rate_uuids_and_tracking_loss(day_in_memory: DayResult) -> None:
    rec = day_in_memory.recordings[0]
    uuids = [tr.uuid for tr in rec.tracks]
    assert len(set(uuids)) == len(uuids) and all(len(u) == 32 for u in uuids)
    for tr in rec.tracks:
        assert (np.diff(tr.frame) == 1).all()  # consecutive logged frames
        stamps = day_in_memory.stamp_ns(tr.frame)
        assert np.allclose(np.diff(stamps), PERIOD * 1e9, atol=1)
    people = [tr.person_id for tr in rec.tracks]
    assert len(set(people)) < len(people)  # someone was lost and found again: a new uuid


def _standing(facing: float) -> PersonFrames:
    plan = Plan(1, 1.75)
    plan.knot_t, plan.knot_xy = [0.0, 30.0], [(2.5, 0.0), (2.5, 0.0)]
    plan.head_t, plan.head_a = [0.0, 30.0], [facing, facing]
    frames = np.arange(1, int(30 / PERIOD))
    joints, heading = pose_sequence(plan, Dimensions.draw(1.75, np.random.default_rng(0)),
                                    frames * PERIOD)
    return PersonFrames(1, frames, joints, heading)


def _shoulder_side(facing: float, seed: int) -> float:
    camera = CameraPose(0.0, 0.0, 0.0, 0.0, 0.15)
    no_boxes = (np.zeros((0, 3)), np.zeros((0, 3)))
    (track,) = sense_session([_standing(facing)], camera, (0, 200), CameraModel(), no_boxes,
                             PERIOD, 0, np.random.default_rng(seed), 0)
    return float(np.median(track.cam[:, J["left_shoulder"], 0]))


def test_people_facing_away_come_out_mirrored() -> None:
    # Facing the camera, a person's left shoulder is on the image's right (x > 0).
    assert all(_shoulder_side(np.pi, s) > 0 for s in range(5))
    # Facing away, the tracker (assuming a frontal person) mostly swaps left and right.
    swapped = [_shoulder_side(0.0, s) > 0 for s in range(20)]
    assert sum(swapped) >= 12
