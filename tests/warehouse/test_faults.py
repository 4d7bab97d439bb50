"""Faults in the warehouse layer: writes the operating system refuses, damaged Parquet files,
a lock file deleted under its holder, a catalog that does not open.

The refused writes are the ``OSError`` the system would raise, injected into
``pyarrow.parquet.write_table`` (as root, no full disk or read-only directory can be made).
"""

from __future__ import annotations

import errno
import os
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from warehouse.catalog import QueryError, build_catalog, query
from warehouse.damage import DamagedFileError
from warehouse.file_schemas import FileSchemas
from warehouse.lake import Warehouse
from warehouse.ledger import RunLedger
from warehouse.lock import LockLostError, WarehouseLock, require_held_here
from warehouse.verify import check_catalog, check_lake, check_ledger
from warehouse.write_errors import WriteFailedError

DAY = "2026-12-07"


def _counts(n: int, count: int = 1) -> pa.Table:
    return pa.table({"doc_id": [f"d{i}" for i in range(n)], "codeword_id": list(range(n)),
                     "count": [count] * n})


def _raw_file(file_id: str, path: str) -> pa.Table:
    from warehouse.tables import TABLES

    schema = TABLES["raw_files"].schema
    row = {name: None for name in schema.names} | {"file_id": file_id, "path": path}
    return pa.Table.from_pylist([row], schema=schema)


def _joints(file_id: str) -> pa.Table:
    from warehouse.tables import TABLES

    schema = TABLES["skeleton_joints"].schema
    row = {name: None for name in schema.names} | {"file_id": file_id}
    return pa.Table.from_pylist([row], schema=schema)


@pytest.fixture
def refuse_writes(monkeypatch):
    """``refuse_writes(code)``: every Parquet write from now on fails with that errno."""
    def refuse(code: int) -> None:
        def refused(*_args, **_kwargs):
            raise OSError(code, os.strerror(code))

        monkeypatch.setattr(pq, "write_table", refused)

    return refuse


