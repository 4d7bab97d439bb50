"""Scale-out: ingest and encoding of simulated days on 1 and 2 workers, side by side: the local
pool, Dask on a LocalCluster, and Dask on a standalone cluster started with the ``dask`` command
line (:func:`pipeline.dask_cluster.standalone_cluster`), as on real machines.

For each executor and worker count, the days' logs are ingested into a fresh warehouse and every
day is transformed (observations, poses, encoding) on that executor. The executor is started
and its workers have imported the stages before the clock starts: a nightly process pays for
that once, not per night. Prints median wall times of ingest, encoding (the per-observation
work the executor runs) and the whole transform, the speedup from 1 to 2 workers beside the
goal, and the per-core rates the README's fleet projection uses. Asserts nothing; the machine is
shared, so quote medians.

``local`` with 1 worker runs in this process, without tasks; ``dask`` with 1 worker is a
cluster of one, paying for tasks.

    python -m benchmarks.scale [--logs DIR] [--days 2] [--layout deployment] [--repeats 3]
    python -m benchmarks.scale --quick      # 1 day, 1 repeat: about a minute
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from pathlib import Path

from benchmarks.warehouses import import_simulated_objects, ingested_warehouse
from pipeline.config import Config
from pipeline.dask_cluster import standalone_cluster
from pipeline.executor import ExecutorSpec, SharedDask, import_stages, open_executor
from pipeline.transform import run_transform
from pipeline.workspace import stage_run
from simulate.api import SimulationParams, simulate

EXECUTORS = ("local pool", "dask LocalCluster", "dask CLI cluster")
WORKERS = (1, 2)
GOAL_SPEEDUP = 1.7
"""What 2 workers should give over 1, ingest and encoding alike."""


@contextmanager
def executor(name: str, workers: int, directory: Path) -> Iterator[ExecutorSpec]:
    """The spec of executor ``name`` with ``workers`` workers, started and warm; stopped after
    (a CLI cluster, and the Dask clients, whose idle workers would slow the next executor)."""
    with ExitStack() as stack:
        if name == "dask CLI cluster":
            address = stack.enter_context(
                standalone_cluster(workers, directory / f"cluster-{workers}"))
            spec = ExecutorSpec(kind="dask", scheduler=address)
        else:
            spec = ExecutorSpec(kind="local" if name == "local pool" else "dask",
                                workers=workers)
        # Before the cluster stops: a client left connected would try to reconnect.
        stack.callback(SharedDask.close_all)
        yield _warm(spec)


def _warm(spec: ExecutorSpec) -> ExecutorSpec:
    """Start ``spec``'s workers and have each import the stages (a Dask client does on
    connecting; a pool starts a worker per waiting task, so two tasks each)."""
    with open_executor(spec) as pool:
        list(pool.imap(import_stages, range(2 * spec.worker_count)))
    return spec


def run_days(logs: Path, root: Path, spec: ExecutorSpec) -> dict[str, float]:
    """Seconds of ingest, encoding and transform of every day of ``logs``, with the messages
    (every topic) and frames they held."""
    config = Config()
    warehouse, summary, ingest_s = ingested_warehouse(root, logs, config, spec)
    import_simulated_objects(warehouse, logs)
    figures = {"ingest": ingest_s, "encode": 0.0, "transform": 0.0, "frames": 0,
               "messages": sum(o.messages for o in summary.outcomes)}
    for date in warehouse.partitions("skeleton_joints"):
        with stage_run(warehouse, "transform", date, refresh_catalog=False) as run:
            start = time.perf_counter()
            transformed = run_transform(run, config, date, executor=spec)
            figures["transform"] += time.perf_counter() - start
        figures["encode"] += transformed.seconds
        figures["frames"] += transformed.frames
    return figures


def measure(logs: Path, directory: Path, repeats: int) -> dict[tuple[str, int], dict]:
    """Median figures of :func:`run_days` by (executor, workers). An executor's 1- and 2-worker
    runs take turns, so that the load other processes put on the machine, which drifts, falls
    on both alike."""
    results = {}
    for name in EXECUTORS:
        with ExitStack() as stack:
            specs = {w: stack.enter_context(executor(name, w, directory)) for w in WORKERS}
            runs: dict[int, list[dict]] = {w: [] for w in WORKERS}
            for k in range(repeats):
                for workers, spec in specs.items():
                    root = directory / f"{name}-{workers}-{k}".replace(" ", "-")
                    runs[workers].append(run_days(logs, root, spec))
        for workers, done in runs.items():
            results[(name, workers)] = {key: statistics.median(r[key] for r in done)
                                        for key in done[0]}
    return results


def report(results: dict[tuple[str, int], dict]) -> None:
    print(f"{'executor':<18} {'workers':>7} {'ingest s':>9} {'speedup':>8} {'encode s':>9} "
          f"{'speedup':>8} {'transform s':>12} {'msgs/core-s':>12} {'frames/core-s':>14}")
    for (name, workers), r in results.items():
        base = results[(name, 1)]
        print(f"{name:<18} {workers:>7} {r['ingest']:9.2f} "
              f"{base['ingest'] / r['ingest']:8.2f} {r['encode']:9.2f} "
              f"{base['encode'] / r['encode']:8.2f} {r['transform']:12.2f} "
              f"{r['messages'] / (r['ingest'] * workers):12,.0f} "
              f"{r['frames'] / (r['encode'] * workers):14,.0f}")
    print(f"\n1 -> 2 workers (goal: at least {GOAL_SPEEDUP}x)")
    for name in EXECUTORS:
        one, two = results[(name, 1)], results[(name, 2)]
        print(f"{name:<18} " + "   ".join(
            f"{stage} {one[stage] / two[stage]:.2f}x ({_verdict(one[stage] / two[stage])})"
            for stage in ("ingest", "encode")))


def _verdict(speedup: float) -> str:
    return f"goal at least {GOAL_SPEEDUP}x: " + ("met" if speedup >= GOAL_SPEEDUP else "not met")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--logs", type=Path, help="output of `awh simulate` (default: simulate)")
    parser.add_argument("--days", type=int, default=2, help="days to simulate")
    parser.add_argument("--layout", choices=("daily", "deployment"), default="deployment",
                        help="simulated files: one a day, or a deployment's split recordings")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--quick", action="store_true", help="1 day, 1 repeat")
    args = parser.parse_args()
    days, repeats = (1, 1) if args.quick else (args.days, args.repeats)
    with tempfile.TemporaryDirectory() as tmp:
        logs = args.logs
        if logs is None:
            logs = Path(tmp) / "logs"
            simulate(SimulationParams(out=logs, days=days, layout=args.layout))
        # Other processes' load caps what 2 workers can gain on a small machine: say what it was.
        before = os.getloadavg()[0]
        results = measure(logs, Path(tmp), repeats)
        print(f"load average {before:.1f} before, {os.getloadavg()[0]:.1f} after "
              f"({os.cpu_count()} cores); the median of {repeats} run(s) each\n")
        report(results)


if __name__ == "__main__":
    main()
