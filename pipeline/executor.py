"""Where per-source and per-document work runs: here, in a process pool, or on Dask (§12).

The stages hand an executor a top-level function and a list of inputs; the executor returns the
outputs in input order, whichever worker produced them, so the tables a stage writes do not
depend on the executor. Functions and inputs must be picklable.

- ``local`` with 1 worker: serial, in this process (no pickling, easiest to debug);
- ``local`` with N workers: a ``ProcessPoolExecutor`` of N spawned processes, started once and
  kept for the life of the process;
- ``dask``: a ``distributed`` client of the cluster at ``--scheduler ADDRESS`` (a standalone
  cluster started with ``dask scheduler`` and ``dask worker``: :mod:`pipeline.dask_cluster`),
  or of a ``LocalCluster`` of N single-threaded worker processes when no address is given; also
  kept for the life of the process.

A stage's items are often far smaller than what a task should hold (an observation encodes in
about 20 ms, a split recording ingests in as much): :func:`imap_batched` groups them into
tasks of about :data:`TASK_TARGET_S` seconds of estimated work, the same way on every
executor, and hands back one output per item, in input order.
"""

from __future__ import annotations

import atexit
import functools
import importlib
import itertools
import logging
import math
import multiprocessing
import os
import warnings
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from types import TracebackType
from typing import Any, ClassVar, Protocol

import numpy as np

from pipeline.errors import PipelineError
from pipeline.signals import quiet_worker

log = logging.getLogger(__name__)

EXECUTORS = ("local", "dask")

TASK_TARGET_S = 1.0
"""Estimated seconds of work a batched task holds (:func:`imap_batched`). A task costs the
executor a few milliseconds whatever it holds (pickling, a scheduler round trip), so a second of
work keeps that under 1%, while a night still makes hundreds of tasks to spread."""

BATCHES_PER_WORKER = 4
"""At least this many batches per worker, where there are items enough: the stage waits for the
last batch, and with several each a worker that finishes early takes another."""

WORKER_WAIT_S = 30.0
"""How long a Dask client waits for the scheduler to have a worker before giving up."""

STAGE_MODULES = ("pipeline.ingest_worker", "pipeline.transform")
"""The modules whose functions the stages send to workers."""


class ExecutorError(PipelineError):
    pass


@dataclass(frozen=True)
class ExecutorSpec:
    """Which executor a command asked for."""

    kind: str = "local"
    workers: int = 0  # 0: one per core
    scheduler: str | None = None

    def __post_init__(self) -> None:
        if self.kind not in EXECUTORS:
            raise ExecutorError(f"unknown executor {self.kind!r}; use local or dask")
        if self.workers < 0:
            raise ExecutorError(f"workers = {self.workers} must be >= 0")
        if self.scheduler and self.kind != "dask":
            raise ExecutorError("--scheduler needs --executor dask")

    @property
    def worker_count(self) -> int:
        return self.workers or os.cpu_count() or 1


