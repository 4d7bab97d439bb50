"""The catalog is views over the lake: deletable, rebuilt from the lake alone, read-only."""

from __future__ import annotations

import datetime as dt
import threading
from collections.abc import Callable

import pyarrow as pa
import pytest

from warehouse.catalog import CatalogReader, QueryError, build_catalog, query
from warehouse.file_schemas import FileSchemas
from warehouse.lake import Warehouse
from warehouse.sandbox import QueryRefusedError
from warehouse.tables import TABLES

from ..conftest import dead_letter_rows


def _fill(warehouse: Warehouse) -> None:
    for day, n in (("2026-12-07", 3), ("2026-12-08", 5)):
        warehouse.write_partition("codeword_counts", day, pa.table({
            "doc_id": [f"{day}-{i}" for i in range(n)],
            "codeword_id": list(range(n)),
            "count": [1] * n,
        }))
    warehouse.write_source("dead_letters", "2026-12-07", "abc123", pa.table({
        "file_id": ["abc123"], "topic": ["/skeletons"], "log_time_ns": [1],
        "msgtype": ["skeleton_tracker/msg/Skeleton"], "error": ["truncated"],
    }))


def test_catalog_rebuilt_from_the_lake_after_deletion(warehouse: Warehouse) -> None:
    _fill(warehouse)
    build_catalog(warehouse)
    before = query(warehouse, "SELECT date, count(*) AS n FROM codeword_counts GROUP BY date "
                              "ORDER BY date").to_pylist()
    warehouse.catalog_path.unlink()
    summary = build_catalog(warehouse)
    assert {"codeword_counts", "dead_letters"} <= set(summary.views)
    after = query(warehouse, "SELECT date, count(*) AS n FROM codeword_counts GROUP BY date "
                             "ORDER BY date").to_pylist()
    assert after == before
    assert [row["n"] for row in after] == [3, 5]


def test_the_catalog_is_rebuilt_only_when_its_views_would_change(warehouse: Warehouse
                                                                    ) -> None:
    """A new partition of a table with views needs no rebuild (the view's glob finds it); a
    table's first files, or a second schema in its files, do; ``force`` always does."""
    def built() -> tuple[int, int]:
        info = warehouse.catalog_path.stat()
        return info.st_ino, info.st_mtime_ns

    _fill(warehouse)
    build_catalog(warehouse)
    first = built()
    warehouse.write_partition("codeword_counts", "2026-12-09", pa.table({
        "doc_id": ["late"], "codeword_id": [1], "count": [4]}))
    summary = build_catalog(warehouse)
    assert built() == first and "codeword_counts" in summary.views
    assert query(warehouse, "SELECT sum(count) AS n FROM codeword_counts").to_pylist() == [
        {"n": 12}]
    assert "topic_words" in summary.empty_tables
    warehouse.write_partition("topic_words", "2026-12-09", pa.table({
        "run_id": ["vb:2026-12-09"], "topic_id": pa.array([0], pa.int32()),
        "codeword_id": [1], "weight": [0.5]}))
    summary = build_catalog(warehouse)
    assert built() != first and "topic_words" in summary.views
    second = built()
    old = warehouse.partition_dir("codeword_counts", "2026-12-01")
    old.mkdir(parents=True)
    import pyarrow.parquet as pq

    pq.write_table(pa.table({"doc_id": ["old"], "codeword_id": pa.array([9], pa.int32())}),
                   old / "part-0.parquet")
    build_catalog(warehouse)
    assert built() != second and "union_by_name" in _view_sql(warehouse, "codeword_counts")
    third = built()
    build_catalog(warehouse, force=True)
    assert built() != third


def test_query_rebuilds_a_missing_catalog(warehouse: Warehouse) -> None:
    _fill(warehouse)
    warehouse.catalog_path.unlink(missing_ok=True)
    rows = query(warehouse, "SELECT count(*) AS n FROM dead_letters").to_pylist()
    assert rows == [{"n": 1}]


