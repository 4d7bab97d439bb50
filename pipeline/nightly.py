"""One night, every stage, under one lock (DESIGN §11): ``awh nightly --date D``.

ingest (new sources in the inbox) -> learned key objects of D (when the configuration uses
them) -> refined joints of D (when it names a pose model, ``refine.model``) -> transform D ->
the online model from D-1 -> activities -> the night's report -> catalog. Each stage is its
own row in the run ledger; a failure stops the night with the stage named and the command that
resumes it, and so does a stop (SIGTERM, :mod:`pipeline.signals`).
``awh backfill`` runs nights in order. Work grows with the night's data, not with the history:
only D's partitions are read, plus the codebook and the previous snapshot.
"""

from __future__ import annotations

import datetime as dt
import logging
import zoneinfo
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pipeline.config import Config
from pipeline.errors import PipelineError
from pipeline.executor import ExecutorSpec
from pipeline.late_data import LateData, mark_late_data, touched_by_ingest
from pipeline.signals import Stopped
from pipeline.workspace import StageRun, stage_run
from warehouse.catalog import build_catalog
from warehouse.errors import AwhError
from warehouse.lake import Warehouse
from warehouse.ledger import RunLedger
from warehouse.lock import WarehouseLock

log = logging.getLogger(__name__)


class NightFailedError(PipelineError):
    """A night that stopped in ``stage``; ``summary`` holds what the stages before it did."""

    def __init__(self, date: dt.date, stage: str, error: Exception,
                 summary: NightSummary | None = None) -> None:
        self.date, self.stage, self.summary = date, stage, summary
        super().__init__(f"night {date} stopped in {stage}: {error}; fix that, then run "
                         f"`awh nightly --date {date}` again")


@dataclass
class NightSummary:
    date: dt.date
    stages: dict[str, Any] = field(default_factory=dict)
    rows: dict[str, int] = field(default_factory=dict)
    late: LateData | None = None
    """Earlier, processed dates that tonight's ingest brought data for (now stale)."""


def inbox_of(warehouse: Warehouse, config: Config, inbox: Path | None) -> Path:
    if inbox is not None:
        return inbox
    if config.warehouse.inbox:
        return Path(config.warehouse.inbox)
    return warehouse.inbox_dir


def _stages(config: Config, inbox: Path, executor: ExecutorSpec
            ) -> list[tuple[str, Callable[[StageRun, dt.date], Any]]]:
    from pipeline.ingest import run_ingest
    from pipeline.model import run_activities, run_model
    from pipeline.transform import run_transform

    stages: list[tuple[str, Callable[[StageRun, dt.date], Any]]] = [
        ("ingest", lambda run, _date: run_ingest(run, config, [inbox], executor=executor)),
        ("transform", lambda run, date: run_transform(run, config, date, executor=executor)),
    ]
    if config.objects.source == "learned":
        from pipeline.objects_learn import learn_objects

        # The learned map of D feeds tomorrow's encoding (and tonight's when a day's sweeps
        # come before its people, as the robots record them in the morning).
        stages.insert(1, ("objects", lambda run, date: learn_objects(run, config, date)))
    if config.refine.model:
        from pipeline.refine import run_refine

        # Before the transform, which reads the refined joints where refine.use says so.
        stages.insert(len(stages) - 1,
                      ("refine", lambda run, date: run_refine(run, config, date)))
    stages.append(("model", lambda run, date: run_model(run, config, date)))
    stages.append(("activities", lambda run, date: run_activities(run, config, date)))
    stages.append(("report", lambda run, date: _report(run.warehouse, config, date)))
    return stages


def _report(warehouse: Warehouse, config: Config, date: dt.date) -> Path:
    """The night's report, over views rebuilt first: a view reads its files by position unless
    their schemas differ (:func:`warehouse.catalog.build_catalog`), and tonight's stages may
    have written the first files of a new schema."""
    from pipeline.reporting import write_daily_report

    build_catalog(warehouse)
    return write_daily_report(warehouse, config, date)


STAGES = ("ingest", "objects", "refine", "transform", "model", "activities", "report",
          "catalog")
"""Every stage a night can have, in order (``objects`` only with learned key objects,
``refine`` only with a pose model, ``refine.model``)."""


def night_date(interval_end: dt.datetime, time_zone: str) -> dt.date:
    """The local date a scheduled run processes: the last local day (in ``time_zone``) that
    had ended when the run's data interval ended.

    A scheduler's interval need not follow the warehouse's zone: a run whose interval ends at
    02:00 UTC is 21:00 of the previous day in New York, whose day has not ended, so it
    processes the day before that. A day that has not ended is never processed.
    """
    if interval_end.tzinfo is None:
        raise PipelineError(f"the end of the data interval {interval_end} has no time zone")
    local = interval_end.astimezone(zoneinfo.ZoneInfo(time_zone))
    return local.date() - dt.timedelta(days=1)


