"""The remembered source hashes: kept while a source's files stat the same, dropped otherwise."""

from __future__ import annotations

import json
import os
from pathlib import Path

from ingest.sources import Source, SourceFormat
from pipeline.source_hashes import SourceHashes, stat_key
from warehouse.lake import Warehouse

from ..conftest import run_awh
from ..ingest import logs


def test_a_hash_is_kept_until_the_file_changes(tmp_path: Path, warehouse: Warehouse) -> None:
    path = tmp_path / "a.bin"
    path.write_bytes(b"x" * 100)
    source = Source(path, SourceFormat.MCAP)
    key = stat_key(source)
    cache = SourceHashes(warehouse)
    assert cache.get(source, key) is None
    cache.put(source, key, source.sha256())
    cache.save()
    reloaded = SourceHashes(warehouse)
    assert reloaded.get(source, stat_key(source)) == source.sha256()

    # Rewritten in place with the same size and its old modification time: still a miss,
    # because the status-change time moved.
    before = path.stat()
    path.write_bytes(b"y" * 100)
    os.utime(path, ns=(before.st_atime_ns, before.st_mtime_ns))
    assert path.stat().st_size == before.st_size
    assert reloaded.get(source, stat_key(source)) is None
    # A folder source stats each of its files; a vanished file gives no key and no hit.
    path.unlink()
    assert stat_key(source) == ""
    assert reloaded.get(source, "") is None


def test_ingest_rereads_a_changed_file_and_skips_an_unchanged_one(
        tmp_path: Path, warehouse: Warehouse) -> None:
    inbox = tmp_path / "inbox"
    inbox.mkdir()
    first = logs.write_mcap_ros2(inbox / "a.mcap")
    run_awh("ingest", str(inbox), "--quiet-period", "0", warehouse=warehouse.root, check=True)
    assert (warehouse.root / "cache" / "source_hashes.parquet").is_file()
    again = run_awh("ingest", str(inbox),
                    "--quiet-period", "0", warehouse=warehouse.root, check=True)
    assert "already ingested" in again.stdout

    # New content under the old name and modification time must be read as a new source.
    mtime = first.stat().st_mtime_ns
    logs.write_mcap_ros2(tmp_path / "other.mcap", chunk_size=100_000)
    (tmp_path / "other.mcap").replace(first)
    os.utime(first, ns=(mtime, mtime))
    changed = run_awh("ingest", str(inbox),
                      "--quiet-period", "0", warehouse=warehouse.root, check=True)
    assert "1 ok" in changed.stdout and "superseded" in changed.stdout
    # The new content at the old path replaced the old content's rows: one source remains.
    rows = json.loads(run_awh("sql", "SELECT count(DISTINCT sha256) AS n FROM raw_files",
                              "--format", "json", warehouse=warehouse.root, check=True).stdout)
    assert rows == [{"n": 1}]
