"""Executors return the same outputs in the same order, whichever runs the work and however
the items are batched into tasks; and the tables a stage writes do not depend on the executor
(local serial, local pool, Dask on a LocalCluster, Dask on a standalone cluster started with the
``dask`` command line, as on real machines)."""

from __future__ import annotations

import datetime as dt
import math
import socket
from collections.abc import Callable
from pathlib import Path

import pytest

from pipeline.dask_cluster import standalone_cluster
from pipeline.executor import (
    DaskExecutor,
    ExecutorError,
    ExecutorSpec,
    batch_bounds,
    imap_batched,
    open_executor,
)
from simulate.api import SimulationParams, simulate
from warehouse.lake import Warehouse

from ..conftest import invoke_awh, run_awh

DAY = dt.date(2026, 12, 7)
TABLES = ("skeleton_joints", "tf", "robot_poses", "joint_states", "raw_files", "observations",
          "poses", "documents", "qsr_intervals", "interval_edges", "codeword_counts",
          "codebook")
RUN_DEPENDENT = {"raw_files": ["ingested_at", "path"]}
"""Columns that say when and from where a source was read, not what it holds."""
SPECS = [ExecutorSpec(workers=1), ExecutorSpec(workers=2), ExecutorSpec(kind="dask", workers=2)]
SPEC_IDS = ["serial", "pool", "dask"]


def _square_root(x: float) -> float:
    return math.sqrt(x)


@pytest.mark.parametrize("spec", SPECS, ids=SPEC_IDS)
def test_outputs_in_input_order(spec: ExecutorSpec) -> None:
    items = list(range(40))
    with open_executor(spec, tasks=len(items)) as executor:
        assert list(executor.imap(_square_root, items)) == [math.sqrt(i) for i in items]


@pytest.mark.parametrize("spec", SPECS, ids=SPEC_IDS)
def test_batched_outputs_in_input_order_whatever_the_estimates(spec: ExecutorSpec) -> None:
    items = list(range(100))
    estimates = {"even": [0.02] * 100, "none": [0.0] * 100, "one long": [0.01] * 50 + [30.0]
                 + [0.01] * 49, "growing": [i / 20 for i in items], "each a task": [2.0] * 100}
    with open_executor(spec, tasks=len(items)) as executor:
        for seconds in estimates.values():
            assert list(imap_batched(executor, _square_root, items, seconds)) == \
                [math.sqrt(i) for i in items]
        assert list(imap_batched(executor, _square_root, [], [])) == []


def test_batch_bounds() -> None:
    def check(seconds: list[float], workers: int) -> list[tuple[int, int]]:
        bounds = batch_bounds(seconds, workers)
        # Contiguous runs that cover every item once, in order.
        assert [start for start, _ in bounds] == [0] + [stop for _, stop in bounds[:-1]]
        assert bounds[-1][1] == len(seconds)
        assert all(start < stop for start, stop in bounds)
        return bounds

    # A night of small items: tasks of about a second, the work shared evenly.
    bounds = check([0.05] * 400, 2)
    assert len(bounds) == 20 and {stop - start for start, stop in bounds} == {20}
    # Little work: still a few tasks for each worker, so that none waits on another's last.
    assert len(check([0.02] * 106, 2)) == 8
    assert len(check([0.02] * 106, 4)) == 16
    # Never more tasks than items; an item far longer than the others is a task of its own.
    assert check([0.02] * 3, 2) == [(0, 1), (1, 2), (2, 3)]
    assert (50, 51) in check([0.01] * 50 + [30.0] + [0.01] * 49, 2)
    assert check([0.0] * 5, 1) == [(0, 1), (1, 2), (2, 3), (3, 4), (4, 5)]
    assert batch_bounds([], 2) == []


def test_bad_specs() -> None:
    with pytest.raises(ExecutorError, match="unknown executor"):
        ExecutorSpec(kind="spark")
    with pytest.raises(ExecutorError, match="needs --executor dask"):
        ExecutorSpec(scheduler="tcp://127.0.0.1:8786")