def scheduled_night(warehouse_root: str | Path, interval_end: dt.datetime) -> dt.date:
    """:func:`night_date` in the time zone of the warehouse at ``warehouse_root``."""
    from pipeline.workspace import open_warehouse

    _, config = open_warehouse(Path(warehouse_root))
    return night_date(interval_end, config.warehouse.time_zone)


def run_stage(warehouse_root: str | Path, stage: str, date: dt.date,
              inbox: str | Path | None = None) -> dict[str, int]:
    """Run one stage of night ``date`` on its own, under the lock: what an Airflow task does.

    Returns the rows the stage wrote, per table.
    """
    from pipeline.workspace import open_warehouse

    warehouse, config = open_warehouse(Path(warehouse_root))
    if stage not in STAGES:
        raise PipelineError(f"unknown stage {stage!r}; the stages are {', '.join(STAGES)}")
    if stage == "catalog":
        with stage_run(warehouse, "catalog", date, refresh_catalog=False):
            _catalog(warehouse)
        return {}
    work = dict(_stages(config, inbox_of(warehouse, config, Path(inbox) if inbox else None),
                        ExecutorSpec(workers=config.ingest.workers)))
    if stage not in work:
        return {}  # not part of this configuration's nights (e.g. objects with manual ones)
    with stage_run(warehouse, stage, date, refresh_catalog=False) as run:
        work[stage](run, date)
    return dict(run.output_rows)


def run_night(warehouse: Warehouse, config: Config, date: dt.date, inbox: Path | None = None,
              executor: ExecutorSpec | None = None) -> NightSummary:
    """Every stage of night ``date``, in order, holding the lock for the whole night."""
    summary = NightSummary(date)
    folder = inbox_of(warehouse, config, inbox)
    folder.mkdir(parents=True, exist_ok=True)
    spec = executor or ExecutorSpec(workers=config.ingest.workers)
    try:
        with WarehouseLock(warehouse.lock_path, command=f"awh nightly --date {date}"):
            _run_stages(warehouse, config, date, summary, _stages(config, folder, spec))
    except Stopped as stop:
        stop.night, stop.resume = date, f"awh nightly --date {date}"
        raise
    return summary


def _run_stages(warehouse: Warehouse, config: Config, date: dt.date, summary: NightSummary,
                stages: list[tuple[str, Callable[[StageRun, dt.date], Any]]]) -> None:
    """The stages of night ``date`` and the closing catalog, under the caller's lock."""
    for repaired in warehouse.staging.recover():
        log.warning("finished an interrupted partition swap at %s", repaired)
    for stage, work in stages:
        try:
            with stage_run(warehouse, stage, date, refresh_catalog=False,
                           lock_held=True) as run:
                summary.stages[stage] = work(run, date)
        except AwhError as err:
            raise NightFailedError(date, stage, err, summary) from err
        for table, rows in run.output_rows.items():
            summary.rows[table] = summary.rows.get(table, 0) + rows
        if stage == "ingest":
            # Marked at once, so that a night that fails later still leaves the marks.
            touched = touched_by_ingest(warehouse, config, summary.stages[stage])
            summary.late = mark_late_data(warehouse, touched, tonight=date)
    if summary.late is not None:
        # Tonight's snapshot grew from a stale one: it is stale as well.
        summary.late = mark_late_data(warehouse, summary.late.dates, tonight=date)
    with stage_run(warehouse, "catalog", date, refresh_catalog=False, lock_held=True):
        _catalog(warehouse)


def _catalog(warehouse: Warehouse) -> None:
    """The night's last stage: the older run records folded into their months' files
    (:meth:`~warehouse.ledger.RunLedger.archive`), then the catalog rebuilt over the lake."""
    folded = RunLedger(warehouse.runs_dir).archive()
    if folded:
        log.info("folded %d older run records into runs/archive", folded)
    build_catalog(warehouse)


def run_backfill(warehouse: Warehouse, config: Config, start: dt.date, end: dt.date,
                 inbox: Path | None = None, executor: ExecutorSpec | None = None,
                 on_night: Callable[[NightSummary], None] | None = None) -> list[NightSummary]:
    """Nights ``start`` .. ``end`` (inclusive) in order; stops at the first that fails."""
    if end < start:
        raise PipelineError(f"backfill from {start} to {end}: the end comes before the start")
    nights = []
    date = start
    while date <= end:
        try:
            night = run_night(warehouse, config, date, inbox, executor)
        except Stopped as stop:
            # The nights after this one are still to do.
            stop.resume = f"awh backfill --start {date} --end {end}"
            raise
        nights.append(night)
        if on_night is not None:
            on_night(night)
        date += dt.timedelta(days=1)
    return nights
