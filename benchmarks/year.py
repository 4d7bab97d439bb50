"""A year of nights: the model stage, its snapshots and the stages that read the history.

``python -m benchmarks.year [--nights 365] [--every 30] [--keep DIR]``

Three days are simulated at the demo's volume and run through `awh nightly` (the real pipeline).
Every later night is synthetic, drawn from the real ones: night k copies the silver partitions
of simulated day 2 or 3 (in turn) to its own date (observations, documents, QSR intervals and
edges, codeword counts; ids made unique to the night, times moved by k days), and every
codeword that was new on that simulated day gets a fresh id, its text copied into the night's
codebook partition. So each night brings the demo's documents and its measured rate of new
codewords (about 4,000 a night on ~50 whole-observation documents), for as many nights as asked;
the bronze tables and poses are not copied (no stage below reads another night's).

Each night then runs, as `awh nightly` runs them, the stages whose work could grow with the
history: ``model`` (last night's snapshot, the online update, tonight's snapshot and gold rows),
``activities``, ``report`` (the daily report and the index) and ``catalog``. Each stage runs in
a forked child, so that its peak memory can be read (`os.wait4`); the figure is the child's peak
resident set over the parent's at the fork, since both share the parent's pages. Printed every
``--every`` nights: each stage's seconds and peak MiB, the model's vocabulary, the codewords its
low-pass filter holds back, and the snapshot's size; then night N over night 2 (night 1 seeds
with Gibbs, night 2 is the first online update), per stage, as medians of the first and last
five nights and of fifteen, beside the goals (issue 18: at most 1.3 in time and in peak memory;
a year of snapshots at most 2 GB on disk). With ``--keep DIR``, every night's figures are left
in ``DIR/figures.jsonl``. Asserts nothing; the machine is shared, so quote medians.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import logging
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

import pipeline.model  # torch and the stages, imported before the children fork
import pipeline.reporting  # noqa: F401
from pipeline.model import STATE_FILE, snapshot_dir
from pipeline.nightly import run_stage
from simulate.api import SimulationParams, simulate
from warehouse.lake import Warehouse

START = dt.date(2026, 1, 1)
SIMULATED = 3
STAGES = ("model", "activities", "report", "catalog")
COPIED = ("observations", "documents", "qsr_intervals", "interval_edges")
ID_COLUMNS = ("obs_id", "uuid", "doc_id", "file_id")
GOALS = {"time": 1.3, "memory": 1.3, "snapshots_gb": 2.0}


def _awh(root: Path, *args: str) -> None:
    subprocess.run([sys.executable, "-m", "pipeline.cli", "--warehouse", str(root), *args],
                   check=True, capture_output=True)


def simulated_warehouse(base: Path) -> Warehouse:
    """Three simulated days through the real pipeline, the manual key objects imported."""
    logs, root = base / "logs", base / "wh"
    # The demo's recorder: a recording a day past local midnight, split every 10 minutes.
    simulate(SimulationParams(out=logs, days=SIMULATED, start_date=START, sweeps=False,
                              layout="deployment", time_zone="America/New_York",
                              split_minutes=10))
    (base / "awh.toml").write_text('[warehouse]\ntime_zone = "America/New_York"\n')
    _awh(root, "init", "--config", str(base / "awh.toml"))
    _awh(root, "objects", "import", str(logs / "ground_truth" / "key_objects.yaml"), "--date",
         START.isoformat())
    for k in range(SIMULATED):
        _awh(root, "nightly", "--date", (START + dt.timedelta(days=k)).isoformat(), "--inbox",
             str(logs), "--quiet-period", "0", "-j", "1")
    return Warehouse(root)


class Template:
    """One simulated day's silver partitions, and which of its codewords were new that day."""

    def __init__(self, warehouse: Warehouse, day: dt.date) -> None:
        self.day = day
        self.tables = {t: warehouse.read_partition(t, day) for t in COPIED}
        self.counts = warehouse.read_partition("codeword_counts", day)
        self.codebook = warehouse.read_partition("codebook", day)  # first seen on `day`
        self.new_ids = self.codebook["codeword_id"].to_numpy()
        ids = self.counts["codeword_id"].to_numpy()
        # Where each count's codeword stands among the new ones (-1: seen before that day).
        order = np.argsort(self.new_ids)
        position = np.searchsorted(self.new_ids[order], ids).clip(max=len(order) - 1)
        self.new_of_count = np.where(self.new_ids[order[position]] == ids, order[position], -1)

    def night(self, date: dt.date, k: int) -> dict[str, pa.Table]:
        """The partitions of synthetic night ``k`` on ``date``."""
        shift = (date - self.day).days
        out = {t: _moved(table, shift, k) for t, table in self.tables.items()}
        fresh = _fresh_ids(self.new_ids, k)
        remapped = self.counts["codeword_id"].to_numpy().copy()
        is_new = self.new_of_count >= 0
        remapped[is_new] = fresh[self.new_of_count[is_new]]
        counts = _moved(self.counts, shift, k)
        out["codeword_counts"] = counts.set_column(
            counts.schema.get_field_index("codeword_id"), "codeword_id",
            pa.array(remapped, pa.int64()))
        codebook = self.codebook.set_column(
            self.codebook.schema.get_field_index("codeword_id"), "codeword_id",
            pa.array(fresh, pa.int64()))
        out["codebook"] = codebook.set_column(
            codebook.schema.get_field_index("first_seen"), "first_seen",
            pa.array([date] * codebook.num_rows, pa.date32()))
        return out


