"""Faults met by whole commands: a full disk, a refused write, a warehouse or lock file deleted
under a run, damaged snapshots and lake files, a garbage catalog.

Each fault ends in one line on stderr that names the file and what to do (no traceback),
leaves what was there before as it was, and a rerun once the fault is gone ends as a clean run.
The disk faults are injected as the ``OSError`` the operating system would raise, by a wrapper
that patches ``pyarrow.parquet.write_table`` and then runs the real command line (as root, no
full disk or read-only directory can be made here).
"""

from __future__ import annotations

import errno
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from warehouse.lake import Warehouse

from ..conftest import PROJECT_ROOT, run_awh
from .conftest import day, night_bytes, nightly

D0, D1, D2 = (day(k) for k in range(3))

# Runs the real command line with every Parquet write to a path containing NEEDLE refused
# with the OSError of ERRNO (argv: ERRNO NEEDLE awh-args...).
REFUSED_WRITES = """
import errno, os, sys
import pyarrow.parquet as pq

code, needle = getattr(errno, sys.argv[1]), sys.argv[2]
write_table = pq.write_table

def refused(table, where, *args, **kwargs):
    if needle in str(where):
        raise OSError(code, os.strerror(code))
    return write_table(table, where, *args, **kwargs)

pq.write_table = refused
from pipeline.cli import main
sys.exit(main(sys.argv[3:]))
"""

# Runs the real command line and, at the first partition write of TABLE, deletes WHAT
# ("root": the warehouse; "lock": its lock file) before the write goes on.
DELETED_UNDER_THE_RUN = """
import shutil, sys
from warehouse.lake import Warehouse

what, table = sys.argv[1], sys.argv[2]
write_partition = Warehouse.write_partition

def deleting(self, name, date, data):
    if name == table:
        if what == "root" and self.root.exists():
            shutil.rmtree(self.root)
        if what == "lock":
            self.lock_path.unlink(missing_ok=True)
    return write_partition(self, name, date, data)

Warehouse.write_partition = deleting
from pipeline.cli import main
sys.exit(main(sys.argv[3:]))
"""


def _run_with(script: str, *args: str, warehouse: Path) -> subprocess.CompletedProcess[str]:
    """``script`` (a wrapper above) with its two arguments, then the ``awh`` arguments."""
    env = {k: v for k, v in os.environ.items() if k != "AWH_WAREHOUSE"}
    command = [sys.executable, "-c", script, *args[:2], "--warehouse", str(warehouse), *args[2:]]
    return subprocess.run(command, capture_output=True, text=True, env=env, cwd=PROJECT_ROOT,
                          timeout=300)


def _error_line(result: subprocess.CompletedProcess[str]) -> str:
    """The one error line of a failed command (progress lines may come before it)."""
    assert result.returncode == 1, result.stderr
    assert "Traceback" not in result.stderr
    lines = [line for line in result.stderr.splitlines() if line.startswith("awh:")]
    assert len(lines) == 1, result.stderr
    assert "internal error" not in lines[0]
    return lines[0]


def _lake_bytes(wh: Warehouse) -> dict[str, bytes]:
    return {str(p.relative_to(wh.root)): p.read_bytes()
            for p in sorted(wh.lake_dir.glob("*/date=*/*.parquet"))}


def _copy(wh: Warehouse, tmp_path: Path) -> Warehouse:
    shutil.copytree(wh.root, tmp_path / "wh", symlinks=True)
    return Warehouse(tmp_path / "wh")


@pytest.mark.parametrize(("code", "table", "said"), [
    ("ENOSPC", "qsr_intervals", "free some space on its disk"),
    ("EACCES", "activities", "give this user permission to write there"),
])
def test_a_refused_partition_write_stops_the_night_and_a_rerun_ends_clean(
        history, logs, tmp_path: Path, code: str, table: str, said: str) -> None:
    wh = _copy(history["night0"], tmp_path)
    before = _lake_bytes(wh)
    result = _run_with(REFUSED_WRITES, code, f"{table}.date=", "nightly", "--date", D1,
                       "--inbox", str(logs), "--workers", "1", warehouse=wh.root)
    line = _error_line(result)
    assert f"{wh.root}/lake/{table}/date={D1}/part-0.parquet" in line
    assert os.strerror(getattr(errno, code)) in line and said in line
    assert f"awh nightly --date {D1}" in line
    after = _lake_bytes(wh)
    assert {path: after[path] for path in before} == before
    assert not wh.partition_files(table, D1)
    assert list(wh.staging.root.iterdir()) == []  # the refused write left nothing staged

    nightly(wh, D1, logs)
    assert night_bytes(wh, D1) == night_bytes(history["clean"], D1)
    assert list(wh.staging.root.iterdir()) == []


def test_a_disk_that_refuses_every_write_names_the_first_file(history, tmp_path: Path) -> None:
    """A full disk refuses the run's ledger record first: nothing is written at all."""
    wh = _copy(history["night0"], tmp_path)
    before = _lake_bytes(wh)
    result = _run_with(REFUSED_WRITES, "ENOSPC", "", "transform", "--date", D1,
                       "--workers", "1", warehouse=wh.root)
    line = _error_line(result)
    assert f"could not write '{wh.runs_dir}/" in line and "No space left on device" in line
    assert _lake_bytes(wh) == before


