"""Simulated days, warehouses after each of three nights, and a night's bytes, shared by the
tests that run whole nights (test_nightly, test_signals, test_faults)."""

from __future__ import annotations

import datetime as dt
import shutil
from collections.abc import Sequence
from pathlib import Path

import pytest

from simulate.api import SimulationParams, simulate
from warehouse.lake import Warehouse

from ..conftest import invoke_awh, run_awh

START = dt.date(2026, 12, 7)
NIGHT_TABLES = ("observations", "poses", "documents", "qsr_intervals", "interval_edges",
                "codeword_counts", "codebook", "model_runs", "topic_words", "document_topics",
                "activities")
"""The tables a night writes for its date after ingest."""
# The simulated logs are complete when written: no quiet period to wait for.
CONFIG = "[models]\ngibbs_iterations = 100\n[ingest]\nquiet_period_s = 0\n"


def day(k: int) -> str:
    """The k-th simulated day, YYYY-MM-DD."""
    return (START + dt.timedelta(days=k)).isoformat()


def new_warehouse(root: Path, logs: Path, config: Path) -> Warehouse:
    """A warehouse built with ``config`` that knows the simulated key objects."""
    run_awh("init", "--config", str(config), warehouse=root, check=True)
    run_awh("objects", "import", str(logs / "ground_truth" / "key_objects.yaml"), "--date",
            day(0), warehouse=root, check=True)
    return Warehouse(root)


def night_bytes(wh: Warehouse, date: str, tables: Sequence[str] = NIGHT_TABLES,
                snapshot: bool = True) -> dict[str, bytes]:
    """The bytes of every file of ``tables`` in partition ``date``, by table and file name, and
    of the night's model snapshot unless ``snapshot`` is false."""
    out = {f"{t}/{p.name}": p.read_bytes() for t in tables for p in wh.partition_files(t, date)}
    if snapshot:
        out["snapshot"] = (wh.models_dir / "vb" / f"date={date}" / "state.npz").read_bytes()
    return out


@pytest.fixture(scope="session")
def logs(tmp_path_factory) -> Path:
    """Three small simulated days (30 people a day, no sweeps), read-only."""
    out = tmp_path_factory.mktemp("nightly") / "logs"
    simulate(SimulationParams(out=out, days=3, start_date=START, seed=11, people_per_day=30,
                              sweeps=False))
    return out


@pytest.fixture(scope="session")
def config(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("config") / "awh.toml"
    path.write_text(CONFIG)
    return path


def nightly(wh: Warehouse, date: str, inbox: Path) -> None:
    """``awh nightly --date DATE`` over ``inbox``, one worker, in this process (a child process
    would spend half the night importing); it must succeed. The tests that stop or break a
    night run it in a child process, and compare its bytes with these."""
    invoke_awh("nightly", "--date", date, "--inbox", str(inbox), "--workers", "1",
               warehouse=wh.root)


@pytest.fixture(scope="session")
def history(logs: Path, config: Path, tmp_path_factory) -> dict[str, Warehouse]:
    """Warehouses after night 0 ("night0"), after night 1 ("night1"), and the clean run of
    all three nights ("clean"). Read-only: a test that writes copies one."""
    folder = tmp_path_factory.mktemp("history")
    wh = new_warehouse(folder / "clean", logs, config)
    kept = {}
    for name, k in (("night0", 0), ("night1", 1), ("clean", 2)):
        nightly(wh, day(k), logs)
        if name != "clean":
            shutil.copytree(wh.root, folder / name, symlinks=True)
            kept[name] = Warehouse(folder / name)
    kept["clean"] = wh
    return kept
