"""The run ledger's months' files: old nights' records folded, nothing lost or doubled."""

from __future__ import annotations

import datetime as dt
import shutil

import pyarrow.parquet as pq

from warehouse.catalog import build_catalog, query
from warehouse.lake import Warehouse
from warehouse.ledger import KEEP_NIGHTS, RunLedger

TONIGHT = dt.date(2026, 3, 10)


def _nights_of_runs(ledger: RunLedger) -> None:
    """Two stages a night from January 20 to tonight, a failed one, and a run without a night."""
    night = dt.date(2026, 1, 20)
    while night <= TONIGHT:
        for stage in ("transform", "model"):
            run = ledger.start(stage, night, input_fingerprint=f"{stage}-{night}")
            ledger.finish(run, {"rows": night.day},
                          error="no documents" if night.day == 31 and stage == "model" else None)
        night += dt.timedelta(days=1)
    ledger.finish(ledger.start("objects_import"))


def _sql_runs(warehouse: Warehouse) -> list[dict]:
    build_catalog(warehouse)
    return query(warehouse, "SELECT * FROM runs ORDER BY started_ns, run_id").to_pylist()


def test_old_nights_fold_into_months_and_read_as_before(warehouse: Warehouse) -> None:
    ledger = RunLedger(warehouse.runs_dir)
    _nights_of_runs(ledger)
    before, sql_before = ledger.read(), _sql_runs(warehouse)
    assert len(sql_before) == before.num_rows == 2 * 50 + 1

    folded = ledger.archive(TONIGHT)
    oldest_kept = TONIGHT - dt.timedelta(days=KEEP_NIGHTS)
    kept = [r for r in before.to_pylist() if r["partition_date"] is None
            or r["partition_date"] >= oldest_kept]
    assert folded == before.num_rows - len(kept)  # the undated run started just now: kept
    assert sorted(p.name for p in ledger.archive_dir.iterdir()) == [
        "2026-01.parquet", "2026-02.parquet", "2026-03.parquet"]
    assert len(list(warehouse.runs_dir.glob("*.parquet"))) == len(kept)
    assert ledger.read().equals(before)
    assert _sql_runs(warehouse) == sql_before
    assert ledger.archive(TONIGHT) == 0  # nothing left to fold

    # A week later (by the clock), the undated run is folded too, into the month it started.
    later = ledger.archive(TONIGHT, now_ns=before["started_ns"][-1].as_py()
                           + (KEEP_NIGHTS + 1) * 86_400 * 10**9)
    assert later == 1 and ledger.read().equals(before)


def test_a_fold_stopped_half_way_reads_each_run_once(warehouse: Warehouse) -> None:
    """The month's file written, the folded records not yet deleted: both copies are there,
    and a record rewritten since (a run that ended after all) wins over its archived copy."""
    ledger = RunLedger(warehouse.runs_dir)
    _nights_of_runs(ledger)
    singles = {p.name: p.read_bytes() for p in warehouse.runs_dir.glob("*.parquet")}
    before = ledger.read()
    ledger.archive(TONIGHT)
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
    sql = {r["run_id"]: r["status"] for r in _sql_runs(warehouse)}
    assert sql == statuses
    # The next fold takes the rewritten copy into the month's file.
    ledger.archive(TONIGHT)
    assert {r["run_id"]: r["status"] for r in ledger.read().to_pylist()} == statuses
    assert not path.exists()


def test_a_damaged_record_is_left_for_check(warehouse: Warehouse, tmp_path) -> None:
    ledger = RunLedger(warehouse.runs_dir)
    run = ledger.finish(ledger.start("transform", dt.date(2026, 1, 2)))
    damaged = warehouse.runs_dir / f"{run.run_id}.parquet"
    shutil.copy(damaged, tmp_path / "whole.parquet")
    damaged.write_bytes(damaged.read_bytes()[:40])
    assert ledger.archive(TONIGHT) == 0
    assert damaged.read_bytes() != (tmp_path / "whole.parquet").read_bytes()
    assert not ledger.archive_dir.exists()
