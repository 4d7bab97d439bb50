"""A standalone Dask cluster on this machine, started with the ``dask`` command line as a real
cluster's machines start theirs: ``dask scheduler`` and, for each worker, ``dask worker
ADDRESS --nworkers 1 --nthreads 1`` in a working directory of its own (§12).

The benchmarks (:mod:`benchmarks.scale`) and the tests run the stages against it with
``--executor dask --scheduler ADDRESS``, the way a deployment does; what a LocalCluster shares
with the process that starts it (its imports, its working directory, its environment as
Python objects) a worker here has only as a machine of a cluster would: from its installed
packages and the file system.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import IO

from pipeline.executor import ExecutorError
from pipeline.signals import die_with_parent

START_TIMEOUT_S = 60.0
"""How long the scheduler and its workers may take to start (seconds): a worker spends a few
importing numpy, pandas and distributed, longer on a busy machine."""

STOP_TIMEOUT_S = 20.0
"""How long a process may take to stop after SIGTERM before it is killed (seconds)."""

DEATH_TIMEOUT_S = 60
"""A worker that has lost its scheduler for this long exits (seconds): none outlives a
scheduler killed before it could stop its workers."""


@contextmanager
def standalone_cluster(workers: int, directory: Path,
                       start_timeout_s: float = START_TIMEOUT_S) -> Iterator[str]:
    """Start a scheduler and ``workers`` single-threaded worker processes; yield the scheduler's
    address (``tcp://127.0.0.1:PORT``); stop them all on the way out, whatever happened.

    ``directory`` gets ``scheduler.json`` (the scheduler file), ``scheduler/`` and
    ``worker-K/`` (each process's working and local directory, with its log ``dask.log``).
    Every process dies with this one. Raises :class:`ExecutorError` when one exits or does not
    start within ``start_timeout_s``.
    """
    if workers < 0:
        raise ExecutorError(f"workers = {workers} must be >= 0")
    directory.mkdir(parents=True, exist_ok=True)
    scheduler_file = directory / "scheduler.json"
    scheduler_file.unlink(missing_ok=True)
    processes: list[_Process] = []
    try:
        # Port 0: the scheduler picks a free port and writes it to the scheduler file, so that
        # two clusters (two test runs) never race for one.
        processes.append(_Process.start(
            ["scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
             "--scheduler-file", str(scheduler_file)], directory / "scheduler"))
        deadline = time.monotonic() + start_timeout_s
        address = _scheduler_address(scheduler_file, processes, deadline)
        for k in range(workers):
            folder = directory / f"worker-{k}"
            processes.append(_Process.start(
                ["worker", address, "--nworkers", "1", "--nthreads", "1", "--name", f"worker-{k}",
                 "--host", "127.0.0.1", "--local-directory", str(folder), "--no-dashboard",
                 "--death-timeout", str(DEATH_TIMEOUT_S)], folder))
        _wait_for_workers(address, workers, processes, deadline)
        yield address
    finally:
        # Workers first, each by its nanny, which closes the worker it started; the scheduler
        # last, so that the workers leave it rather than wait out their death timeout.
        for process in reversed(processes):
            process.stop()


def dask_command() -> str:
    """The ``dask`` script of this environment (beside its Python), else the one on PATH."""
    beside = Path(sys.executable).with_name("dask")
    found = str(beside) if beside.is_file() else shutil.which("dask")
    if found is None:
        raise ExecutorError("no `dask` command: pip install 'activity-warehouse[dask]'")
    return found


class _Process:
    """One ``dask`` process, its working directory and its log."""

    def __init__(self, popen: subprocess.Popen[bytes], log_path: Path, log: IO[bytes]) -> None:
        self.popen = popen
        self.log_path = log_path
        self._log = log

    @classmethod
    def start(cls, arguments: list[str], folder: Path) -> _Process:
        folder.mkdir(parents=True, exist_ok=True)
        log_path = folder / "dask.log"
        log = log_path.open("wb")
        # Its own session: a Ctrl-C meant for this process does not reach the cluster, which
        # is stopped below, in order.
        popen = subprocess.Popen([dask_command(), *arguments], cwd=folder, stdout=log,
                                 stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                 start_new_session=True, preexec_fn=die_with_parent)
        return cls(popen, log_path, log)

    def check_running(self) -> None:
        if self.popen.poll() is not None:
            raise ExecutorError(f"`dask {self.popen.args[1]}` exited with "
                                f"{self.popen.returncode}: {self.log_tail()}")

    def log_tail(self, lines: int = 10) -> str:
        self._log.flush()
        text = self.log_path.read_text(errors="replace").splitlines()
        return "\n".join(text[-lines:])

    def stop(self) -> None:
        """SIGTERM (a nanny closes its worker, the scheduler its connections), then SIGKILL
        after :data:`STOP_TIMEOUT_S`; wait for it either way."""
        if self.popen.poll() is None:
            self.popen.terminate()
            try:
                self.popen.wait(STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait()
        self._log.close()


def _scheduler_address(scheduler_file: Path, processes: list[_Process], deadline: float) -> str:
    """The address the scheduler wrote to its file, once it has."""
    while time.monotonic() < deadline:
        processes[0].check_running()
        with suppress(FileNotFoundError, json.JSONDecodeError, KeyError):
            # Written while read: an unfinished file does not parse yet.
            return json.loads(scheduler_file.read_text())["address"]
        time.sleep(0.1)
    raise ExecutorError(f"the Dask scheduler did not start: {processes[0].log_tail()}")


def _wait_for_workers(address: str, workers: int, processes: list[_Process],
                      deadline: float) -> None:
    """Return once ``workers`` workers are registered with the scheduler at ``address``."""
    from distributed import Client

    with Client(address, timeout=max(deadline - time.monotonic(), 1.0)) as client:
        while len(client.nthreads()) < workers:
            for process in processes:
                process.check_running()
            if time.monotonic() > deadline:
                raise ExecutorError(f"{len(client.nthreads())} of {workers} Dask workers "
                                    f"started: {processes[-1].log_tail()}")
            time.sleep(0.1)
