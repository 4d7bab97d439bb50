"""QDC and QTC against moving key objects: a track per frame in place of a fixed point."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from tests.transforms.qsrlib_vectors import load_expected
from transforms.codewords import GraphPathParams
from transforms.encoding import document_objects, encode_document, map_intervals
from transforms.errors import ShapeError
from transforms.qsr import QSRParams
from warehouse.tables import JOINT_NAMES

# Short sequences (under 2n + 1 frames) leave the mode filter out, so values are hand-checkable.
PARAMS = QSRParams(qdc_subjects=("right_hand",), calculi=("qdc", "qtc_b"),
                   qtc_quantisation=0.01)
HAND = np.array([0.0, 0.0, 1.0])


def _still_hand(n_frames: int) -> dict[str, np.ndarray]:
    return {"right_hand": np.tile(HAND, (n_frames, 1))}


def _rows(table) -> list[tuple[str, int, int]]:
    return list(zip(table.value.tolist(), table.start.tolist(), table.end.tolist(), strict=True))


def _along_x(x: list[float]) -> np.ndarray:
    return np.stack([np.array(x), np.zeros(len(x)), np.ones(len(x))], axis=1)


def test_an_object_coming_to_a_still_hand_is_minus_in_the_second_symbol():
    cup = _along_x([1.0, 0.8, 0.6, 0.4, 0.2, 0.1])  # distances 1.0 (medium) ... 0.1 (touch)
    table = map_intervals(_still_hand(6), {"cup": cup}, PARAMS)
    assert _rows(table) == [("medium|0,-", 1, 2), ("near|0,-", 3, 3), ("touch|0,-", 4, 5)]


def test_an_object_leaving_a_still_hand_is_plus_in_the_second_symbol():
    cup = _along_x([0.1, 0.2, 0.4, 0.6])
    table = map_intervals(_still_hand(4), {"cup": cup}, PARAMS)
    assert _rows(table) == [("touch|0,+", 1, 1), ("near|0,+", 2, 2), ("medium|0,+", 3, 3)]


def test_both_moving():
    # Hand and cup come towards each other, then the cup stays and the hand goes back.
    hand = _along_x([0.0, 0.1, 0.2, 0.2, 0.1])
    cup = _along_x([0.9, 0.8, 0.7, 0.7, 0.7])
    table = map_intervals({"right_hand": hand}, {"cup": cup}, PARAMS)
    # Distances 0.9, 0.7, 0.5, 0.5, 0.6: medium, medium, near (0.5 is inclusive), near, medium.
    assert _rows(table) == [("medium|-,-", 1, 1), ("near|-,-", 2, 2), ("near|0,0", 3, 3),
                            ("medium|+,0", 4, 4)]


def test_motion_under_the_quantisation_is_still():
    cup = _along_x([0.6, 0.595, 0.59])  # 5 mm a frame, under the 1 cm threshold
    table = map_intervals(_still_hand(3), {"cup": cup}, PARAMS)
    assert _rows(table) == [("medium|0,0", 1, 2)]


@pytest.mark.parametrize("params", [PARAMS, QSRParams(), QSRParams(calculi=("qdc",)),
                                    QSRParams(calculi=("qdc", "qtc_c"), filter_window=3)])
def test_a_stationary_track_encodes_as_the_fixed_point_byte_for_byte(params):
    rng = np.random.default_rng(3)
    n = 60
    start = np.array([0.5, 0.2, 1.0])
    map_xyz = np.cumsum(rng.normal(0, 0.03, (n, len(JOINT_NAMES), 3)), axis=0) + start
    map_xyz[20:25, JOINT_NAMES.index("left_hand")] = np.nan
    camera = rng.normal(0, 0.3, (n, len(JOINT_NAMES), 3))
    point = np.array([0.9, 0.4, 1.05])
    paths = GraphPathParams()
    fixed = encode_document(camera, map_xyz, {"sink": point, "fridge": np.array([3.0, 0, 1])},
                            params, paths)
    tracked = encode_document(camera, map_xyz, {"sink": np.tile(point, (n, 1)),
                                                "fridge": np.array([3.0, 0, 1])}, params, paths)
    for name in ("graph", "subject", "obj", "value", "start", "end"):
        a, b = getattr(fixed[0], name), getattr(tracked[0], name)
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), name
    np.testing.assert_array_equal(fixed[1].codeword_id, tracked[1].codeword_id)
    np.testing.assert_array_equal(fixed[1].count, tracked[1].count)
    assert len(fixed[0]) > 0


def test_unknown_object_frames_are_gaps():
    cup = _along_x([1.0, 0.8, 0.6, 0.4, 0.2, 0.1])
    cup[3] = np.nan  # the cup is not seen at frame 3: no distance there, no step into or out
    table = map_intervals(_still_hand(6), {"cup": cup}, PARAMS)
    assert _rows(table) == [("medium|0,-", 1, 2), ("touch|0,-", 5, 5)]


def test_an_object_known_only_in_the_plane_uses_the_planar_distance():
    cup = _along_x([0.3, 0.3])
    cup[:, 2] = np.nan
    table = map_intervals({"right_hand": np.tile([0.0, 0.0, 5.0], (2, 1))}, {"cup": cup},
                          QSRParams(qdc_subjects=("right_hand",), calculi=("qdc",)))
    assert _rows(table) == [("near", 0, 1)]


def test_a_track_of_the_wrong_length_is_refused():
    with pytest.raises(ShapeError, match="cup"):
        map_intervals(_still_hand(4), {"cup": _along_x([1.0, 0.9, 0.8])}, PARAMS)


def test_document_objects_cut_tracks_and_keep_points():
    track = _along_x([0.0, 1.0, 2.0, 3.0])
    cut = document_objects({"cup": track, "sink": HAND}, np.array([1, 3]))
    np.testing.assert_array_equal(cut["cup"], track[[1, 3]])
    np.testing.assert_array_equal(cut["sink"], HAND)


@pytest.mark.parametrize("variant, vectors", [("qtc_b", "data1_qtcbs_novalidate_nocollapse.txt"),
                                              ("qtc_c", "data1_qtccs_novalidate_nocollapse.txt")])
def test_map_rows_with_a_moving_object_match_qsrlib_on_data1(world, variant, vectors):
    """QSRlib's data1 world: o1 stands, o2 moves. Either one as the joint, the other as a
    moving key object: the map values' QTC part is QSRlib's, step by step."""
    points = world("data1.csv")
    expected = load_expected(vectors)
    n = len(points["o1"])
    params = QSRParams(qdc_subjects=("right_hand",), calculi=("qdc", variant),
                       qdc_boundaries=(1e6,), qdc_labels=("near", "ignore"),
                       qtc_quantisation=0.0, filter_window=n)  # shorter than 2n + 1: unfiltered
    for subject, obj in itertools.permutations(sorted(points), 2):
        table = map_intervals({"right_hand": points[subject]}, {obj: points[obj]}, params)
        got = np.full(n, "", dtype=object)
        for value, start, end in _rows(table):
            got[start:end + 1] = value.split("|")[1]
        want = [expected[(t, (subject, obj))] for t in range(1, n)]
        assert got[1:].tolist() == want, (subject, obj)
