"""Moving objects matched to the observations' frames and placed in the map."""

from __future__ import annotations

import numpy as np

from transforms.object_poses import ObjectRows, object_tracks_of, place_objects
from transforms.observations import Frames, ObservationSpans
from transforms.poses import map_poses
from transforms.tf_buffer import TransformBuffer

CAMERA = "cam/optical"


def _frames(uuids: list[str], stamps: list[int]) -> Frames:
    n = len(stamps)
    return Frames(np.array(["f"] * n, object), np.array(["rec"] * n, object),
                  np.array(uuids, object), np.array([CAMERA] * n, object),
                  np.array(stamps, np.int64), np.array(stamps, np.int64),
                  np.zeros((n, 15, 3)), np.ones((n, 15), np.float32))


def _buffer(first_ns: int, last_ns: int) -> TransformBuffer:
    """map -> camera: a translation by (1, 2, 3) m, known over [first_ns, last_ns]."""
    return TransformBuffer(["map", "map"], [CAMERA, CAMERA], [first_ns, last_ns],
                           [[1.0, 2.0, 3.0]] * 2, [[0, 0, 0, 1.0]] * 2, [False, False])


def test_rows_go_to_their_observation_frame_in_the_map():
    # Person a: two observations (frames 0-2 and 3-4); person b: frames 5-6.
    frames = _frames(["a"] * 5 + ["b"] * 2, [10, 20, 30, 100, 110, 20, 30])
    spans = ObservationSpans(np.array([0, 3, 5]), np.array([3, 5, 7]),
                             np.array(["a-1", "a-2", "b-1"], object))
    buffers = {"rec": _buffer(0, 1000)}
    placed = map_poses(frames, spans, buffers, {}, 1.66)
    rows = ObjectRows(
        uuid=np.array(["a", "a", "a", "b", "a", "c"], object),
        frame_id=np.array([CAMERA] * 6, object),
        object_id=np.array(["cup", "cup", "bowl", "cup", "cup", "cup"], object),
        stamp_ns=np.array([20, 110, 10, 30, 25, 20], np.int64),  # 25: no frame; c: no person
        xyz=np.array([[0, 0, 1.0], [0, 0, 2], [1, 1, 1], [0, 1, 0], [9, 9, 9], [9, 9, 9]]))
    poses = place_objects(frames, spans, placed, rows, buffers, {}, 1.66)
    assert poses.observation.tolist() == [0, 0, 1, 2]
    assert poses.object_id.tolist() == ["bowl", "cup", "cup", "cup"]
    assert poses.frame.tolist() == [0, 1, 1, 1]
    np.testing.assert_allclose(poses.xyz, [[2, 3, 4], [1, 2, 4], [1, 2, 5], [1, 3, 3]])

    tracks = object_tracks_of(poses, 0, 3)
    assert list(tracks) == ["bowl", "cup"]
    np.testing.assert_allclose(tracks["cup"], [[np.nan] * 3, [1, 2, 4], [np.nan] * 3])
    assert object_tracks_of(poses, 5, 4) == {}


def test_an_observation_that_could_not_be_placed_has_no_objects():
    frames = _frames(["a", "a", "b", "b"], [10, 20, 500, 600])
    spans = ObservationSpans(np.array([0, 2]), np.array([2, 4]), np.array(["a-1", "b-1"], object))
    buffers = {"rec": _buffer(0, 100)}  # b's frames lie beyond what tf knows
    placed = map_poses(frames, spans, buffers, {}, 1.66)
    assert placed.error[0] is None and placed.error[1] is not None
    rows = ObjectRows(np.array(["a", "b"], object), np.array([CAMERA] * 2, object),
                      np.array(["cup", "cup"], object), np.array([10, 500], np.int64),
                      np.array([[0.0, 0, 1], [0, 0, 1]]))
    poses = place_objects(frames, spans, placed, rows, buffers, {}, 1.66)
    assert poses.observation.tolist() == [0]


def test_no_rows_no_objects():
    frames = _frames(["a"], [10])
    spans = ObservationSpans(np.array([0]), np.array([1]), np.array(["a-1"], object))
    placed = map_poses(frames, spans, {"rec": _buffer(0, 100)}, {}, 1.66)
    empty = ObjectRows(*(np.zeros(0, object) for _ in range(3)), np.zeros(0, np.int64),
                       np.zeros((0, 3)))
    assert len(place_objects(frames, spans, placed, empty, {}, {}, 1.66).frame) == 0
