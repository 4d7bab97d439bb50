"""Shared small simulations: one day, few people, so the suite stays fast."""

from __future__ import annotations

import datetime as dt
from pathlib import Path

import pytest

from simulate.api import SimulationParams, SimulationSummary, simulate
from simulate.day import DayResult, simulate_day
from simulate.world import default_world

DATE = dt.date(2026, 12, 7)
PEOPLE = 40


def small_params(out: Path, **kw: object) -> SimulationParams:
    """One day, PEOPLE visitors, default everything else."""
    base: dict = {"out": out, "days": 1, "start_date": DATE, "seed": 3, "people_per_day": PEOPLE}
    base.update(kw)
    return SimulationParams(**base)


@pytest.fixture(scope="session")
def mcap_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, SimulationSummary]:
    """A one-day MCAP simulation on disk."""
    out = tmp_path_factory.mktemp("sim") / "mcap"
    return out, simulate(small_params(out))


@pytest.fixture(scope="session")
def day_in_memory() -> DayResult:
    """The same day as ``mcap_run``, in memory (with the ground-truth bodies)."""
    p = small_params(Path("unused"))
    return simulate_day(DATE, seed=p.seed, people=p.people_per_day, robots=p.robots,
                        n_waypoints=p.waypoints, log_period=p.log_period, sweeps=p.sweeps,
                        world=default_world())


@pytest.fixture(scope="session")
def mcap_messages(mcap_run: tuple[Path, SimulationSummary]) -> dict[str, list]:
    """The one-day MCAP decoded by the reference reader, by topic."""
    from tests.simulate.readers import read_mcap

    out, _ = mcap_run
    (path,) = sorted(out.glob("robot_1/*/*.mcap"))
    return read_mcap(path)
