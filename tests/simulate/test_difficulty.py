"""The sources of difficulty: each does what its switch says, and only when it is on."""

from __future__ import annotations

import dataclasses
import datetime as dt

import numpy as np
import pytest

from simulate import difficulty as knobs
from simulate import tracker_faults
from simulate.activities import CLASSES, routine_weights
from simulate.body import J
from simulate.day import simulate_day
from simulate.difficulty import Difficulty
from simulate.errors import SimulationParamsError
from simulate.geometry import CameraModel, CameraPose
from simulate.planner import Plan, Planner
from simulate.world import default_world

DATE = dt.date(2026, 12, 7)


def test_specs_parse_and_print_back() -> None:
    assert Difficulty.parse("all") == Difficulty()
    assert Difficulty.parse("none") == Difficulty.none()
    one_off = Difficulty.parse("all,-hand_snap")
    assert not one_off.hand_snap and one_off.jitter
    assert Difficulty.parse("jitter,edge_loss") == dataclasses.replace(
        Difficulty.none(), jitter=True, edge_loss=True)
    for spec in ("all", "none", "all,-hand_snap", "jitter,edge_loss"):
        assert Difficulty.parse(Difficulty.parse(spec).spec()) == Difficulty.parse(spec)
    with pytest.raises(SimulationParamsError, match="hand_snap"):
        Difficulty.parse("all,-hand_snapp")


def test_box_distance_by_hand() -> None:
    lo, hi = np.array([[0.0, 0.0, 0.0]]), np.array([[1.0, 1.0, 1.0]])
    points = np.array([[0.5, 0.5, 0.5], [2.0, 0.5, 0.5], [2.0, 3.0, 1.0]])
    assert np.allclose(tracker_faults.box_distance(points, lo, hi)[:, 0],
                       [0.0, 1.0, np.hypot(1.0, 2.0)])


def test_lost_joints_freeze_at_their_last_position() -> None:
    reported = np.arange(5 * 15 * 3, dtype=float).reshape(5, 15, 3)
    lost = np.zeros((5, 15), bool)
    lost[2:4, 3] = True  # lost at frames 2 and 3, back at 4
    lost[0:2, 7] = True  # lost from the start: nothing to hold, reported as is
    out = tracker_faults.freeze_lost(reported, lost)
    assert np.array_equal(out[2, 3], reported[1, 3]) and np.array_equal(out[3, 3], reported[1, 3])
    assert np.array_equal(out[4, 3], reported[4, 3])
    assert np.array_equal(out[:2, 7], reported[:2, 7])
    assert np.array_equal(out[:, 0], reported[:, 0])


def test_joints_at_the_image_edge_are_lost() -> None:
    model = CameraModel()
    # Optical frame: x right, z forward; at 2 m the image's half-width is 2 tan(29 deg).
    half = 2.0 * np.tan(model.h_fov / 2)
    cam = np.array([[[0.0, 0.0, 2.0], [0.97 * half, 0.0, 2.0], [1.2 * half, 0.0, 2.0]]])
    assert tracker_faults.edge_lost(cam, model)[0].tolist() == [False, True, True]


def _camera() -> CameraPose:
    return CameraPose(0.0, 0.0, 0.0, 0.0, 0.0)


