"""The calculi on hand-written cases, bad input, missing frames and their parameters."""

from __future__ import annotations

import math

import numpy as np
import pytest

from transforms.errors import InvalidParameterError, LengthMismatchError, ShapeError, TransformError
from transforms.qsr import (
    MISSING,
    TPCC_RELATIONS,
    QSRParams,
    qdc,
    qdc_codes,
    qtc_b,
    qtc_bc,
    qtc_c,
    tpcc,
    tpcc_codes,
)
from transforms.qtc import QTC_RELATIONS, qtc_codes
from warehouse.errors import AwhError

ARGD = ((10, 20, 30, 40), ("close", "near", "far", "veryfar"))


def _one(value: np.ndarray) -> str:
    assert value.shape == (1,)
    return str(value[0])


@pytest.mark.parametrize(
    ("points", "triple", "expected"),
    [
        ({"o1": (8, 20), "o2": (6, 35), "o3": (26, 3)}, ("o1", "o2", "o3"), "drf"),
        ({"o1": (8, 20), "o2": (6, 35), "o3": (26, 3)}, ("o1", "o3", "o2"), "dlf"),
        ({"o1": (8, 20), "o2": (6, 35), "o3": (26, 3)}, ("o2", "o1", "o3"), "dlb"),
        ({"o1": (8, 20), "o2": (6, 35), "o3": (26, 3)}, ("o2", "o3", "o1"), "crf"),
        ({"o1": (8, 20), "o2": (6, 35), "o3": (26, 3)}, ("o3", "o1", "o2"), "crb"),
        ({"o1": (8, 20), "o2": (6, 35), "o3": (26, 3)}, ("o3", "o2", "o1"), "clf"),
        ({"o1": (3, 12), "o2": (10, 19), "o3": (4, 13)}, ("o1", "o3", "o2"), "dsb"),
        ({"o1": (3, 12), "o2": (10, 19), "o3": (4, 13)}, ("o2", "o3", "o1"), "csb"),
        ({"o1": (3, 12), "o2": (10, 19), "o3": (4, 13)}, ("o3", "o1", "o2"), "dsf"),
        ({"o1": (21, 40), "o2": (26, 14), "o3": (26, 14)}, ("o1", "o2", "o3"), "sam"),
        ({"o1": (21, 40), "o2": (26, 14), "o3": (26, 14)}, ("o2", "o1", "o3"), "csf"),
    ],
)
def test_tpcc_hand_written(points, triple, expected):
    origin, relatum, referent = (np.array([points[name]], dtype=float) for name in triple)
    assert _one(tpcc(origin, relatum, referent)) == expected


def test_tpcc_broadcasts_points_and_returns_one_value_per_frame():
    referent = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -2.0]])
    got = tpcc((0.0, -1.0), (0.0, 0.0), referent)
    # Looking from (0,-1) through (0,0): +y is straight back, +x to the right... as QSRlib says.
    assert got.tolist() == ["csr", "csb", "csl", "dsf"]
    assert set(got) <= set(TPCC_RELATIONS)


def test_tpcc_frames_with_a_missing_point_have_no_value():
    referent = np.array([[1.0, 2.0], [np.nan, 2.0], [1.0, np.inf]])
    got = tpcc((0.0, 0.0), (0.0, 1.0), referent)
    assert got[0] != MISSING
    assert got[1:].tolist() == [MISSING, MISSING]


def test_qdc_hand_written():
    assert _one(qdc([[20, 38]], [[12, 44]], *ARGD)) == "close"  # d = 10 exactly: upper inclusive
    assert _one(qdc([[48, 50]], [[18, 50]], *ARGD)) == "far"  # d = 30 exactly
    far_point = np.array([[10.0, 36.0 + 40.5]])  # d = 40.5, beyond the last boundary
    assert _one(qdc(far_point, [[10, 36]], *ARGD)) == "veryfar"