def test_a_warehouse_deleted_before_or_during_a_run(history, logs, tmp_path: Path) -> None:
    wh = _copy(history["night0"], tmp_path)
    result = _run_with(DELETED_UNDER_THE_RUN, "root", "observations", "transform", "--date", D1,
                       "--workers", "1", warehouse=wh.root)
    line = _error_line(result)
    assert f"the warehouse '{wh.root}' was removed or moved while this run was writing" in line
    assert not wh.root.exists()  # not made again, half, by the writes after the deletion

    result = run_awh("nightly", "--date", D1, "--inbox", str(logs), warehouse=wh.root)
    assert f"'{wh.root}' is not a warehouse" in _error_line(result)
    assert "awh --warehouse" in result.stderr and "init" in result.stderr


def test_a_lock_file_deleted_before_or_during_a_run(history, logs, tmp_path: Path) -> None:
    wh = _copy(history["night0"], tmp_path)
    wh.lock_path.unlink()
    run_awh("catalog", warehouse=wh.root, check=True)  # before a run: made again, and taken
    assert wh.lock_path.is_file()

    result = _run_with(DELETED_UNDER_THE_RUN, "lock", "observations", "nightly", "--date", D1,
                       "--inbox", str(logs), "--workers", "1", warehouse=wh.root)
    line = _error_line(result)
    assert f"night {D1} stopped in transform" in line
    assert f"the lock file '{wh.lock_path}' was removed while this run held it" in line
    assert "awh check" in line

    nightly(wh, D1, logs)
    assert night_bytes(wh, D1) == night_bytes(history["clean"], D1)


def _cut_short(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _scribble(path: Path) -> None:
    """Overwrite bytes in the middle, keeping the size (a bad sector, a stray write)."""
    data = bytearray(path.read_bytes())
    middle = len(data) // 2
    data[middle: middle + 64] = bytes(64)
    path.write_bytes(bytes(data))


def test_a_truncated_snapshot_fails_the_next_night_until_its_night_is_rerun(
        history, logs, tmp_path: Path) -> None:
    wh = _copy(history["night1"], tmp_path)
    snapshot = wh.models_dir / "vb" / f"date={D1}" / "state.npz"
    _cut_short(snapshot)
    result = run_awh("nightly", "--date", D2, "--inbox", str(logs), "--workers", "1",
                     warehouse=wh.root)
    line = _error_line(result)
    assert f"night {D2} stopped in model: '{snapshot}' is damaged" in line
    assert f"rerun the night that wrote it, `awh nightly --date {D1}`" in line
    check = run_awh("check", warehouse=wh.root)
    assert check.returncode == 1
    assert f"{snapshot}: not a readable .npz file" in check.stdout
    assert "checked " in check.stdout and ": 1 damaged" in check.stdout
    assert str(snapshot) in run_awh("status", warehouse=wh.root, check=True).stdout

    nightly(wh, D1, logs)
    nightly(wh, D2, logs)
    assert night_bytes(wh, D2) == night_bytes(history["clean"], D2)
    assert run_awh("check", warehouse=wh.root).returncode == 0


def test_a_corrupt_snapshot_is_named_by_the_night_and_by_check(history, logs,
                                                               tmp_path: Path) -> None:
    wh = _copy(history["night1"], tmp_path)
    snapshot = wh.models_dir / "vb" / f"date={D1}" / "state.npz"
    _scribble(snapshot)
    result = run_awh("nightly", "--date", D2, "--inbox", str(logs), "--workers", "1",
                     warehouse=wh.root)
    line = _error_line(result)
    assert f"'{snapshot}' is damaged" in line and f"awh nightly --date {D1}" in line
    check = run_awh("check", warehouse=wh.root)
    assert check.returncode == 1 and f"{snapshot}: " in check.stdout


def test_a_truncated_lake_file_is_flagged_and_rewritten_by_its_night(history, logs,
                                                                     tmp_path: Path) -> None:
    wh = _copy(history["night1"], tmp_path)
    [damaged] = wh.partition_files("qsr_intervals", D1)
    _cut_short(damaged)
    advice = f"rerun `awh nightly --date {D1}` to rewrite it"

    status = run_awh("status", warehouse=wh.root, check=True).stdout
    assert "damaged: 1 file" in status
    assert f"  {damaged}: cut short or overwritten" in status and advice in status
    check = run_awh("check", warehouse=wh.root)
    assert check.returncode == 1
    assert check.stdout.splitlines()[0].startswith(f"{damaged}: cut short")
    assert advice in check.stdout and ": 1 damaged" in check.stdout
    assert "1 damaged file (listed above)" in _error_line(check)
    query = run_awh("sql", "SELECT count(*) AS n FROM qsr_intervals", warehouse=wh.root)
    assert str(damaged) in _error_line(query)

    nightly(wh, D1, logs)
    assert night_bytes(wh, D1) == night_bytes(history["night1"], D1)
    check = run_awh("check", warehouse=wh.root)
    assert check.returncode == 0 and ": 0 damaged" in check.stdout
    assert "damaged" not in run_awh("status", warehouse=wh.root, check=True).stdout


def test_a_garbage_catalog_is_flagged_and_rebuilt(history, tmp_path: Path) -> None:
    wh = _copy(history["night1"], tmp_path)
    wh.catalog_path.write_bytes(b"not a duckdb file at all" * 100)
    check = run_awh("check", warehouse=wh.root)
    assert check.returncode == 1
    assert f"{wh.catalog_path}: DuckDB cannot open it" in check.stdout
    assert "`awh catalog`" in check.stdout
    rows = run_awh("sql", "SELECT count(*) AS n FROM activities", "--format", "csv",
                   warehouse=wh.root, check=True).stdout.split()
    assert int(rows[-1]) > 0
    assert run_awh("check", warehouse=wh.root).returncode == 0
