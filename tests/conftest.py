"""Shared fixtures: a fresh warehouse, and running the real `awh` command line (as a console
script in a child process, or in this process for tests that run dozens of commands)."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pyarrow as pa
import pytest

from pipeline.config import Config
from pipeline.executor import SharedDask
from pipeline.workspace import init_warehouse
from warehouse.lake import Warehouse

PROJECT_ROOT = Path(__file__).resolve().parent.parent
SHARED = PROJECT_ROOT.parent / "shared"


# Folders whose conftest builds session-scoped data for several modules (simulated logs, a
# warehouse of two nights): under `pytest -n N --dist loadscope`, each runs in one worker, so
# that data is built once. Every other test file is a unit of its own, so that its
# module-scoped fixtures are built once.
_SHARED_FOLDERS = frozenset({"reports", "simulate", "transforms"})


def _worker_unit(nodeid: str) -> str:
    """The unit of tests that one xdist worker runs together: a shared folder or a file."""
    path = nodeid.split("::", 1)[0]
    parts = Path(path).parts
    folder = parts[1] if len(parts) > 2 and parts[0] == "tests" else ""
    return f"tests/{folder}" if folder in _SHARED_FOLDERS else path


@pytest.hookimpl(optionalhook=True)
def pytest_xdist_make_scheduler(config: pytest.Config, log: object) -> object | None:
    """``--dist loadscope`` by :func:`_worker_unit` (xdist's own loadgroup marks cannot set the
    node ids of pytest 9, so they would group nothing)."""
    if config.getvalue("dist") != "loadscope":
        return None
    from xdist.scheduler import LoadScopeScheduling

    class UnitScheduling(LoadScopeScheduling):
        def _split_scope(self, nodeid: str) -> str:
            return _worker_unit(nodeid)

    return UnitScheduling(config, log)


@pytest.fixture(scope="session", autouse=True)
def close_shared_dask() -> Iterator[None]:
    """Shut the shared Dask clients down while pytest still captures output: at exit, their
    shutdown logs to streams pytest has closed."""
    yield
    SharedDask.close_all()


@pytest.fixture
def warehouse(tmp_path: Path) -> Warehouse:
    """An initialised, empty warehouse with the default configuration."""
    return init_warehouse(tmp_path / "wh", Config()).warehouse


def run_awh(*args: str, warehouse: Path | None = None, check: bool = False,
            timeout: float = 300) -> subprocess.CompletedProcess[str]:
    """Run the installed `awh` entry point in a child process, as a user would."""
    env = dict(os.environ)
    env.pop("AWH_WAREHOUSE", None)
    command = [sys.executable, "-m", "pipeline.cli"]
    if warehouse is not None:
        command += ["--warehouse", str(warehouse)]
    result = subprocess.run(command + list(args), capture_output=True, text=True, env=env,
                            cwd=PROJECT_ROOT, timeout=timeout)
    if check and result.returncode != 0:
        raise AssertionError(f"awh {' '.join(args)} failed: {result.stderr}")
    return result


def invoke_awh(*args: str, warehouse: Path, check: bool = True):
    """The real `awh` command line in this process (click's runner); returns its result, whose
    ``output`` is what it printed. For tests that run dozens of commands: a child process each
    would spend most of the test importing."""
    from click.testing import CliRunner

    from pipeline.cli import cli

    result = CliRunner().invoke(cli, ["--warehouse", str(warehouse), *args],
                                catch_exceptions=False)
    if check and result.exit_code != 0:
        raise AssertionError(f"awh {' '.join(args)} failed: {result.output}")
    return result


def dead_letter_rows(file_id: str, n: int) -> pa.Table:
    """``n`` rows of the ``dead_letters`` table for source ``file_id``: a small per-source table
    for tests of the lake's per-source files."""
    return pa.table({"file_id": [file_id] * n, "topic": ["/t"] * n,
                     "log_time_ns": list(range(n)), "msgtype": ["m"] * n, "error": ["e"] * n})
