"""The DuckDB catalog: a view over the lake for every table, and read-only queries (DESIGN §3).

``catalog.duckdb`` holds no data of its own: a view per table that has files
(``read_parquet(..., hive_partitioning = true)``), an empty table with the table's schema where
none exist yet (so that queries of a new warehouse still run), the ``runs`` ledger view, and a
``catalog_info`` table saying where the lake was when the catalog was built. It is built under a
temporary name and renamed into place, so readers never see it half-built, and it can be
deleted and rebuilt from the lake at any time.
"""

from __future__ import annotations

import datetime as dt
import json
import logging
import os
import time
import uuid
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import duckdb
import pyarrow as pa

from warehouse.atomic import fsync_directory
from warehouse.errors import WarehouseError
from warehouse.file_schemas import FileSchemas
from warehouse.lake import Warehouse
from warehouse.ledger import ARCHIVE_DIR, RUN_SCHEMA
from warehouse.sandbox import OutsideTheWarehouseError, check_statements, confine
from warehouse.tables import PARTITION_COLUMN, TABLES

log = logging.getLogger(__name__)
# Runs of a query whose files a writer replaced while it read them, with a pause before each
# rerun that doubles from _FIRST_PAUSE_S (8 runs wait 1.3 s in all): a writer that supersedes
# sources back to back can win three quick reruns in a row on a busy machine.
_ATTEMPTS = 8
_FIRST_PAUSE_S = 0.01

# Nothing may be downloaded at run time: parquet and json are built into the DuckDB wheel.
_OFFLINE = {"autoinstall_known_extensions": False, "autoload_known_extensions": False}


class QueryError(WarehouseError):
    def __init__(self, message: str) -> None:
        super().__init__(f"query failed: {_first_line(message)}")


@dataclass(frozen=True)
class CatalogSummary:
    """What a catalog build produced."""

    path: Path
    views: tuple[str, ...]
    empty_tables: tuple[str, ...]


def _quote(text: str) -> str:
    return "'" + text.replace("'", "''") + "'"


def _create_empty(con: duckdb.DuckDBPyConnection, name: str, schema: pa.Schema,
                  partitioned: bool, database: str = "") -> None:
    """An empty table ``name`` of ``schema`` (and the partition column), in ``database`` (the
    current one when empty)."""
    empty = schema.empty_table()
    if partitioned:
        empty = empty.append_column(PARTITION_COLUMN, pa.array([], pa.date32()))
    where = f"{database}.main." if database else ""
    con.register("_empty", empty)
    con.execute(f'CREATE TABLE {where}"{name}" AS SELECT * FROM _empty')
    con.unregister("_empty")


class ViewError(WarehouseError):
    def __init__(self, name: str, message: str) -> None:
        self.name = name
        super().__init__(f"cannot make the view {name!r} over its files: {_first_line(message)}; "
                         "`awh check` lists the damaged files and what writes each again")


def _create_view(con: duckdb.DuckDBPyConnection, name: str, sql: str) -> None:
    """Run a ``CREATE VIEW``; DuckDB reads the footers it binds to (the first file, or all of
    them by name), so a damaged one fails it."""
    try:
        con.execute(sql)
    except duckdb.Error as err:
        raise ViewError(name, str(err)) from err


