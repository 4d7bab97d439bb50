"""Files that change while they are read: truncated or replaced by another process part-way.

A memory-mapped file that shrinks under its reader faults (SIGBUS) and kills the process, so the
readers run in a child process here: a signal death fails the test instead of the test run.
Each read must end as the whole old file (a file replaced by a rename) or as a damaged source
with one line that says what happened, keeping the messages before the cut.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.writer import CompressionType

import ingest.mcap_reader
from ingest.api import read_source
from ingest.log_readers import open_log
from ingest.results import IngestOptions
from ingest.sources import discover

from ..conftest import PROJECT_ROOT
from . import logs

# Run in a child: read a source's batches; after the first, truncate or replace its data file.
_CHILD = """
import json, os, shutil, sys
from pathlib import Path
import ingest.mcap_reader
from ingest.log_readers import open_log
from ingest.errors import DamagedSourceError
from ingest.sources import discover

path, data_file, change = Path(sys.argv[1]), Path(sys.argv[2]), sys.argv[3]
ingest.mcap_reader._BLOCK = 512  # small blocks: most of the file is read after the change
[source] = discover([path])
messages, error = 0, None
try:
    for k, batch in enumerate(open_log(source).batches()):
        messages += len(batch.log_times)
        if k == 0:
            if change == "truncate":
                os.truncate(data_file, data_file.stat().st_size * 2 // 5)
            else:
                other = data_file.with_name("other.tmp")
                other.write_bytes(b"\\0" * data_file.stat().st_size)
                os.replace(other, data_file)
except DamagedSourceError as err:
    error = err.reason
print(json.dumps({"messages": messages, "error": error}))
"""


def _write(kind: str, folder: Path) -> tuple[Path, Path]:
    """(source path, the file whose bytes change) of a small log of ``kind``."""
    if kind == "mcap-chunked":
        path = logs.write_mcap_ros2(folder / "log.mcap", chunk_size=2048)
        return path, path
    if kind == "mcap-unchunked":
        chunked = logs.write_mcap_ros2(folder / "chunked.mcap")
        path = logs.rewrite_mcap(chunked, folder / "log.mcap", use_chunking=False)
        chunked.unlink()
        return path, path
    if kind == "rosbag1":
        path = logs.write_rosbag1(folder / "log.bag")
        return path, path
    storage = kind.removeprefix("rosbag2-")
    path = logs.write_rosbag2(folder / "bag", storage=storage)
    [data_file] = [p for p in path.iterdir() if p.suffix in (".db3", ".mcap")]
    return path, data_file


def _messages_of(path: Path) -> int:
    [source] = discover([path])
    return sum(len(b.log_times) for b in open_log(source).batches())


KINDS = ["mcap-chunked", "mcap-unchunked", "rosbag1", "rosbag2-sqlite3", "rosbag2-mcap"]


@pytest.mark.parametrize("change", ["truncate", "replace"])
@pytest.mark.parametrize("kind", KINDS)
def test_a_file_changed_while_read_never_kills_the_reader(tmp_path: Path, kind: str,
                                                          change: str) -> None:
    path, data_file = _write(kind, tmp_path)
    whole = _messages_of(path)
    child = subprocess.run([sys.executable, "-c", _CHILD, str(path), str(data_file), change],
                           cwd=PROJECT_ROOT, capture_output=True, text=True, timeout=120,
                           env={**os.environ, "PYTHONPATH": str(PROJECT_ROOT)})
    assert child.returncode == 0, (child.returncode, child.stderr[-2000:])
    assert "Traceback" not in child.stderr
    outcome = json.loads(child.stdout)
    if change == "replace" or outcome["error"] is None:
        # A rename leaves the reader on the file it opened; a reader that had it all in memory
        # (rosbags reads a whole ROS 1 chunk at once) ends with every message too.
        assert (outcome["messages"], outcome["error"]) == (whole, None)
    else:
        assert 0 < outcome["messages"] < whole
        assert "\n" not in outcome["error"]
    if kind.startswith("mcap") and change == "truncate":
        assert "shrank" in outcome["error"] and "while it was read" in outcome["error"]


def _mcap_variants(folder: Path) -> list[Path]:
    chunked = logs.write_mcap_ros2(folder / "chunked.mcap", chunk_size=1500)
    return [chunked,
            logs.rewrite_mcap(chunked, folder / "unchunked.mcap", use_chunking=False),
            logs.rewrite_mcap(chunked, folder / "plain.mcap", chunk_size=3000,
                              compression=CompressionType.NONE)]


def test_the_block_size_does_not_change_what_is_read(tmp_path: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    """Records that straddle blocks, runs of messages cut by a block's end: the same tables."""
    for path in _mcap_variants(tmp_path):
        [source] = discover([path])
        whole = read_source(source, IngestOptions())
        for block in (64, 509, 4096):
            monkeypatch.setattr(ingest.mcap_reader, "_BLOCK", block)
            small = read_source(source, IngestOptions())
            assert (small.status, small.messages) == (whole.status, whole.messages)
            for name, table in whole.tables.items():
                if name == "raw_files":  # when it was read differs, nothing else may
                    table, small.tables[name] = (t.drop_columns(["ingested_at"]) for t in
                                                 (table, small.tables[name]))
                assert small.tables[name].equals(table), (path.name, block, name)
        monkeypatch.undo()