def _fresh_ids(ids: np.ndarray, k: int) -> np.ndarray:
    """Ids no real codeword has: the real ones mixed with the night (stable hashes are 63-bit)."""
    mixed = (ids.astype(np.uint64) * np.uint64(0x9E3779B97F4A7C15)
             + np.full(ids.shape, k, np.uint64) * np.uint64(0xBF58476D1CE4E5B9))
    return (mixed >> np.uint64(1)).astype(np.int64)


def _moved(table: pa.Table, days: int, k: int) -> pa.Table:
    """The rows with ids made the night's own and times moved by ``days``."""
    for name in table.column_names:
        column = table[name]
        index = table.schema.get_field_index(name)
        if name in ID_COLUMNS and pa.types.is_string(column.type):
            column = pc.binary_join_element_wise(column, pa.scalar(f"n{k}"), "-")
        elif pa.types.is_timestamp(column.type):
            column = pc.add(column, pa.scalar(dt.timedelta(days=days)))
        elif name.endswith("_ns") and pa.types.is_int64(column.type):
            column = pc.add(column, days * 86_400 * 10**9)
        table = table.set_column(index, name, column)
    return table


def _status_mib(field: str) -> float:
    """A ``VmRSS`` or ``VmHWM`` (peak) line of /proc/self/status, in MiB."""
    with open("/proc/self/status") as handle:
        for line in handle:
            if line.startswith(field + ":"):
                return int(line.split()[1]) / 1024
    raise SystemExit(f"year: no {field} in /proc/self/status (Linux only)")


def run_forked(root: Path, stage: str, date: dt.date) -> tuple[float, float]:
    """(seconds, peak MiB) of one stage in a forked child: its resident set's peak during the
    stage over its resident set when the stage began (the child starts with the parent's)."""
    read, write = os.pipe()
    start = time.perf_counter()
    pid = os.fork()
    if pid == 0:  # the child: run the stage, exit without the parent's clean-up
        os.close(read)
        status = 0
        try:
            with open("/proc/self/clear_refs", "w") as handle:
                handle.write("5")  # resets VmHWM to the current resident set
            begin = _status_mib("VmRSS")
            run_stage(root, stage, date)
            os.write(write, f"{_status_mib('VmHWM') - begin}".encode())
        except BaseException as err:  # reported by the parent
            print(f"{stage} {date}: {err}", file=sys.stderr)
            status = 1
        os._exit(status)
    os.close(write)
    with os.fdopen(read) as handle:
        peak = handle.read()
    _, status = os.waitpid(pid, 0)
    seconds = time.perf_counter() - start
    if status != 0 or not peak:
        raise SystemExit(f"year: stage {stage} of {date} failed")
    return seconds, float(peak)