def build_catalog(warehouse: Warehouse, force: bool = False) -> CatalogSummary:
    """Rebuild ``catalog.duckdb`` from the lake alone (unless it already holds exactly the
    views the lake needs, and ``force`` is false); return what it holds.

    A view reads its files by name (``union_by_name``) only when their schemas differ (files
    written before a column was added): that makes DuckDB read the footer of every file of the
    table each time a query binds the view, a cost that grows with the history. Whether they
    differ is known from :mod:`warehouse.file_schemas`, which reads a partition's footers once.

    A view's glob sees new partitions by itself, so the catalog of last night is still right
    tonight unless a table gained or lost its first files or a second schema: the views planned
    are compared with those the catalog was built with (``catalog_info.plan``), and a rebuild,
    whose cost grows with the lake's partitions, happens only when they differ.
    """
    target = warehouse.catalog_path
    schemas = FileSchemas.load(warehouse)
    plan = {name: _view_kind(schemas.table_schemas(warehouse, name)) for name in TABLES}
    plan["runs"] = "by_name" if any(warehouse.runs_dir.rglob("*.parquet")) else "empty"
    schemas.save(warehouse)
    views = tuple(name for name, kind in plan.items() if kind != "empty")
    empty = tuple(name for name, kind in plan.items() if kind == "empty")
    summary = CatalogSummary(target, views, empty)
    signature = json.dumps(plan, sort_keys=True)
    if not force and _catalog_plan(target) == (str(warehouse.root), signature):
        return summary
    tmp = target.with_name(f".{target.name}.tmp-{uuid.uuid4().hex[:12]}")
    try:
        con = duckdb.connect(str(tmp), config=_OFFLINE)
        try:
            for name in TABLES:
                if plan[name] == "empty":
                    _create_empty(con, name, TABLES[name].schema, partitioned=True)
                    continue
                by_name = ", union_by_name = true" if plan[name] == "by_name" else ""
                _create_view(
                    con, name,
                    f'CREATE VIEW "{name}" AS SELECT * FROM read_parquet('
                    f"{_quote(warehouse.table_glob(name))}, hive_partitioning = true, "
                    f"hive_types = {{'{PARTITION_COLUMN}': DATE}}{by_name})"
                )
            if plan["runs"] == "empty":
                _create_empty(con, "runs", RUN_SCHEMA, partitioned=False)
            else:
                # The runs of a month's file and of single files (warehouse.ledger); a run in
                # both (a fold stopped half way) is its single file's copy.
                runs_glob = warehouse.runs_dir / "**" / "*.parquet"
                _create_view(
                    con, "runs",
                    "CREATE VIEW runs AS SELECT * EXCLUDE (filename) FROM read_parquet("
                    f"{_quote(str(runs_glob))}, union_by_name = true, filename = true) "
                    f"QUALIFY row_number() OVER (PARTITION BY run_id ORDER BY "
                    f"contains(filename, {_quote('/' + ARCHIVE_DIR + '/')}), filename) = 1"
                )
            con.execute("CREATE TABLE catalog_info AS SELECT ? AS warehouse_root, "
                        "?::VARCHAR[] AS views, ? AS plan",
                        [str(warehouse.root), sorted(views), signature])
        finally:
            con.close()
        os.replace(tmp, target)
        fsync_directory(target.parent)
    finally:
        tmp.unlink(missing_ok=True)
        Path(f"{tmp}.wal").unlink(missing_ok=True)
    return summary


def _view_kind(schemas: set[str]) -> str:
    """``empty`` (no files), ``by_position`` (one schema) or ``by_name`` (several)."""
    return "empty" if not schemas else "by_name" if len(schemas) > 1 else "by_position"


def _catalog_rows(path: Path, sql: str) -> list[tuple] | None:
    """The rows of ``sql`` over a catalog file opened read-only; None if it is missing,
    unreadable or lacks what ``sql`` asks for (the catalog is rebuilt then)."""
    if not path.is_file():
        return None
    try:
        con = duckdb.connect(str(path), read_only=True, config=_OFFLINE)
    except duckdb.Error:
        return None
    try:
        return con.execute(sql).fetchall()
    except duckdb.Error:
        return None
    finally:
        con.close()


def _catalog_info(path: Path) -> tuple[str, list[str]] | None:
    """(warehouse root, tables with views) recorded in a catalog file, or None if unreadable."""
    rows = _catalog_rows(path, "SELECT warehouse_root, views FROM catalog_info")
    return (rows[0][0], list(rows[0][1])) if rows else None


def _catalog_plan(path: Path) -> tuple[str, str] | None:
    """(warehouse root, plan of its views) recorded in a catalog file, or None."""
    rows = _catalog_rows(path, "SELECT warehouse_root, plan FROM catalog_info")
    return (rows[0][0], rows[0][1]) if rows else None


def _tables_with_data(warehouse: Warehouse) -> list[str]:
    names = [name for name in TABLES if warehouse.has_data(name)]
    if any(warehouse.runs_dir.rglob("*.parquet")):
        names.append("runs")
    return sorted(names)


def ensure_catalog(warehouse: Warehouse) -> Path:
    """The catalog path, rebuilt first if it is missing, was built elsewhere, or is stale.

    A view's glob sees new partitions by itself; only a table that gained its first files (or
    lost its last) needs a rebuild. Rebuilding needs no lock: the catalog is derived data,
    swapped in by one rename.
    """
    path = warehouse.catalog_path
    info = _catalog_info(path)
    if info != (str(warehouse.root), _tables_with_data(warehouse)):
        build_catalog(warehouse)
    return path


def query(warehouse: Warehouse, sql: str, time_zone: str = "UTC",
          allow_files: Sequence[Path] = ()) -> pa.Table:
    """Run a person's SQL against the catalog, read-only; the last statement's result as Arrow.

    The connection is confined (:mod:`warehouse.sandbox`): it reads the lake, the run ledger
    and the directories in ``allow_files``, and nothing else; every statement must only read.
    The session's ``TimeZone`` is ``time_zone`` (the warehouse's, for a person's query): the
    ``TIMESTAMP WITH TIME ZONE`` columns (``start_time``, ...) then print as local times with
    their offset, and ``hour(start_time)`` or ``start_time::DATE`` are the local hour and date,
    as the date partitions are. DuckDB's ICU support is built in; nothing is loaded.

    Raises :class:`~warehouse.sandbox.QueryRefusedError` for a statement that does more than
    read, :class:`~warehouse.sandbox.OutsideTheWarehouseError` for a file the sandbox does not
    open, and :class:`QueryError` (one line) for anything else DuckDB rejects.
    """
    with CatalogReader(warehouse, time_zone, allow_files) as reader:
        return reader.query(sql)