def _warehouse(awh: Callable[..., object], root: Path, logs: Path, *options: str) -> Warehouse:
    """Ingest ``logs`` and transform DAY into a new warehouse at ``root``, both with
    ``options``, through the `awh` command line (``awh``: :func:`run_awh`, in a child process,
    or :func:`invoke_awh`, in this one)."""
    awh("init", warehouse=root, check=True)
    awh("ingest", str(logs), "--quiet-period", "0", *options, warehouse=root, check=True)
    awh("objects", "import", str(logs / "ground_truth" / "key_objects.yaml"), "--date",
        DAY.isoformat(), warehouse=root, check=True)
    awh("transform", "--date", DAY.isoformat(), *options, warehouse=root, check=True)
    return Warehouse(root)


def _rows(wh: Warehouse) -> dict[str, list[dict]]:
    """Every row of TABLES, by table, sorted (the run-dependent columns left out)."""
    out = {}
    for table in TABLES:
        rows = []
        for date in wh.partitions(table):
            rows += wh.read_partition(table, date).drop_columns(
                RUN_DEPENDENT.get(table, [])).to_pylist()
        out[table] = sorted(rows, key=repr)
    return out


def _bytes(wh: Warehouse) -> dict[str, bytes]:
    """The bytes of every file of TABLES but those with run-dependent columns, by path."""
    return {str(path.relative_to(wh.root)): path.read_bytes()
            for table in TABLES if table not in RUN_DEPENDENT
            for date in wh.partitions(table) for path in wh.partition_files(table, date)}


@pytest.fixture(scope="module")
def shared(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The folder every process sees (a shared file system), with one simulated day in
    ``logs``: a deployment's split recordings, a few dozen small sources that ingest batches
    several to a task, and a dozen observations for encoding."""
    folder = tmp_path_factory.mktemp("shared")
    simulate(SimulationParams(out=folder / "logs", days=1, start_date=DAY, seed=5,
                              people_per_day=24, sweeps=False, layout="deployment",
                              split_minutes=30, state_period_s=5.0))
    return folder


@pytest.fixture(scope="module")
def serial(shared: Path) -> Warehouse:
    """The day ingested and transformed serially, in this process (it saves importing the
    command line four times)."""
    return _warehouse(invoke_awh, shared / "serial", shared / "logs", "--executor", "local",
                      "-j", "1")


@pytest.mark.parametrize("name, options", [
    ("pool", ["--executor", "local", "-j", "2"]),
    ("dask", ["--executor", "dask", "-j", "2"]),
], ids=["pool", "dask-local-cluster"])
def test_the_executors_write_what_a_serial_run_writes(shared: Path, serial: Warehouse,
                                                       name: str, options: list[str]) -> None:
    # In this process: the pool and the local cluster the tests above started are reused.
    wh = _warehouse(invoke_awh, shared / name, shared / "logs", *options)
    expected = _rows(serial)
    assert all(expected[t] for t in TABLES)
    assert _rows(wh) == expected
    assert _bytes(wh) == _bytes(serial)


def test_a_standalone_cluster_writes_what_a_serial_run_writes(shared: Path, serial: Warehouse,
                                                               tmp_path: Path) -> None:
    """A scheduler and two workers started with the `dask` command line, each worker in a
    directory of its own, which imports the project as installed; the client is `awh`, in a
    child process, as a user runs it."""
    with standalone_cluster(2, tmp_path / "cluster") as address:
        wh = _warehouse(run_awh, shared / "standalone", shared / "logs", "--executor", "dask",
                        "--scheduler", address)
    assert _rows(wh) == _rows(serial)
    assert _bytes(wh) == _bytes(serial)
    for k in range(2):
        assert (tmp_path / "cluster" / f"worker-{k}" / "dask-scratch-space").is_dir()


def test_a_scheduler_without_workers_fails_and_the_cluster_stops(tmp_path: Path) -> None:
    with pytest.raises(ExecutorError, match="has no workers after 1 s"), \
            standalone_cluster(0, tmp_path / "cluster") as address:
        DaskExecutor(0, address, worker_wait_s=1)
    # Stopped on the way out of the failed block: nothing listens at the address any more.
    host, port = address.removeprefix("tcp://").rsplit(":", 1)
    with pytest.raises(ConnectionRefusedError):
        socket.create_connection((host, int(port)), timeout=5).close()
