"""Relation sequences to intervals (QSRlib episodes), filtering and the map values."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from transforms.errors import ShapeError
from transforms.intervals import (
    MISSING_CODE,
    combine_map_values,
    decode_values,
    encode_values,
    episodes,
    filter_strings,
    filter_values,
)
from transforms.qsr import MISSING


def brute_episodes(codes: np.ndarray) -> list[tuple[int, int, int, int]]:
    found = []
    for row, values in enumerate(codes.tolist()):
        t = 0
        while t < len(values):
            if values[t] == MISSING_CODE:
                t += 1
                continue
            first = t
            while t + 1 < len(values) and values[t + 1] == values[first]:
                t += 1
            found.append((row, values[first], first, t))
            t += 1
    return found


def test_episodes_small_example():
    codes = np.array([[0, 0, 1, 1, 1, -1, 1], [-1, -1, -1, -1, -1, -1, -1], [2, 2, 2, 2, 2, 2, 2]])
    found = episodes(codes)
    assert list(zip(found.row, found.value, found.start, found.end, strict=True)) == [
        (0, 0, 0, 1),
        (0, 1, 2, 4),
        (0, 1, 6, 6),  # a missing frame ends an interval
        (2, 2, 0, 6),
    ]


@settings(max_examples=200, deadline=None)
@given(
    matrix=st.integers(1, 5).flatmap(
        lambda rows: st.lists(
            st.lists(st.integers(-1, 2), min_size=0, max_size=25).map(tuple),
            min_size=rows,
            max_size=rows,
        )
    ),
    frames=st.integers(0, 25),
)
def test_episodes_equal_brute_force(matrix, frames):
    codes = np.array([(list(row) + [-1] * frames)[:frames] for row in matrix], dtype=np.int64)
    codes = codes.reshape(len(matrix), frames)
    found = episodes(codes)
    got = list(
        zip(
            found.row.tolist(),
            found.value.tolist(),
            found.start.tolist(),
            found.end.tolist(),
            strict=True,
        )
    )
    assert got == brute_episodes(codes)


def test_encode_and_decode_values_round_trip_with_missing():
    values = np.array([["near", "", "touch"], ["", "", ""]])
    codes, vocabulary = encode_values(values)
    assert vocabulary.tolist() == ["near", "touch"]
    assert codes.tolist() == [[0, -1, 1], [-1, -1, -1]]
    assert decode_values(codes, vocabulary).tolist() == values.tolist()


def test_filter_skips_missing_frames_as_qsrlib_does():
    # QSRlib filters the list of values a row has: the gaps are not values.
    row = np.array([0] * 12 + [-1] * 5 + [1] + [0] * 12)
    out = filter_values(row, 3)
    assert (out[12:17] == -1).all()
    assert out[17] == 0  # the lone 1 is smoothed away across the gap


def test_filter_strings_per_row():
    values = np.array([["a"] * 10 + ["b"] + ["a"] * 10, [""] * 21])
    out = filter_strings(values, 3)
    assert out[0].tolist() == ["a"] * 21
    assert out[1].tolist() == [""] * 21


def test_combine_map_values_starts_at_frame_1_and_drops_ignore():
    qdc = np.array([["near", "near", "ignore", "touch", ""]])
    qtc = np.array([["-,0", "0,0", "+,0", "-,0"]])
    combined = combine_map_values(qdc, qtc, "ignore")
    assert combined.tolist() == [[MISSING, "near|-,0", MISSING, "touch|+,0", MISSING]]


def test_combine_map_values_checks_shapes():
    with pytest.raises(ShapeError):
        combine_map_values(np.array([["near"] * 4]), np.array([["0,0"] * 4]), "ignore")
