"""What ``awh status`` reports: partitions per table, the last runs, model snapshots, the lock,
and the damaged files met on the way (footers and snapshot directories only: ``awh check``
reads more)."""

from __future__ import annotations

import datetime as dt
import fcntl
import os
from dataclasses import dataclass

from pipeline.check import snapshot_damage, snapshot_files
from pipeline.late_data import stale_dates
from warehouse.damage import Damage, DamagedFileError
from warehouse.lake import PartitionInfo, Warehouse, parse_partition_name
from warehouse.ledger import RunLedger
from warehouse.lock import LockHolder, read_holder
from warehouse.tables import TABLES
from warehouse.verify import check_ledger


@dataclass(frozen=True)
class TableStatus:
    name: str
    layer: str
    partitions: tuple[PartitionInfo, ...]

    @property
    def rows(self) -> int:
        return sum(p.rows for p in self.partitions)

    @property
    def bytes(self) -> int:
        return sum(p.bytes for p in self.partitions)


@dataclass(frozen=True)
class RunStatus:
    run_id: str
    stage: str
    partition_date: dt.date | None
    status: str  # ok | failed | running | interrupted
    started: dt.datetime
    seconds: float | None
    error: str | None


@dataclass(frozen=True)
class SnapshotStatus:
    model: str
    dates: tuple[dt.date, ...]
    stale: tuple[dt.date, ...] = ()


@dataclass(frozen=True)
class WarehouseStatus:
    root: str
    tables: tuple[TableStatus, ...]
    runs: tuple[RunStatus, ...]
    snapshots: tuple[SnapshotStatus, ...]
    lock_holder: LockHolder | None
    late: tuple[dt.date, ...] = ()
    """Dates that received data after they were processed (:mod:`pipeline.late_data`)."""
    damaged: tuple[Damage, ...] = ()
    """Files whose footer (or, for a model snapshot, zip directory) cannot be read."""
    ledger_damaged: bool = False
    """The run ledger holds a damaged record, so ``runs`` is empty."""

    @property
    def empty(self) -> bool:
        return all(not t.partitions for t in self.tables)


