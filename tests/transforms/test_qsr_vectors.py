"""The calculi against QSRlib's own test vectors (../shared/qsrlib-vectors, DESIGN §8)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from tests.transforms.qsrlib_vectors import load_expected
from transforms.qsr import qdc, qtc_b, qtc_bc, qtc_c, tpcc

ARGD_BOUNDARIES = (10, 20, 30, 40)
ARGD_LABELS = ("close", "near", "far", "veryfar")


def _expected_rows(expected, objects: tuple[str, ...], n_frames: int, first: int = 0) -> np.ndarray:
    return np.array([expected[(t, objects)] for t in range(first, first + n_frames)])


@pytest.mark.parametrize("data", ["data3", "data4"])
def test_tpcc_matches_qsrlib_for_every_triple_and_frame(world, data):
    points = world(f"{data}.csv")
    expected = load_expected(f"{data}_tpcc_defaults.txt")
    n_frames = len(next(iter(points.values())))
    checked = 0
    for triple in itertools.permutations(sorted(points), 3):
        got = tpcc(*(points[name] for name in triple))
        want = _expected_rows(expected, triple, n_frames)
        # data3 has 22 entries where origin and relatum coincide (the relation is undefined);
        # QSRlib still gives them a value, and so do we, the same one, so they are kept.
        mismatch = np.flatnonzero(got != want)
        assert mismatch.size == 0, (
            f"{data} {triple}: {mismatch.size} frames differ, first at frame {mismatch[:1]}: "
            f"got {got[mismatch[:3]]}, want {want[mismatch[:3]]}"
        )
        checked += n_frames
    assert checked == len(expected)


@pytest.mark.parametrize("data", ["data3", "data4"])
def test_qdc_matches_qsrlib_argd_for_every_pair_and_frame(world, data):
    points = world(f"{data}.csv")
    expected = load_expected(f"{data}_argd_defaults.txt")
    n_frames = len(next(iter(points.values())))
    for pair in itertools.permutations(sorted(points), 2):
        got = qdc(points[pair[0]], points[pair[1]], ARGD_BOUNDARIES, ARGD_LABELS)
        want = _expected_rows(expected, pair, n_frames)
        np.testing.assert_array_equal(got, want, err_msg=f"{data} {pair}")


@pytest.mark.parametrize(
    ("calculus", "vectors"),
    [
        (qtc_b, "data1_qtcbs_novalidate_nocollapse.txt"),
        (qtc_c, "data1_qtccs_novalidate_nocollapse.txt"),
        (qtc_bc, "data1_qtcbcs_novalidate_nocollapse.txt"),
    ],
)
def test_qtc_matches_qsrlib_on_data1(world, calculus, vectors):
    points = world("data1.csv")
    expected = load_expected(vectors)
    n_frames = len(points["o1"])
    for pair in itertools.permutations(sorted(points), 2):
        got = calculus(points[pair[0]], points[pair[1]], 0.0)
        # The step from frame t-1 to t is stamped at t: the first value belongs to frame 1.
        want = _expected_rows(expected, pair, n_frames - 1, first=1)
        np.testing.assert_array_equal(got, want, err_msg=f"{calculus.__name__} {pair}")


def test_qtc_bc_uses_both_forms_on_data1(world):
    """data1 crosses the 1.22 threshold, so both forms are exercised by the test above."""
    points = world("data1.csv")
    values = qtc_bc(points["o1"], points["o2"])
    lengths = {len(v) for v in values}
    assert lengths == {3, 7}