def test_every_table_is_queryable_on_an_empty_warehouse(warehouse: Warehouse) -> None:
    build_catalog(warehouse)
    for name, spec in TABLES.items():
        result = query(warehouse, f'SELECT * FROM "{name}"')
        assert result.num_rows == 0
        assert result.column_names == [*spec.schema.names, "date"]
    assert query(warehouse, "SELECT count(*) AS n FROM runs").to_pylist() == [{"n": 0}]


@pytest.mark.parametrize("sql", [
    "CREATE TABLE x (a INT)",
    "INSERT INTO codeword_counts VALUES ('d', 1, 1, DATE '2026-12-07')",
    "DROP VIEW codeword_counts",
    "COPY (SELECT 1) TO 'out.csv'",
    "ATTACH 'other.duckdb'",
    "SELECT 1; DELETE FROM codeword_counts",
    "INSTALL httpfs",
])
def test_writes_are_refused(warehouse: Warehouse, sql: str) -> None:
    with pytest.raises(QueryRefusedError):
        query(warehouse, sql)


def test_query_errors_are_one_line(warehouse: Warehouse) -> None:
    with pytest.raises(QueryError) as caught:
        query(warehouse, "SELECT no_such_column FROM codeword_counts")
    assert "\n" not in str(caught.value)
    with pytest.raises(QueryError):
        query(warehouse, "SELEC 1")


def _view_sql(warehouse: Warehouse, name: str) -> str:
    import duckdb

    con = duckdb.connect(str(warehouse.catalog_path), read_only=True)
    try:
        return con.execute("SELECT sql FROM duckdb_views() WHERE view_name = ?", [name]
                           ).fetchone()[0]
    finally:
        con.close()


def test_views_read_by_name_only_where_file_schemas_differ(warehouse: Warehouse) -> None:
    """Files of one schema are read by position (no footer of every file at each query); a
    file written before a column existed makes the view read by name, and its rows get NULL."""
    import pyarrow.parquet as pq

    _fill(warehouse)
    build_catalog(warehouse)
    assert "union_by_name" not in _view_sql(warehouse, "codeword_counts")
    # An old partition without the `count` column, as code before that column would write.
    old = warehouse.partition_dir("codeword_counts", "2026-12-06")
    old.mkdir(parents=True)
    pq.write_table(pa.table({"doc_id": ["old"], "codeword_id": pa.array([9], pa.int32())}),
                   old / "part-0.parquet")
    build_catalog(warehouse)
    assert "union_by_name" in _view_sql(warehouse, "codeword_counts")
    got = query(warehouse, "SELECT doc_id, count FROM codeword_counts WHERE date = "
                           "DATE '2026-12-06'").to_pylist()
    assert got == [{"doc_id": "old", "count": None}]
    assert query(warehouse, "SELECT sum(count) AS n FROM codeword_counts").to_pylist() == [
        {"n": 8}]
    # The schemas read are kept for the next build, one row per partition directory.
    kept = {key[0]: len(hashes) for key, hashes in FileSchemas.load(warehouse).known.items()}
    partitions = {f"lake/{name}/date={d}": 1 for name in TABLES for d in warehouse.partitions(name)}
    assert kept == partitions
    # Rewriting the old partition with today's schema makes the view read by position again.
    warehouse.write_partition("codeword_counts", "2026-12-06", pa.table({
        "doc_id": ["old"], "codeword_id": [9], "count": [2]}))
    build_catalog(warehouse)
    assert "union_by_name" not in _view_sql(warehouse, "codeword_counts")
    assert query(warehouse, "SELECT sum(count) AS n FROM codeword_counts").to_pylist() == [
        {"n": 10}]