def _lock_is_held(warehouse: Warehouse) -> bool:
    if not warehouse.lock_path.exists():
        return False
    fd = os.open(warehouse.lock_path, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    else:
        fcntl.flock(fd, fcntl.LOCK_UN)
        return False
    finally:
        os.close(fd)


def _snapshots(warehouse: Warehouse) -> tuple[SnapshotStatus, ...]:
    if not warehouse.models_dir.is_dir():
        return ()
    found = []
    for model_dir in sorted(p for p in warehouse.models_dir.iterdir() if p.is_dir()):
        dates, stale = [], []
        for child in sorted(model_dir.iterdir()):
            date = parse_partition_name(child.name)
            if date is None:
                continue
            dates.append(date)
            if (child / "STALE").exists():
                stale.append(date)
        found.append(SnapshotStatus(model_dir.name, tuple(dates), tuple(stale)))
    return tuple(found)


def warehouse_status(warehouse: Warehouse, last_runs: int = 10) -> WarehouseStatus:
    """Collect the status of ``warehouse``; reads Parquet footers and the ledger only."""
    tables = tuple(
        TableStatus(name, spec.layer.value, tuple(warehouse.describe(name)))
        for name, spec in TABLES.items()
    )
    damaged = [d for table in tables for p in table.partitions for d in p.damaged]
    held = _lock_is_held(warehouse)
    try:
        ledger, ledger_damaged = RunLedger(warehouse.runs_dir).read().to_pylist(), False
    except DamagedFileError:
        ledger, ledger_damaged = [], True
        damaged.extend(check_ledger(warehouse).damage)
    for date, path in snapshot_files(warehouse):
        snapshot = snapshot_damage(path, date, whole=False)
        if snapshot is not None:
            damaged.append(snapshot)
    holder = read_holder(warehouse.lock_path) if held else None
    runs = []
    for row in ledger[-last_runs:][::-1]:
        status = row["status"]
        # Running only while its own process holds the lock: a run killed (SIGKILL) before
        # the one holding it now (its rerun, say) was interrupted.
        if status == "running" and not (held and (holder is None or holder.pid == row["pid"])):
            status = "interrupted"
        seconds = None
        if row["finished_ns"] is not None:
            seconds = (row["finished_ns"] - row["started_ns"]) / 1e9
        started = dt.datetime.fromtimestamp(row["started_ns"] / 1e9, dt.UTC)
        runs.append(RunStatus(row["run_id"], row["stage"], row["partition_date"], status,
                              started, seconds, row["error"]))
    return WarehouseStatus(str(warehouse.root), tables, tuple(runs), _snapshots(warehouse), holder,
                           tuple(stale_dates(warehouse)), tuple(damaged), ledger_damaged)


def status_lines(status: WarehouseStatus, partitions: bool = False) -> list[str]:
    """``status`` as lines of text for the terminal."""
    from pipeline.output import human_bytes

    lines = [f"warehouse {status.root}"]
    if status.lock_holder is not None:
        h = status.lock_holder
        lines.append(f"  locked by pid {h.pid} (`{h.command}`, since {h.started})")
    lines.append("")
    if status.empty:
        lines.append("tables: no data yet; start with `awh ingest PATH...` "
                     "(logs from `awh simulate` will do)")
    else:
        lines.append(f"{'table':<18} {'layer':<7} {'partitions':>10} {'rows':>12} {'size':>10}"
                     "  dates")
        for table in status.tables:
            if not table.partitions:
                continue
            first, last = table.partitions[0].date, table.partitions[-1].date
            span = first.isoformat() if first == last else f"{first} .. {last}"
            lines.append(f"{table.name:<18} {table.layer:<7} {len(table.partitions):>10} "
                         f"{table.rows:>12,} {human_bytes(table.bytes):>10}  {span}")
            if partitions:
                for p in table.partitions:
                    lines.append(f"  {p.date}  {p.files:>4} files {p.rows:>12,} rows "
                                 f"{human_bytes(p.bytes):>10}")
    lines.append("")
    if status.runs:
        lines.append("last runs:")
        for run in status.runs:
            date = run.partition_date.isoformat() if run.partition_date else "-"
            took = f"{run.seconds:.1f} s" if run.seconds is not None else ""
            lines.append(f"  {run.started:%Y-%m-%d %H:%M:%S}  {run.stage:<12} {date:<10} "
                         f"{run.status:<11} {took:>9}  {run.error or ''}".rstrip())
    elif status.ledger_damaged:
        lines.append("last runs: not shown, the run ledger holds a damaged record (below)")
    else:
        lines.append("last runs: none yet")
    lines.append("")
    if status.snapshots:
        lines.append("model snapshots:")
        for snap in status.snapshots:
            span = f"{snap.dates[0]} .. {snap.dates[-1]}" if snap.dates else "none"
            lines.append(f"  {snap.model:<18} {len(snap.dates):>4} nights  {span}")
            if snap.stale:
                lines.append(f"    stale (an earlier night was rerun): "
                             f"{', '.join(map(str, snap.stale))}; run `awh backfill --start "
                             f"{snap.stale[0]} --end {snap.stale[-1]}`")
    else:
        lines.append("model snapshots: none yet")
    if status.late:
        end = max([status.late[-1]] + [s.dates[-1] for s in status.snapshots if s.dates])
        lines.append("")
        lines.append(f"late data: {', '.join(map(str, status.late))} received data after "
                     f"they were processed; run `awh backfill --start {status.late[0]} --end "
                     f"{end}`")
    if status.damaged:
        lines.append("")
        lines.append(f"damaged: {len(status.damaged)} file{'s' if len(status.damaged) > 1 else ''}"
                     " (`awh check` reads every file)")
        lines.extend(f"  {damage.line()}" for damage in status.damaged)
    return lines
