"""Atomic writes: a partition is always either the old one or the new one, whole."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from warehouse.atomic import RetiredFiles, StagingArea, atomic_write_bytes, exchange_paths
from warehouse.lake import Warehouse

from ..conftest import PROJECT_ROOT

ROWS = 400_000

# A writer that replaces one partition over and over, alternating two versions of it. Each
# version is one large file whose every row carries the version number, so a reader can tell a
# whole version from a mix.
WRITER = textwrap.dedent(
    """
    import sys
    import pyarrow as pa
    from warehouse.lake import Warehouse

    warehouse = Warehouse(sys.argv[1])
    rows = int(sys.argv[2])
    version = 1
    print("ready", flush=True)
    while True:
        version += 1
        table = pa.table({
            "doc_id": pa.array([f"doc-{version}"] * rows),
            "codeword_id": pa.array(range(rows), pa.int64()),
            "count": pa.array([version] * rows, pa.int32()),
        })
        warehouse.write_partition("codeword_counts", "2026-12-07", table)
    """
)


def _version_of(warehouse: Warehouse) -> int:
    table = warehouse.read_partition("codeword_counts", "2026-12-07")
    assert table.num_rows == ROWS, "the partition is not whole"
    versions = set(table.column("count").to_pylist())
    assert len(versions) == 1, f"the partition mixes versions {sorted(versions)}"
    assert table.column("codeword_id").to_pylist() == list(range(ROWS))
    return versions.pop()


def test_writer_killed_mid_replacement_leaves_a_whole_partition(warehouse: Warehouse) -> None:
    first = pa.table({
        "doc_id": pa.array(["doc-1"] * ROWS),
        "codeword_id": pa.array(range(ROWS), pa.int64()),
        "count": pa.array([1] * ROWS, pa.int32()),
    })
    warehouse.write_partition("codeword_counts", "2026-12-07", first)
    seen = set()
    for delay in (0.05, 0.2, 0.35, 0.5, 0.8, 1.1, 1.3, 1.7):
        child = subprocess.Popen(
            [sys.executable, "-c", WRITER, str(warehouse.root), str(ROWS)],
            cwd=PROJECT_ROOT, stdout=subprocess.PIPE, text=True,
        )
        assert child.stdout.readline().strip() == "ready"
        time.sleep(delay)
        child.send_signal(signal.SIGKILL)
        child.wait()
        seen.add(_version_of(warehouse))
        # Whatever the kill left in the staging area is cleaned by the next writer.
        warehouse.staging.recover()
        assert not any(warehouse.staging.root.iterdir())
    assert len(list(warehouse.partition_dir("codeword_counts", "2026-12-07").iterdir())) == 1
    print("versions seen after kills:", sorted(seen))


def test_atomic_write_bytes_replaces_whole_file(tmp_path: Path) -> None:
    target = tmp_path / "a" / "file.bin"
    atomic_write_bytes(target, b"old")
    atomic_write_bytes(target, b"new contents")
    assert target.read_bytes() == b"new contents"
    assert [p.name for p in target.parent.iterdir()] == ["file.bin"]


def test_failed_write_leaves_old_file(tmp_path: Path) -> None:
    from warehouse.atomic import atomic_write_with

    def crash_half_way(tmp: Path) -> None:
        tmp.write_bytes(b"half")
        raise RuntimeError("crash while writing")

    target = tmp_path / "file.bin"
    atomic_write_bytes(target, b"old")
    with pytest.raises(RuntimeError):
        atomic_write_with(target, crash_half_way)
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["file.bin"]


def test_exchange_swaps_directories(tmp_path: Path) -> None:
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    (a / "x").write_text("in a")
    (b / "y").write_text("in b")
    if not exchange_paths(a, b):
        pytest.skip("this system has no renameat2(RENAME_EXCHANGE)")
    assert (a / "y").read_text() == "in b"
    assert (b / "x").read_text() == "in a"


def test_recover_finishes_a_two_rename_swap_cut_between_renames(tmp_path: Path) -> None:
    # The state a crash leaves between the fallback's two renames: the journal is written, the
    # old partition has been moved aside, the staged one not yet moved in.
    staging = StagingArea(tmp_path / ".staging", RetiredFiles(tmp_path / ".retired"))
    target = tmp_path / "lake" / "t" / "date=2026-12-07"
    staged = staging.new_directory("t")
    pq.write_table(pa.table({"a": [2]}), staged / "part-0.parquet")
    old = staging.root / "old.1"
    old.mkdir()
    pq.write_table(pa.table({"a": [1]}), old / "part-0.parquet")
    journal = staging._journal_path(target)
    journal.write_text(json.dumps({"target": str(target), "staged": str(staged), "old": str(old)}))
    target.parent.mkdir(parents=True)

    assert staging.recover() == [target]
    assert pq.read_table(target / "part-0.parquet").column("a").to_pylist() == [2]
    assert list(staging.root.iterdir()) == []


def test_two_rename_fallback_installs_new_partition(tmp_path: Path, monkeypatch) -> None:
    import warehouse.atomic as atomic

    monkeypatch.setattr(atomic, "exchange_paths", lambda a, b: False)
    warehouse = Warehouse(tmp_path)
    for version in (1, 2):
        warehouse.write_partition("codeword_counts", "2026-12-07", pa.table({
            "doc_id": ["d"], "codeword_id": [version], "count": [version]}))
    table = warehouse.read_partition("codeword_counts", "2026-12-07")
    assert table.column("codeword_id").to_pylist() == [2]
    assert os.listdir(warehouse.staging.root) == []


def test_what_a_writer_replaces_is_retired_for_readers_then_purged(tmp_path: Path) -> None:
    """A partition swapped out and a removed source's file stay readable, by a handle opened
    before and at their retired path, until a writer purges them after the grace period."""
    warehouse = Warehouse(tmp_path)
    warehouse.write_partition("codeword_counts", "2026-12-07", pa.table({
        "doc_id": ["d"], "codeword_id": [1], "count": [1]}))
    old_handle = pq.ParquetFile(warehouse.partition_files("codeword_counts", "2026-12-07")[0])
    warehouse.write_partition("codeword_counts", "2026-12-07", pa.table({
        "doc_id": ["d"], "codeword_id": [2], "count": [2]}))
    warehouse.write_source("raw_files", "2026-12-07", "f1", _raw_file_row("f1"))
    assert warehouse.remove_source("f1") == 1
    assert warehouse.source_files("f1") == []

    retired = warehouse.staging.retired
    kept = sorted(p.name.split(".", 2)[2] for p in retired.root.iterdir())
    assert kept == ["codeword_counts.date=2026-12-07", "raw_files.date=2026-12-07.f1.parquet"]
    assert old_handle.read().column("codeword_id").to_pylist() == [1]
    [old_partition] = [p for p in retired.root.iterdir() if p.is_dir()]
    assert pq.read_table(old_partition / "part-0.parquet").column("count").to_pylist() == [1]

    warehouse.staging.recover()  # the next writer: within the grace period, nothing goes
    assert len(list(retired.root.iterdir())) == 2
    later = time.time_ns() + int((retired.grace_s + 1) * 1e9)
    assert retired.purge(now_ns=later) == 2
    assert list(retired.root.iterdir()) == []
    table = warehouse.read_partition("codeword_counts", "2026-12-07")
    assert table.column("codeword_id").to_pylist() == [2]


def _raw_file_row(file_id: str) -> pa.Table:
    from warehouse.tables import table_spec

    schema = table_spec("raw_files").schema
    row = {f.name: [None] for f in schema if f.name != "date"}
    row["file_id"] = [file_id]
    return pa.table(row, schema=pa.schema([f for f in schema if f.name != "date"]))


def test_a_source_file_writer_killed_part_way_leaves_nothing_in_the_lake(
        warehouse: Warehouse) -> None:
    """The temporary file of a per-source write lies in the staging area, which the next
    writer's recovery empties; nothing half-written stays in the lake, hidden or not."""
    dies_writing = textwrap.dedent("""
        import os, signal, sys
        import pyarrow.parquet as pq
        from tests.warehouse.test_atomic import _raw_file_row
        from warehouse.lake import Warehouse

        def half_then_killed(table, where, *args, **kwargs):
            with open(where, "wb") as half:
                half.write(b"PAR1 half a file")
            os.kill(os.getpid(), signal.SIGKILL)

        pq.write_table = half_then_killed
        Warehouse(sys.argv[1]).write_source("raw_files", "2026-12-07", "f1", _raw_file_row("f1"))
    """)
    child = subprocess.run([sys.executable, "-c", dies_writing, str(warehouse.root)],
                           cwd=PROJECT_ROOT, capture_output=True, text=True)
    assert child.returncode == -signal.SIGKILL
    partition = warehouse.partition_dir("raw_files", "2026-12-07")
    assert not partition.exists() or list(partition.iterdir()) == []
    assert any(warehouse.staging.root.iterdir())  # the half-written file
    warehouse.staging.recover()
    assert list(warehouse.staging.root.iterdir()) == []
