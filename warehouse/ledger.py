"""The run ledger: one record per stage run, kept as ``runs/<run_id>.parquet`` (DESIGN §3).

A run is written when it starts (status ``running``) and rewritten when it ends (``ok``,
``failed``, or ``interrupted`` by Ctrl-C or a stop signal), each time atomically. A record still
``running`` while nobody holds the lock is a run that was killed: ``awh status`` shows it as
interrupted too.

A year of nights is thousands of runs, and a file each would make every reader of the ledger
open thousands of files. So the nightly catalog stage folds every record but the newest
:data:`KEEP_RECORDS` into one file per month of their nights, ``runs/archive/<YYYY-MM>.parquet``
(:meth:`RunLedger.archive`). It writes the month's file first and deletes the folded records
after, so a stop in between leaves a record in both places, never in neither; readers take the
single file's copy of a run found twice.
"""

from __future__ import annotations

import datetime as dt
import functools
import hashlib
import importlib.metadata
import json
import os
import subprocess
import sys
import time
import uuid
from dataclasses import dataclass, field, replace
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from warehouse.atomic import atomic_write_with
from warehouse.damage import ARCHIVE_REMEDY, LEDGER_REMEDY, DamagedFileError, read_lake_file
from warehouse.tables import TIMESTAMP
from warehouse.write_errors import reported_writes

ARCHIVE_DIR = "archive"
KEEP_RECORDS = 120
"""Run records kept in a file each (a fortnight of nights); older ones are in their month's."""

RUN_SCHEMA = pa.schema(
    [
        ("run_id", pa.string()),
        ("stage", pa.string()),
        ("partition_date", pa.date32()),
        ("status", pa.string()),  # running | ok | failed | interrupted
        ("started_ns", pa.int64()),
        ("finished_ns", pa.int64()),
        ("started", TIMESTAMP),
        ("finished", TIMESTAMP),
        ("pid", pa.int64()),
        ("command", pa.string()),
        ("input_fingerprint", pa.string()),
        ("output_rows", pa.string()),  # JSON object: table -> rows written
        ("code_version", pa.string()),
        ("error", pa.string()),
    ]
)


