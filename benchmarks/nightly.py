"""The nightly cost curve: 30 simulated days at constant volume, one `awh nightly` each.

The logs are a real deployment's (``--layout deployment``, the default): a recording a day from
the morning sweep past local midnight in ``--time-zone``, split every 10 minutes, /tf_static
once per recording, so every night reads transforms across its edges and the static ones from
the recording's first file. Before each night, the files recorded by two hours after its local
midnight are moved into the inbox, as a robot would upload them, and the night runs as its own
process so that its peak memory can be read. The issue's goal: night 30
takes at most 1.3 times night 1, and peak memory stays flat (work grows with the day, not with
the history). Prints every night (wall and CPU seconds, peak memory), the seconds of each
stage from the run ledger, and the ratios, also as medians of the first and last five nights
(single nights are noisy on a shared machine); asserts nothing. The inbox keeps every earlier
day's file, as an inbox nobody empties would.

    python -m benchmarks.nightly [--days 30] [--layout deployment|daily] [--time-zone Z]
                                 [--keep DIR]
"""

from __future__ import annotations

import argparse
import csv
import datetime as dt
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pipeline.day_inputs import local_midnight_ns
from pipeline.nightly import STAGES
from simulate.api import SimulationParams, simulate
from warehouse.ledger import RunLedger

START = dt.date(2026, 12, 7)
NIGHT = """
import resource, sys
from pipeline.cli import main
status = main(sys.argv[1:])
print("peak_rss_kib", resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, file=sys.stderr)
sys.exit(status)
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--days", type=int, default=30)
    parser.add_argument("--layout", choices=("deployment", "daily"), default="deployment")
    parser.add_argument("--time-zone", default="America/New_York")
    parser.add_argument("--keep", type=Path, metavar="DIR",
                        help="work in DIR (new or empty) and keep the logs and the warehouse")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = args.keep or Path(tmp)
        root.mkdir(parents=True, exist_ok=True)
        logs, inbox, warehouse = root / "logs", root / "inbox", root / "wh"
        start = time.perf_counter()
        simulate(SimulationParams(out=logs, days=args.days, start_date=START, sweeps=False,
                                  layout=args.layout, time_zone=args.time_zone))
        print(f"simulated {args.days} days ({args.layout}, {args.time_zone}) in "
              f"{time.perf_counter() - start:.0f} s")
        inbox.mkdir()
        awh = [sys.executable, "-m", "pipeline.cli", "--warehouse", str(warehouse)]
        config = root / "awh.toml"
        config.write_text(f'[warehouse]\ntime_zone = "{args.time_zone}"\n')
        subprocess.run([*awh, "init", "--config", str(config)], check=True, capture_output=True)
        subprocess.run([*awh, "objects", "import", str(logs / "ground_truth" /
                                                      "key_objects.yaml"),
                        "--date", START.isoformat()], check=True, capture_output=True)
        print(f"{'night':<12} {'seconds':>8} {'cpu s':>7} {'peak MiB':>9}")
        nights = []
        pending = _recorded_files(logs)
        for k in range(args.days):
            date = START + dt.timedelta(days=k)
            due = local_midnight_ns(date + dt.timedelta(days=1), args.time_zone) + 2 * 3600e9
            for path in sorted(p for p, first in pending.items() if first < due):
                shutil.move(str(path), inbox / path.name)
                del pending[path]
            begin, cpu_begin = time.perf_counter(), _children_cpu()
            result = subprocess.run([sys.executable, "-c", NIGHT, "--warehouse", str(warehouse),
                                     "nightly", "--date", date.isoformat(), "--inbox",
                                     str(inbox), "--quiet-period", "0", "-j", "1"],
                                    capture_output=True, text=True)
            seconds, cpu = time.perf_counter() - begin, _children_cpu() - cpu_begin
            if result.returncode != 0:
                errors = [line for line in result.stderr.splitlines()
                          if line.strip() and not line.startswith("peak_rss_kib")]
                print(f"night {date} failed: {errors[-1] if errors else result.returncode}")
                return
            rss = int(result.stderr.rsplit("peak_rss_kib", 1)[1].split()[0]) / 1024
            nights.append((date, seconds, cpu, rss))
            print(f"{date!s:<12} {seconds:8.1f} {cpu:7.1f} {rss:9.0f}")
        _print_stages(warehouse, [night[0] for night in nights])
        _print_ratios(nights)


def _recorded_files(logs: Path) -> dict[Path, int]:
    """Each log file (a rosbag2 folder counts as one) with its first log time."""
    files: dict[Path, int] = {}
    with open(logs / "ground_truth" / "recordings.csv", encoding="utf-8") as handle:
        for row in csv.DictReader(handle):
            path = logs / row["file"]
            if (path.parent / "metadata.yaml").is_file():
                path = path.parent
            files[path] = min(files.get(path, int(row["first_log_ns"])), int(row["first_log_ns"]))
    return files


def _children_cpu() -> float:
    """CPU seconds (user + system) of the finished child processes: steadier than wall time."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _print_ratios(nights: list[tuple[dt.date, float, float, float]]) -> None:
    first, last = nights[0], nights[-1]
    # Night 1 seeds with Gibbs instead of a VB update: compare with night 2 as well.
    second = nights[1] if len(nights) > 1 else first
    print(f"night {len(nights)} / night 1: time {last[1] / first[1]:.2f}, cpu "
          f"{last[2] / first[2]:.2f}, peak memory {last[3] / first[3]:.2f}; / night 2: time "
          f"{last[1] / second[1]:.2f}, cpu {last[2] / second[2]:.2f}, peak memory "
          f"{last[3] / second[3]:.2f} (goal: time <= 1.3, memory flat)")
    if len(nights) >= 10:
        # Single nights are noisy on a shared machine: the medians of the first and last five.
        head, tail = nights[:5], nights[-5:]
        ratio = [statistics.median(n[i] for n in tail) / statistics.median(n[i] for n in head)
                 for i in (1, 2, 3)]
        print(f"median of the last 5 nights / first 5: time {ratio[0]:.2f}, cpu {ratio[1]:.2f}, "
              f"peak memory {ratio[2]:.2f}")


def _print_stages(warehouse: Path, dates: list[dt.date]) -> None:
    """Seconds per stage of each night, from the run ledger: where growth would show first."""
    records = RunLedger(warehouse / "runs").read().to_pylist()
    stages = [s for s in STAGES if any(r["stage"] == s for r in records)]
    seconds = {(r["partition_date"], r["stage"]): (r["finished_ns"] - r["started_ns"]) / 1e9
               for r in records if r["finished_ns"] is not None}
    print(f"{'night':<12}" + "".join(f"{s:>11}" for s in stages))
    for date in dates:
        print(f"{date!s:<12}" + "".join(f"{seconds.get((date, s), 0.0):11.2f}" for s in stages))


if __name__ == "__main__":
    main()