def model_facts(warehouse: Warehouse, date: dt.date) -> tuple[int, int, int]:
    """(vocabulary, codewords held back, snapshot bytes) of night ``date``."""
    path = snapshot_dir(warehouse, date) / STATE_FILE
    with np.load(path, allow_pickle=False) as state:
        return int(state["vocabulary"].shape[0]), int(state["pending_ids"].shape[0]), \
            path.stat().st_size


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--nights", type=int, default=365)
    parser.add_argument("--every", type=int, default=30, help="print every N nights")
    parser.add_argument("--keep", type=Path, metavar="DIR",
                        help="work in DIR (new or empty) and keep the warehouse")
    args = parser.parse_args()
    logging.disable(logging.WARNING)
    with tempfile.TemporaryDirectory() as tmp:
        base = args.keep or Path(tmp)
        base.mkdir(parents=True, exist_ok=True)
        began = time.perf_counter()
        warehouse = simulated_warehouse(base)
        templates = [Template(warehouse, START + dt.timedelta(days=d)) for d in (1, 2)]
        print(f"year: {SIMULATED} simulated days through `awh nightly` in "
              f"{time.perf_counter() - began:.0f} s; then synthetic nights from days 2 and 3 "
              f"({', '.join(f'{t.new_ids.size:,}' for t in templates)} new codewords, "
              f"{', '.join(str(t.tables['documents'].num_rows) for t in templates)} documents)")
        print(f"{'night':>5} " + "".join(f"{s + ' s':>12}{s + ' MiB':>13}" for s in STAGES)
              + f"{'vocabulary':>11}{'held back':>10}{'snapshot MB':>12}")
        figures: list[dict[str, float]] = []
        for n in range(1, args.nights + 1):
            date = START + dt.timedelta(days=n - 1)
            if n > SIMULATED:
                template = templates[n % 2]
                for table, data in template.night(date, n).items():
                    warehouse.write_partition(table, date, data)
                row: dict[str, float] = {}
                for stage in STAGES:
                    row[f"{stage} s"], row[f"{stage} MiB"] = run_forked(warehouse.root, stage,
                                                                        date)
            else:
                row = _ledger_seconds(warehouse, date)
            vocabulary, held, size = model_facts(warehouse, date)
            row |= {"vocabulary": vocabulary, "held back": held, "snapshot MB": size / 1e6}
            figures.append(row)
            if n == 1 or n % args.every == 0 or n == args.nights:
                print(f"{n:>5} " + "".join(f"{row.get(s + ' s', 0):12.2f}"
                                           f"{row.get(s + ' MiB', 0):13.0f}" for s in STAGES)
                      + f"{vocabulary:>11,}{held:>10,}{size / 1e6:12.2f}")
        if args.keep is not None:  # every night's figures, for another look
            (base / "figures.jsonl").write_text(
                "".join(json.dumps(row, default=float) + "\n" for row in figures))
        _print_goals(warehouse, figures)
        if args.keep is None:
            shutil.rmtree(base / "logs", ignore_errors=True)


def _ledger_seconds(warehouse: Warehouse, date: dt.date) -> dict[str, float]:
    """The simulated nights' stage seconds, from the run ledger (no peak memory: one process)."""
    from warehouse.ledger import RunLedger

    records = RunLedger(warehouse.root / "runs").read().to_pylist()
    return {f"{r['stage']} s": (r["finished_ns"] - r["started_ns"]) / 1e9 for r in records
            if r["partition_date"] == date and r["stage"] in STAGES and r["finished_ns"]}


def _print_goals(warehouse: Warehouse, figures: list[dict[str, float]]) -> None:
    synthetic = figures[SIMULATED:]
    if len(synthetic) < 30:
        print("(ratios need at least 30 synthetic nights)")
        return
    last = len(figures)
    # The held-back codewords fill their window (vb.pending_nights, 30) over the first month,
    # by design: compare with the first synthetic nights, and with the first after the window.
    references = [(SIMULATED, "the first synthetic nights")]
    if last >= 30 + 5 + 30:
        references.append((30 + 5, "the first nights after the held-back window filled"))
    # Five nights (the goal's figure), and fifteen: on a shared machine a busy quarter of an
    # hour moves a median of five.
    for width in (5, 15):
        tail = figures[-width:]
        for start, what in references:
            head = figures[start:start + width]
            print(f"median of nights {last - width + 1}-{last} / nights {start + 1}-"
                  f"{start + width}, {what} (goal: at most {GOALS['time']} in time and in "
                  "memory)")
            for stage in STAGES:
                ratios = []
                for unit in ("s", "MiB"):
                    key = f"{stage} {unit}"
                    first = statistics.median(r[key] for r in head)
                    ratios.append(statistics.median(r[key] for r in tail) / first if first
                                  else float("nan"))
                print(f"  {stage:<11} time {ratios[0]:.2f}  peak memory {ratios[1]:.2f}")
    total = sum(p.stat().st_size for p in (warehouse.root / "models").rglob("*") if p.is_file())
    print(f"snapshots (every night kept whole): {total / 1e9:.2f} GB for {last} nights, "
          f"{total / last * 365 / 1e9:.2f} GB a year at this rate (goal: at most "
          f"{GOALS['snapshots_gb']} GB)")
    print(json.dumps({"last": figures[-1]}, default=float))


if __name__ == "__main__":
    main()