@functools.cache
def code_version() -> str:
    """``git describe`` of the source tree when it is a checkout, else the package version."""
    source = Path(__file__).resolve().parent.parent
    if (source / ".git").exists():
        try:
            described = subprocess.run(
                ["git", "describe", "--always", "--dirty", "--tags"],
                cwd=source,
                capture_output=True,
                text=True,
                timeout=10,
                check=True,
            ).stdout.strip()
            if described:
                return described
        except (OSError, subprocess.SubprocessError):
            pass
    try:
        return importlib.metadata.version("activity-warehouse")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def fingerprint(*parts: object) -> str:
    """A short stable hash of JSON-serialisable parts (file hashes, parameters...)."""
    text = json.dumps(parts, sort_keys=True, default=str, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class RunRecord:
    """One row of the ledger."""

    run_id: str
    stage: str
    partition_date: dt.date | None
    status: str
    started_ns: int
    pid: int
    command: str
    input_fingerprint: str | None = None
    finished_ns: int | None = None
    output_rows: dict[str, int] = field(default_factory=dict)
    code_version: str = ""
    error: str | None = None

    def as_row(self) -> dict[str, object]:
        return {
            "run_id": self.run_id,
            "stage": self.stage,
            "partition_date": self.partition_date,
            "status": self.status,
            "started_ns": self.started_ns,
            "finished_ns": self.finished_ns,
            "started": self.started_ns // 1000,
            "finished": None if self.finished_ns is None else self.finished_ns // 1000,
            "pid": self.pid,
            "command": self.command,
            "input_fingerprint": self.input_fingerprint,
            "output_rows": json.dumps(self.output_rows, sort_keys=True),
            "code_version": self.code_version,
            "error": self.error,
        }


class RunLedger:
    """Reads and writes the records under ``runs/``."""

    def __init__(self, runs_dir: Path) -> None:
        self.runs_dir = runs_dir

    def start(
        self,
        stage: str,
        partition_date: dt.date | None = None,
        input_fingerprint: str | None = None,
        command: str | None = None,
    ) -> RunRecord:
        started_ns = time.time_ns()
        stamp = dt.datetime.fromtimestamp(started_ns / 1e9, dt.UTC).strftime("%Y%m%dT%H%M%S")
        record = RunRecord(
            run_id=f"{stamp}-{stage}-{uuid.uuid4().hex[:8]}",
            stage=stage,
            partition_date=partition_date,
            status="running",
            started_ns=started_ns,
            pid=os.getpid(),
            command=command or " ".join(sys.argv),
            input_fingerprint=input_fingerprint,
            code_version=code_version(),
        )
        self._write(record)
        return record

    def finish(
        self,
        record: RunRecord,
        output_rows: dict[str, int] | None = None,
        error: str | None = None,
        input_fingerprint: str | None = None,
        interrupted: bool = False,
    ) -> RunRecord:
        """Close a run: ``ok`` without an error, ``failed`` with one, ``interrupted`` when it
        was stopped (``error`` then says by what)."""
        done = replace(
            record,
            input_fingerprint=input_fingerprint or record.input_fingerprint,
            status="interrupted" if interrupted else "failed" if error else "ok",
            finished_ns=time.time_ns(),
            output_rows=dict(output_rows or {}),
            error=error,
        )
        self._write(done)
        return done

    def _write(self, record: RunRecord) -> None:
        table = pa.Table.from_pylist([record.as_row()], schema=RUN_SCHEMA)
        path = self.runs_dir / f"{record.run_id}.parquet"
        with reported_writes(path):
            atomic_write_with(path, lambda tmp: pq.write_table(table, tmp))

    @property
    def archive_dir(self) -> Path:
        return self.runs_dir / ARCHIVE_DIR

    def read(self) -> pa.Table:
        """Every record, oldest first; a run both archived and in its own file, once (its own
        file's copy)."""
        singles = sorted(self.runs_dir.glob("*.parquet")) if self.runs_dir.is_dir() else []
        months = sorted(self.archive_dir.glob("*.parquet")) if self.archive_dir.is_dir() else []
        tables = [read_lake_file(path, RUN_SCHEMA, ARCHIVE_REMEDY) for path in months]
        tables += [read_lake_file(path, RUN_SCHEMA, LEDGER_REMEDY) for path in singles]
        return _one_per_run(tables)

    def archive(self, keep: int | None = None) -> int:
        """Fold every record but the newest ``keep`` (:data:`KEEP_RECORDS`) into the file of
        its night's month; return how many were folded.

        Which records are newest comes from the file names (a run id starts with its start
        time), so only the records folded are read. A damaged record is left
        where it is, for ``awh check`` to name.
        """
        keep = KEEP_RECORDS if keep is None else keep
        singles = sorted(self.runs_dir.glob("*.parquet")) if self.runs_dir.is_dir() else []
        by_month: dict[str, list[tuple[Path, pa.Table]]] = {}
        for path in singles[:max(len(singles) - keep, 0)]:
            try:
                table = read_lake_file(path, RUN_SCHEMA, LEDGER_REMEDY)
            except (DamagedFileError, FileNotFoundError):
                continue
            by_month.setdefault(_month(path.stem, table), []).append((path, table))
        for month, folded in sorted(by_month.items()):
            target = self.archive_dir / f"{month}.parquet"
            tables = [read_lake_file(target, RUN_SCHEMA, ARCHIVE_REMEDY)] if target.is_file() \
                else []
            merged = _one_per_run(tables + [table for _, table in folded])
            target.parent.mkdir(parents=True, exist_ok=True)
            with reported_writes(target):
                atomic_write_with(target, lambda tmp, m=merged: pq.write_table(m, tmp))
            for path, _ in folded:
                path.unlink(missing_ok=True)
        return sum(len(folded) for folded in by_month.values())


def _month(run_id: str, record: pa.Table) -> str:
    """``YYYY-MM`` of a run's night, or of its start for a run without one (its id's prefix,
    ``YYYYMMDDTHHMMSS``, else its record): a backfill of old nights joins their month."""
    night = record["partition_date"][0].as_py() if record.num_rows else None
    if night is not None:
        return night.strftime("%Y-%m")
    try:
        return dt.datetime.strptime(run_id[:15], "%Y%m%dT%H%M%S").strftime("%Y-%m")
    except ValueError:
        started = record["started_ns"][0].as_py() if record.num_rows else None
        return (dt.datetime.fromtimestamp(started / 1e9, dt.UTC).strftime("%Y-%m")
                if started is not None else "undated")


def _one_per_run(tables: list[pa.Table]) -> pa.Table:
    """The records of ``tables``, one per run (a later table's copy wins), oldest first."""
    if not tables:
        return RUN_SCHEMA.empty_table()
    rows = {r["run_id"]: r for table in tables for r in table.to_pylist()}
    table = pa.Table.from_pylist(list(rows.values()), schema=RUN_SCHEMA)
    return table.sort_by([("started_ns", "ascending"), ("run_id", "ascending")])
