"""The key-object learner's pure functions on small synthetic scenes: planes, boxes and noise."""

from __future__ import annotations

import numpy as np
import pytest

from transforms.errors import InvalidParameterError, LengthMismatchError, ShapeError
from transforms.objects import (
    CloudError,
    check_cloud,
    fuse_clouds,
    remove_planes,
    segment_candidates,
)
from transforms.objects_evidence import (
    evaluate_map,
    hand_speeds,
    interaction_support,
    match_within,
    merged_candidates,
)
from transforms.objects_params import EvidenceParams, SegmentationParams

SPACING = 0.01


def _rect(rng: np.random.Generator, origin, u, v) -> np.ndarray:
    """Points on the rectangle origin + s u + t v, every SPACING metres, jittered."""
    origin, u, v = (np.asarray(a, float) for a in (origin, u, v))
    s = np.arange(0, 1, SPACING / np.linalg.norm(u))
    t = np.arange(0, 1, SPACING / np.linalg.norm(v))
    ss, tt = np.meshgrid(s, t)
    points = origin + ss.reshape(-1, 1) * u + tt.reshape(-1, 1) * v
    return points + rng.normal(0, 0.003, points.shape)


def _box(rng: np.random.Generator, lo, hi) -> np.ndarray:
    """The faces of a box a camera could see: its top and four sides (not the bottom)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    dx, dy, dz = np.diag(hi - lo)
    faces = [_rect(rng, lo + dz, dx, dy), _rect(rng, lo, dx, dz), _rect(rng, lo, dy, dz),
             _rect(rng, lo + dy, dx, dz), _rect(rng, lo + dx, dy, dz)]
    return np.concatenate(faces)


BOXES = {  # name: (lo, hi)
    "kettle": ((0.8, 2.3, 0.9), (1.0, 2.5, 1.15)),  # on the counter top
    "bin": ((2.0, 1.0, 0.0), (2.4, 1.4, 0.6)),  # on the floor
    "dispenser": ((0.0, 1.2, 1.2), (0.12, 1.5, 1.5)),  # against the wall
}


def _scene(seed: int = 0) -> np.ndarray:
    """A 3 m x 3 m room corner: floor, a wall, a counter (top and front), three boxes, outliers."""
    rng = np.random.default_rng(seed)
    parts = [
        _rect(rng, (0, 0, 0), (3, 0, 0), (0, 3, 0)),  # floor
        _rect(rng, (0, 0, 0), (0, 3, 0), (0, 0, 2.4)),  # wall x = 0
        _rect(rng, (0.5, 2.2, 0.9), (2.0, 0, 0), (0, 0.8, 0)),  # counter top, 1.6 m2
        _rect(rng, (0.5, 2.2, 0.0), (2.0, 0, 0), (0, 0, 0.9)),  # counter front
    ]
    boxes = [_box(rng, lo, hi) for lo, hi in BOXES.values()]
    outliers = rng.uniform((0, 0, 0), (3, 3, 2.4), (300, 3))
    return np.concatenate([*parts, *boxes, outliers])


@pytest.fixture(scope="module")
def scene() -> np.ndarray:
    return _scene()


def test_check_cloud_drops_non_finite_points() -> None:
    rng = np.random.default_rng(1)
    points = rng.uniform(0, 1, (100, 3))
    points[:5] = np.nan
    assert check_cloud(points, "c").shape == (95, 3)


@pytest.mark.parametrize("points, problem", [
    (np.zeros((0, 3)), "fewer than"),
    (np.full((50, 3), np.nan), "fewer than"),
    (np.zeros((50, 3)), "degenerate"),
    (np.column_stack([np.linspace(0, 1, 50), np.zeros(50), np.zeros(50)]), "degenerate"),
])
def test_check_cloud_rejects_empty_and_degenerate_clouds(points: np.ndarray,
                                                         problem: str) -> None:
    with pytest.raises(CloudError, match=problem) as info:
        check_cloud(points, "file/cloud_3")
    assert info.value.cloud == "file/cloud_3"


def test_check_cloud_wants_n_by_3() -> None:
    with pytest.raises(ShapeError):
        check_cloud(np.zeros((10, 2)), "c")


def test_fuse_clouds_downsamples_on_the_voxel_grid(scene) -> None:
    points = scene
    once = fuse_clouds([points], 0.03)
    twice = fuse_clouds([points, points], 0.03)
    assert len(once) < len(points) / 4
    np.testing.assert_allclose(once, twice)
    assert (np.diff(once[:, 0]) >= 0).all()  # sorted, not in Open3D's hash order


def test_remove_planes_removes_floor_wall_and_counter_but_not_the_boxes(scene) -> None:
    points = scene
    params = SegmentationParams()
    down = fuse_clouds([points], params.voxel_size_m)
    keep, planes = remove_planes(down, params)
    assert len(planes.model) >= 3
    for name, (lo, hi) in BOXES.items():
        # The box's faces away from the planes it stands on or leans against.
        lo_, hi_ = np.add(lo, (-0.02, -0.02, 0.05)), np.add(hi, 0.02)
        on_box = ((down >= lo_) & (down <= hi_)).all(axis=1) & (down[:, 0] > 0.05)
        assert on_box.sum() > 50
        assert keep[on_box].mean() > 0.8, name
    floor = (np.abs(down[:, 2]) < 0.01) & (down[:, 0] > 0.1) & (down[:, 1] < 2.0)
    wall = (np.abs(down[:, 0]) < 0.01) & (down[:, 2] > 0.1) & (down[:, 1] < 1.0)
    top = (np.abs(down[:, 2] - 0.9) < 0.01) & (down[:, 0] > 1.2)
    for name, where in (("floor", floor), ("wall", wall), ("counter top", top)):
        assert where.sum() > 100
        assert keep[where].mean() < 0.05, name


def test_segment_candidates_finds_the_boxes_deterministically(scene) -> None:
    points = scene
    params = SegmentationParams()
    first = segment_candidates([points], params)
    again = segment_candidates([points], params)
    np.testing.assert_array_equal(first.candidates.centroid, again.candidates.centroid)
    found = first.candidates
    assert len(found) <= 6
    assert (np.diff(found.centroid[:, 0]) >= 0).all()
    for name, (lo, hi) in BOXES.items():
        truth = (np.asarray(lo) + np.asarray(hi)) / 2
        distance = np.linalg.norm(found.centroid - truth, axis=1)
        k = distance.argmin()
        assert distance[k] < 0.1, name
        np.testing.assert_allclose(found.extent[k], np.subtract(hi, lo), atol=0.1)
        assert found.n_points[k] > params.candidate_min_points
    assert (found.extent.max(axis=1) <= params.candidate_max_extent_m).all()
    assert first.downsampled_points < first.fused_points
    assert len(first.points) == len(first.member)
    assert set(first.member.tolist()) == set(range(len(found)))


def test_segment_candidates_of_a_bare_room_is_empty() -> None:
    rng = np.random.default_rng(2)
    floor = _rect(rng, (0, 0, 0), (3, 0, 0), (0, 3, 0))
    wall = _rect(rng, (0, 0, 0), (0, 3, 0), (0, 0, 2.4))
    assert len(segment_candidates([floor, wall], SegmentationParams()).candidates) == 0


@pytest.mark.parametrize("field, value", [("voxel_size_m", 0.0), ("cluster_eps_m", -1.0),
                                          ("cluster_min_points", 0), ("max_planes", -1),
                                          ("horizontal_tolerance", 1.0)])
def test_segmentation_params_are_validated(field: str, value: float) -> None:
    with pytest.raises(InvalidParameterError, match=field):
        SegmentationParams(**{field: value})


def test_evidence_params_are_validated() -> None:
    with pytest.raises(InvalidParameterError, match="min_support"):
        EvidenceParams(min_support=0)
    with pytest.raises(InvalidParameterError, match="reach_m"):
        EvidenceParams(reach_m=float("nan"))


def test_hand_speeds_per_track() -> None:
    track = np.array([0, 0, 0, 1, 1])
    t = np.array([0, 1, 2, 2, 5]) * 10**9 // 2  # half-second steps; a 1.5 s step in track 1
    xyz = np.array([[0, 0, 0], [0.1, 0, 0], [0.1, 0, 0], [5, 5, 5], [5, 5.3, 5]], float)
    speed = hand_speeds(track, t, xyz, max_gap_s=2.0)
    np.testing.assert_allclose(speed, [np.nan, 0.2, 0.0, np.nan, 0.2], equal_nan=True)
    assert np.isnan(hand_speeds(track, t, xyz, max_gap_s=1.0)[4])
    with pytest.raises(LengthMismatchError):
        hand_speeds(track[:2], t, xyz)


def test_interaction_support_counts_slow_hands_within_reach_for_the_nearest() -> None:
    points = np.array([[0, 0, 1], [0.1, 0, 1], [1, 0, 1], [1.1, 0, 1]], float)
    member = np.array([0, 0, 1, 1])
    hands = np.array([[0.05, 0.1, 1],   # slow, near candidate 0
                      [0.05, 0.1, 1],   # fast: not counted
                      [0.9, 0.0, 1.1],  # slow, near candidate 1
                      [0.5, 0.0, 1.0],  # slow, out of reach of both
                      [np.nan] * 3])    # not seen
    speed = np.array([0.01, 1.0, 0.05, 0.0, 0.0])
    counts = interaction_support(points, member, 2, hands, speed, EvidenceParams(reach_m=0.2))
    np.testing.assert_array_equal(counts, [1, 1])
    wide = interaction_support(points, member, 2, hands, speed, EvidenceParams(reach_m=0.45))
    np.testing.assert_array_equal(wide, [2, 1])  # the middle hand goes to the nearer only


def test_match_within_maximises_pairs_inside_the_radius() -> None:
    a = np.array([[0, 0, 0], [1, 0, 0], [5, 5, 5]], float)
    b = np.array([[0.15, 0, 0], [0.9, 0, 0], [0.05, 0, 0]], float)
    ia, ib, d = match_within(a, b, 0.2)
    assert ia.tolist() == [0, 1]
    assert ib.tolist() == [2, 1]
    np.testing.assert_allclose(d, [0.05, 0.1])
    # A greedy nearest-first choice would leave one of them unmatched.
    ia, ib, _ = match_within(np.array([[0, 0, 0], [0.25, 0, 0]]),
                             np.array([[0.1, 0, 0], [-0.2, 0, 0]]), 0.3)
    assert sorted(zip(ia.tolist(), ib.tolist(), strict=True)) == [(0, 1), (1, 0)]
    assert len(match_within(np.zeros((0, 3)), b, 0.3)[0]) == 0


def test_evaluate_map_precision_recall_and_error() -> None:
    reference = np.array([[0, 0, 0], [2, 0, 0], [4, 0, 0], [6, 0, 0]], float)
    learned = np.array([[0.1, 0, 0], [2, 0.2, 0], [9, 9, 9]], float)
    result = evaluate_map(learned, reference, 0.3)
    assert (result.matched, result.n_learned, result.n_reference) == (2, 3, 4)
    assert result.precision == pytest.approx(2 / 3)
    assert result.recall == pytest.approx(0.5)
    assert result.position_error_m == pytest.approx(0.15)
    empty = evaluate_map(np.zeros((0, 3)), reference)
    assert empty.precision == 0 and empty.recall == 0 and np.isnan(empty.position_error_m)


def test_merged_candidates_hold_a_known_position() -> None:
    lo = np.array([[0, 0, 0], [2, 2, 2]], float)
    hi = np.array([[1, 1, 1], [3, 3, 3]], float)
    merged = merged_candidates(lo, hi, np.array([[0.5, 0.5, 0.5]]))
    assert merged.tolist() == [True, False]
    assert merged_candidates(lo, hi, np.zeros((0, 3))).tolist() == [False, False]
