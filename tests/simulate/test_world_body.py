"""The world's layout, people's plans and the body model."""

from __future__ import annotations

import itertools

import numpy as np

from simulate.activities import CLASSES, LABELS, PAPER_COUNTS, ROUTINES, routine_weights
from simulate.behaviour import Plan, arrival_times, plan_visit
from simulate.body import Dimensions, J, pose_sequence
from simulate.world import default_world


def test_twelve_key_objects_at_plausible_heights() -> None:
    world = default_world()
    assert len(world.key_objects) == 12
    for o in world.key_objects.values():
        assert 0.2 <= o.location[2] <= 1.8
        assert np.linalg.norm(np.subtract(o.location, o.interaction)) < 0.4
    boxes = {b.name: b for b in world.boxes}
    gap = boxes["water_cooler"].lo[0] - boxes["microwave"].hi[0]
    assert abs(gap - 0.3) < 1e-9  # as in the paper
    assert len(world.waypoints) == 6  # a robot uses 3 to 6 of them
    assert any(b.kind == "clutter" for b in world.boxes)


def test_paths_go_around_furniture() -> None:
    world = default_world()
    path = world.path((1.45, 0.5), (5.15, 1.3))
    table = next(b for b in world.boxes if b.name == "table")
    samples = np.vstack([np.linspace(a, b, 50) for a, b in itertools.pairwise(path)])
    inside = ((samples[:, 0] > table.lo[0]) & (samples[:, 0] < table.hi[0])
              & (samples[:, 1] > table.lo[1]) & (samples[:, 1] < table.hi[1]))
    assert not inside.any()


def test_routine_weights_cover_every_label() -> None:
    w = routine_weights()
    assert np.isclose(w.sum(), 1.0) and (w > 0).all() and len(w) == len(ROUTINES)
    counts = np.array([[r.count(lb) for r in ROUTINES] for lb in LABELS]) @ w
    assert (counts > 0).all()
    assert set(PAPER_COUNTS) == set(LABELS) == {c.label for c in CLASSES.values()} - {None}


def test_arrivals_are_in_the_working_day() -> None:
    t = arrival_times(500, np.random.default_rng(0)) / 3600
    assert t.min() >= 8 and t.max() <= 18
    # Lunch is busier than early morning.
    assert ((t > 12) & (t < 13.2)).sum() > 2 * ((t > 8) & (t < 9.2)).sum()


def _body(plan: Plan, rng: np.random.Generator) -> tuple[np.ndarray, Dimensions]:
    dims = Dimensions.draw(plan.height, rng)
    t = np.arange(plan.t_start, plan.t_end, 8 / 30)
    joints, _ = pose_sequence(plan, dims, t)
    return joints, dims


def test_bodies_keep_their_bone_lengths_and_stand_on_the_floor() -> None:
    rng = np.random.default_rng(5)
    world = default_world()
    weights = routine_weights()
    for i in range(10):
        for plan in plan_visit(i, 36000.0, rng, world, weights):
            joints, dims = _body(plan, rng)
            for a, b, length in (("left_shoulder", "left_elbow", dims.upper_arm),
                                 ("right_elbow", "right_hand", dims.forearm),
                                 ("left_hip", "left_knee", dims.thigh),
                                 ("right_knee", "right_foot", dims.shank)):
                d = np.linalg.norm(joints[:, J[a]] - joints[:, J[b]], axis=1)
                np.testing.assert_allclose(d, length, rtol=1e-6)
            feet = joints[:, [J["left_foot"], J["right_foot"]], 2]
            assert feet.min() > -0.05 and np.median(feet) < 0.15
            head = joints[:, J["head"], 2]
            assert np.median(head) > 0.8 * plan.height


def test_hands_reach_the_objects_of_their_activities() -> None:
    rng = np.random.default_rng(7)
    world = default_world()
    weights = routine_weights()
    reached = []
    for i in range(30):
        for plan in plan_visit(i, 40000.0, rng, world, weights):
            joints, _ = _body(plan, rng)
            t = np.arange(plan.t_start, plan.t_end, 8 / 30)[: len(joints)]
            for ep in plan.episodes:
                if ep.label is None or ep.target not in world.key_objects:
                    continue
                sel = (t >= ep.t0) & (t <= ep.t1)
                if not sel.any():
                    continue
                hands = joints[sel][:, [J["left_hand"], J["right_hand"]]].reshape(-1, 3)
                point = world.key_objects[ep.target].interaction
                reached.append(np.linalg.norm(hands - point, axis=1).min())
    assert len(reached) > 20
    assert np.quantile(reached, 0.9) < 0.25
