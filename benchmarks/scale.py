"""Scale-out: ingest and encoding of the simulated week on 1 and 2 workers, local pool and Dask.

For each executor, the week's logs are ingested into a fresh warehouse and every night is
transformed (observations, poses, encoding) with the same executor. Prints wall times, the
speedup over one worker, and the per-core rates the README's fleet projection uses: skeleton
messages and frames per core-second. Asserts nothing; the machine is shared, so quote medians.

    python -m benchmarks.scale [--logs DIR] [--repeats 1]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from benchmarks.warehouses import import_simulated_objects, ingested_warehouse
from pipeline.config import Config
from pipeline.executor import ExecutorSpec
from pipeline.transform import run_transform
from pipeline.workspace import stage_run
from simulate.api import SimulationParams, simulate

SPECS = (("local", 1), ("local", 2), ("dask", 1), ("dask", 2))


def run_week(logs: Path, root: Path, spec: ExecutorSpec) -> tuple[float, float, int, int]:
    """(ingest seconds, transform seconds, messages of every topic, frames) of the week."""
    config = Config()
    warehouse, summary, ingest_s = ingested_warehouse(root, logs, config, spec)
    messages = sum(o.messages for o in summary.outcomes)
    dates = warehouse.partitions("skeleton_joints")
    import_simulated_objects(warehouse, logs)
    transform_s, frames = 0.0, 0
    for date in dates:
        with stage_run(warehouse, "transform", date, refresh_catalog=False) as run:
            start = time.perf_counter()
            frames += run_transform(run, config, date, executor=spec).frames
            transform_s += time.perf_counter() - start
    return ingest_s, transform_s, messages, frames


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--logs", type=Path, help="output of `awh simulate` (default: simulate)")
    parser.add_argument("--repeats", type=int, default=1)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        logs = args.logs
        if logs is None:
            logs = Path(tmp) / "logs"
            simulate(SimulationParams(out=logs))
        results = {}
        for kind, workers in SPECS:
            runs = [run_week(logs, Path(tmp) / f"{kind}{workers}-{k}",
                             ExecutorSpec(kind=kind, workers=workers))
                    for k in range(args.repeats)]
            results[(kind, workers)] = tuple(statistics.median(r[i] for r in runs)
                                             for i in range(4))
        print(f"{'executor':<10} {'workers':>7} {'ingest s':>9} {'speedup':>8} "
              f"{'encode s':>9} {'speedup':>8} {'msgs/core-s':>12} {'frames/core-s':>14}")
        for (kind, workers), (ingest_s, transform_s, messages, frames) in results.items():
            base_ingest, base_transform = results[(kind, 1)][:2]
            print(f"{kind:<10} {workers:>7} {ingest_s:9.1f} {base_ingest / ingest_s:8.2f} "
                  f"{transform_s:9.1f} {base_transform / transform_s:8.2f} "
                  f"{messages / (ingest_s * workers):12,.0f} "
                  f"{frames / (transform_s * workers):14,.0f}")


if __name__ == "__main__":
    main()
