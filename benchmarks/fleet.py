"""A fleet's night on a Dask cluster: core-seconds per robot-day, per stage, and the projection.

``python -m benchmarks.fleet [--robots 10] [--workers 2] [--keep DIR]``

Simulates one day of ``--robots`` robots watching the kitchen (the demo's recorder: a recording
a day, split every 10 minutes, in New York), starts a standalone Dask cluster with the ``dask``
command line (:func:`pipeline.dask_cluster.standalone_cluster`, ``--workers`` single-threaded
workers in their own directories), and runs the night's stages in order, as `awh nightly` does
(ingest and the transform's encoding on the cluster, the rest in this process): ingest,
transform, model, activities, report, catalog. For each stage it prints the wall seconds and
the core-seconds it used, this process's and the workers' together (user + system CPU time,
read with psutil before and after), per robot-day; then the README's projection for a fleet of
100 robots: core-seconds a night per stage, and the workers that finish the night in an hour.
CPU time, unlike wall time, hardly depends on what else the machine runs; still, quote it as a
measurement on a shared machine. Asserts nothing.
"""

from __future__ import annotations

import argparse
import datetime as dt
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import psutil

from benchmarks.warehouses import import_simulated_objects
from pipeline.config import Config, with_quiet_period
from pipeline.dask_cluster import standalone_cluster
from pipeline.executor import ExecutorSpec, SharedDask, import_stages, open_executor
from pipeline.ingest import run_ingest
from pipeline.model import run_activities, run_model
from pipeline.reporting import write_daily_report
from pipeline.transform import run_transform
from pipeline.workspace import init_warehouse, stage_run
from simulate.api import SimulationParams, simulate
from warehouse.catalog import build_catalog

START = dt.date(2026, 12, 7)
FLEET = 100
"""The fleet the README projects to."""
NIGHT_S = 3600.0
"""The time a night's work should take, for the projection's worker count."""


def core_seconds() -> float:
    """User + system CPU seconds of this process and of every process under it (the cluster's
    scheduler and workers), so far."""
    me = psutil.Process()
    total = 0.0
    for process in [me, *me.children(recursive=True)]:
        try:
            times = process.cpu_times()
        except psutil.NoSuchProcess:
            continue
        total += times.user + times.system + times.children_user + times.children_system
    return total


def measured(stage: Callable[[], object]) -> tuple[float, float]:
    """(wall seconds, core-seconds) of ``stage()``."""
    cpu, wall = core_seconds(), time.perf_counter()
    stage()
    return time.perf_counter() - wall, core_seconds() - cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", type=int, default=10)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--keep", type=Path, metavar="DIR",
                        help="work in DIR (new or empty) and keep the logs and the warehouse")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        base = args.keep or Path(tmp)
        base.mkdir(parents=True, exist_ok=True)
        logs = base / "logs"
        began = time.perf_counter()
        summary = simulate(SimulationParams(out=logs, days=1, start_date=START,
                                            robots=args.robots, layout="deployment",
                                            time_zone="America/New_York", split_minutes=10))
        print(f"fleet: simulated 1 day of {args.robots} robots in "
              f"{time.perf_counter() - began:.0f} s ({summary.people_visited} visitors)")
        config = Config()
        warehouse = init_warehouse(base / "wh", config).warehouse
        with standalone_cluster(args.workers, base / "cluster") as address:
            spec = ExecutorSpec(kind="dask", scheduler=address)
            with open_executor(spec) as pool:  # connected, and the workers warm
                list(pool.imap(import_stages, range(2 * args.workers)))
            figures = _night(warehouse, config, logs, spec)
            SharedDask.close_all()
        _print(figures, args.robots, args.workers)


def _night(warehouse, config: Config, logs: Path, spec: ExecutorSpec
           ) -> dict[str, tuple[float, float]]:
    """(wall s, core-s) of each stage of the fleet's night."""
    figures: dict[str, tuple[float, float]] = {}
    with stage_run(warehouse, "ingest", refresh_catalog=False) as run:
        figures["ingest"] = measured(lambda: run_ingest(run, with_quiet_period(config, 0),
                                                        [logs], executor=spec))
    import_simulated_objects(warehouse, logs)
    # A recording runs past midnight: the night is the first day's, its tail the next one's.
    dates = warehouse.partitions("skeleton_joints")
    stages: list[tuple[str, Callable]] = [
        ("transform", lambda run, d: run_transform(run, config, d, executor=spec)),
        ("model", lambda run, d: run_model(run, config, d)),
        ("activities", lambda run, d: run_activities(run, config, d)),
        ("report", lambda run, d: write_daily_report(warehouse, config, d)),
    ]
    for name, work in stages:
        total = (0.0, 0.0)
        # After the transform, the nights are the dates with documents.
        for date in dates if name == "transform" else warehouse.partitions("documents"):
            with stage_run(warehouse, name, date, refresh_catalog=False) as run:
                wall, cpu = measured(lambda run=run, date=date, work=work: work(run, date))
            total = (total[0] + wall, total[1] + cpu)
        figures[name] = total
    figures["catalog"] = measured(lambda: build_catalog(warehouse))
    return figures


def _print(figures: dict[str, tuple[float, float]], robots: int, workers: int) -> None:
    print(f"{'stage':<11} {'wall s':>8} {'core-s':>8} {'core-s per robot-day':>21} "
          f"{f'core-s a night, {FLEET} robots':>27}")
    total = 0.0
    for stage, (wall, cpu) in figures.items():
        per_robot = cpu / robots
        total += per_robot
        print(f"{stage:<11} {wall:8.1f} {cpu:8.1f} {per_robot:21.1f} {per_robot * FLEET:27,.0f}")
    print(f"{'total':<11} {'':>8} {'':>8} {total:21.1f} {total * FLEET:27,.0f}")
    needed = total * FLEET / NIGHT_S
    print(f"a night of {FLEET} robots: {total * FLEET:,.0f} core-seconds, {needed:.1f} "
          f"single-threaded workers to finish in an hour (measured on {workers} workers; the "
          "model, activities, report and catalog stages run on one core, once a night)")


if __name__ == "__main__":
    main()
