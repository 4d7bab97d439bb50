"""The ingest stage: sources under the given paths into the bronze tables (DESIGN §6).

Sources are hashed first, so that a source already in ``raw_files`` (the same bytes under any
name) is skipped, and two copies handed over in one run are read once. Each remaining source is
read and written by one worker process: ``ingest_source`` writes the source's files of every
bronze table, one per date partition, and its ``raw_files`` row last, so a source whose row is
missing was never finished and is read again, its leftovers replaced.
"""

from __future__ import annotations

import datetime as dt
import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa

from ingest.api import IngestOptions, SourceResult, finish, read_source
from ingest.sources import Source, discover, file_id_of
from pipeline.config import Config
from pipeline.executor import Executor, ExecutorSpec, open_executor
from pipeline.progress import StageProgress
from pipeline.source_hashes import SourceHashes, stat_key
from pipeline.workspace import StageRun
from warehouse.lake import Warehouse
from warehouse.ledger import fingerprint

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SourceOutcome:
    """What ingesting one source did, as the summary and the ledger count it."""

    path: str
    file_id: str
    format: str
    status: str  # ok | partial | failed | skipped
    error: str | None = None
    messages: int = 0
    rows: dict[str, int] = field(default_factory=dict)
    size: int = 0


@dataclass
class IngestSummary:
    outcomes: list[SourceOutcome] = field(default_factory=list)
    seconds: float = 0.0

    def count(self, status: str) -> int:
        return sum(1 for o in self.outcomes if o.status == status)

    @property
    def rows(self) -> dict[str, int]:
        total: dict[str, int] = {}
        for outcome in self.outcomes:
            for table, n in outcome.rows.items():
                total[table] = total.get(table, 0) + n
        return total


def summary_messages(summary: IngestSummary) -> int:
    return sum(o.messages for o in summary.outcomes)


def ingest_options(config: Config) -> IngestOptions:
    return IngestOptions(topic_roles=dict(config.ingest.topic_roles),
                         time_zone=config.warehouse.time_zone)


def ingested_hashes(warehouse: Warehouse) -> dict[str, tuple[str, str]]:
    """sha256 -> (path, status) of every source already in ``raw_files``."""
    known = {}
    for date in warehouse.partitions("raw_files"):
        table = warehouse.read_partition("raw_files", date)
        for sha, path, status in zip(table.column("sha256").to_pylist(),
                                     table.column("path").to_pylist(),
                                     table.column("status").to_pylist(), strict=True):
            known[sha] = (path, status)
    return known


def _skip_reason(path: str, earlier_path: str, earlier_status: str) -> str:
    if earlier_status == "in this run":
        return f"the same content as {earlier_path}, read in this run"
    where = "" if earlier_path == path else f" as {earlier_path}"
    if earlier_status == "failed":
        return f"already tried{where} and it failed; --force tries again"
    return f"already ingested{where} ({earlier_status}); --force reads it again"


def ingest_source(root: str, source: Source, sha256: str, options: IngestOptions) -> SourceOutcome:
    """Read one source and write its bronze files; runs in a worker process."""
    warehouse = Warehouse(root)
    file_id = file_id_of(sha256)
    warehouse.remove_source(file_id)  # leftovers of an unfinished or --force run
    try:
        result = read_source(source, options, sha256=sha256)
    except Exception as err:
        # A bug met on one source must not stop the others: record it and go on.
        log.exception("internal error while reading %s", source.path)
        result = failed_result(source, sha256, options, f"internal error: {type(err).__name__}: "
                               f"{(str(err).splitlines() or [''])[0]}")
    rows = {}
    raw_files = result.tables.pop("raw_files")
    for table_name, table in sorted(result.tables.items()):
        rows[table_name] = _write_by_date(warehouse, table_name, file_id, table)
    _write_by_date(warehouse, "raw_files", file_id, raw_files)
    return SourceOutcome(str(source.path), file_id, result.format, result.status, result.error,
                         result.messages, rows, result.size)