def test_a_garbage_catalog_is_rebuilt_from_the_lake(warehouse: Warehouse) -> None:
    _fill(warehouse)
    build_catalog(warehouse)
    warehouse.catalog_path.write_bytes(b"not a duckdb file at all" * 100)
    assert query(warehouse, "SELECT count(*) AS n FROM codeword_counts").to_pylist() == [
        {"n": 8}]
    # A catalog cut short is treated the same way.
    data = warehouse.catalog_path.read_bytes()
    warehouse.catalog_path.write_bytes(data[: len(data) // 3])
    assert query(warehouse, "SELECT count(*) AS n FROM dead_letters").to_pylist() == [{"n": 1}]


def _answers_while(warehouse: Warehouse, sql: str, writes: Callable[[], None]
                   ) -> tuple[list[str], set[tuple]]:
    """Two threads query ``sql`` over and over while ``writes()`` runs; (the errors they met,
    the distinct first rows they got)."""
    errors: list[str] = []
    seen: set[tuple] = set()
    done = threading.Event()

    def read() -> None:
        while not done.is_set():
            try:
                seen.add(tuple(query(warehouse, sql, "America/New_York").to_pylist()[0].values()))
            except Exception as err:  # any failure is what the test is looking for
                errors.append(str(err))

    readers = [threading.Thread(target=read) for _ in range(2)]
    for reader in readers:
        reader.start()
    try:
        writes()
    finally:
        done.set()
        for reader in readers:
            reader.join()
    return errors, seen


def test_readers_during_swaps_see_the_old_or_the_new_partition(warehouse: Warehouse) -> None:
    """Queries running beside each other and beside a writer that replaces a partition over
    and over: each sees one whole version, and none fails (each has a database of its own)."""
    n = 20_000

    def write(version: int) -> None:
        warehouse.write_partition("codeword_counts", "2026-12-07", pa.table({
            "doc_id": [f"d{i}" for i in range(n)], "codeword_id": list(range(n)),
            "count": [version] * n}))

    write(1)
    build_catalog(warehouse)
    errors, seen = _answers_while(
        warehouse, "SELECT min(count) AS lo, max(count) AS hi, count(*) AS n FROM codeword_counts",
        lambda: [write(version) for version in range(2, 40)])
    assert errors == []
    assert len(seen) > 1  # the readers did run across the swaps
    assert all(lo == hi and rows == n for lo, hi, rows in seen)


def test_readers_while_sources_are_superseded_never_fail(warehouse: Warehouse) -> None:
    """A writer that replaces one source by another over and over (write the new, retire the
    old): a query that listed a file a moment before it left runs again and sees the lake as
    it is then; no reader fails, and each sees one source or both (the overlap is on purpose,
    see ``pipeline.ingest_worker.ingest_source``), never neither."""
    n = 2_000

    def letters(file_id: str) -> pa.Table:
        return dead_letter_rows(file_id, n)

    def supersede_over_and_over() -> None:
        for k in range(1, 300):
            warehouse.write_source("dead_letters", "2026-12-07", f"s{k}", letters(f"s{k}"))
            warehouse.remove_source(f"s{k - 1}")

    warehouse.write_source("dead_letters", "2026-12-07", "s0", letters("s0"))
    build_catalog(warehouse)
    errors, seen = _answers_while(warehouse, "SELECT count(*) AS n FROM dead_letters",
                                  supersede_over_and_over)
    assert errors == []
    assert seen and seen <= {(n,), (2 * n,)}


def test_a_readers_night_holds_that_dates_partitions_alone(warehouse: Warehouse) -> None:
    """``night.<table>`` reads the night's partition and nothing else; a table without one
    there is empty, with its columns; the catalog's views still see every date."""
    letters = dead_letter_rows
    warehouse.write_source("dead_letters", "2026-12-07", "a", letters("a", 3))
    warehouse.write_source("dead_letters", "2026-12-07", "b", letters("b", 2))
    warehouse.write_source("dead_letters", "2026-12-08", "c", letters("c", 5))
    build_catalog(warehouse)
    night = dt.date(2026, 12, 7)
    with CatalogReader(warehouse, night=night, night_tables=("dead_letters", "observations")
                       ) as db:
        mine = db.query("SELECT file_id, count(*) AS n, min(date) AS d FROM night.dead_letters "
                        "GROUP BY ALL ORDER BY file_id").to_pylist()
        assert mine == [{"file_id": "a", "n": 3, "d": night}, {"file_id": "b", "n": 2, "d": night}]
        none = db.query("SELECT count(*) AS n FROM night.observations")
        assert none.column("n")[0].as_py() == 0
        assert "obs_id" in db.query("SELECT * FROM night.observations").column_names
        assert db.query("SELECT count(*) AS n FROM dead_letters").column("n")[0].as_py() == 10
