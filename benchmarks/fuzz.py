"""Fuzzing the log readers: seeded mutations of a small valid log of every format, read as
``awh ingest`` reads them, each judged by readers other than ours.

Writes the seeds (:mod:`benchmarks.fuzzing.seeds`), then reads ``--inputs`` mutated inputs, the
formats taking turns, ``--workers`` at a time in worker processes (:mod:`benchmarks.fuzzing.pool`),
each under a ``--timeout``. Prints per format and in total: inputs, how many sources came out
``ok``, ``partial`` and ``failed``, crashes (an exception out of ``read_source``, or the
process died), hangs (past the timeout), property violations (:mod:`benchmarks.fuzzing.oracle`),
and the median and 99th percentile of the time to find and read one input; then every bad
input with its mutations and how to make it again. Exits 1 if there was any crash, hang or
violation.

Run from the repository root (the seeds are written by ``tests.ingest.logs``):

    python -m benchmarks.fuzz [--inputs 10000] [--seed 0] [--workers 2] [--timeout 10]
        [--format NAME ...] [--index I ...] [--keep DIR]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

from benchmarks.fuzzing.core import Inputs, Outcome, fuzz
from benchmarks.fuzzing.seeds import write_seeds

_COLUMNS = ("inputs", "ok", "partial", "failed", "crashes", "hangs", "violations")


def is_bad(outcome: Outcome) -> bool:
    """A crash, a hang or a property violation."""
    return outcome.status in ("crash", "hang") or bool(outcome.violations)


def _row(name: str, outcomes: list[Outcome]) -> str:
    counts = {"inputs": len(outcomes), "crashes": 0, "hangs": 0, "ok": 0, "partial": 0,
              "failed": 0, "violations": sum(bool(o.violations) for o in outcomes)}
    for outcome in outcomes:
        key = {"crash": "crashes", "hang": "hangs"}.get(outcome.status, outcome.status)
        counts[key] += 1
    times = [o.read_ms for o in outcomes if o.read_ms is not None]
    median, p99 = np.percentile(times, [50, 99]) if times else (float("nan"),) * 2
    return (f"{name:<18}" + "".join(f"{counts[c]:>{max(len(c), 7) + 1},}" for c in _COLUMNS)
            + f"{median:>11.1f}{p99:>9.1f}")


def print_table(outcomes: list[Outcome], formats: tuple[str, ...]) -> None:
    """The counts and times per format and in total."""
    print(f"{'format':<18}" + "".join(f"{c:>{max(len(c), 7) + 1}}" for c in _COLUMNS)
          + f"{'median ms':>11}{'p99 ms':>9}")
    by_format = defaultdict(list)
    for outcome in outcomes:
        by_format[outcome.format].append(outcome)
    for name in formats:
        if by_format[name]:
            print(_row(name, by_format[name]))
    print(_row("total", outcomes))


def print_bad(bad: list[Outcome], seed: int, show: int) -> None:
    """Each bad input (up to ``show``): what it was, what happened, how to make it again."""
    for outcome in bad[:show]:
        what = "crash" if outcome.status == "crash" else "hang" if outcome.status == "hang" \
            else f"{len(outcome.violations)} violation(s), status {outcome.status}"
        print(f"\n{what}: {outcome.format} input {outcome.index} (seed {seed}), "
              f"{outcome.target} mutated: {'; '.join(outcome.mutations)}")
        for line in outcome.violations or (outcome.error or "",):
            print(f"    {line}")
        if outcome.status == "crash" and outcome.detail:
            print("    " + "\n    ".join(outcome.detail.strip().splitlines()[-6:]))
        print(f"    again: python -m benchmarks.fuzz --seed {seed} --index {outcome.index} "
              "--keep DIR")
    if len(bad) > show:
        print(f"\n... and {len(bad) - show} more (--show N)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--inputs", type=int, default=10_000, help="mutated inputs to read")
    parser.add_argument("--seed", type=int, default=0, help="seed of every mutation")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--timeout", type=float, default=10.0, help="seconds per input")
    parser.add_argument("--format", action="append", default=[],
                        help="only the inputs of this format (repeatable)")
    parser.add_argument("--index", type=int, action="append", default=[],
                        help="only this input (repeatable), as numbered in a full run")
    parser.add_argument("--keep", type=Path, help="write every bad input under this folder")
    parser.add_argument("--show", type=int, default=20, help="bad inputs to list")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        seeds = write_seeds(Path(tmp) / "seeds")
        formats = tuple(seeds)
        unknown = set(args.format) - set(formats)
        if unknown:
            parser.error(f"no format {sorted(unknown)}; the formats are {', '.join(formats)}")
        indices = args.index or [i for i in range(args.inputs)
                                 if not args.format or formats[i % len(formats)] in args.format]
        print(f"fuzzing {len(indices):,} inputs over {len(formats)} formats (seed {args.seed}, "
              f"{args.workers} workers, {args.timeout:g} s per input)")
        scratch = Path(tmp) / "scratch"
        scratch.mkdir()
        start = time.perf_counter()
        outcomes = []
        for outcome in fuzz(seeds, args.seed, indices, args.workers, args.timeout, scratch):
            outcomes.append(outcome)
            if len(outcomes) % 1000 == 0:
                print(f"  {len(outcomes):,} read, {time.perf_counter() - start:.0f} s",
                      file=sys.stderr)
        wall = time.perf_counter() - start
        outcomes.sort(key=lambda o: o.index)
        print_table(outcomes, formats)
        print(f"wall time {wall:.1f} s ({wall / max(len(outcomes), 1) * 1e3:.1f} ms per input "
              f"with {args.workers} workers, worker start-up included)")
        blamed = [o for o in outcomes if o.detail.startswith("the reference reader")]
        if blamed:
            print(f"{len(blamed)} input(s) where the reference reader, not ours, died or hung")
        bad = [o for o in outcomes if is_bad(o)]
        print_bad(bad, args.seed, args.show)
        if args.keep and bad:
            inputs = Inputs(seeds, args.seed)
            for outcome in bad:
                folder = args.keep / str(outcome.index)
                folder.mkdir(parents=True, exist_ok=True)
                inputs.materialise(outcome.index, folder)
            print(f"\nbad inputs written under {args.keep}/<index>/")
    if bad:
        sys.exit(1)


if __name__ == "__main__":
    main()
