"""Key-object learning speed: points per second through fusion, plane removal and clustering.

Simulates one day with its morning sweeps (or takes ``--logs DIR`` from `awh simulate`, and
``--date``), ingests it, registers the day's sweeps in the map frame through tf, and times the
point-cloud steps of the learner with the default parameters: fusion with voxel downsampling,
plane removal by repeated RANSAC, DBSCAN clustering. Open3D uses the cores it finds.

Prints, per step, the median seconds over the repeats and the rate in input points per second
(fused points for fusion and for the whole, downsampled points for plane removal, remaining
points for clustering), and the candidate count. Asserts nothing.

    python -m benchmarks.objects [--logs DIR --date YYYY-MM-DD] [--repeats 3]
"""

from __future__ import annotations

import argparse
import datetime as dt
import tempfile
from pathlib import Path

from benchmarks.models import timed
from benchmarks.warehouses import ingested_warehouse
from pipeline.config import Config, segmentation_params
from pipeline.objects_learn import registered_clouds
from simulate.api import SimulationParams, simulate
from transforms.objects import cluster_candidates, fuse_clouds, remove_planes

DAY = dt.date(2026, 12, 7)


def _median_time(step, repeats: int):
    seconds, results = timed(step, repeats)
    return seconds, results[-1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--logs", type=Path, help="output of `awh simulate` (default: simulate)")
    parser.add_argument("--date", type=dt.date.fromisoformat, default=DAY,
                        help="the day whose sweeps are timed (default 2026-12-07)")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    config = Config()
    with tempfile.TemporaryDirectory() as tmp:
        logs = args.logs
        if logs is None:
            logs = Path(tmp) / "logs"
            simulate(SimulationParams(out=logs, days=1, start_date=args.date, people_per_day=10))
        warehouse, _, _ = ingested_warehouse(Path(tmp) / "wh", logs, config)
        clouds, _, skipped = registered_clouds(warehouse, config, args.date)
    if not clouds:
        raise SystemExit(f"no usable sweeps on {args.date} ({len(skipped)} skipped)")
    params = segmentation_params(config, seed=0)
    fused = sum(len(c) for c in clouds)
    t_fuse, down = _median_time(lambda: fuse_clouds(clouds, params.voxel_size_m), args.repeats)
    t_planes, (keep, planes) = _median_time(lambda: remove_planes(down, params), args.repeats)
    rest = down[keep]
    t_cluster, (candidates, _) = _median_time(lambda: cluster_candidates(rest, params),
                                              args.repeats)
    total = t_fuse + t_planes + t_cluster
    print(f"sweeps of {args.date}: {len(clouds)} clouds, {fused:,} points "
          f"(median of {args.repeats} runs)")
    print(f"  fusion + voxel grid  {t_fuse:7.3f} s  {fused / t_fuse:12,.0f} points/s  "
          f"-> {len(down):,} points")
    print(f"  plane removal        {t_planes:7.3f} s  {len(down) / t_planes:12,.0f} points/s  "
          f"-> {int((planes.removed > 0).sum())} planes, {len(rest):,} points left")
    print(f"  clustering (DBSCAN)  {t_cluster:7.3f} s  {len(rest) / t_cluster:12,.0f} points/s  "
          f"-> {len(candidates)} candidates")
    print(f"  whole                {total:7.3f} s  {fused / total:12,.0f} points/s")


if __name__ == "__main__":
    main()