class CatalogReader:
    """One confined, read-only connection to the catalog, for many queries in a row.

    A report runs dozens of queries: opening, attaching and confining a database for each cost
    more than most of them. ``with CatalogReader(warehouse) as db: db.query(sql)`` checks the
    catalog once and keeps one connection; each query behaves as :func:`query` (which is one
    query through a reader of its own).

    With ``night``, the database ``night`` holds a view of each of ``night_tables`` over that
    date's partition alone (``night.observations``; empty where the partition is): a catalog
    view lists every partition of its table before DuckDB keeps the date's, 20 to 30 ms a
    query after a year of nights, against 4 ms for the one partition. (Making a view reads a
    footer: only the tables asked for get one.)
    """

    def __init__(self, warehouse: Warehouse, time_zone: str = "UTC",
                 allow_files: Sequence[Path] = (), night: dt.date | None = None,
                 night_tables: Sequence[str] = ()) -> None:
        self.warehouse = warehouse
        self.time_zone = time_zone
        self.allow_files = tuple(allow_files)
        self.night = night
        self.night_tables = tuple(night_tables)
        self._con: duckdb.DuckDBPyConnection | None = None

    def __enter__(self) -> CatalogReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        if self._con is not None:
            self._con.close()
            self._con = None

    def query(self, sql: str) -> pa.Table:
        """The last statement's result as Arrow; raises as :func:`query` does."""
        try:
            statements = check_statements(sql)
        except duckdb.Error as err:
            raise QueryError(str(err)) from err
        if not statements:
            raise QueryError("the query is empty")
        attempt = 1
        while True:
            try:
                return self._run(statements)
            except duckdb.IOException as err:
                # A writer retired a file the query had listed but not opened yet: the query
                # only reads, so running it again sees the lake as it is now, whole.
                if attempt == _ATTEMPTS or not _vanished_from_lake(self.warehouse, str(err)):
                    raise QueryError(str(err)) from err
                log.info("a file of the lake was replaced while the query read it; "
                         "running it again")
                time.sleep(_FIRST_PAUSE_S * 2 ** (attempt - 1))
                attempt += 1

    def _connection(self) -> duckdb.DuckDBPyConnection:
        if self._con is None:
            path = ensure_catalog(self.warehouse)
            # A database of its own for every reader, with the catalog attached: connections
            # to one database file in a process share its settings, and the sandbox locks
            # them, so a second reader beside the first (a thread, a report) could not set
            # its own time zone.
            con = duckdb.connect(":memory:", config=_OFFLINE)
            try:
                con.execute(f"ATTACH {_quote(str(path))} AS catalog (READ_ONLY)")
                con.execute("USE catalog")
                con.execute(f"SET TimeZone = {_quote(self.time_zone)}")
                if self.night is not None:
                    _night_views(con, self.warehouse, self.night, self.night_tables)
                confine(con, [self.warehouse.lake_dir, self.warehouse.runs_dir,
                              *self.allow_files])
            except BaseException:
                con.close()
                raise
            self._con = con
        return self._con

    def _run(self, statements: list[str]) -> pa.Table:
        con = self._connection()
        try:
            for statement in statements[:-1]:
                con.execute(statement)
            relation = con.sql(statements[-1])
            return pa.table({}) if relation is None else relation.to_arrow_table()
        except duckdb.PermissionException as err:
            raise OutsideTheWarehouseError(_first_line(str(err))) from err
        except duckdb.IOException:
            raise
        except duckdb.Error as err:
            raise QueryError(str(err)) from err


def _night_views(con: duckdb.DuckDBPyConnection, warehouse: Warehouse, night: dt.date,
                 tables: Sequence[str]) -> None:
    """Database ``night``: each of ``tables`` over the partition of ``night`` alone, by a glob
    of its folder (listed again by every query, as the catalog's views are)."""
    con.execute("ATTACH ':memory:' AS night")
    for name in tables:
        files = warehouse.partition_files(name, night)
        if not files:
            _create_empty(con, name, TABLES[name].schema, partitioned=True, database="night")
            continue
        by_name = ", union_by_name = true" if len(files) > 1 else ""
        glob = warehouse.partition_dir(name, night) / "*.parquet"
        con.execute(
            f'CREATE VIEW night.main."{name}" AS SELECT * FROM read_parquet('
            f"{_quote(str(glob))}, hive_partitioning = true, "
            f"hive_types = {{'{PARTITION_COLUMN}': DATE}}{by_name})")


def _vanished_from_lake(warehouse: Warehouse, message: str) -> bool:
    """Whether a DuckDB I/O error is about a file of the lake that is no longer there."""
    missing = "No such file or directory" in message or "No files found" in message
    return missing and str(warehouse.lake_dir) in message


def _first_line(message: str) -> str:
    return message.strip().splitlines()[0] if message.strip() else "unknown error"
