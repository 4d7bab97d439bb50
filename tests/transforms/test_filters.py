"""The mode filter against a plain transcription of QSRlib's ``median_filter``."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from transforms.errors import InvalidParameterError, ShapeError
from transforms.filters import mode_filter


def qsrlib_median_filter(data: list, n: int) -> list:
    """QSRlib's ``qsrlib_utils.filters.median_filter``, line by line (without its prints)."""
    if len(data) < 2 * n + 1:
        return data
    initial_window = data[0:n]
    counts = Counter(initial_window)
    top = max(counts.values())
    if list(counts.values()).count(top) == 1:
        ret = [max(counts, key=counts.get)] * n
    else:
        ret = [initial_window[-1]] * n
    for i in range(n, len(data)):
        window = ret[i - n : i] + data[i : i + n + 1]
        counts = Counter(window)
        top = max(counts.values())
        if list(counts.values()).count(top) == 1:
            ret.append(max(counts, key=counts.get))
        else:
            ret.append(ret[-1])
    return ret


def _noisy_runs(rng: np.random.Generator, n_frames: int, n_values: int, mean_run: float) -> list:
    """Runs of random values with mean length ``mean_run``, plus flickers of single frames."""
    out = []
    while len(out) < n_frames:
        out += [int(rng.integers(n_values))] * int(rng.geometric(1 / mean_run))
    data = np.array(out[:n_frames])
    flicker = rng.random(n_frames) < 0.05
    data[flicker] = rng.integers(n_values, size=int(flicker.sum()))
    return data.tolist()


@pytest.mark.parametrize("seed", range(40))
def test_mode_filter_matches_qsrlib_on_random_sequences(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 12))
    n_values = int(rng.integers(1, 6))
    mean_run = float(rng.choice([1.0, 2.0, 5.0, 15.0, 60.0]))
    data = _noisy_runs(rng, int(rng.integers(0, 400)), n_values, mean_run)
    got = mode_filter(np.array(data, dtype=np.int64), n).tolist()
    assert got == qsrlib_median_filter(data, n)


@settings(max_examples=300, deadline=None)
@given(
    data=st.lists(st.sampled_from(["a", "b", "c"]), max_size=80),
    n=st.integers(min_value=1, max_value=8),
)
def test_mode_filter_matches_qsrlib_on_any_short_sequence(data, n):
    got = mode_filter(np.array(data, dtype=str), n)
    assert got.tolist() == qsrlib_median_filter(list(data), n)


def test_mode_filter_keeps_short_sequences_and_dtype():
    data = np.array(["dlf", "clf", "dlf"])
    assert mode_filter(data, 10).tolist() == data.tolist()
    assert mode_filter(np.array(["a"] * 30), 10).dtype.kind == "U"


def test_mode_filter_removes_flickers_and_delays_switches():
    data = ["a"] * 30 + ["b"] + ["a"] * 30 + ["b"] * 40
    out = mode_filter(np.array(data), 10).tolist()
    assert "b" not in out[:61]  # the single flicker is gone
    assert out[61:].count("b") == 40  # a full run of n+1 values switches at once


@pytest.mark.parametrize("window", [0, -1, 2.5, True])
def test_mode_filter_refuses_a_bad_window(window):
    with pytest.raises(InvalidParameterError):
        mode_filter(np.array(["a"] * 30), window)


def test_mode_filter_refuses_a_matrix():
    with pytest.raises(ShapeError):
        mode_filter(np.zeros((3, 30)), 2)
