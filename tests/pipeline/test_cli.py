"""The `awh` command line, run as a user runs it: a child process, its output and exit code."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pyarrow as pa

from warehouse.lake import Warehouse

from ..conftest import run_awh


def test_help_and_version() -> None:
    result = run_awh("--help", check=True)
    for command in ("init", "status", "sql", "catalog", "config"):
        assert command in result.stdout
    version = run_awh("--version", check=True)
    assert version.stdout.startswith("awh 0.1.0")


def test_init_status_on_an_empty_warehouse(tmp_path: Path) -> None:
    root = tmp_path / "wh"
    result = run_awh("init", warehouse=root, check=True)
    assert "created warehouse" in result.stdout
    assert (root / "awh.toml").is_file() and (root / "catalog.duckdb").is_file()
    status = run_awh("status", warehouse=root, check=True)
    assert "no data yet" in status.stdout
    assert "last runs: none yet" in status.stdout
    again = run_awh("init", warehouse=root, check=True)
    assert "already exists" in again.stdout


def test_init_with_a_config_typo_fails_in_one_line(tmp_path: Path) -> None:
    config = tmp_path / "awh.toml"
    config.write_text("[qsr]\nfiltre_window = 4\n")
    result = run_awh("init", "--config", str(config), warehouse=tmp_path / "wh")
    assert result.returncode == 1
    assert result.stderr.strip().count("\n") == 0
    assert "did you mean 'qsr.filter_window'?" in result.stderr
    assert not (tmp_path / "wh").exists()


def test_missing_warehouse_is_a_clear_error(tmp_path: Path) -> None:
    result = run_awh("status", warehouse=tmp_path / "nowhere")
    assert result.returncode == 1
    assert "is not a warehouse" in result.stderr and " init`" in result.stderr
    assert "Traceback" not in result.stderr


def test_sql_formats(warehouse: Warehouse) -> None:
    warehouse.write_partition("codeword_counts", "2026-12-07", pa.table({
        "doc_id": ["a", "b"], "codeword_id": [10, -3], "count": [1, 7]}))
    query = "SELECT doc_id, count, date FROM codeword_counts ORDER BY doc_id"
    table = run_awh("sql", query, warehouse=warehouse.root, check=True).stdout
    assert "doc_id" in table and "(2 rows)" in table and "2026-12-07" in table
    rows = list(csv.DictReader(io.StringIO(
        run_awh("sql", query, "--format", "csv", warehouse=warehouse.root, check=True).stdout)))
    assert rows == [{"doc_id": "a", "count": "1", "date": "2026-12-07"},
                    {"doc_id": "b", "count": "7", "date": "2026-12-07"}]
    records = json.loads(
        run_awh("sql", query, "--format", "json", warehouse=warehouse.root, check=True).stdout)
    assert records == [{"doc_id": "a", "count": 1, "date": "2026-12-07"},
                       {"doc_id": "b", "count": 7, "date": "2026-12-07"}]


def test_sql_refuses_writes_in_one_line(warehouse: Warehouse) -> None:
    for statement in ("DELETE FROM codeword_counts", "CREATE TABLE t AS SELECT 1",
                      "COPY (SELECT 1) TO 'leak.csv'"):
        result = run_awh("sql", statement, warehouse=warehouse.root)
        assert result.returncode == 1
        assert result.stderr.strip().count("\n") == 0
        assert "refused" in result.stderr and "only reads" in result.stderr
    assert not (Path.cwd() / "leak.csv").exists()


def test_sql_query_error_is_one_line(warehouse: Warehouse) -> None:
    result = run_awh("sql", "SELECT * FROM no_such_table", warehouse=warehouse.root)
    assert result.returncode == 1
    assert result.stderr.strip().count("\n") == 0
    assert "query failed" in result.stderr and "no_such_table" in result.stderr
    debug = run_awh("--debug", "sql", "SELECT * FROM no_such_table", warehouse=warehouse.root)
    assert "Traceback" in debug.stderr


def test_catalog_command_and_ledger(warehouse: Warehouse) -> None:
    warehouse.catalog_path.unlink()
    result = run_awh("catalog", warehouse=warehouse.root, check=True)
    assert "views over the lake" in result.stdout
    assert warehouse.catalog_path.is_file()
    runs = json.loads(run_awh("sql", "SELECT stage, status FROM runs", "--format", "json",
                              warehouse=warehouse.root, check=True).stdout)
    assert runs == [{"stage": "catalog", "status": "ok"}]
    status = run_awh("status", warehouse=warehouse.root, check=True).stdout
    assert "catalog" in status and "ok" in status


def test_config_show(warehouse: Warehouse) -> None:
    shown = run_awh("config", "show", warehouse=warehouse.root, check=True).stdout
    assert shown == warehouse.config_path.read_text()
    assert "filter_window = 10" in shown


def test_usage_error_exit_code() -> None:
    result = run_awh("sql")
    assert result.returncode == 2
    assert "Missing argument" in result.stderr


def test_json_output_holds_every_type_a_query_returns() -> None:
    """Sums of integers come back as DECIMAL(38, 0) from DuckDB, intervals as durations..."""
    import json

    import duckdb

    from pipeline.output import render

    table = duckdb.sql(
        "SELECT sum(x) AS total, 2.5::DECIMAL(10, 2) AS price, INTERVAL 90 MINUTE AS span, "
        "TIME '12:30:00' AS at, '6ba7b810-9dad-11d1-80b4-00c04fd430c8'::UUID AS id, "
        "'nan'::DOUBLE AS bad, DATE '2026-12-07' AS day, ['kettle', 'sink'] AS objects, "
        "{'a': 1} AS pair FROM range(5) t(x)").to_arrow_table()
    [row] = json.loads(render(table, "json"))
    assert row == {"total": 10, "price": 2.5, "span": "PT1H30M", "at": "12:30:00",
                   "id": "6ba7b810-9dad-11d1-80b4-00c04fd430c8", "bad": None,
                   "day": "2026-12-07", "objects": ["kettle", "sink"], "pair": {"a": 1}}
    [csv_row] = csv.DictReader(io.StringIO(render(table, "csv")))
    assert (csv_row["total"], csv_row["span"], csv_row["objects"], csv_row["pair"]) == (
        "10", "PT1H30M", '["kettle", "sink"]', '{"a": 1}')
    assert "PT1H30M" in render(table, "table")
