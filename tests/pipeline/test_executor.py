"""Executors return the same outputs in the same order, whichever runs the work; and the
tables a stage writes do not depend on the executor (local serial, local pool, Dask)."""

from __future__ import annotations

import datetime as dt
import math
from pathlib import Path

import pytest

from pipeline.executor import ExecutorError, ExecutorSpec, open_executor
from simulate.api import SimulationParams, simulate
from warehouse.lake import Warehouse

from ..conftest import run_awh

DAY = dt.date(2026, 12, 7)
TABLES = ("skeleton_joints", "tf", "raw_files", "observations", "poses", "documents",
          "qsr_intervals", "interval_edges", "codeword_counts", "codebook")


def _square_root(x: float) -> float:
    return math.sqrt(x)


@pytest.mark.parametrize("spec", [ExecutorSpec(workers=1), ExecutorSpec(workers=2),
                                  ExecutorSpec(kind="dask", workers=2)],
                         ids=["serial", "pool", "dask"])
def test_outputs_in_input_order(spec: ExecutorSpec) -> None:
    items = list(range(40))
    with open_executor(spec, tasks=len(items)) as executor:
        assert list(executor.imap(_square_root, items)) == [math.sqrt(i) for i in items]


def test_bad_specs() -> None:
    with pytest.raises(ExecutorError, match="unknown executor"):
        ExecutorSpec(kind="spark")
    with pytest.raises(ExecutorError, match="needs --executor dask"):
        ExecutorSpec(scheduler="tcp://127.0.0.1:8786")


def _partitions(root: Path) -> dict[str, bytes]:
    wh = Warehouse(root)
    out = {}
    for table in TABLES:
        for date in wh.partitions(table):
            for path in wh.partition_files(table, date):
                data = wh.read_partition(table, date)
                if table == "raw_files":
                    data = data.drop_columns(["ingested_at", "path"])
                out[f"{table}/{date}/{path.name}"] = data.to_pylist()
    return out


def test_dask_local_cluster_writes_what_the_local_executor_writes(tmp_path: Path) -> None:
    logs = tmp_path / "logs"
    simulate(SimulationParams(out=logs, days=1, start_date=DAY, seed=5, people_per_day=8,
                              sweeps=False))
    results = []
    for name, options in (("local", ["--executor", "local", "-j", "1"]),
                          ("dask", ["--executor", "dask", "-j", "2"])):
        root = tmp_path / name
        run_awh("init", warehouse=root, check=True)
        run_awh("ingest", str(logs), "--quiet-period", "0", *options, warehouse=root, check=True)
        run_awh("objects", "import", str(logs / "ground_truth" / "key_objects.yaml"),
                "--date", DAY.isoformat(), warehouse=root, check=True)
        run_awh("transform", "--date", DAY.isoformat(), *options, warehouse=root, check=True)
        results.append(_partitions(root))
    assert results[0].keys() == results[1].keys()
    assert results[0] == results[1]