def test_a_hand_touching_an_object_lands_on_it_and_stays_a_moment(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(knobs, "SNAP_PROB", 1.0)
    box = (np.array([[2.0, -0.1, 0.9]]), np.array([[2.2, 0.1, 1.1]]))
    joints = np.zeros((40, 15, 3))
    joints[:, :, 0] = 1.0
    joints[10:20, J["right_hand"]] = [1.97, 0.0, 1.0]  # 3 cm from the box for 10 frames
    camera = _camera()
    cam = camera.to_camera(joints)
    out = tracker_faults.snap_hands(cam, joints, camera, box, 0.25, np.random.default_rng(1))
    centre = camera.to_camera(np.array([2.1, 0.0, 1.0]))
    assert np.linalg.norm(out[10:20, J["right_hand"]] - centre, axis=-1).max() < 0.08
    assert np.linalg.norm(out[20, J["right_hand"]] - centre) < 0.08  # held after it leaves
    assert np.array_equal(out[30:, J["right_hand"]], cam[30:, J["right_hand"]])
    assert np.array_equal(out[:10], cam[:10])
    assert np.array_equal(out[:, J["left_hand"]], cam[:, J["left_hand"]])


def test_a_large_object_pulls_the_trunk_and_a_small_one_does_not(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(knobs, "MERGE_PROB", 1.0)
    joints = np.zeros((20, 15, 3))
    joints[..., 0], joints[..., 2] = 1.0, 1.2
    camera = _camera()
    cam = camera.to_camera(joints)
    fridge = (np.array([[1.2, -0.4, 0.0]]), np.array([[1.9, 0.4, 1.8]]))  # 0.2 m away, 1 m^3
    out = tracker_faults.merge_objects(cam, joints, camera, fridge, np.random.default_rng(0))
    towards = camera.to_camera(np.array([1.55, 0.0, 0.9])) - cam[10, J["torso"]]
    moved = out[10, J["torso"]] - cam[10, J["torso"]]
    assert np.dot(moved, towards) > 0.1 * np.dot(towards, towards)
    assert np.array_equal(out[:, J["left_hand"]], cam[:, J["left_hand"]])
    kettle = (np.array([[1.2, -0.1, 0.9]]), np.array([[1.4, 0.1, 1.15]]))  # 0.01 m^3
    out = tracker_faults.merge_objects(cam, joints, camera, kettle, np.random.default_rng(0))
    assert np.array_equal(out, cam)


def _visit(difficulty: Difficulty, activity: str, nested: str | None = None,
           seed: int = 0) -> Plan:
    world = default_world()
    plan = Plan(1, 1.75)
    p = Planner(plan, np.random.default_rng(seed), world, 36000.0, (1.5, 3.6), difficulty,
                np.random.default_rng(seed + 1))
    p.act(CLASSES[activity], nested=CLASSES[nested] if nested else None)
    return plan


def test_shared_objects_send_a_hand_to_the_neighbouring_object() -> None:
    sink = np.array(default_world().key_objects["sink"].interaction)

    def nearest_to_sink(plan: Plan) -> float:
        return min(float(np.linalg.norm(ev.p0 - sink)) for ev in plan.events if not ev.body)

    on = dataclasses.replace(Difficulty.none(), shared_objects=True)
    assert nearest_to_sink(_visit(on, "use_kettle")) < 0.2
    assert nearest_to_sink(_visit(Difficulty.none(), "use_kettle")) > 0.3


def test_a_nested_activity_lies_inside_the_clip_of_the_one_it_interrupts() -> None:
    plan = _visit(Difficulty.none(), "use_kettle", nested="take_tea_coffee")
    outer = next(e for e in plan.episodes if e.name == "use_kettle")
    inner = next(e for e in plan.episodes if e.name == "take_tea_coffee")
    assert outer.t0 < inner.t0 < inner.t1 < outer.t1
    # The kettle's hand events stop while the tea is made and go on after it.
    kettle = np.array(default_world().key_objects["kettle"].interaction)
    near_kettle = [ev for ev in plan.events if np.linalg.norm(ev.p0 - kettle) < 0.3]
    assert any(ev.t1 <= inner.t0 for ev in near_kettle)
    assert any(ev.t0 >= inner.t1 for ev in near_kettle)


def test_interruptions_pause_activities_only_when_on() -> None:
    def paused(difficulty: Difficulty) -> int:
        """Visits with a look at the phone in the middle of the activity."""
        count = 0
        for seed in range(20):
            plan = _visit(difficulty, "wash_cup", seed=seed)
            episode = plan.episodes[0]
            count += any(ev.body and episode.t0 < ev.t0 < episode.t1 for ev in plan.events)
        return count

    assert paused(Difficulty.none()) == 0
    assert paused(dataclasses.replace(Difficulty.none(), interruptions=True)) >= 6


def _day(difficulty: Difficulty):
    world = default_world()
    return simulate_day(DATE, seed=5, people=30, robots=1, n_waypoints=4, log_period=8 / 30,
                        sweeps=False, world=world, difficulty=difficulty)


def test_annotators_boundaries_are_off_by_seconds_only_with_boundary_noise() -> None:
    clean = _day(Difficulty.none()).recordings[0]
    noisy = _day(dataclasses.replace(Difficulty.none(), boundary_noise=True)).recordings[0]
    # Boundary noise draws from the annotators' own stream: the tracks are the same.
    assert [t.uuid for t in clean.tracks] == [t.uuid for t in noisy.tracks]
    exact = {(a.uuid, a.label): (a.start_frame, a.end_frame) for a in clean.annotations}
    shifts = []
    for a in noisy.annotations:
        start, end = exact[(a.uuid, a.label)]
        shifts += [a.start_frame - start, a.end_frame - end]
    most = round(knobs.BOUNDARY_MAX_S / (8 / 30))
    assert max(abs(s) for s in shifts) <= most and np.mean(np.abs(shifts)) > 1.0


def test_partial_views_annotate_more_of_what_is_seen_in_part() -> None:
    clean = _day(Difficulty.none()).recordings[0]
    partial = _day(dataclasses.replace(Difficulty.none(), partial_views=True)).recordings[0]
    assert len(partial.annotations) > len(clean.annotations)


def test_routine_weights_still_sum_to_one() -> None:
    assert routine_weights().sum() == pytest.approx(1.0)


def test_a_bad_difficulty_on_the_command_line_is_one_line(tmp_path, capsys) -> None:
    from pipeline.cli import main

    status = main(["simulate", "--out", str(tmp_path / "logs"), "--days", "1",
                   "--difficulty", "all,-hand_snapp"])
    err = capsys.readouterr().err.strip()
    assert status == 1 and len(err.splitlines()) == 1
    assert "difficulty" in err and "hand_snap" in err and "Traceback" not in err
    assert not (tmp_path / "logs").exists()