class Executor(Protocol):
    def imap(self, function: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[Any]:
        """``function(item)`` for each item, yielded in input order."""
        ...

    def workers(self) -> int:
        """Worker processes (Dask: worker threads) the tasks are spread over now; 0 when they
        run in this process."""
        ...

    def close(self) -> None: ...

    def terminate(self) -> None:
        """End the work under way now: the command was interrupted."""
        ...


class SerialExecutor:
    """Runs everything in this process."""

    def imap(self, function: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[Any]:
        for item in items:
            yield function(item)

    def workers(self) -> int:
        return 0

    def close(self) -> None:
        pass

    def terminate(self) -> None:
        pass


class PoolExecutor:
    """A pool of worker processes, started on first use."""

    def __init__(self, workers: int) -> None:
        self._workers = workers
        self._pool: ProcessPoolExecutor | None = None

    def imap(self, function: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[Any]:
        if self._pool is None:
            # Spawned, not forked: a forked worker would inherit the warehouse lock and hold it
            # after a killed run, locking the warehouse until the orphan exits. Workers leave
            # stopping to this process and die with it (:func:`pipeline.signals.quiet_worker`).
            self._pool = ProcessPoolExecutor(max_workers=self._workers,
                                             mp_context=multiprocessing.get_context("spawn"),
                                             initializer=quiet_worker,
                                             initargs=(os.getpid(),))
        futures = [self._pool.submit(function, item) for item in items]
        for future in futures:
            yield future.result()

    def workers(self) -> int:
        return self._workers

    def terminate(self) -> None:
        """End the workers at once, whatever they run, and drop what waits (the next
        :meth:`imap` starts new workers). Their writes are atomic: one cut short leaves the
        file it was replacing as it was."""
        if self._pool is None:
            return
        pool, self._pool = self._pool, None
        # ProcessPoolExecutor has no public way to end running work before Python 3.14.
        for process in list(pool._processes.values()):
            process.kill()
        pool.shutdown(wait=True, cancel_futures=True)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None


class DaskExecutor:
    """A Dask ``distributed`` client: an existing scheduler, or a LocalCluster of processes.

    On a cluster of its own (``dask scheduler``, ``dask worker``) every worker must import the
    project (it is installed there, the same version), and see the warehouse and the logs at
    the paths this process sees them: ingest workers read the sources and write bronze files
    themselves.
    """

    def __init__(self, workers: int, scheduler: str | None,
                 worker_wait_s: float = WORKER_WAIT_S) -> None:
        try:
            from distributed import Client, LocalCluster
        except ImportError as err:
            raise ExecutorError("the dask executor needs the dask extra: pip install "
                                "'activity-warehouse[dask]'") from err
        self._cluster = None
        try:
            if scheduler:
                self._client = Client(scheduler, timeout=30)
            else:
                self._cluster = LocalCluster(n_workers=workers, threads_per_worker=1,
                                             processes=True, dashboard_address=":0")
                self._client = Client(self._cluster)
        except (OSError, TimeoutError) as err:
            raise ExecutorError(f"cannot reach the Dask scheduler {scheduler!r}: {err}; check "
                                "the address or leave --scheduler out for a local cluster") \
                from err
        try:
            self._check_workers(scheduler, worker_wait_s)
        except ExecutorError:
            self.close()
            raise
        log.info("dask executor: %s", self._client)

    def _check_workers(self, scheduler: str | None, wait_s: float) -> None:
        """Fail now, saying what to do, where the stage would otherwise hang (a scheduler
        without workers queues tasks for ever) or fail at its first task with an import error
        from a worker; import the stage modules on every worker meanwhile, which the first
        tasks would otherwise pay for."""
        where = scheduler or "of the local cluster"
        try:
            self._client.wait_for_workers(1, timeout=wait_s)
        except TimeoutError as err:
            hint = f"; start them with `dask worker {scheduler}`" if scheduler else ""
            raise ExecutorError(f"the Dask scheduler {where} has no workers after "
                                f"{wait_s:g} s{hint}") from err
        try:
            self._client.run(import_stages)
        except Exception as err:  # whatever the worker raised, unpickling or importing
            raise ExecutorError(f"a Dask worker of {where} cannot import the project ({err}); "
                                "install activity-warehouse (the same version) on every "
                                "worker") from err

    def imap(self, function: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[Any]:
        # Observations travel inside the task graph; distributed warns about graphs of a few
        # MiB, which is what a night's worth of frames is. Scattering would not help: each
        # input goes to exactly one task.
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="Sending large graph",
                                    category=UserWarning)
            futures = self._client.map(function, list(items), pure=False)
        for future in futures:
            yield future.result()

    def workers(self) -> int:
        return sum(self._client.nthreads().values())

    def close(self) -> None:
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()

    def terminate(self) -> None:
        # Released futures are cancelled by the scheduler; tasks already running on a worker
        # cannot be ended from here.
        pass


class ManagedExecutor:
    """An executor as a context manager that closes it."""

    def __init__(self, executor: Executor) -> None:
        self.executor = executor

    def __enter__(self) -> Executor:
        return self.executor

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if exc is not None and not isinstance(exc, Exception):
            # Ctrl-C or a stop signal (pipeline.signals), raised here or in the stage's own
            # code: the workers end now, while the stage still holds the lock, not at exit
            # after finishing everything queued.
            self.executor.terminate()
        self.executor.close()


class SharedPool:
    """A process pool kept for the life of this process, so that the stages of a night (and
    the nights of a backfill) do not each pay for starting worker processes."""

    _pools: ClassVar[dict[int, PoolExecutor]] = {}

    def __init__(self, workers: int) -> None:
        if workers not in self._pools:
            self._pools[workers] = PoolExecutor(workers)
            atexit.register(self._pools[workers].close)
        self._pool = self._pools[workers]

    def imap(self, function: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[Any]:
        return self._pool.imap(function, items)

    def workers(self) -> int:
        return self._pool.workers()

    def close(self) -> None:
        pass  # shut down at exit

    def terminate(self) -> None:
        self._pool.terminate()


class SharedDask:
    """A Dask client (and its LocalCluster) kept for the life of this process, like
    :class:`SharedPool`: a local cluster takes seconds to start."""

    _clients: ClassVar[dict[tuple[int, str | None], DaskExecutor]] = {}

    def __init__(self, workers: int, scheduler: str | None) -> None:
        key = (workers, scheduler)
        if key not in self._clients:
            self._clients[key] = DaskExecutor(workers, scheduler)
            atexit.register(self._clients[key].close)
        self._dask = self._clients[key]

    def imap(self, function: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[Any]:
        return self._dask.imap(function, items)

    def workers(self) -> int:
        return self._dask.workers()

    def close(self) -> None:
        pass  # closed at exit

    def terminate(self) -> None:
        self._dask.terminate()

    @classmethod
    def close_all(cls) -> None:
        """Close the shared clients now, not at exit (a test session ends before it exits)."""
        for executor in cls._clients.values():
            executor.close()
        cls._clients.clear()


def open_executor(spec: ExecutorSpec, tasks: int | None = None) -> ManagedExecutor:
    """The executor ``spec`` asks for; serial when there is one worker or at most one task."""
    if spec.kind == "dask":
        return ManagedExecutor(SharedDask(spec.worker_count, spec.scheduler))
    workers = spec.worker_count if tasks is None else min(spec.worker_count, tasks)
    if workers <= 1:
        return ManagedExecutor(SerialExecutor())
    return ManagedExecutor(SharedPool(workers))


def import_stages(*_: object) -> None:
    """Import the modules of :data:`STAGE_MODULES` here (on a worker: before its first task,
    which would otherwise spend a second importing numpy, pyarrow and the transforms)."""
    for name in STAGE_MODULES:
        importlib.import_module(name)


def batch_bounds(seconds: Sequence[float], workers: int, target_s: float = TASK_TARGET_S,
                 per_worker: int = BATCHES_PER_WORKER) -> list[tuple[int, int]]:
    """Contiguous ``(start, stop)`` runs of items, in order, that cover them all: the tasks.

    ``seconds`` is each item's estimated work in seconds (its shape: the items'). There are as
    many runs as it takes for each to hold about ``target_s``, but at least ``per_worker`` per
    worker (so that the workers stay busy to the end) and at most one per item; the work is
    shared out evenly: an item goes to the run its midpoint falls in, so a long item makes a
    run of its own.
    """
    n = len(seconds)
    if n == 0:
        return []
    cost = np.maximum(np.asarray(seconds, np.float64), 0.0)
    total = float(cost.sum())
    if total <= 0:
        cost, total = np.ones(n), float(n)
    count = min(n, max(workers * per_worker, math.ceil(total / target_s)))
    share = total / count
    midpoint = np.cumsum(cost) - cost / 2
    run_of = np.minimum((midpoint / share).astype(np.int64), count - 1)
    edges = [0, *(np.flatnonzero(np.diff(run_of)) + 1).tolist(), n]
    return list(itertools.pairwise(edges))


def run_batch(function: Callable[[Any], Any], items: Sequence[Any]) -> list[Any]:
    """``function(item)`` for each item of one batch, in order: one task's work."""
    return [function(item) for item in items]


def imap_batched(executor: Executor, function: Callable[[Any], Any], items: Sequence[Any],
                 seconds: Sequence[float]) -> Iterator[Any]:
    """``function(item)`` for each item, yielded in input order, run as tasks of several items.

    ``seconds``: each item's estimated work (see :func:`batch_bounds`); only how the items are
    grouped depends on it, never the outputs. Run in this process, items go one by one: there
    is no task to save. An item that raises fails its batch, and the stage with it, as it
    would alone.
    """
    if len(seconds) != len(items):
        raise ValueError(f"{len(seconds)} estimates for {len(items)} items")
    workers = executor.workers()
    if workers == 0:
        yield from executor.imap(function, items)
        return
    batches = [items[start:stop] for start, stop in batch_bounds(seconds, workers)]
    for outputs in executor.imap(functools.partial(run_batch, function), batches):
        yield from outputs
