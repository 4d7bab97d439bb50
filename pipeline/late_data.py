"""Data that arrives after its date was processed: which partitions it makes stale (§11).

Logs reach the inbox late (a file of Monday arriving on Wednesday), or a source is replaced by
a longer copy. Ingest writes their rows into the partitions of the dates they belong to; the
silver and gold partitions of those dates, and every model snapshot from the earliest of them
on (tonight's model starts from last night's), were computed without them.

They are marked stale rather than recomputed on the spot: recomputing means rerunning every
night from the earliest touched date, in order, which is a backfill the operator should choose
to run (and can run in the background, or after more late files have come). The marks name the
exact command; ``awh status`` lists them; each night that reruns a date clears its own marks.

A stale date's mark is a small file ``stale/date=YYYY-MM-DD`` in the warehouse holding the
reason; a stale snapshot keeps the ``STALE`` file beside its state, as after a rerun.
"""

from __future__ import annotations

import datetime as dt
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from pipeline.config import Config
from pipeline.snapshots import snapshot_dates
from warehouse.atomic import atomic_write_bytes
from warehouse.lake import Warehouse, parse_partition_name, partition_name

if TYPE_CHECKING:
    from pipeline.ingest import IngestSummary

STALE_DIR = "stale"


@dataclass(frozen=True)
class LateData:
    """Processed dates that received new data, and the backfill that brings them up to date.

    Attributes
    ----------
    dates : tuple of datetime.date
        Dates whose silver partitions were computed before the new data arrived.
    snapshots : tuple of datetime.date
        Model snapshots computed from those dates (directly or through later nights).
    """

    dates: tuple[dt.date, ...]
    snapshots: tuple[dt.date, ...]

    @property
    def backfill(self) -> str:
        """The command that recomputes everything the late data made stale."""
        end = max(self.dates[-1:] + self.snapshots[-1:])
        return f"awh backfill --start {self.dates[0]} --end {end}"

    def line(self) -> str:
        days = ", ".join(map(str, self.dates))
        return (f"late data for {days}: their partitions and the model snapshots from "
                f"{self.dates[0]} on are stale; run `{self.backfill}`")


def processed_dates(warehouse: Warehouse) -> set[dt.date]:
    """Dates that the transform stage has written."""
    return set(warehouse.partitions("observations"))


def touched_by_ingest(warehouse: Warehouse, config: Config, summary: IngestSummary
                      ) -> set[dt.date]:
    """The dates an ingest run changed the inputs of: those it wrote or removed rows of, and
    those whose transform reads the new sources' rows across a day's edge or through a
    recording's static transforms (:func:`pipeline.day_inputs.dates_reading`)."""
    from pipeline.day_inputs import dates_reading

    read = [o.file_id for o in summary.outcomes if o.status in ("ok", "partial")]
    return set(summary.touched_dates()) | dates_reading(warehouse, config, read)


def mark_late_data(warehouse: Warehouse, touched: Iterable[dt.date],
                   tonight: dt.date | None = None) -> LateData | None:
    """Mark the processed dates among ``touched`` stale, and the snapshots that follow.

    Parameters
    ----------
    warehouse : Warehouse
    touched : iterable of datetime.date
        Dates that ingest wrote rows to or removed rows from.
    tonight : datetime.date, optional
        The night being run, which computes its own date from the new data anyway (it is
        never stale for data that arrived before its transform).

    Returns
    -------
    LateData or None
        None when no processed date was touched.
    """
    from pipeline.model import mark_snapshots_stale  # torch loads only where a model is used

    done = processed_dates(warehouse)
    late = sorted(d for d in set(touched) if d in done and d != tonight)
    if not late:
        return None
    for date in late:
        atomic_write_bytes(stale_path(warehouse, date),
                           f"data for {date} arrived after it was processed\n".encode())
    reason = f"computed before late data for {late[0]} arrived"
    stale = mark_snapshots_stale(warehouse, since=late[0], reason=reason)
    return LateData(tuple(late), tuple(stale))


def stale_path(warehouse: Warehouse, date: dt.date) -> Path:
    return warehouse.root / STALE_DIR / partition_name(date)


def clear_stale(warehouse: Warehouse, date: dt.date) -> None:
    """Date ``date`` was transformed again: it is up to date."""
    stale_path(warehouse, date).unlink(missing_ok=True)


def stale_dates(warehouse: Warehouse) -> list[dt.date]:
    """Dates marked stale by late data, sorted."""
    folder = warehouse.root / STALE_DIR
    if not folder.is_dir():
        return []
    dates = (parse_partition_name(p.name) for p in folder.iterdir() if p.is_file())
    return sorted(d for d in dates if d is not None)


def pending_backfill(warehouse: Warehouse) -> LateData | None:
    """What late data left stale, as :func:`mark_late_data` reported it (for ``awh status``)."""
    dates = stale_dates(warehouse)
    if not dates:
        return None
    later = [d for d in snapshot_dates(warehouse) if d >= dates[0]]
    return LateData(tuple(dates), tuple(later))
