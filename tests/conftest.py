"""Shared fixtures: a fresh warehouse, and running the real `awh` console script."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from pipeline.config import Config
from pipeline.executor import SharedDask
from pipeline.workspace import init_warehouse
from warehouse.lake import Warehouse

PROJECT_ROOT = Path(__file__).resolve().parent.parent
SHARED = PROJECT_ROOT.parent / "shared"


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
