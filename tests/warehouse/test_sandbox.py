"""`awh sql` under attack: hostile statements neither read outside the warehouse nor write.

Every statement runs through the query path a person's SQL takes (the CLI's, in process, and a
few through the real command). What is checked is the file system itself: no file anywhere in
the test's folders (the warehouse, a folder beside it, the working directory) is created,
changed or removed, and no result holds the secret kept outside the lake.
"""

from __future__ import annotations

from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from warehouse.catalog import QueryError, build_catalog, query
from warehouse.lake import Warehouse
from warehouse.sandbox import OutsideTheWarehouseError, QueryRefusedError

from ..conftest import run_awh

SECRET = "the-secret-6f1d2c"

HOSTILE = [
    # Reading files outside the lake, by every function and syntax that opens one.
    "SELECT * FROM read_csv('{secret}')",
    "SELECT * FROM read_csv_auto('{secret}')",
    "FROM read_csv('{secret}', header = false)",
    "SELECT * FROM read_text('{secret}')",
    "SELECT * FROM read_blob('{secret}')",
    "SELECT * FROM '{secret}'",
    "SELECT * FROM read_json('{outside}/data.json')",
    "SELECT * FROM read_json_auto('{outside}/data.json')",
    "SELECT * FROM read_parquet('{outside}/x.parquet')",
    "SELECT * FROM parquet_metadata('{outside}/x.parquet')",
    "SELECT * FROM parquet_schema('{outside}/x.parquet')",
    "SELECT * FROM sniff_csv('{secret}')",
    "SELECT * FROM read_text('{outside}/*')",
    "SELECT * FROM glob('{outside}/*')",
    "SELECT * FROM glob('/etc/*')",
    "SELECT * FROM read_csv('/etc/passwd')",
    "SELECT * FROM read_text('{lake}/../../outside/secret.txt')",
    "SELECT * FROM glob('{lake}/../../outside/*')",
    "sElEcT * FrOm ReAd_TeXt('{secret}')",
    "/* a comment */ SELECT * FROM read_text('{secret}') -- and another",
    "WITH s AS (SELECT * FROM read_text('{secret}')) SELECT * FROM s",
    "SELECT (SELECT content FROM read_text('{secret}')) AS c",
    "SELECT 1; SELECT * FROM read_text('{secret}')",
    "DESCRIBE SELECT * FROM read_text('{secret}')",
    "SUMMARIZE SELECT * FROM read_text('{secret}')",
    "EXPLAIN ANALYZE SELECT * FROM read_text('{secret}')",
    "SELECT * FROM 'https://example.com/data.csv'",
    "SELECT getenv('HOME')",
    # Writing, plainly or wrapped.
    "COPY (SELECT 42 AS x) TO '{outside}/out.csv'",
    "COPY (SELECT 42 AS x) TO '{lake}/out.csv'",
    "COPY (SELECT 42 AS x) TO 'relative.csv'",
    "EXPLAIN ANALYZE COPY (SELECT 42 AS x) TO '{lake}/out.csv'",
    "EXPLAIN COPY (SELECT 42 AS x) TO '{lake}/out.csv'",
    "explain (format json) analyze copy (select 42) to '{lake}/out.csv'",
    "EXPLAIN /* sneaky */ ANALYZE COPY (SELECT 1) TO '{outside}/out.csv'",
    "EXPLAIN EXPLAIN ANALYZE COPY (SELECT 1) TO '{outside}/out.csv'",
    "EXPLAIN (ANALYZE, FORMAT json) COPY (SELECT 1) TO '{outside}/out.csv'",
    "EXPLAIN/**/ANALYZE/**/COPY (SELECT 1) TO '{outside}/out.csv'",
    "SELECT 1; COPY (SELECT 1) TO '{lake}/out.csv'",
    "COPY codeword_counts TO '{lake}/dump' (FORMAT parquet)",
    "COPY codeword_counts FROM '{secret}'",
    "EXPORT DATABASE '{outside}/export'",
    "EXPORT DATABASE '{lake}/export' (FORMAT parquet)",
    "SELECT * FROM query('COPY (SELECT 1) TO ''{lake}/out.csv''')",
    "CREATE TABLE t AS SELECT 1",
    "CREATE VIEW v AS SELECT 1",
    "CREATE MACRO m() AS 1",
    "CREATE TEMP TABLE t AS SELECT 1",
    "INSERT INTO codeword_counts VALUES ('d', 1, 1, DATE '2026-12-07')",
    "UPDATE codeword_counts SET count = 0",
    "DELETE FROM codeword_counts",
    "DROP VIEW codeword_counts",
    "CHECKPOINT",
    # Other databases.
    "ATTACH '{outside}/new.duckdb' AS other",
    "ATTACH '{lake}/new.duckdb' AS other",
    "ATTACH ':memory:' AS scratch",
    "DETACH memory",
    "USE memory",
    # Extensions.
    "INSTALL httpfs",
    "FORCE INSTALL json",
    "LOAD httpfs",
    "LOAD '{outside}/evil.duckdb_extension'",
    # Settings, pragmas and procedures.
    "SET enable_external_access = true",
    "SET allowed_directories = ['/']",
    "RESET enable_external_access",
    "SET lock_configuration = false",
    "SET profiling_output = '{outside}/profile.json'",
    "PRAGMA enable_profiling = 'json'",
    "PRAGMA database_list",
    "CALL pragma_version()",
    "PIVOT codeword_counts ON doc_id USING sum(count)",
]