def test_qdc_with_one_label_more_than_boundaries():
    distances = np.array([0.0, 0.25, 0.2500001, 0.5, 0.9, 1.0, 1.01, 100.0])
    subject = np.stack([distances, np.zeros_like(distances), np.zeros_like(distances)], axis=1)
    got = qdc(subject, (0.0, 0.0, 0.0), (0.25, 0.5, 1.0), ("touch", "near", "medium", "ignore"))
    assert got.tolist() == [
        "touch", "touch", "near", "near", "medium", "medium", "ignore", "ignore",
    ]  # fmt: skip


def test_qdc_uses_the_plane_where_z_is_unknown_and_marks_missing_xy():
    subject = np.array([[0.0, 0.0, 5.0], [0.0, 0.0, np.nan], [np.nan, 0.0, 0.0]])
    got = qdc(subject, (0.3, 0.0, 0.0), (0.25, 0.5, 1.0), ("touch", "near", "medium", "ignore"))
    assert got.tolist() == ["ignore", "near", MISSING]


def test_qtc_b_hand_written():
    o1 = np.array([[5.0, 5.0]] * 6)
    o2 = np.array([[2, 2], [2, 3], [2, 4], [2, 5], [2, 6], [2, 7]], dtype=float)
    assert qtc_b(o1, o2, 0.0).tolist() == ["0,-", "0,-", "0,-", "0,0", "0,+"]
    assert qtc_b(o2, o1, 0.0)[0] == "-,0"
    assert qtc_b(o2, (5.0, 5.0), 0.0)[0] == "-,0"  # a static object given as one point


def test_qtc_quantisation_turns_small_moves_into_zero():
    k = np.array([[0.0, 0.0], [0.005, 0.0], [0.05, 0.0]])
    assert qtc_b(k, (1.0, 0.0), 0.01).tolist() == ["0,0", "-,0"]
    assert qtc_b(k, (1.0, 0.0), 0.0).tolist() == ["-,0", "-,0"]


def test_qtc_c_side_components_and_coincident_points():
    k = np.array([[0.0, 0.0], [0.0, 1.0], [0.0, 1.0]])
    # k moves along the perpendicular through k (q1 = 0) to the left of the line from k to
    # l = (1, 0) (q4 = -); then it stands still.
    assert qtc_c(k, (1.0, 0.0)).tolist() == ["0,0,-,0", "0,0,0,0"]
    same = np.zeros((3, 2))
    assert qtc_c(same, same).tolist() == ["0,0,0,0", "0,0,0,0"]
    assert qtc_b(same, same).tolist() == ["0,0", "0,0"]


def test_qtc_bc_switches_form_at_the_distance_threshold():
    k = np.array([[0.0, 0.0], [0.1, 0.0], [-2.0, 0.0]])
    got = qtc_bc(k, (1.32, 0.0), 0.0, distance_threshold=1.22)
    assert got.tolist() == ["-,0,0,0", "+,0"]  # 1.22 apart (at the threshold), then 3.32


def test_qtc_steps_with_a_missing_point_have_no_value():
    k = np.array([[0.0, 0.0], [np.nan, 0.0], [0.1, 0.0], [0.2, 0.0]])
    assert qtc_b(k, (1.0, 0.0)).tolist() == [MISSING, MISSING, "-,0"]


@pytest.mark.parametrize(
    ("call", "error"),
    [
        (lambda: tpcc(np.zeros((3, 3)), np.zeros(2), np.zeros(2)), ShapeError),
        (lambda: tpcc(np.zeros((3, 2)), np.zeros((4, 2)), np.zeros(2)), LengthMismatchError),
        (lambda: qdc(np.zeros((3, 3)), np.zeros(2), (1.0,), ("a", "b")), ShapeError),
        (
            lambda: qdc(np.zeros((3, 2)), np.zeros(2), (2.0, 1.0), ("a", "b", "c")),
            InvalidParameterError,
        ),
        (lambda: qdc(np.zeros((3, 2)), np.zeros(2), (1.0, 2.0), ("a",)), InvalidParameterError),
        (lambda: qtc_b(np.zeros((1, 2)), np.zeros(2)), ShapeError),
        (lambda: qtc_b(np.zeros((3, 2)), np.zeros(2), -0.1), InvalidParameterError),
        (lambda: qtc_bc(np.zeros((3, 2)), np.zeros(2), 0.0, math.nan), InvalidParameterError),
    ],
)
def test_bad_input_raises_a_transform_error_naming_the_value(call, error):
    with pytest.raises(error) as raised:
        call()
    assert isinstance(raised.value, TransformError)
    assert isinstance(raised.value, AwhError)
    assert "\n" not in str(raised.value)


