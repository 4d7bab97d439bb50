"""The warehouse on disk: its layout, and reading and writing partitions of the lake (DESIGN §3).

```
<root>/
  awh.toml                                   the configuration the warehouse was built with
  lake/<table>/date=YYYY-MM-DD/<part>.parquet
  models/<model>/date=YYYY-MM-DD/state.*
  reports/
  catalog.duckdb                             views only; rebuilt by `awh catalog`
  runs/<run_id>.parquet                      the run ledger
  inbox/                                     where the nightly run looks for new logs
  .staging/                                  partitions being built (never read)
  .retired/                                  what writers replaced, kept an hour for readers
  .lock                                      the single-writer lock
```
"""

from __future__ import annotations

import datetime as dt
import os
import shutil
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from warehouse.atomic import RetiredFiles, StagingArea, atomic_write_with, lake_name
from warehouse.damage import Damage, DamagedFileError, read_footer, read_lake_file
from warehouse.errors import WarehouseError
from warehouse.tables import PARTITION_COLUMN, TableSpec, table_spec
from warehouse.write_errors import reported_writes

CONFIG_FILE = "awh.toml"
PARTITION_FILE = "part-0.parquet"
SOURCE_LEDGER = "raw_files"  # the per-source table whose row marks a source as ingested
_PARQUET_OPTIONS = {"compression": "zstd", "write_statistics": True}


class NotAWarehouseError(WarehouseError):
    def __init__(self, root: Path) -> None:
        self.root = root
        super().__init__(
            f"{str(root)!r} is not a warehouse (no {CONFIG_FILE}); "
            f"create one with `awh --warehouse {root} init` or pass --warehouse DIR"
        )


class WarehouseGoneError(WarehouseError):
    def __init__(self, root: Path) -> None:
        self.root = root
        super().__init__(
            f"the warehouse {str(root)!r} was removed or moved while this run was writing to "
            "it; nothing more was written; put it back, or create it again with `awh init`, "
            "then run the command again")

    def __reduce__(self) -> tuple[type, tuple[Path]]:
        return type(self), (self.root,)  # whole across a process pool (an ingest worker's)


class SchemaMismatchError(WarehouseError):
    def __init__(self, table: str, problem: str) -> None:
        self.table = table
        self.problem = problem
        super().__init__(f"cannot write table {table!r}: {problem}")


class BadPartitionError(WarehouseError):
    def __init__(self, value: object) -> None:
        super().__init__(f"bad partition date {value!r}; write it as YYYY-MM-DD")


def partition_name(date: dt.date) -> str:
    """Directory name of a date partition, ``date=YYYY-MM-DD``."""
    return f"{PARTITION_COLUMN}={date.isoformat()}"


def parse_partition_name(name: str) -> dt.date | None:
    """The date of a partition directory name, or None if it is not one."""
    prefix = f"{PARTITION_COLUMN}="
    if not name.startswith(prefix):
        return None
    try:
        return dt.date.fromisoformat(name[len(prefix) :])
    except ValueError:
        return None


def as_date(value: dt.date | str) -> dt.date:
    """Accept a date or an ISO ``YYYY-MM-DD`` string."""
    if isinstance(value, dt.datetime):
        raise BadPartitionError(value)
    if isinstance(value, dt.date):
        return value
    try:
        return dt.date.fromisoformat(value)
    except (TypeError, ValueError):
        raise BadPartitionError(value) from None


@dataclass(frozen=True)
class PartitionInfo:
    """What ``awh status`` shows of one partition."""

    table: str
    date: dt.date
    files: int
    rows: int
    bytes: int
    damaged: tuple[Damage, ...] = ()
    """Files whose footer cannot be read (counted in ``files``, not in ``rows``)."""


@dataclass(frozen=True)
class DataFile:
    """One data file of the lake: its path relative to the warehouse root, its size (bytes) and
    modification time (ns), which tell a cache whether it still holds what was read of it."""

    path: str
    size: int
    mtime_ns: int