def _cut_short(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def test_a_full_disk_while_writing_a_partition(warehouse: Warehouse, refuse_writes) -> None:
    warehouse.write_partition("codeword_counts", DAY, _counts(3))
    [path] = warehouse.partition_files("codeword_counts", DAY)
    before = path.read_bytes()
    refuse_writes(errno.ENOSPC)
    with pytest.raises(WriteFailedError) as caught:
        warehouse.write_partition("codeword_counts", DAY, _counts(5))
    assert caught.value.path == path and caught.value.errno == errno.ENOSPC
    message = str(caught.value)
    assert f"could not write {str(path)!r}: No space left on device" in message
    assert "nothing there was changed; free some space on its disk" in message
    assert path.read_bytes() == before
    assert list(warehouse.staging.root.iterdir()) == []


def test_a_refused_write_of_a_source_file(warehouse: Warehouse, refuse_writes) -> None:
    warehouse.write_source("skeleton_joints", DAY, "f1", _joints("f1"))
    [path] = warehouse.partition_files("skeleton_joints", DAY)
    before = path.read_bytes()
    refuse_writes(errno.EACCES)
    with pytest.raises(WriteFailedError, match="give this user permission to write there"):
        warehouse.write_source("skeleton_joints", DAY, "f1", _joints("f1"))
    assert path.read_bytes() == before
    assert sorted(p.name for p in path.parent.iterdir()) == ["f1.parquet"]  # no temporary


def test_a_refused_run_record_names_its_file(warehouse: Warehouse, refuse_writes) -> None:
    refuse_writes(errno.ENOSPC)
    with pytest.raises(WriteFailedError) as caught:
        RunLedger(warehouse.runs_dir).start("ingest")
    assert caught.value.path.parent == warehouse.runs_dir


def test_a_truncated_partition_is_described_and_named_by_a_read(warehouse: Warehouse) -> None:
    warehouse.write_partition("codeword_counts", DAY, _counts(3))
    warehouse.write_partition("codeword_counts", "2026-12-08", _counts(5))
    [path] = warehouse.partition_files("codeword_counts", DAY)
    _cut_short(path)
    first, second = warehouse.describe("codeword_counts")
    assert (first.files, first.rows, second.rows) == (1, 0, 5)
    [damage] = first.damaged
    assert damage.path == path and "cut short" in damage.problem
    assert damage.remedy == f"rerun `awh nightly --date {DAY}` to rewrite it"
    with pytest.raises(DamagedFileError) as caught:
        warehouse.read_partition("codeword_counts", DAY)
    assert caught.value.path == path
    assert str(caught.value).startswith(f"{str(path)!r} is damaged (cut short")


def test_remedies_follow_who_wrote_the_file(warehouse: Warehouse) -> None:
    from warehouse.tables import TABLES

    warehouse.write_source("raw_files", DAY, "f1", _raw_file("f1", "/logs/day.mcap"))
    warehouse.write_source("skeleton_joints", DAY, "f1", _joints("f1"))
    warehouse.write_partition("model_runs", DAY, TABLES["model_runs"].schema.empty_table())
    for table in ("skeleton_joints", "model_runs"):
        _cut_short(warehouse.partition_files(table, DAY)[0])
    found = {d.path.parent.parent.name: d for d in check_lake(warehouse).damage}
    assert found["skeleton_joints"].remedy == (
        "ingest its source again with `awh ingest --force /logs/day.mcap`")
    assert found["model_runs"].remedy.startswith(
        f"delete it, then rerun `awh nightly --date {DAY}` and the experiments")
    # With its raw_files row lost too, the source's path is not known any more.
    _cut_short(warehouse.partition_files("raw_files", DAY)[0])
    found = {d.path.parent.parent.name: d for d in check_lake(warehouse).damage}
    assert found["raw_files"].remedy.startswith("delete it: its source (file id f1) is then new")
    assert found["skeleton_joints"].remedy.endswith(
        "`awh ingest --force PATH` (the source with file id f1)")


def test_check_knows_an_older_file_from_a_wrong_one(warehouse: Warehouse) -> None:
    warehouse.write_partition("codeword_counts", DAY, _counts(3))
    # Written before the `count` column existed, with a narrower id: the catalog reads it.
    older = warehouse.partition_dir("codeword_counts", "2026-12-06")
    older.mkdir(parents=True)
    pq.write_table(pa.table({"doc_id": ["old"], "codeword_id": pa.array([9], pa.int32())}),
                   older / "part-0.parquet")
    # Not this table's: a string where the ids are, and a column it never had.
    wrong = warehouse.partition_dir("codeword_counts", "2026-12-05")
    wrong.mkdir(parents=True)
    pq.write_table(pa.table({"doc_id": ["x"], "codeword_id": ["nine"], "colour": ["red"]}),
                   wrong / "part-0.parquet")
    result = check_lake(warehouse)
    assert (result.files, result.tables) == (3, 1)
    [damage] = result.damage
    assert damage.path == wrong / "part-0.parquet"
    assert "columns ['colour'] are not the table's" in damage.problem
    assert "column 'codeword_id' is string, the table's is int64" in damage.problem


def test_deep_check_reads_the_data_pages_the_footers_leave_out(warehouse: Warehouse) -> None:
    n = 50_000
    warehouse.write_partition("codeword_counts", DAY, pa.table({
        "doc_id": [f"doc-{i * 7919 % n}" for i in range(n)], "codeword_id": list(range(n)),
        "count": [i % 13 for i in range(n)]}))
    [path] = warehouse.partition_files("codeword_counts", DAY)
    data = bytearray(path.read_bytes())
    footer = pq.read_metadata(path).serialized_size + 8
    for start in range(4, len(data) - footer - 64, 4096):  # every page gets a scratch
        data[start: start + 64] = bytes(range(64))
    path.write_bytes(bytes(data))
    assert check_lake(warehouse).damage == []  # its footer is whole
    [damage] = check_lake(warehouse, deep=True).damage
    assert damage.path == path and "row group 0 of 1 cannot be read" in damage.problem


def test_the_catalog_is_built_beside_a_damaged_file(warehouse: Warehouse) -> None:
    warehouse.write_partition("codeword_counts", "2026-12-06", _counts(2))
    warehouse.write_partition("codeword_counts", DAY, _counts(3))
    [path] = warehouse.partition_files("codeword_counts", DAY)
    _cut_short(path)
    build_catalog(warehouse)
    assert query(warehouse, "SELECT count(*) AS n FROM codeword_counts WHERE date = "
                            "DATE '2026-12-06'").to_pylist() == [{"n": 2}]
    with pytest.raises(QueryError, match=str(path)):
        query(warehouse, "SELECT sum(count) FROM codeword_counts")
    # The damaged partition's schema is not reused: the next build reads it again.
    reused = {key[0] for key in FileSchemas.load(warehouse).known}
    assert reused == {"lake/codeword_counts/date=2026-12-06"}


def test_a_damaged_run_record_and_catalog_are_found(warehouse: Warehouse) -> None:
    ledger = RunLedger(warehouse.runs_dir)
    ledger.finish(ledger.start("ingest"))
    [record] = warehouse.runs_dir.glob("*.parquet")
    _cut_short(record)
    [damage] = check_ledger(warehouse).damage
    assert damage.path == record and damage.remedy.startswith("delete it")
    with pytest.raises(DamagedFileError):
        ledger.read()

    assert check_catalog(warehouse) is None
    warehouse.catalog_path.write_bytes(b"garbage" * 100)
    damage = check_catalog(warehouse)
    assert damage is not None and "`awh catalog`" in damage.remedy
    warehouse.catalog_path.unlink()
    assert check_catalog(warehouse) is None  # missing: the next query builds it


def test_a_lock_file_deleted_under_its_holder_is_noticed(warehouse: Warehouse) -> None:
    with WarehouseLock(warehouse.lock_path):
        require_held_here(warehouse.lock_path)
        warehouse.lock_path.unlink()
        with pytest.raises(LockLostError, match="was removed while this run held it"):
            require_held_here(warehouse.lock_path)
        # Another writer now makes a new lock file and takes it.
        warehouse.lock_path.write_text('{"pid": 1, "command": "awh nightly", '
                                       '"started": "now", "host": "elsewhere"}')
        with pytest.raises(LockLostError, match="pid 1 on elsewhere"):
            require_held_here(warehouse.lock_path)


def test_the_errors_cross_a_process_pool_whole(tmp_path: Path) -> None:
    """An ingest worker's refused write or damaged read reaches the command line as raised
    (a process pool pickles the worker's exception)."""
    import pickle

    from warehouse.damage import Damage
    from warehouse.lake import WarehouseGoneError

    for error in (WriteFailedError(tmp_path / "a.parquet", OSError(errno.ENOSPC, "No space")),
                  DamagedFileError(Damage(tmp_path / "b.parquet", "cut short", "rerun it")),
                  WarehouseGoneError(tmp_path)):
        again = pickle.loads(pickle.dumps(error))
        assert type(again) is type(error) and str(again) == str(error)
        assert again.__dict__ == error.__dict__
