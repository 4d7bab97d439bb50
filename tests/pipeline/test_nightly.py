"""Nightly runs: seeded first night, VB after; identical reruns, staleness, missing upstream,
and a night killed half-way then rerun equals a clean one."""

from __future__ import annotations

import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from pipeline.model import TEXTS_FILE
from simulate.api import SimulationParams, simulate
from warehouse.catalog import query
from warehouse.lake import Warehouse

from ..conftest import PROJECT_ROOT, invoke_awh, run_awh
from .conftest import START
from .conftest import day as _day
from .conftest import new_warehouse as _new_warehouse
from .conftest import night_bytes as _night_bytes


@pytest.fixture(scope="module")
def three_nights(history, tmp_path_factory) -> Warehouse:
    """A copy of the clean three nights, for this module to rerun nights in."""
    root = tmp_path_factory.mktemp("wh") / "wh"
    shutil.copytree(history["clean"].root, root, symlinks=True)
    return Warehouse(root)


def test_nights_write_snapshots_and_activities(three_nights: Warehouse) -> None:
    wh = three_nights
    assert [d.isoformat() for d in wh.partitions("activities")] == [_day(k) for k in range(3)]
    for k in range(3):
        assert (wh.models_dir / "vb" / f"date={_day(k)}" / "state.npz").is_file()
    status = run_awh("status", warehouse=wh.root, check=True).stdout
    assert "vb" in status and "3 nights" in status
    names = run_awh("sql", "SELECT DISTINCT topic_name FROM activities", "--format", "csv",
                    warehouse=wh.root, check=True).stdout.splitlines()[1:]
    assert names and all(n.strip('"') for n in names)
    runs = run_awh("sql", "SELECT count(*) AS n FROM model_runs WHERE model_kind = 'vb'",
                   "--format", "csv", warehouse=wh.root, check=True).stdout.split()
    assert runs[-1] == "3"


def test_each_snapshot_keeps_its_vocabularys_texts(three_nights: Warehouse) -> None:
    # The next night names its topics from them, and reads only the codebook's newest
    # partitions for the codewords that entered since.
    codebook = {r["codeword_id"]: r["text"] for r in
                query(three_nights, "SELECT codeword_id, text FROM codebook").to_pylist()}
    for k in range(3):
        folder = three_nights.models_dir / "vb" / f"date={_day(k)}"
        texts = pq.read_table(folder / TEXTS_FILE).to_pylist()
        with np.load(folder / "state.npz") as state:
            vocabulary = state["vocabulary"].tolist()
        assert [r["codeword_id"] for r in texts] == vocabulary
        assert all(r["text"] == codebook[r["codeword_id"]] and r["text"] for r in texts)


def test_rerun_is_identical_and_marks_later_nights_stale(three_nights: Warehouse) -> None:
    wh = three_nights
    before = _night_bytes(wh, _day(1))
    result = run_awh("nightly", "--date", _day(1), "--inbox", str(wh.inbox_dir),
                     warehouse=wh.root, check=True)
    assert "stale" in result.stdout
    assert _night_bytes(wh, _day(1)) == before
    status = run_awh("status", warehouse=wh.root, check=True).stdout
    assert f"stale (an earlier night was rerun): {_day(2)}" in status
    run_awh("backfill", "--start", _day(2), "--end", _day(2), "--inbox", str(wh.inbox_dir),
            warehouse=wh.root, check=True)
    assert "stale" not in run_awh("status", warehouse=wh.root, check=True).stdout


def test_missing_upstream_is_a_clear_error(logs, config, tmp_path: Path) -> None:
    wh = _new_warehouse(tmp_path / "wh", logs, config)
    run_awh("nightly", "--date", _day(0), "--inbox", str(logs), warehouse=wh.root, check=True)
    result = run_awh("nightly", "--date", _day(2), "--inbox", str(logs), warehouse=wh.root)
    assert result.returncode == 1
    line = result.stderr.strip().splitlines()[-1]
    assert "no model snapshot for " + _day(1) in line
    assert f"awh backfill --start {_day(1)} --end {_day(1)}" in line
    assert "Traceback" not in result.stderr
    # What the stages before the model did is still said.
    assert f"night {_day(2)}:" in result.stdout
    assert "  ingest " in result.stdout and "  transform " in result.stdout


def test_night_killed_half_way_then_rerun_equals_a_clean_run(logs, config, three_nights,
                                                             tmp_path: Path) -> None:
    wh = _new_warehouse(tmp_path / "wh", logs, config)
    run_awh("nightly", "--date", _day(0), "--inbox", str(logs), warehouse=wh.root, check=True)
    for delay in (1.0, 3.0):
        child = subprocess.Popen(
            [sys.executable, "-m", "pipeline.cli", "--warehouse", str(wh.root), "nightly",
             "--date", _day(1), "--inbox", str(logs)],
            cwd=PROJECT_ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(delay)
        child.send_signal(signal.SIGKILL)
        child.wait()
    run_awh("nightly", "--date", _day(1), "--inbox", str(logs), warehouse=wh.root, check=True)
    assert _night_bytes(wh, _day(1)) == _night_bytes(three_nights, _day(1))


def test_a_quiet_first_night_seeds_no_more_topics_than_documents(config, tmp_path: Path) -> None:
    """A robot's first day out saw few people: the night still learns (one topic a document
    at most, the configured 12 being the key objects), and the next night updates it."""
    logs = tmp_path / "logs"
    simulate(SimulationParams(out=logs, days=2, start_date=START, seed=5, people_per_day=8,
                              sweeps=False))
    wh = _new_warehouse(tmp_path / "wh", logs, config)
    for k in (0, 1):
        invoke_awh("nightly", "--date", _day(k), "--inbox", str(logs), "--workers", "1",
                   warehouse=wh.root)
    first = query(wh, f"SELECT count(*) AS n FROM documents WHERE date = '{_day(0)}' "
                      "AND segmentation = 'whole'").column("n")[0].as_py()
    assert 1 <= first < 12
    topics = query(wh, "SELECT date, count(DISTINCT topic_id) AS k FROM topic_words "
                       "GROUP BY date ORDER BY date").to_pylist()
    assert [row["date"].isoformat() for row in topics] == [_day(0), _day(1)]
    assert topics[0]["k"] == first
