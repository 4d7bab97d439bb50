"""Benchmark of the simulator: a default week (or what the arguments say), timed.

Run ``python -m benchmarks.simulate [--days N] [--format mcap|rosbag2|rosbag1|leeds]``; prints
the wall time, the simulated (logged) skeleton frames per second of wall time, and the statistics
``awh simulate`` prints. The issue's bar: a default week in under 2 minutes.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from simulate.api import SimulationParams, simulate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--days", type=int, default=7)
    parser.add_argument("--format", default="mcap")
    parser.add_argument("--robots", type=int, default=1)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        params = SimulationParams(out=Path(tmp) / "sim", days=args.days, format=args.format,
                                  robots=args.robots)
        start = time.perf_counter()
        summary = simulate(params)
        wall = time.perf_counter() - start
        size = sum(p.stat().st_size for p in (Path(tmp) / "sim").rglob("*") if p.is_file())
    print(f"simulate: {args.days} day(s), format {args.format}, {args.robots} robot(s)")
    print(f"wall time: {wall:.1f} s; {summary.skeleton_messages / wall:.0f} logged skeleton "
          f"frames/s ({summary.skeleton_messages * params.log_every / wall:.0f} camera frames/s); "
          f"output {size / 2**20:.0f} MiB")
    for line in summary.lines():
        print(line)


if __name__ == "__main__":
    main()
