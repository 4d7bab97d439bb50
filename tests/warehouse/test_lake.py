"""Partition layout, schema conformance, per-source files."""

from __future__ import annotations

import datetime as dt

import pyarrow as pa
import pytest

from warehouse.lake import BadPartitionError, SchemaMismatchError, Warehouse
from warehouse.ledger import RunLedger

from ..conftest import dead_letter_rows


def _counts(n: int) -> pa.Table:
    return pa.table({"doc_id": ["d"] * n, "codeword_id": list(range(n)), "count": [2] * n})


def test_partition_paths_and_round_trip(warehouse: Warehouse) -> None:
    path = warehouse.write_partition("codeword_counts", dt.date(2026, 12, 7), _counts(4))
    assert path == warehouse.root / "lake/codeword_counts/date=2026-12-07/part-0.parquet"
    table = warehouse.read_partition("codeword_counts", "2026-12-07")
    assert table.schema.field("count").type == pa.int32()  # cast to the registered schema
    assert table.column("codeword_id").to_pylist() == [0, 1, 2, 3]
    assert warehouse.partitions("codeword_counts") == [dt.date(2026, 12, 7)]
    [info] = warehouse.describe("codeword_counts")
    assert (info.files, info.rows) == (1, 4)


def test_absent_partition_reads_empty(warehouse: Warehouse) -> None:
    table = warehouse.read_partition("poses", "2026-12-07")
    assert table.num_rows == 0 and "map" not in table.column_names


def test_schema_mismatch_is_named(warehouse: Warehouse) -> None:
    with pytest.raises(SchemaMismatchError, match="missing columns"):
        warehouse.write_partition("codeword_counts", "2026-12-07", pa.table({"doc_id": ["d"]}))
    with pytest.raises(SchemaMismatchError, match="unknown columns"):
        warehouse.write_partition("codeword_counts", "2026-12-07",
                                  _counts(1).append_column("extra", pa.array([1])))
    with pytest.raises(SchemaMismatchError):
        warehouse.write_partition("codeword_counts", "2026-12-07", pa.table({
            "doc_id": ["d"], "codeword_id": ["not a number"], "count": [1]}))
    assert warehouse.partitions("codeword_counts") == []


def test_bad_partition_date(warehouse: Warehouse) -> None:
    with pytest.raises(BadPartitionError, match="YYYY-MM-DD"):
        warehouse.partition_dir("poses", "07/12/2026")


def test_per_source_files_replace_and_remove(warehouse: Warehouse) -> None:
    letters = dead_letter_rows
    warehouse.write_source("dead_letters", "2026-12-07", "aaa", letters("aaa", 2))
    warehouse.write_source("dead_letters", "2026-12-07", "bbb", letters("bbb", 3))
    warehouse.write_source("dead_letters", "2026-12-07", "aaa", letters("aaa", 1))
    assert warehouse.read_partition("dead_letters", "2026-12-07").num_rows == 4
    assert warehouse.remove_source("aaa") == 1
    assert warehouse.read_partition("dead_letters", "2026-12-07").num_rows == 3
    with pytest.raises(SchemaMismatchError):
        warehouse.write_partition("dead_letters", "2026-12-07", letters("c", 1))


def test_ledger_records_runs(warehouse: Warehouse) -> None:
    ledger = RunLedger(warehouse.runs_dir)
    run = ledger.start("transform", dt.date(2026, 12, 7), input_fingerprint="f00")
    ledger.finish(run, {"poses": 10})
    failed = ledger.start("model")
    ledger.finish(failed, error="no documents")
    rows = ledger.read().to_pylist()
    assert [r["status"] for r in rows] == ["ok", "failed"]
    assert rows[0]["partition_date"] == dt.date(2026, 12, 7)
    assert rows[0]["output_rows"] == '{"poses": 10}'
    assert rows[1]["error"] == "no documents"


def test_replace_rows_keeps_other_runs(warehouse: Warehouse) -> None:
    def runs(run_id: str, n: int) -> pa.Table:
        return pa.table({"run_id": [run_id] * n, "metric": ["v_measure"] * n,
                         "value": [float(i) for i in range(n)], "detail": [None] * n})

    warehouse.write_partition("evaluations", "2026-12-07", pa.concat_tables([runs("a", 2),
                                                                             runs("b", 3)]))
    warehouse.replace_rows("evaluations", "2026-12-07", "run_id", ["a"], runs("a", 1))
    table = warehouse.read_partition("evaluations", "2026-12-07")
    assert sorted(table.column("run_id").to_pylist()) == ["a", "b", "b", "b"]
