"""One source read and written by a worker process: :func:`ingest_source` (DESIGN §6).

The worker reads the whole source into memory before it writes anything, checks that the files
did not move while they were read, and writes in the order :func:`ingest_source` explains, so
that the ``raw_files`` row, which marks a source as ingested, comes last.
"""

from __future__ import annotations

import datetime as dt
import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa

from ingest.api import read_source
from ingest.arrivals import CHANGED_DURING_READ, FileStat, changed_during_read, stat_files
from ingest.results import IngestOptions, SourceResult, finish
from ingest.sources import Source, file_id_of
from warehouse.lake import SOURCE_LEDGER, Warehouse, parse_partition_name

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SourceOutcome:
    """What ingesting one source did, as the summary and the ledger count it.

    Attributes
    ----------
    status : str
        ``ok``, ``partial`` or ``failed`` (read; ``error`` says what went wrong), ``skipped``
        (its content is in already) or ``waiting`` (not ready, left for a later run;
        ``error`` says why).
    superseded : tuple of str
        file_ids of the sources once read at the same path, whose rows this one replaced.
    dates : tuple of datetime.date
        Sorted partition dates of every bronze row this source wrote and of every row of a
        superseded source that was removed (``raw_files`` left out: a failed source's row is
        dated by the day of the run, not by data). What later stages must look at again.
    """

    path: str
    file_id: str
    format: str
    status: str
    error: str | None = None
    messages: int = 0
    rows: dict[str, int] = field(default_factory=dict)
    size: int = 0
    superseded: tuple[str, ...] = ()
    dates: tuple[dt.date, ...] = ()


@dataclass(frozen=True)
class IngestTask:
    """One source for a worker: what to read, how, and what it replaces.

    Attributes
    ----------
    stats : tuple of FileStat
        Its files as stat'ed before they were hashed; compared again after the read.
    supersedes : tuple of str
        file_ids read before at the same path with other content.
    """

    root: str
    source: Source
    sha256: str
    options: IngestOptions
    stats: tuple[FileStat, ...]
    supersedes: tuple[str, ...] = ()


def waiting(source_path: Path | str, reason: str, fmt: str = "") -> SourceOutcome:
    """The outcome of a source left for a later run."""
    return SourceOutcome(str(source_path), "", fmt, "waiting", reason)


def ingest_source(task: IngestTask) -> SourceOutcome:
    """Read one source and write its bronze files; runs in a worker process.

    The order of the writes, so that a crash at any point leaves a state the next run repairs,
    and readers never lose the source's data while it is replaced:

    1. read the whole source into memory, then stat its files again: if they moved since
       they were hashed, nothing is written and the source waits;
    2. remove this file_id's ``raw_files`` row if it has one (``--force``): from here on a
       crash leaves the source to be read again;
    3. write the new source's bronze files, every table, every date, each replacing its old
       version in one rename; then remove the old files it did not write again (leftovers of
       an unfinished run, dates the new read no longer has);
    4. remove each superseded source's files, its ``raw_files`` row last;
    5. write the new source's ``raw_files`` row.

    A crash before 5 leaves the new source without its row: the next run reads it again
    (replacing its leftovers) and, since the path still differs from what ``raw_files`` says
    of it, supersedes what is left of the old one. Until then the old source's rows (whole
    before 4, in part during 4) stand beside the new ones; the other order (remove first)
    would leave the night with neither, and a crash is rarer than a reader.
    """
    source = task.source
    warehouse = Warehouse(task.root)
    file_id = file_id_of(task.sha256)
    try:
        result = read_source(source, task.options, sha256=task.sha256)
    except Exception as err:
        # A bug met on one source must not stop the others: record it and go on.
        log.exception("internal error while reading %s", source.path)
        result = failed_result(source, task.sha256, task.options, "internal error: "
                               f"{type(err).__name__}: {(str(err).splitlines() or [''])[0]}")
    if changed_during_read(task.stats, stat_files(source.files())):
        return waiting(source.path, CHANGED_DURING_READ, result.format)
    earlier = warehouse.source_files(file_id)
    warehouse.remove_files([path for table, _, path in earlier if table == SOURCE_LEDGER])
    rows: dict[str, int] = {}
    dates: set[dt.date] = set()
    written: set[Path] = set()
    raw_files = result.tables.pop(SOURCE_LEDGER)
    for table_name, table in sorted(result.tables.items()):
        rows[table_name], paths = _write_by_date(warehouse, table_name, file_id, table)
        dates.update(parse_partition_name(path.parent.name) for path in paths)
        written.update(paths)
    warehouse.remove_files([path for table, _, path in earlier
                            if table != SOURCE_LEDGER and path not in written])
    superseded = tuple(old for old in task.supersedes if old != file_id)
    for old in superseded:
        dates.update(remove_superseded(warehouse, old))
    _write_by_date(warehouse, SOURCE_LEDGER, file_id, raw_files)
    return SourceOutcome(str(source.path), file_id, result.format, result.status, result.error,
                         result.messages, rows, result.size, superseded, tuple(sorted(dates)))


def remove_superseded(warehouse: Warehouse, file_id: str) -> set[dt.date]:
    """Remove source ``file_id`` from the lake; return the dates of its data rows."""
    dates = {date for table, date, _ in warehouse.source_files(file_id)
             if table != SOURCE_LEDGER}
    warehouse.remove_source(file_id)
    log.info("superseded source %s (partitions %s)", file_id,
             ", ".join(map(str, sorted(dates))) or "none")
    return dates


def failed_result(source: Source, sha256: str, options: IngestOptions,
                  error: str) -> SourceResult:
    result = SourceResult(source, sha256, file_id_of(sha256), source.size(), source.format.value,
                          status="failed", error=error)
    return finish(result, {}, [], options)


def _write_by_date(warehouse: Warehouse, table_name: str, file_id: str,
                   table: pa.Table) -> tuple[int, list[Path]]:
    """Write a source's table, one file per date partition; return its rows and the files."""
    days = table.column("date").combine_chunks().cast(pa.int32()).to_numpy()
    data = table.drop_columns(["date"])
    # One date (the usual case) needs no sort of every row's day.
    unique_days = days[:1] if len(days) and days.min() == days.max() else np.unique(days)
    paths = []
    for day in unique_days:
        part = data if len(unique_days) == 1 else data.filter(pa.array(days == day))
        date = dt.date(1970, 1, 1) + dt.timedelta(days=int(day))
        paths.append(warehouse.write_source(table_name, date, file_id, part))
    return table.num_rows, paths
