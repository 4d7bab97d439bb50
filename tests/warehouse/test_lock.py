"""One writer at a time: a second process is refused at once, told who holds the lock."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from warehouse.lake import Warehouse
from warehouse.lock import WarehouseLock, WarehouseLockedError

from ..conftest import PROJECT_ROOT, run_awh

HOLDER = textwrap.dedent(
    """
    import sys
    from pathlib import Path
    from warehouse.lock import WarehouseLock

    with WarehouseLock(Path(sys.argv[1]), command="awh nightly --date 2026-12-07"):
        print("locked", flush=True)
        sys.stdin.readline()
    """
)


@pytest.fixture
def held_lock(warehouse: Warehouse):
    child = subprocess.Popen(
        [sys.executable, "-c", HOLDER, str(warehouse.lock_path)],
        cwd=PROJECT_ROOT, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
    )
    assert child.stdout.readline().strip() == "locked"
    yield child
    child.stdin.close()
    child.wait(timeout=30)


def test_second_process_is_refused_with_holder(warehouse: Warehouse, held_lock) -> None:
    with pytest.raises(WarehouseLockedError) as caught:
        WarehouseLock(warehouse.lock_path).acquire()
    holder = caught.value.holder
    assert holder is not None
    assert holder.pid == held_lock.pid
    assert holder.command == "awh nightly --date 2026-12-07"
    assert f"pid {held_lock.pid}" in str(caught.value)


def test_cli_writer_fails_at_once_with_one_line(warehouse: Warehouse, held_lock) -> None:
    result = run_awh("catalog", warehouse=warehouse.root)
    assert result.returncode == 1
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert f"pid {held_lock.pid}" in lines[0]
    assert "awh nightly --date 2026-12-07" in lines[0]
    assert "Traceback" not in result.stderr


def test_status_shows_the_holder(warehouse: Warehouse, held_lock) -> None:
    result = run_awh("status", warehouse=warehouse.root, check=True)
    assert f"locked by pid {held_lock.pid}" in result.stdout


def test_lock_is_free_after_holder_dies(warehouse: Warehouse) -> None:
    child = subprocess.Popen(
        [sys.executable, "-c", HOLDER, str(warehouse.lock_path)],
        cwd=PROJECT_ROOT, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
    )
    assert child.stdout.readline().strip() == "locked"
    child.kill()
    child.wait()
    with WarehouseLock(warehouse.lock_path) as lock:
        assert lock.held


def test_reacquire_after_release_in_same_process(warehouse: Warehouse) -> None:
    lock = WarehouseLock(warehouse.lock_path)
    lock.acquire()
    lock.release()
    lock.acquire()
    lock.release()
