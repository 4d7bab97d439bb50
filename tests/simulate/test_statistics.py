"""A default week looks like the paper's Mobile Robot Dataset (each figure within 25%)."""

from __future__ import annotations

import datetime as dt

import numpy as np
import pytest

from simulate.activities import LABELS, PAPER_COUNTS
from simulate.api import DEFAULT_PEOPLE_PER_DAY, SimulationParams
from simulate.day import simulate_day
from simulate.world import default_world

# A whole default week in memory: about 10 s.
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def week() -> dict:
    """The statistics of the default week, simulated in memory (no sweeps, no files)."""
    p = SimulationParams(out=None)  # type: ignore[arg-type]
    obs, clips, labels = [], [], dict.fromkeys(LABELS, 0)
    observed, labelled = set(), set()
    for d in range(p.days):
        date = p.start_date + dt.timedelta(days=d)
        day = simulate_day(date, seed=p.seed, people=DEFAULT_PEOPLE_PER_DAY, robots=1,
                           n_waypoints=p.waypoints, log_period=p.log_period, sweeps=False,
                           world=default_world())
        rec = day.recordings[0]
        obs += [len(t.frame) for t in rec.tracks]
        observed |= {(date, t.person_id) for t in rec.tracks}
        for a in rec.annotations:
            clips.append(a.end_frame - a.start_frame + 1)
            labels[a.label] += 1
            labelled.add((date, a.person_id))
    return {"obs": np.array(obs), "clips": np.array(clips), "labels": labels,
            "people": len(observed), "none": 1 - len(labelled & observed) / len(observed)}


def test_observed_people(week: dict) -> None:
    assert abs(week["people"] - 287) <= 0.25 * 287, week["people"]  # the paper: 287


@pytest.mark.parametrize(("key", "mean", "std"), [("obs", 513, 588), ("clips", 137, 190)])
def test_pose_counts_within_25_percent_of_the_paper(week: dict, key: str, mean: float,
                                                    std: float) -> None:
    values = week[key]
    assert abs(values.mean() - mean) <= 0.25 * mean, values.mean()
    assert abs(values.std() - std) <= 0.25 * std, values.std()


def test_label_frequencies_follow_the_paper(week: dict) -> None:
    counts = week["labels"]
    total = sum(counts.values())
    assert 300 <= total <= 600
    paper_total = sum(PAPER_COUNTS.values())
    for label, n in counts.items():
        expected = PAPER_COUNTS[label] * total / paper_total
        # Within a factor of two: a week of a robot is a small sample of a rare class.
        assert expected / 2 <= n <= expected * 2 + 4, (label, n, expected)
    assert 0.15 <= week["none"] <= 0.35