def failed_result(source: Source, sha256: str, options: IngestOptions,
                  error: str) -> SourceResult:
    result = SourceResult(source, sha256, file_id_of(sha256), source.size(), source.format.value,
                          status="failed", error=error)
    return finish(result, {}, [], options)


def _write_by_date(warehouse: Warehouse, table_name: str, file_id: str, table: pa.Table) -> int:
    days = table.column("date").combine_chunks().cast(pa.int32()).to_numpy()
    data = table.drop_columns(["date"])
    # One date (the usual case) needs no sort of every row's day.
    unique_days = days[:1] if len(days) and days.min() == days.max() else np.unique(days)
    for day in unique_days:
        part = data if len(unique_days) == 1 else data.filter(pa.array(days == day))
        date = dt.date(1970, 1, 1) + dt.timedelta(days=int(day))
        warehouse.write_source(table_name, date, file_id, part)
    return table.num_rows


def _hash_task(source: Source) -> tuple[str, int]:
    return source.sha256(), source.size()


def _hashes(pool: Executor, sources: list[Source], keys: list[str],
            remembered: SourceHashes | None) -> list[tuple[str, int]]:
    """(sha256, size) of each source: remembered where its files stat as before, else read."""
    cached = [remembered.get(s, k) if remembered else None
              for s, k in zip(sources, keys, strict=True)]
    unknown = [s for s, sha in zip(sources, cached, strict=True) if sha is None]
    fresh = iter(pool.imap(_hash_task, unknown))
    return [(sha, source.size()) if sha is not None else next(fresh)
            for source, sha in zip(sources, cached, strict=True)]


def _ingest_task(task: tuple[str, Source, str, IngestOptions]) -> SourceOutcome:
    return ingest_source(*task)


def run_ingest(run: StageRun, config: Config, paths: list[Path],
               executor: ExecutorSpec | None = None, force: bool = False) -> IngestSummary:
    """Ingest every source under ``paths`` into ``run.warehouse`` (which the caller holds).

    Sources are hashed and read in parallel on ``executor`` (default: local, one process per
    core or ``ingest.workers``); the tables do not depend on which executor ran.
    """
    warehouse = run.warehouse
    options = ingest_options(config)
    sources = discover(paths)
    spec = executor or ExecutorSpec(workers=config.ingest.workers)
    summary = IngestSummary()
    known = {} if force else ingested_hashes(warehouse)
    remembered = SourceHashes(warehouse)
    keys = [stat_key(source) for source in sources]
    with open_executor(spec, tasks=len(sources)) as pool:
        hashes = _hashes(pool, sources, keys, None if force else remembered)
        for source, key, (sha256, _) in zip(sources, keys, hashes, strict=True):
            remembered.put(source, key, sha256)
        remembered.save()
        todo: list[tuple[Source, str]] = []
        for source, (sha256, size) in zip(sources, hashes, strict=True):
            earlier = known.get(sha256)
            if earlier is not None:
                summary.outcomes.append(SourceOutcome(
                    str(source.path), file_id_of(sha256), source.format.value, "skipped",
                    _skip_reason(str(source.path), *earlier), size=size))
                continue
            known[sha256] = (str(source.path), "in this run")
            todo.append((source, sha256))
        run.input_fingerprint = fingerprint(sorted(sha for _, sha in todo), options.time_zone)
        done_bytes = 0
        with StageProgress("ingest", len(todo), "sources") as progress:
            tasks = [(str(warehouse.root), source, sha, options) for source, sha in todo]
            for outcome in pool.imap(_ingest_task, tasks):
                summary.outcomes.append(outcome)
                for table, n in outcome.rows.items():
                    run.wrote(table, n)
                done_bytes += outcome.size
                rate = done_bytes / 1e6 / max(progress.elapsed_s, 1e-9)
                progress.advance(detail=f"{summary_messages(summary):,} messages, "
                                        f"{rate:.1f} MB/s")
            summary.seconds = progress.elapsed_s
    return summary