class Warehouse:
    """A warehouse root and its layout. Creating the object touches nothing on disk."""

    def __init__(self, root: Path | str) -> None:
        self.root = Path(root).absolute()

    # Layout -------------------------------------------------------------------------------

    @property
    def config_path(self) -> Path:
        return self.root / CONFIG_FILE

    @property
    def lake_dir(self) -> Path:
        return self.root / "lake"

    @property
    def models_dir(self) -> Path:
        return self.root / "models"

    @property
    def reports_dir(self) -> Path:
        return self.root / "reports"

    @property
    def runs_dir(self) -> Path:
        return self.root / "runs"

    @property
    def inbox_dir(self) -> Path:
        return self.root / "inbox"

    @property
    def catalog_path(self) -> Path:
        return self.root / "catalog.duckdb"

    @property
    def lock_path(self) -> Path:
        return self.root / ".lock"

    @property
    def staging(self) -> StagingArea:
        return StagingArea(self.root / ".staging", RetiredFiles(self.root / ".retired"))

    def exists(self) -> bool:
        return self.config_path.is_file()

    def require(self) -> Warehouse:
        """Return self if the warehouse exists, else raise :class:`NotAWarehouseError`."""
        if not self.exists():
            raise NotAWarehouseError(self.root)
        return self

    def create_directories(self) -> None:
        for path in (self.lake_dir, self.models_dir, self.reports_dir, self.runs_dir,
                     self.inbox_dir):
            path.mkdir(parents=True, exist_ok=True)

    def table_dir(self, table: str) -> Path:
        return self.lake_dir / table_spec(table).name

    def partition_dir(self, table: str, date: dt.date | str) -> Path:
        return self.table_dir(table) / partition_name(as_date(date))

    def table_glob(self, table: str) -> str:
        """Glob of every data file of a table, for ``read_parquet``."""
        return str(self.table_dir(table) / f"{PARTITION_COLUMN}=*" / "*.parquet")

    # Reading ------------------------------------------------------------------------------

    def partitions(self, table: str) -> list[dt.date]:
        """Dates of the table's partitions that hold at least one data file, sorted."""
        return sorted({date for date, _ in self._data_entries(table, first_only=True)})

    def has_data(self, table: str) -> bool:
        """Whether any partition of the table holds a data file (stops at the first)."""
        return next(iter(self._data_entries(table, first_only=True)), None) is not None

    def data_files(self, table: str) -> list[DataFile]:
        """Every data file of ``table`` (``date=*/*.parquet``), sorted by path."""
        prefix = len(str(self.root)) + 1  # entries lie under the (absolute) root
        files = [DataFile(entry.path[prefix:], info.st_size, info.st_mtime_ns)
                 for _, entry in self._data_entries(table) for info in [entry.stat()]]
        return sorted(files, key=lambda f: f.path)

    def _data_entries(self, table: str, first_only: bool = False
                      ) -> Iterator[tuple[dt.date, os.DirEntry]]:
        """(partition date, directory entry) of the table's data files; with ``first_only``,
        one per partition."""
        directory = self.table_dir(table)
        if not directory.is_dir():
            return
        with os.scandir(directory) as partitions:
            for partition in partitions:
                date = parse_partition_name(partition.name)
                if date is None or not partition.is_dir():
                    continue
                with os.scandir(partition.path) as entries:
                    for entry in entries:
                        if entry.name.endswith(".parquet") and entry.is_file():
                            yield date, entry
                            if first_only:
                                break

    def partition_files(self, table: str, date: dt.date | str) -> list[Path]:
        directory = self.partition_dir(table, date)
        if not directory.is_dir():
            return []
        return sorted(p for p in directory.glob("*.parquet") if not p.name.startswith("."))

    def read_partition(self, table: str, date: dt.date | str,
                       columns: Sequence[str] | None = None) -> pa.Table:
        """All rows of one partition (every source file), in the table's schema.

        ``columns`` reads only those (Parquet is columnar: the others are not read at all).
        An absent partition reads as an empty table.
        """
        spec = table_spec(table)
        schema = spec.schema
        if columns is not None:
            schema = pa.schema([schema.field(name) for name in columns])
        files = self.partition_files(table, date)
        if not files:
            return schema.empty_table()
        return pa.concat_tables([read_lake_file(path, schema) for path in files])

    def describe(self, table: str) -> list[PartitionInfo]:
        """Files, rows and bytes of each partition, from the Parquet footers (no data read);
        a file whose footer cannot be read is listed in its partition's ``damaged``."""
        infos = []
        for date in self.partitions(table):
            files = self.partition_files(table, date)
            rows, size, damaged = 0, 0, []
            for path in files:
                try:
                    size += path.stat().st_size
                    rows += read_footer(path).num_rows
                except DamagedFileError as err:
                    damaged.append(err.damage)
                except FileNotFoundError:
                    continue  # a source removed since the listing
            infos.append(PartitionInfo(table, date, len(files), rows, size, tuple(damaged)))
        return infos

    # Writing (callers hold the warehouse lock) -------------------------------------------

    def write_partition(self, table: str, date: dt.date | str, data: pa.Table) -> Path:
        """Replace partition ``date`` of a per-partition table with ``data``, atomically.

        Readers see the old partition until the new one is complete, then the new one.
        """
        spec = table_spec(table)
        if spec.per_source:
            raise SchemaMismatchError(table, "it keeps one file per source; use write_source")
        conformed = conform(spec, data)
        target = self.partition_dir(table, date)
        self.require_root()
        with reported_writes(target / PARTITION_FILE):
            staged = self.staging.new_directory(f"{table}.{partition_name(as_date(date))}")
            try:
                pq.write_table(conformed, staged / PARTITION_FILE, **_PARQUET_OPTIONS)
            except BaseException:
                shutil.rmtree(staged, ignore_errors=True)  # a full disk wants its space back
                raise
            self.staging.install(staged, target)
        return target / PARTITION_FILE

    def replace_rows(self, table: str, date: dt.date | str, column: str, values: list[str],
                     data: pa.Table) -> Path:
        """Rewrite partition ``date`` with ``data`` in place of the rows whose ``column`` is in
        ``values``, keeping every other row (other runs sharing a gold partition), atomically."""
        existing = self.read_partition(table, date)
        kept = existing.filter(pc.invert(pc.is_in(existing[column],
                                                  value_set=pa.array(values, pa.string()))))
        spec = table_spec(table)
        return self.write_partition(table, date, pa.concat_tables(
            [kept, conform(spec, data).cast(spec.schema)]))

    def write_source(
        self, table: str, date: dt.date | str, file_id: str, data: pa.Table
    ) -> Path:
        """Write (or replace) one source's file in a partition of a per-source table."""
        spec = table_spec(table)
        if not spec.per_source:
            raise SchemaMismatchError(table, "it keeps one file per partition; use write_partition")
        conformed = conform(spec, data)
        path = self.partition_dir(table, date) / f"{file_id}.parquet"
        self.require_root()
        with reported_writes(path):
            # Written in the staging area: what a worker killed part-way leaves there, the
            # next writer's recovery deletes (a temporary file in the lake nobody would).
            atomic_write_with(path, lambda tmp: pq.write_table(conformed, tmp,
                                                               **_PARQUET_OPTIONS),
                              tmp_dir=self.staging.root)
        return path

    def require_root(self) -> None:
        """Raise :class:`WarehouseGoneError` if the root directory is gone: a writer must not
        create it again (a lake without its configuration) when it was deleted under it."""
        if not self.root.is_dir():
            raise WarehouseGoneError(self.root)

    def source_files(self, file_id: str) -> list[tuple[str, dt.date, Path]]:
        """(table, partition date, path) of every file of source ``file_id`` in every
        per-source table and every date partition; ``raw_files`` last (see
        :meth:`remove_source`)."""
        files = []
        for path in self.lake_dir.glob(f"*/{PARTITION_COLUMN}=*/{file_id}.parquet"):
            date = parse_partition_name(path.parent.name)
            if date is not None:
                files.append((path.parent.parent.name, date, path))
        return sorted(files, key=lambda f: (f[0] == SOURCE_LEDGER, f[0], f[1]))

    def remove_source(self, file_id: str) -> int:
        """Delete every file of source ``file_id`` from every per-source table, in every
        partition; return the count.

        The source's ``raw_files`` row goes last: that row is what marks a source as
        ingested, so a crash part-way leaves a source without its row, which the next ingest
        of its path reads again or supersedes, removing what is left.
        """
        files = self.source_files(file_id)
        self.remove_files([path for _, _, path in files])
        return len(files)

    def remove_files(self, paths: Sequence[Path]) -> None:
        """Remove data files of per-source tables, in order.

        Each leaves with one rename into the retired files (a reader sees it whole or not at
        all, and one that has it open reads on; it is deleted later, see
        :class:`~warehouse.atomic.RetiredFiles`).
        """
        retired = self.staging.retired
        for path in paths:
            retired.retire(path, lake_name(path))


def conform(spec: TableSpec, data: pa.Table) -> pa.Table:
    """Select and cast ``data``'s columns to the table's schema, or say what does not fit."""
    missing = [name for name in spec.schema.names if name not in data.column_names]
    if missing:
        raise SchemaMismatchError(spec.name, f"missing columns {missing}")
    extra = [name for name in data.column_names if name not in spec.schema.names]
    if extra:
        raise SchemaMismatchError(spec.name, f"unknown columns {extra}")
    selected = data.select(spec.schema.names)
    # A dictionary-encoded string column stays encoded: Parquet stores it that way anyway, and
    # readers see plain strings. Casting it first would only build every string once more.
    target = pa.schema([
        pa.field(f.name, selected.schema.field(f.name).type)
        if _is_dictionary_of(selected.schema.field(f.name).type, f.type) else f
        for f in spec.schema
    ])
    try:
        return selected.cast(target)
    except (pa.ArrowInvalid, pa.ArrowNotImplementedError) as err:
        raise SchemaMismatchError(spec.name, str(err).splitlines()[0]) from err


def _is_dictionary_of(actual: pa.DataType, wanted: pa.DataType) -> bool:
    return pa.types.is_dictionary(actual) and actual.value_type == wanted
