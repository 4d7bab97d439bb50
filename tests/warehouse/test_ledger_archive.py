"""The run ledger's months' files: older records folded, nothing lost or doubled."""

from __future__ import annotations

import datetime as dt
import shutil
from dataclasses import replace

import pyarrow.parquet as pq
import pytest

from warehouse.catalog import build_catalog, query
from warehouse.damage import ARCHIVE_REMEDY, DamagedFileError
from warehouse.lake import Warehouse
from warehouse.ledger import RunLedger
from warehouse.verify import check_ledger

MONTHS = ("2026-01", "2026-02", "2026-03")


def _runs(ledger: RunLedger, per_month: int = 30) -> None:
    """Two stages a night over three months (their start times set, as if run then), a failed
    one, and a run without a night."""
    record = ledger.start("transform")
    for k in range(3 * per_month):
        month, day = divmod(k, per_month)
        night = dt.date(2026, month + 1, day % 28 + 1)
        started = dt.datetime(2026, month + 1, day % 28 + 1, 3, 0, k % 60, tzinfo=dt.UTC)
        ns = int(started.timestamp() * 1e9)
        for n, stage in enumerate(("transform", "model")):
            run = replace(record, run_id=f"{started:%Y%m%dT%H%M%S}-{stage}-{k:08x}",
                          stage=stage, partition_date=night, started_ns=ns + n)
            ledger._write(run)
            ledger.finish(run, {"rows": k}, error="no documents" if k == 31 and n else None)
    (ledger.runs_dir / f"{record.run_id}.parquet").unlink()
    ledger.finish(ledger.start("objects_import"))  # started now: the newest


def _sql_runs(warehouse: Warehouse) -> list[dict]:
    build_catalog(warehouse)
    return query(warehouse, "SELECT * FROM runs ORDER BY started_ns, run_id").to_pylist()


def test_older_records_fold_into_months_and_read_as_before(warehouse: Warehouse) -> None:
    ledger = RunLedger(warehouse.runs_dir)
    _runs(ledger)
    before, sql_before = ledger.read(), _sql_runs(warehouse)
    assert len(sql_before) == before.num_rows == 2 * 90 + 1

    assert ledger.archive(keep=50) == before.num_rows - 50
    names = sorted(p.stem for p in warehouse.runs_dir.glob("*.parquet"))
    assert names == sorted(before["run_id"].to_pylist())[-50:]  # the newest kept
    assert sorted(p.stem for p in ledger.archive_dir.iterdir()) == list(MONTHS)
    for month in MONTHS:  # each run in its night's month (here, the month it started in)
        archived = pq.read_table(ledger.archive_dir / f"{month}.parquet")
        assert {r[:6] for r in archived["run_id"].to_pylist()} == {month.replace("-", "")}
    assert ledger.read().equals(before)
    assert _sql_runs(warehouse) == sql_before
    assert ledger.archive(keep=50) == 0  # nothing left to fold
    assert ledger.archive(keep=10) == 40 and ledger.read().equals(before)


def test_a_fold_stopped_half_way_reads_each_run_once(warehouse: Warehouse) -> None:
    """The month's file written, the folded records not yet deleted: both copies are there,
    and a record rewritten since (a run that ended after all) wins over its archived copy."""
    ledger = RunLedger(warehouse.runs_dir)
    _runs(ledger)
    singles = {p.name: p.read_bytes() for p in warehouse.runs_dir.glob("*.parquet")}
    before = ledger.read()
    ledger.archive(keep=20)
    for name, data in singles.items():  # as if the deletions never happened
        (warehouse.runs_dir / name).write_bytes(data)
    assert ledger.read().equals(before)
    assert _sql_runs(warehouse) == before.to_pylist()

    first = before.slice(0, 1).to_pylist()[0]
    path = warehouse.runs_dir / f"{first['run_id']}.parquet"
    table = pq.read_table(path)
    pq.write_table(table.set_column(table.schema.get_field_index("status"), "status",
                                    [["interrupted"]]), path)
    statuses = {r["run_id"]: r["status"] for r in ledger.read().to_pylist()}
    assert statuses[first["run_id"]] == "interrupted" and len(statuses) == before.num_rows
    assert {r["run_id"]: r["status"] for r in _sql_runs(warehouse)} == statuses
    # The next fold takes the rewritten copy into the month's file.
    ledger.archive(keep=20)
    assert {r["run_id"]: r["status"] for r in ledger.read().to_pylist()} == statuses
    assert not path.exists()


def test_a_damaged_record_is_left_for_check(warehouse: Warehouse, tmp_path) -> None:
    ledger = RunLedger(warehouse.runs_dir)
    run = ledger.finish(ledger.start("transform", dt.date(2026, 1, 2)))
    damaged = warehouse.runs_dir / f"{run.run_id}.parquet"
    shutil.copy(damaged, tmp_path / "whole.parquet")
    damaged.write_bytes(damaged.read_bytes()[:40])
    assert ledger.archive(keep=0) == 0
    assert damaged.read_bytes() != (tmp_path / "whole.parquet").read_bytes()
    assert not ledger.archive_dir.exists()


def test_a_damaged_months_file_is_named_with_what_to_do(warehouse: Warehouse) -> None:
    ledger = RunLedger(warehouse.runs_dir)
    _runs(ledger, per_month=3)
    ledger.archive(keep=2)
    month = ledger.archive_dir / f"{MONTHS[0]}.parquet"
    month.write_bytes(month.read_bytes()[:60])
    [damage] = check_ledger(warehouse).damage
    assert damage.path == month and damage.remedy == ARCHIVE_REMEDY
    with pytest.raises(DamagedFileError, match="month's older stage runs"):
        ledger.read()
