"""A per-source table read whole through its cache always equals the lake's files."""

from __future__ import annotations

import pyarrow as pa

from warehouse.lake import Warehouse
from warehouse.table_cache import read_all

COLUMNS = ["file_id", "topic", "error"]


def _letter(file_id: str, error: str) -> pa.Table:
    return pa.table({"file_id": [file_id], "topic": ["/skeletons"], "log_time_ns": [1],
                     "msgtype": ["skeleton_tracker/msg/Skeleton"], "error": [error]})


def _from_lake(warehouse: Warehouse) -> list[dict]:
    parts = [warehouse.read_partition("dead_letters", d, COLUMNS)
             for d in warehouse.partitions("dead_letters")]
    return sorted(pa.concat_tables(parts).to_pylist(), key=lambda r: r["file_id"]) \
        if parts else []


def _cached(warehouse: Warehouse) -> list[dict]:
    return sorted(read_all(warehouse, "dead_letters", COLUMNS).to_pylist(),
                  key=lambda r: r["file_id"])


def test_cache_follows_new_rewritten_and_removed_files(warehouse: Warehouse) -> None:
    assert _cached(warehouse) == []
    for k, day in enumerate(("2026-12-07", "2026-12-08", "2026-12-09")):
        warehouse.write_source("dead_letters", day, f"f{k}", _letter(f"f{k}", "first"))
    assert _cached(warehouse) == _from_lake(warehouse)
    cache = warehouse.root / "cache" / "dead_letters.parquet"
    assert cache.is_file()
    # A source rewritten in place, one removed, one added: the cache notices each.
    warehouse.write_source("dead_letters", "2026-12-08", "f1", _letter("f1", "second, longer"))
    warehouse.remove_source("f0")
    warehouse.write_source("dead_letters", "2026-12-10", "f3", _letter("f3", "new"))
    assert _cached(warehouse) == _from_lake(warehouse)
    assert [r["error"] for r in _cached(warehouse)] == ["second, longer", "first", "new"]


def test_a_damaged_cache_is_rebuilt_from_the_lake(warehouse: Warehouse) -> None:
    warehouse.write_source("dead_letters", "2026-12-07", "f0", _letter("f0", "x"))
    assert _cached(warehouse) == _from_lake(warehouse)
    (warehouse.root / "cache" / "dead_letters.parquet").write_bytes(b"not parquet")
    assert _cached(warehouse) == _from_lake(warehouse)
