"""The elbow of a decreasing curve, and its fallbacks."""

from __future__ import annotations

import numpy as np
import pytest
from kneed import KneeLocator

from models.corpus import InvalidParameterError, LengthMismatchError
from models.selection import elbow


def test_a_bend_is_found_where_the_steep_part_ends() -> None:
    # Falls by 10 a step down to 10 (position 5), then by 0.5 a step.
    curve = [60, 50, 40, 30, 20, 10, 9.5, 9, 8.5, 8, 7.5, 7]
    found = elbow(curve)
    assert found.found
    assert found.index == 5
    assert found.x == 6.0
    assert found.reason == "Kneedle"


def test_x_values_are_returned_at_the_elbow() -> None:
    inertia = [100.0, 40.0, 15.0, 12.0, 11.0, 10.5, 10.0]
    found = elbow(inertia, x=np.arange(2, 9))
    assert found.found
    assert (found.index, found.x) == (2, 4.0)


def test_agrees_with_kneed_where_kneed_finds_a_knee() -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        y = np.sort(rng.exponential(size=15))[::-1] + np.linspace(1, 0, 15)
        locator = KneeLocator(np.arange(1, 16), y, curve="convex", direction="decreasing")
        found = elbow(y)
        if locator.knee is not None:
            assert found.found
            assert found.x == locator.knee


@pytest.mark.parametrize(
    ("curve", "reason"),
    [
        ([5.0], "only 1 points"),
        ([5.0, 1.0], "only 2 points"),
        ([2.0, 2.0, 2.0, 2.0], "flat"),
        ([5.0, 4.0, 3.0, 2.0, 1.0], "straight or concave"),
        ([5.0, 4.9, 4.6, 4.0, 1.0], "straight or concave"),
    ],
)
def test_curves_without_a_bend_fall_back_to_the_first_point(curve: list[float],
                                                            reason: str) -> None:
    found = elbow(curve)
    assert not found.found
    assert found.index == 0
    assert reason in found.reason


def test_bad_curves_are_rejected() -> None:
    with pytest.raises(InvalidParameterError, match="non-empty 1-D curve"):
        elbow([])
    with pytest.raises(InvalidParameterError):
        elbow([3.0, np.nan, 1.0])
    with pytest.raises(LengthMismatchError):
        elbow([3.0, 2.0, 1.0], x=[1, 2])
    with pytest.raises(InvalidParameterError, match="strictly increasing"):
        elbow([3.0, 2.0, 1.0], x=[1, 1, 2])
    with pytest.raises(InvalidParameterError, match="sensitivity"):
        elbow([3.0, 2.0, 1.0], sensitivity=0)


def test_a_bend_too_gentle_for_the_sensitivity_falls_back_to_kneedles_candidate() -> None:
    curve = [10, 6, 4, 3, 2.5, 2.2, 2.0]
    assert elbow(curve).found
    strict = elbow(curve, sensitivity=20)
    assert not strict.found
    assert "too gentle" in strict.reason
    assert strict.index == elbow(curve).index == 2
