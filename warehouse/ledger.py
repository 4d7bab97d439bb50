"""The run ledger: one record per stage run, kept as ``runs/<run_id>.parquet`` (DESIGN §3).

A run is written when it starts (status ``running``) and rewritten when it ends (``ok``,
``failed``, or ``interrupted`` by Ctrl-C or a stop signal), each time atomically. A record still
``running`` while nobody holds the lock is a run that was killed: ``awh status`` shows it as
interrupted too.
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
from warehouse.damage import LEDGER_REMEDY, read_lake_file
from warehouse.tables import TIMESTAMP
from warehouse.write_errors import reported_writes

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

    def read(self) -> pa.Table:
        """Every record, oldest first."""
        files = sorted(self.runs_dir.glob("*.parquet")) if self.runs_dir.is_dir() else []
        if not files:
            return RUN_SCHEMA.empty_table()
        table = pa.concat_tables([read_lake_file(path, RUN_SCHEMA, LEDGER_REMEDY)
                                  for path in files])
        return table.sort_by([("started_ns", "ascending"), ("run_id", "ascending")])