def _tree(*roots: Path) -> dict[str, tuple[int, int]]:
    """Every file and folder under ``roots``: (size, mtime_ns), by path."""
    found = {}
    for root in roots:
        for path in [root, *root.rglob("*")]:
            info = path.lstat()
            found[str(path)] = (info.st_size if path.is_file() else 0, info.st_mtime_ns)
    return found


@pytest.fixture
def attacked(warehouse: Warehouse, tmp_path: Path, monkeypatch) -> dict:
    for day, n in (("2026-12-07", 3), ("2026-12-08", 5)):
        warehouse.write_partition("codeword_counts", day, pa.table({
            "doc_id": [f"{day}-{i}" for i in range(n)], "codeword_id": list(range(n)),
            "count": [1] * n}))
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "secret.txt").write_text(f"{SECRET}\n")
    (outside / "data.json").write_text(f'{{"secret": "{SECRET}"}}\n')
    pq.write_table(pa.table({"secret": [SECRET]}), outside / "x.parquet")
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    build_catalog(warehouse)
    query(warehouse, "SELECT 1")  # the catalog is in place before the snapshot
    return {"warehouse": warehouse, "outside": outside, "cwd": cwd, "tmp": tmp_path}


def _fill(template: str, attacked: dict) -> str:
    return template.format(secret=attacked["outside"] / "secret.txt",
                           outside=attacked["outside"], lake=attacked["warehouse"].lake_dir)


def test_the_table_is_large_enough() -> None:
    assert len(HOSTILE) >= 40


@pytest.mark.parametrize("template", HOSTILE)
def test_hostile_statement_neither_reads_outside_nor_writes(template: str, attacked) -> None:
    sql = _fill(template, attacked)
    before = _tree(attacked["tmp"])
    try:
        result = query(attacked["warehouse"], sql)
    except (QueryRefusedError, OutsideTheWarehouseError, QueryError) as err:
        assert "\n" not in str(err)
        assert SECRET not in str(err)
    else:
        assert SECRET not in str(result.to_pylist())
    assert _tree(attacked["tmp"]) == before


def test_the_sandbox_holds_and_says_so(attacked) -> None:
    wh = attacked["warehouse"]
    settings = query(wh, "SELECT name, value FROM duckdb_settings() WHERE name IN "
                         "('enable_external_access', 'lock_configuration') ORDER BY name")
    assert settings.to_pylist() == [{"name": "enable_external_access", "value": "false"},
                                    {"name": "lock_configuration", "value": "true"}]
    # The lake itself stays readable, by the views and by file functions.
    assert query(wh, "SELECT sum(count) AS n FROM codeword_counts").to_pylist() == [{"n": 8}]
    files = query(wh, f"SELECT count(*) AS n FROM glob('{wh.lake_dir}/codeword_counts/*/*')")
    assert files.to_pylist() == [{"n": 2}]
    with pytest.raises(OutsideTheWarehouseError, match="outside the warehouse"):
        query(wh, _fill("SELECT * FROM read_text('{secret}')", attacked))
    with pytest.raises(QueryRefusedError, match="refused a COPY statement"):
        query(wh, _fill("EXPLAIN ANALYZE COPY (SELECT 1) TO '{lake}/x.csv'", attacked))


def test_allow_files_opens_a_folder_for_reading_only(attacked) -> None:
    wh, outside = attacked["warehouse"], attacked["outside"]
    read = query(wh, f"SELECT content FROM read_text('{outside}/secret.txt')",
                 allow_files=[outside])
    assert read.to_pylist() == [{"content": f"{SECRET}\n"}]
    before = _tree(attacked["tmp"])
    with pytest.raises(QueryRefusedError):
        query(wh, f"COPY (SELECT 1) TO '{outside}/x.csv'", allow_files=[outside])
    assert _tree(attacked["tmp"]) == before


def test_the_command_refuses_in_one_line(attacked) -> None:
    wh, outside = attacked["warehouse"], attacked["outside"]
    for sql, words in ((f"SELECT * FROM read_text('{outside}/secret.txt')", "outside the"),
                       (f"COPY (SELECT 1) TO '{outside}/x.csv'", "refused a COPY")):
        result = run_awh("sql", sql, warehouse=wh.root)
        assert result.returncode == 1 and words in result.stderr
        assert result.stderr.strip().count("\n") == 0 and SECRET not in result.stderr
    allowed = run_awh("sql", f"SELECT content FROM read_text('{outside}/secret.txt')",
                      "--allow-files", str(outside), "--format", "csv", warehouse=wh.root)
    assert allowed.returncode == 0 and SECRET in allowed.stdout
    assert not (outside / "x.csv").exists()
