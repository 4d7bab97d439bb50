"""A small warehouse of two simulated nights, shared by the report tests (built once)."""

from __future__ import annotations

import datetime as dt
import subprocess
import sys
from pathlib import Path

import pytest

from reports.index import daily_path, experiments_path, index_path
from simulate.api import SimulationParams, simulate
from warehouse.lake import Warehouse

from ..conftest import PROJECT_ROOT, invoke_awh, run_awh

START = dt.date(2026, 12, 7)
NIGHTS = (START, START + dt.timedelta(days=1))
CONFIG = "[models]\ngibbs_iterations = 50\n"


def awh(*args: str, warehouse: Path, check: bool = True) -> subprocess.CompletedProcess[str]:
    """Run `awh` in a child process through ``pipeline.cli.main`` (the console script's way:
    the module is imported whole, so every command registered at its end is there)."""
    command = [sys.executable, "-c",
               "import sys; from pipeline.cli import main; sys.exit(main(sys.argv[1:]))",
               "--warehouse", str(warehouse), *args]
    result = subprocess.run(command, capture_output=True, text=True, cwd=PROJECT_ROOT,
                            timeout=300)
    if check and result.returncode != 0:
        raise AssertionError(f"awh {' '.join(args)} failed: {result.stderr}")
    return result


@pytest.fixture(scope="session")
def two_nights(tmp_path_factory) -> Warehouse:
    """Two nights of 40 visitors each, nightly runs done, no experiments run."""
    base = tmp_path_factory.mktemp("reports")
    logs, root, config = base / "logs", base / "wh", base / "awh.toml"
    simulate(SimulationParams(out=logs, days=2, start_date=START, seed=3, people_per_day=40,
                              sweeps=False))
    config.write_text(CONFIG)
    run_awh("init", "--config", str(config), warehouse=root, check=True)
    run_awh("objects", "import", str(logs / "ground_truth" / "key_objects.yaml"), "--date",
            START.isoformat(), warehouse=root, check=True)
    for night in NIGHTS:
        invoke_awh("nightly", "--date", night.isoformat(), "--inbox", str(logs), "--workers",
                   "1", "--quiet-period", "0", warehouse=root)
    return Warehouse(root)


@pytest.fixture(scope="session")
def written(two_nights) -> dict[Path, bytes]:
    """Every report written once through `awh report`, and their bytes."""
    for night in NIGHTS:
        out = awh("report", "--date", night.isoformat(), warehouse=two_nights.root)
        assert str(daily_path(two_nights, night)) in out.stdout
    out = awh("report", "experiments", warehouse=two_nights.root)
    assert str(experiments_path(two_nights)) in out.stdout
    paths = [daily_path(two_nights, n) for n in NIGHTS] + [experiments_path(two_nights),
                                                         index_path(two_nights)]
    return {p: p.read_bytes() for p in paths}
