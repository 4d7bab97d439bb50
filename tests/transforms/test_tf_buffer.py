"""The transform buffer: interpolation, composition, no extrapolation; the robot-pose formula."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from transforms.tf_buffer import (
    NoTransformPathError,
    OutsideBufferError,
    TransformBuffer,
    robot_camera_to_map,
)


def _yaw(degrees: float) -> list[float]:
    return Rotation.from_euler("z", degrees, degrees=True).as_quat().tolist()


@pytest.fixture
def buffer() -> TransformBuffer:
    # map -> base moves from x=0 to x=10 and turns 0 -> 90 degrees over 10 ns;
    # base -> camera is static, 1 m up.
    return TransformBuffer(
        parent=["map", "map", "base"], child=["base", "base", "camera"], stamp_ns=[0, 10, 0],
        translation=[[0, 0, 0], [10, 0, 0], [0, 0, 1]],
        quaternion=[_yaw(0), _yaw(90), [0, 0, 0, 1]], is_static=[False, False, True])


def test_interpolates_translation_linearly_and_rotation_by_slerp(buffer) -> None:
    rigid = buffer.lookup("map", "camera", np.array([0, 5, 10]))
    points = rigid.apply(np.array([[[1.0, 0.0, 0.0]]] * 3))
    expected = [[1, 0, 1], [5 + np.sqrt(0.5), np.sqrt(0.5), 1], [10, 1, 1]]
    np.testing.assert_allclose(points[:, 0], expected, atol=1e-12)


def test_inverse_lookup_round_trips(buffer) -> None:
    stamps = np.array([2, 7])
    points = np.random.default_rng(0).normal(size=(2, 15, 3))
    there = buffer.lookup("map", "camera", stamps).apply(points)
    back = buffer.lookup("camera", "map", stamps).apply(there)
    np.testing.assert_allclose(back, points, atol=1e-12)


def test_no_extrapolation(buffer) -> None:
    with pytest.raises(OutsideBufferError, match="not at 11 ns"):
        buffer.lookup("map", "camera", np.array([3, 11]))


def test_unconnected_frames(buffer) -> None:
    with pytest.raises(NoTransformPathError):
        buffer.lookup("map", "elsewhere", np.array([1]))


def test_robot_formula_matches_an_equivalent_tf_chain() -> None:
    rng = np.random.default_rng(1)
    n = 6
    yaw, pan, tilt = rng.uniform(-3, 3, n), rng.uniform(-1, 1, n), rng.uniform(-0.5, 0.5, n)
    robot = np.column_stack([rng.uniform(-5, 5, (n, 2)), np.zeros(n)])
    camera = rng.normal(size=(n, 15, 3)) + np.array([0.0, 0.0, 3.0])
    quaternion = Rotation.from_euler("z", yaw[:, None]).as_quat()
    mapped = robot_camera_to_map(camera, robot, quaternion, pan, tilt, 1.66)
    # The same placement as rotations: Rz(yaw + pan) Ry(tilt) applied to the body-frame point.
    body = np.stack([camera[..., 2], -camera[..., 0], -camera[..., 1]], axis=-1)
    for k in range(n):
        rotation = Rotation.from_euler("ZY", [yaw[k] + pan[k], tilt[k]])  # Rz then Ry, intrinsic
        expected = rotation.apply(body[k]) + robot[k] + [0, 0, 1.66]
        np.testing.assert_allclose(mapped[k], expected, atol=1e-12)
    # A positive tilt looks down: a point straight ahead ends up lower than the camera.
    ahead = robot_camera_to_map(np.array([[[0.0, 0.0, 2.0]]]), np.zeros((1, 3)),
                                [[0, 0, 0, 1]], [0.0], [0.3], 1.66)
    assert ahead[0, 0, 2] < 1.66


def test_observation_outside_the_buffer_fails_with_the_reason(buffer) -> None:
    from transforms.observations import Frames, ObservationSpans
    from transforms.poses import map_poses

    n = 4
    frames = Frames(
        file_id=np.array(["f"] * n, object), recording=np.array(["r"] * n, object),
        uuid=np.array(["u"] * n, object),
        frame_id=np.array(["camera"] * n, object), log_time_ns=np.arange(n, dtype=np.int64),
        stamp_ns=np.array([2, 4, 9, 12], np.int64), camera=np.zeros((n, 15, 3)),
        confidence=np.ones((n, 15), np.float32))
    spans = ObservationSpans(np.array([0, 2]), np.array([2, 4]), np.array(["a", "b"], object))
    placed = map_poses(frames, spans, {"r": buffer}, {}, 1.66)
    assert placed.error[0] is None
    assert "not at 12 ns" in placed.error[1]
    assert np.isfinite(placed.xyz[:2]).all() and np.isnan(placed.xyz[2:]).all()
    np.testing.assert_allclose(placed.robot_xy[0], [2.0, 0.0])