def test_qsr_params_defaults_are_the_papers():
    params = QSRParams()
    assert params.tpcc_origin == "head" and params.tpcc_relatum == "torso"
    assert params.tpcc_referents == ("left_hand", "right_hand", "left_shoulder", "right_shoulder")
    assert params.qdc_subjects == ("left_hand", "right_hand", "torso")
    assert params.qdc_boundaries == (0.25, 0.5, 1.0)
    assert params.qdc_labels == ("touch", "near", "medium", "ignore")
    assert params.qtc_quantisation == 0.1
    assert params.filter_window == 10
    assert params.qtc == "qtc_b" and params.ignore_label == "ignore"
    hash(params)  # frozen, hashable


def test_qsr_params_store_lists_as_tuples():
    params = QSRParams(qdc_boundaries=[0.15, 0.4, 0.8, 1.0], qdc_labels=list("abcde"))
    assert params.qdc_boundaries == (0.15, 0.4, 0.8, 1.0)
    assert params.qdc_labels == tuple("abcde")


@pytest.mark.parametrize(
    ("changes", "named"),
    [
        ({"tpcc_origin": "nose"}, "tpcc_origin"),
        ({"tpcc_relatum": "head"}, "tpcc_relatum"),
        ({"tpcc_referents": ("left_hand", "left_hand")}, "tpcc_referents"),
        ({"tpcc_referents": ("head",)}, "tpcc_referents"),
        ({"qdc_subjects": "torso"}, "qdc_subjects"),
        ({"qdc_boundaries": (0.5, 0.25, 1.0)}, "qdc_boundaries"),
        ({"qdc_boundaries": (0.0, 0.5, 1.0)}, "qdc_boundaries"),
        ({"qdc_labels": ("touch", "near", "ignore")}, "qdc_labels"),
        ({"qdc_labels": ("touch", "near", "me|dium", "ignore")}, "qdc_labels"),
        ({"qtc_quantisation": -1.0}, "qtc_quantisation"),
        ({"qtc_quantisation": True}, "qtc_quantisation"),
        ({"filter_window": 0}, "filter_window"),
        ({"filter_window": 2.5}, "filter_window"),
        ({"calculi": ("tpcc", "rcc8")}, "calculi"),
        ({"calculi": ("qdc", "qtc_b", "qtc_c")}, "calculi"),
        ({"calculi": ("tpcc", "qtc_b")}, "calculi"),
        ({"calculi": ()}, "calculi"),
    ],
)
def test_qsr_params_refuse_bad_values_with_the_name_and_value(changes, named):
    with pytest.raises(InvalidParameterError) as raised:
        QSRParams(**changes)
    assert raised.value.name == named
    assert repr(raised.value.value) in str(raised.value)


def test_codes_are_the_relations_as_indices():
    rng = np.random.default_rng(3)
    points = rng.integers(-3, 4, size=(3, 200, 2)).astype(float)
    points[2, ::17] = np.nan
    codes = tpcc_codes(*points)
    strings = tpcc(*points)
    assert (codes == -1).sum() == (strings == MISSING).sum() > 0
    assert [TPCC_RELATIONS[c] for c in codes[codes >= 0]] == strings[codes >= 0].tolist()

    labels = ("touch", "near", "medium", "ignore")
    d = qdc_codes(points[0], points[1], (1.0, 2.0, 3.0), labels)
    assert [labels[c] for c in d] == qdc(points[0], points[1], (1.0, 2.0, 3.0), labels).tolist()

    for variant, strings_of in (("qtc_b", qtc_b), ("qtc_c", qtc_c), ("qtc_bc", qtc_bc)):
        codes = qtc_codes(points[0], points[2], variant, 0.5)
        strings = strings_of(points[0], points[2], 0.5)
        vocabulary = QTC_RELATIONS[variant]
        assert [vocabulary[c] if c >= 0 else MISSING for c in codes] == strings.tolist()
