"""The catalog is views over the lake: deletable, rebuilt from the lake alone, read-only."""

from __future__ import annotations

import pyarrow as pa
import pytest

from warehouse.catalog import QueryError, WriteRefusedError, build_catalog, query
from warehouse.lake import Warehouse
from warehouse.tables import TABLES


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
    with pytest.raises(WriteRefusedError):
        query(warehouse, sql)


def test_query_errors_are_one_line(warehouse: Warehouse) -> None:
    with pytest.raises(QueryError) as caught:
        query(warehouse, "SELECT no_such_column FROM codeword_counts")
    assert "\n" not in str(caught.value)
    with pytest.raises(QueryError):
        query(warehouse, "SELEC 1")
