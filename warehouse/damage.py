"""Damaged files of the warehouse: what is wrong with one, and which command writes it again.

A file of the lake, a run record or a model snapshot can be cut short (a disk that filled, a
copy that stopped) or overwritten by hand. Whoever meets one (a stage that reads it, ``awh
status``, ``awh check``) reports it as a :class:`Damage`: the file, what is wrong with it, and
what to do, which depends on who wrote it (:func:`lake_remedy`). Nothing here repairs a file:
every file of the warehouse is written by a command, and running that command again is the
repair.
"""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from warehouse.errors import WarehouseError
from warehouse.tables import Layer, table_spec

UNREADABLE = (OSError, pa.ArrowException)
"""What pyarrow raises for a file it cannot parse (a missing one is :class:`FileNotFoundError`,
which is no damage: a partition swapped away under a reader)."""

_PARQUET_MAGIC = b"PAR1"
_SOURCE_LEDGER = "raw_files"  # lake.SOURCE_LEDGER (lake reads its files through this module)

# Partitions that several commands share, each replacing only its own rows: they read the
# partition before they write it, so a damaged one must be deleted before any can rewrite it.
_RUNS_OF_THE_NIGHT = ("delete it, then rerun `awh nightly --date {date}` and the experiments "
                      "whose runs were stored on {date}")
_SHARED_REMEDIES = {
    "key_objects": "delete it, then write the sets it held again: `awh objects import FILE "
                   "--date {date}` (manual), `awh objects --date {date}` (learned)",
    "model_runs": _RUNS_OF_THE_NIGHT,
    "topic_words": _RUNS_OF_THE_NIGHT,
    "document_topics": _RUNS_OF_THE_NIGHT,
    "evaluations": "delete it, then rerun the experiments and `awh objects --date {date} "
                   "--evaluate FILE` whose results were stored on {date}",
}


@dataclass(frozen=True)
class Damage:
    """One damaged file: where, what is wrong, what to do (the command that rewrites it)."""

    path: Path
    problem: str
    remedy: str

    def line(self) -> str:
        """One line for a person: ``PATH: problem; remedy``."""
        return f"{self.path}: {self.problem}; {self.remedy}"


class DamagedFileError(WarehouseError):
    """A file of the warehouse that cannot be read; ``damage`` says which and what to do."""

    def __init__(self, damage: Damage) -> None:
        self.damage = damage
        self.path = damage.path
        super().__init__(f"{str(damage.path)!r} is damaged ({damage.problem}); {damage.remedy}")

    def __reduce__(self) -> tuple[type, tuple[Damage]]:
        return type(self), (self.damage,)  # whole across a process pool, as it was raised


def unreadable_problem(path: Path, err: BaseException) -> str:
    """What is wrong with a Parquet file pyarrow could not open, in words."""
    try:
        size = path.stat().st_size
        with open(path, "rb") as handle:
            handle.seek(max(size - len(_PARQUET_MAGIC), 0))
            tail = handle.read()
    except OSError:
        size, tail = -1, b""
    if size >= 0 and tail != _PARQUET_MAGIC:
        return f"cut short or overwritten: its {size} bytes do not end in a Parquet footer"
    detail = (str(err).strip().splitlines() or [type(err).__name__])[0]
    return f"not a readable Parquet file ({detail})"


def read_footer(path: Path, remedy: str | None = None) -> pq.FileMetaData:
    """The Parquet footer of ``path`` (its schema, row groups and row count); reads no data.

    Raises :class:`DamagedFileError` if it cannot be parsed; ``remedy`` says what to do
    (default: :func:`lake_remedy`, for a file of the lake).
    """
    try:
        return pq.read_metadata(path)
    except FileNotFoundError:
        raise
    except UNREADABLE as err:
        raise DamagedFileError(Damage(path, unreadable_problem(path, err),
                                      remedy or lake_remedy(path))) from err


def read_lake_file(path: Path, schema: pa.Schema, remedy: str | None = None) -> pa.Table:
    """Every row of one Parquet file of the lake in ``schema`` (columns missing from an older
    file read as nulls); raises :class:`DamagedFileError` for a file that cannot be read
    (``remedy`` as for :func:`read_footer`)."""
    try:
        return pq.read_table(path, schema=schema, columns=list(schema.names))
    except FileNotFoundError:
        raise
    except UNREADABLE as err:
        # pyarrow tells a bad footer and a bad data page apart only in its wording.
        try:
            read_footer(path, remedy)
        except DamagedFileError as damaged:
            raise damaged from err
        problem = f"a data page cannot be read ({(str(err).strip().splitlines() or [''])[0]})"
        raise DamagedFileError(Damage(path, problem, remedy or lake_remedy(path))) from err


def lake_remedy(path: Path) -> str:
    """What writes ``<root>/lake/<table>/date=D/<file>.parquet`` again, as advice.

    A bronze file is one source's: that source is ingested again. A silver or gold partition
    is one night's (or, for the partitions shared by several commands, theirs).
    """
    from warehouse.lake import parse_partition_name  # lake reads its files through here

    table, date = path.parent.parent.name, parse_partition_name(path.parent.name)
    try:
        spec = table_spec(table)
    except WarehouseError:
        return "it is not a file of any table of the lake: move it out of lake/"
    when = date.isoformat() if date else "D"
    if spec.layer is Layer.BRONZE:
        file_id = path.stem
        if table == _SOURCE_LEDGER:
            return (f"delete it: its source (file id {file_id}) is then new to the warehouse, "
                    "and the next `awh nightly` (or `awh ingest PATH`) reads it again")
        source = source_path(path.parents[3], file_id)
        return (f"ingest its source again with `awh ingest --force {source or 'PATH'}`"
                + ("" if source else f" (the source with file id {file_id})"))
    if table in _SHARED_REMEDIES:
        return _SHARED_REMEDIES[table].format(date=when)
    return f"rerun `awh nightly --date {when}` to rewrite it"


LEDGER_REMEDY = ("delete it: it is the record of one stage run, and what the run wrote is in the "
                 "lake (`awh status` then no longer lists that run)")
ARCHIVE_REMEDY = ("delete it: it holds the records of a month's older stage runs, and what they "
                  "wrote is in the lake (`awh status` then no longer lists them)")


def snapshot_remedy(date: dt.date | None) -> str:
    """What writes the model snapshot of night ``date`` again, as advice."""
    if date is None:
        return "delete it: it is no snapshot of any night"
    return (f"rerun the night that wrote it, `awh nightly --date {date}` (or `awh backfill "
            f"--start {date} --end LAST` where later nights grew from it)")


def source_path(root: Path, file_id: str) -> str | None:
    """The path source ``file_id`` was ingested from, as ``raw_files`` says; None if unknown."""
    for ledger in sorted((root / "lake" / _SOURCE_LEDGER).glob(f"*/{file_id}.parquet")):
        try:
            paths = pq.read_table(ledger, columns=["path"])["path"].to_pylist()
        except UNREADABLE:
            continue
        if paths and paths[0]:
            return str(paths[0])
    return None

