"""The ingest stage: sources under the given paths into the bronze tables (DESIGN §6).

First the arrival rules (:mod:`ingest.arrivals`): a temporary name, or a source whose files
changed less than ``ingest.quiet_period_s`` ago, is left *waiting* for a later run, unread.
The others are hashed, so that a source already in ``raw_files`` (the same bytes under any
name) is skipped, and two copies handed over in one run are read once. Each remaining source is
read and written by one worker process (:func:`ingest_source`; small sources go several to a
task); a source whose files moved between the stat before hashing and the one after reading is
discarded and waits too.

A source at a path that ``raw_files`` holds with other content (the file grew, was completed,
or was replaced) *supersedes* the old one: the old file_id's rows leave every bronze table.
The order of the writes is chosen so that the ``raw_files`` row, which marks a source as
ingested, always comes last; see :func:`ingest_source`.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path

from ingest.arrivals import FileStat, quiet_wait_reason, stat_files
from ingest.results import IngestOptions
from ingest.sources import Source, file_id_of, find_sources
from pipeline.config import Config
from pipeline.executor import Executor, ExecutorSpec, imap_batched, open_executor
from pipeline.ingest_worker import (
    IngestTask,
    SourceOutcome,
    ingest_source,
    remove_superseded,
    waiting,
)
from pipeline.known_sources import KnownSources
from pipeline.progress import StageProgress
from pipeline.source_hashes import SourceHashes, stat_key
from pipeline.workspace import StageRun
from warehouse.lake import Warehouse
from warehouse.ledger import fingerprint

__all__ = ["IngestSummary", "SourceOutcome", "run_ingest"]

log = logging.getLogger(__name__)

STATUSES = ("ok", "partial", "failed", "skipped", "waiting")
"""Every status a :class:`SourceOutcome` can have, in the order the summary lists them."""

INGEST_S_PER_SOURCE = 0.02
INGEST_S_PER_MB = 0.07
HASH_S_PER_SOURCE = 0.001
HASH_S_PER_MB = 0.002
"""Seconds to read and write a source (one core, simulated MCAP: 20 ms for a split recording
of 150 kB, about 1 s for a whole day's 14 MB), and to hash one; only how sources are batched
into tasks depends on them."""


@dataclass
class IngestSummary:
    """Every source's outcome, in the order found (waiting ones first), and the time taken."""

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

    @property
    def superseding(self) -> list[SourceOutcome]:
        """The outcomes that replaced sources read before at their path."""
        return [o for o in self.outcomes if o.superseded]

    def touched_dates(self) -> tuple[dt.date, ...]:
        """Sorted partition dates any source of the run wrote to or removed rows from."""
        return tuple(sorted({d for o in self.outcomes for d in o.dates}))


def summary_messages(summary: IngestSummary) -> int:
    return sum(o.messages for o in summary.outcomes)


def ingest_options(config: Config) -> IngestOptions:
    return IngestOptions(topic_roles=dict(config.ingest.topic_roles),
                         time_zone=config.warehouse.time_zone,
                         tracker_gap_s=config.ingest.tracker_gap_s,
                         azure_joints=dict(config.ingest.azure_joints),
                         trackers={name: dict(values)
                                   for name, values in config.ingest.trackers.items()})


def _skip_reason(path: str, earlier_path: str, earlier_status: str) -> str:
    if earlier_status == "in this run":
        return f"the same content as {earlier_path}, read in this run"
    where = "" if earlier_path == path else f" as {earlier_path}"
    if earlier_status == "failed":
        return f"already tried{where} and it failed; --force tries again"
    return f"already ingested{where} ({earlier_status}); --force reads it again"


def _hash_task(source: Source) -> tuple[str, int]:
    return source.sha256(), source.size()


def _hashes(pool: Executor, sources: list[Source], keys: list[str],
            remembered: SourceHashes | None) -> list[tuple[str, int]]:
    """(sha256, size) of each source: remembered where its files stat as before, else read."""
    cached = [remembered.get(s, k) if remembered else None
              for s, k in zip(sources, keys, strict=True)]
    unknown = [s for s, sha in zip(sources, cached, strict=True) if sha is None]
    fresh = iter(imap_batched(pool, _hash_task, unknown, [
        HASH_S_PER_SOURCE + HASH_S_PER_MB * s.size() / 1e6 for s in unknown]))
    return [(sha, source.size()) if sha is not None else next(fresh)
            for source, sha in zip(sources, cached, strict=True)]


def _ready(sources: list[Source], quiet_period_s: float, summary: IngestSummary
           ) -> list[tuple[Source, tuple[FileStat, ...]]]:
    """The sources past their quiet period, each with its stats; the others wait."""
    now_ns = time.time_ns()
    ready = []
    for source in sources:
        stats = stat_files(source.files())
        reason = quiet_wait_reason(stats, now_ns, quiet_period_s)
        if reason is None:
            ready.append((source, stats))
        else:
            summary.outcomes.append(waiting(source.path, reason, source.format.value))
    return ready


def run_ingest(run: StageRun, config: Config, paths: list[Path],
               executor: ExecutorSpec | None = None, force: bool = False) -> IngestSummary:
    """Ingest every source under ``paths`` into ``run.warehouse`` (which the caller holds).

    Sources are hashed and read in parallel on ``executor`` (default: local, one process per
    core or ``ingest.workers``); the tables do not depend on which executor ran. Sources not
    ready (see the module docstring) come back as ``waiting`` outcomes, first.
    """
    warehouse = run.warehouse
    options = ingest_options(config)
    found = find_sources(paths)
    summary = IngestSummary([waiting(w.path, w.reason) for w in found.waiting])
    ready = _ready(found.sources, config.ingest.quiet_period_s, summary)
    sources = [source for source, _ in ready]
    spec = executor or ExecutorSpec(workers=config.ingest.workers)
    known = KnownSources.read(warehouse)
    remembered = SourceHashes(warehouse)
    keys = [stat_key(source) for source in sources]
    with open_executor(spec, tasks=len(sources)) as pool:
        hashes = _hashes(pool, sources, keys, None if force else remembered)
        for source, key, (sha256, _) in zip(sources, keys, hashes, strict=True):
            remembered.put(source, key, sha256)
        remembered.save()
        tasks: list[IngestTask] = []
        emptied: list[tuple[int, tuple[str, ...]]] = []
        in_this_run: dict[str, str] = {}
        for (source, stats), (sha256, size) in zip(ready, hashes, strict=True):
            supersedes = known.superseded_by(source.path, sha256)
            earlier = known.by_sha.get(sha256)
            if sha256 in in_this_run:
                summary.outcomes.append(_skipped(source, sha256, size, _skip_reason(
                    str(source.path), in_this_run[sha256], "in this run")))
                continue
            if earlier is not None and not force:
                summary.outcomes.append(_skipped(source, sha256, size, _skip_reason(
                    str(source.path), earlier.path, earlier.status)))
                if supersedes:
                    # Its new content is in under another name: the old content goes.
                    emptied.append((len(summary.outcomes) - 1, supersedes))
                continue
            in_this_run[sha256] = str(source.path)
            tasks.append(IngestTask(str(warehouse.root), source, sha256, options, stats,
                                    supersedes))
        run.input_fingerprint = fingerprint(sorted(t.sha256 for t in tasks), options.time_zone)
        _run_tasks(run, pool, tasks, summary, remembered)
    _supersede_skipped(warehouse, emptied, summary)
    remembered.save()
    return summary


def ingest_seconds(task: IngestTask) -> float:
    """Estimated seconds :func:`ingest_source` takes on ``task``, from its files' sizes."""
    return INGEST_S_PER_SOURCE + INGEST_S_PER_MB * sum(s.size for s in task.stats) / 1e6


def _run_tasks(run: StageRun, pool: Executor, tasks: list[IngestTask], summary: IngestSummary,
               remembered: SourceHashes) -> None:
    """Ingest ``tasks`` on ``pool``, several small sources to a task; record the outcomes."""
    done_bytes = 0
    outcomes = imap_batched(pool, ingest_source, tasks, [ingest_seconds(t) for t in tasks])
    with StageProgress("ingest", len(tasks), "sources") as progress:
        for task, outcome in zip(tasks, outcomes, strict=True):
            summary.outcomes.append(outcome)
            if outcome.status == "waiting":
                # Hashed while it changed: that hash belongs to no content that stays.
                remembered.forget(task.source)
            for table, n in outcome.rows.items():
                run.wrote(table, n)
            done_bytes += outcome.size
            rate = done_bytes / 1e6 / max(progress.elapsed_s, 1e-9)
            progress.advance(detail=f"{summary_messages(summary):,} messages, "
                                    f"{rate:.1f} MB/s")
        summary.seconds = progress.elapsed_s


def _skipped(source: Source, sha256: str, size: int, reason: str) -> SourceOutcome:
    return SourceOutcome(str(source.path), file_id_of(sha256), source.format.value, "skipped",
                         reason, size=size)


def _supersede_skipped(warehouse: Warehouse, emptied: list[tuple[int, tuple[str, ...]]],
                       summary: IngestSummary) -> None:
    """Remove what was read before at the path of a skipped source, whose new content is in
    ``raw_files`` under another name already."""
    for index, supersedes in emptied:
        dates: set[dt.date] = set()
        for old in supersedes:
            dates.update(remove_superseded(warehouse, old))
        summary.outcomes[index] = dataclasses.replace(
            summary.outcomes[index], superseded=supersedes, dates=tuple(sorted(dates)))
