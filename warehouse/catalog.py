"""The DuckDB catalog: a view over the lake for every table, and read-only queries (DESIGN §3).

``catalog.duckdb`` holds no data of its own: a view per table that has files
(``read_parquet(..., hive_partitioning = true)``), an empty table with the table's schema where
none exist yet (so that queries of a new warehouse still run), the ``runs`` ledger view, and a
``catalog_info`` table saying where the lake was when the catalog was built. It is built under a
temporary name and renamed into place, so readers never see it half-built, and it can be
deleted and rebuilt from the lake at any time.
"""

from __future__ import annotations

import os
import uuid
from dataclasses import dataclass
from pathlib import Path

import duckdb
import pyarrow as pa

from warehouse.atomic import fsync_directory
from warehouse.errors import WarehouseError
from warehouse.lake import Warehouse
from warehouse.ledger import RUN_SCHEMA
from warehouse.tables import PARTITION_COLUMN, TABLES

# Nothing may be downloaded at run time: parquet and json are built into the DuckDB wheel.
_OFFLINE = {"autoinstall_known_extensions": False, "autoload_known_extensions": False}

_READ_ONLY_STATEMENTS = {duckdb.StatementType.SELECT, duckdb.StatementType.EXPLAIN}


class QueryError(WarehouseError):
    def __init__(self, message: str) -> None:
        first_line = message.strip().splitlines()[0] if message.strip() else "unknown error"
        super().__init__(f"query failed: {first_line}")


class WriteRefusedError(WarehouseError):
    def __init__(self, statement_type: str) -> None:
        self.statement_type = statement_type
        super().__init__(
            f"refused a {statement_type} statement: `awh sql` is read-only; "
            "the lake is written only by awh's stages"
        )


@dataclass(frozen=True)
class CatalogSummary:
    """What a catalog build produced."""

    path: Path
    views: tuple[str, ...]
    empty_tables: tuple[str, ...]


def _quote(text: str) -> str:
    return "'" + text.replace("'", "''") + "'"


def _create_empty(con: duckdb.DuckDBPyConnection, name: str, schema: pa.Schema,
                  partitioned: bool) -> None:
    empty = schema.empty_table()
    if partitioned:
        empty = empty.append_column(PARTITION_COLUMN, pa.array([], pa.date32()))
    con.register("_empty", empty)
    con.execute(f'CREATE TABLE "{name}" AS SELECT * FROM _empty')
    con.unregister("_empty")


def build_catalog(warehouse: Warehouse) -> CatalogSummary:
    """Rebuild ``catalog.duckdb`` from the lake alone; return what it holds."""
    target = warehouse.catalog_path
    tmp = target.with_name(f".{target.name}.tmp-{uuid.uuid4().hex[:12]}")
    views, empty = [], []
    try:
        con = duckdb.connect(str(tmp), config=_OFFLINE)
        try:
            for name in TABLES:
                if warehouse.partitions(name):
                    glob = warehouse.table_glob(name)
                    con.execute(
                        f'CREATE VIEW "{name}" AS SELECT * FROM read_parquet({_quote(glob)}, '
                        f"hive_partitioning = true, hive_types = {{'{PARTITION_COLUMN}': DATE}}, "
                        "union_by_name = true)"
                    )
                    views.append(name)
                else:
                    _create_empty(con, name, TABLES[name].schema, partitioned=True)
                    empty.append(name)
            runs_glob = warehouse.runs_dir / "*.parquet"
            if any(warehouse.runs_dir.glob("*.parquet")):
                con.execute(
                    f"CREATE VIEW runs AS SELECT * FROM read_parquet({_quote(str(runs_glob))}, "
                    "union_by_name = true)"
                )
                views.append("runs")
            else:
                _create_empty(con, "runs", RUN_SCHEMA, partitioned=False)
                empty.append("runs")
            con.execute("CREATE TABLE catalog_info AS SELECT ? AS warehouse_root, "
                        "?::VARCHAR[] AS views", [str(warehouse.root), sorted(views)])
        finally:
            con.close()
        os.replace(tmp, target)
        fsync_directory(target.parent)
    finally:
        tmp.unlink(missing_ok=True)
        Path(f"{tmp}.wal").unlink(missing_ok=True)
    return CatalogSummary(target, tuple(views), tuple(empty))


def _catalog_info(path: Path) -> tuple[str, list[str]] | None:
    """(warehouse root, tables with views) recorded in a catalog file, or None if unreadable."""
    try:
        con = duckdb.connect(str(path), read_only=True, config=_OFFLINE)
    except duckdb.Error:
        return None
    try:
        row = con.execute("SELECT warehouse_root, views FROM catalog_info").fetchone()
        return (row[0], list(row[1])) if row else None
    except duckdb.Error:
        return None
    finally:
        con.close()


def _tables_with_data(warehouse: Warehouse) -> list[str]:
    names = [name for name in TABLES if warehouse.partitions(name)]
    if any(warehouse.runs_dir.glob("*.parquet")):
        names.append("runs")
    return sorted(names)


def ensure_catalog(warehouse: Warehouse) -> Path:
    """The catalog path, rebuilt first if it is missing, was built elsewhere, or is stale.

    A view's glob sees new partitions by itself; only a table that gained its first files (or
    lost its last) needs a rebuild. Rebuilding needs no lock: the catalog is derived data,
    swapped in by one rename.
    """
    path = warehouse.catalog_path
    info = _catalog_info(path) if path.is_file() else None
    if info != (str(warehouse.root), _tables_with_data(warehouse)):
        build_catalog(warehouse)
    return path


def check_read_only(sql: str) -> None:
    """Raise :class:`WriteRefusedError` unless every statement of ``sql`` only reads."""
    try:
        statements = duckdb.extract_statements(sql)
    except duckdb.Error as err:
        raise QueryError(str(err)) from err
    if not statements:
        raise QueryError("the query is empty")
    for statement in statements:
        if statement.type not in _READ_ONLY_STATEMENTS:
            raise WriteRefusedError(statement.type.name)


def query(warehouse: Warehouse, sql: str, time_zone: str = "UTC") -> pa.Table:
    """Run read-only SQL against the catalog; the result of the last statement as Arrow.

    The session's ``TimeZone`` is ``time_zone`` (the warehouse's, for a person's query): the
    ``TIMESTAMP WITH TIME ZONE`` columns (``start_time``, ...) then print as local times with
    their offset, and ``hour(start_time)`` or ``start_time::DATE`` are the local hour and date,
    as the date partitions are. DuckDB's ICU support is built in; nothing is loaded.

    Raises :class:`WriteRefusedError` for a statement that would write and
    :class:`QueryError` (one line) for anything DuckDB rejects.
    """
    check_read_only(sql)
    path = ensure_catalog(warehouse)
    con = duckdb.connect(str(path), read_only=True, config=_OFFLINE)
    try:
        con.execute(f"SET TimeZone = {_quote(time_zone)}")
        statements = duckdb.extract_statements(sql)
        for statement in statements[:-1]:
            con.execute(statement.query)
        relation = con.sql(statements[-1].query)
        return pa.table({}) if relation is None else relation.to_arrow_table()
    except duckdb.Error as err:
        raise QueryError(str(err)) from err
    finally:
        con.close()
