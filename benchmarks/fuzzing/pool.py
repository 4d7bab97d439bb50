"""Jobs run by number in worker processes, each under a time bound, a dead worker told apart.

``concurrent.futures.ProcessPoolExecutor`` cannot serve a fuzzer: a worker killed by a signal
breaks the whole pool without saying which input killed it, and a job past its time cannot be
stopped. Here every worker is a process of its own with a pipe: the parent hands it one number
at a time, so when a worker dies (a segfault, SIGBUS, an out-of-memory kill) or runs past
``timeout_s`` (killed then), the number it held is the input to blame, reported as a
:class:`Dead` and a fresh worker takes its place. Workers are started with ``spawn``: nothing
of the parent's state (threads, open files) leaks into them.

A job is made in each worker by ``make_job(*job_args)`` (both picklable) and called as
``job(index, note)``; ``note(text)`` records how far it got, which a :class:`Dead` repeats.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import resource
import signal
import time
import traceback
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from typing import Any

_START_TIMEOUT_S = 300.0  # a worker's imports and warm-up, on a loaded machine


@dataclass(frozen=True)
class Dead:
    """A job that did not come back.

    Attributes
    ----------
    index : int
    how : str
        ``crash`` (the worker died) or ``hang`` (killed after the time bound).
    detail : str
        The signal or exit code, or the time bound.
    note : str
        The job's last note before it died ("" if none).
    """

    index: int
    how: str
    detail: str
    note: str


class HarnessError(RuntimeError):
    """A job raised, or a worker could not start: a bug of the harness, not of what it runs."""


def _worker(conn: Connection, make_job: Callable[..., Callable], job_args: tuple,
            memory_bytes: int | None) -> None:
    if memory_bytes:
        # A corrupt length can ask for 2**63 bytes: fail that allocation (MemoryError), not
        # the machine.
        resource.setrlimit(resource.RLIMIT_AS, (memory_bytes, memory_bytes))
    try:
        job = make_job(*job_args)
    except Exception:
        conn.send(("error", None, traceback.format_exc()))
        return
    conn.send(("ready", None, None))
    while (index := conn.recv()) is not None:
        try:
            result = job(index, lambda text, i=index: conn.send(("note", i, text)))
        except Exception:
            conn.send(("error", index, traceback.format_exc()))
            return
        conn.send(("done", index, result))


class _Slot:
    """One worker process and the job it holds."""

    def __init__(self, context: Any, args: tuple) -> None:
        self.conn, child = context.Pipe()
        self.process = context.Process(target=_worker, args=(child, *args), daemon=True)
        self.process.start()
        child.close()
        self.ready = False
        self.index: int | None = None
        self.note = ""
        self.deadline = time.monotonic() + _START_TIMEOUT_S

    def give(self, index: int, timeout_s: float) -> None:
        self.conn.send(index)
        self.index, self.note = index, ""
        self.deadline = time.monotonic() + timeout_s

    def stop(self, kill: bool) -> None:
        if kill:
            self.process.kill()
        else:
            with contextlib.suppress(OSError):  # it died already
                self.conn.send(None)
        self.process.join(timeout=10)
        if self.process.is_alive():
            self.process.kill()
            self.process.join()
        self.conn.close()


def _how_it_ended(code: int | None) -> str:
    if code is not None and code < 0:
        return f"killed by {signal.Signals(-code).name}"
    return f"exited with code {code}"


def run_pool(indices: Iterable[int], make_job: Callable[..., Callable], job_args: tuple,
             workers: int, timeout_s: float,
             memory_bytes: int | None = 12 << 30) -> Iterator[tuple[int, Any]]:
    """Run ``job(index)`` for every index, ``workers`` at a time; (index, result or Dead) in
    the order they finish.

    Parameters
    ----------
    indices : iterable of int
    make_job, job_args
        ``make_job(*job_args)`` builds a worker's job.
    workers : int
    timeout_s : float
        Seconds one job may take, wall clock, measured by the parent.
    memory_bytes : int, optional
        Address-space limit of each worker: above what a corrupt 32-bit length can ask for
        (which overcommitted memory grants in production too), below a corrupt 64-bit one.
    """
    context = multiprocessing.get_context("spawn")
    queue = deque(indices)
    args = (make_job, job_args, memory_bytes)
    slots = [_Slot(context, args) for _ in range(max(1, min(workers, len(queue))))]
    try:
        while queue or any(s.index is not None for s in slots):
            for slot in slots:
                if slot.ready and slot.index is None and queue:
                    slot.give(queue.popleft(), timeout_s)
            busy = [s for s in slots if s.index is not None or not s.ready]
            wait([s.conn for s in busy] + [s.process.sentinel for s in busy],
                 timeout=max(0.0, min(s.deadline for s in busy) - time.monotonic()))
            for slot in busy:
                yield from _drain(slot)
                alive = slot.process.is_alive()  # once: the worker may die at any moment
                dead = None
                if alive and time.monotonic() > slot.deadline:
                    if slot.index is None:
                        raise HarnessError("a worker did not start in time")
                    dead = Dead(slot.index, "hang", f"over {timeout_s:g} s", slot.note)
                    slot.process.kill()
                    slot.process.join()
                elif not alive:
                    slot.process.join()
                    yield from _drain(slot)  # what it sent just before it ended
                    if slot.index is not None:
                        dead = Dead(slot.index, "crash", _how_it_ended(slot.process.exitcode),
                                    slot.note)
                    elif not slot.ready:
                        raise HarnessError("a worker died while starting "
                                           f"({_how_it_ended(slot.process.exitcode)})")
                if dead is not None:
                    slot.index = None
                    yield dead.index, dead
                if dead is not None or not alive:
                    slot.stop(kill=True)
                    slots.remove(slot)
                    if queue:
                        slots.append(_Slot(context, args))
    finally:
        for slot in slots:
            slot.stop(kill=False)


def _drain(slot: _Slot) -> Iterator[tuple[int, Any]]:
    """Take in what ``slot``'s worker has sent; yield (index, result) of each job done."""
    try:
        while slot.conn.poll():
            kind, index, payload = slot.conn.recv()
            if kind == "ready":
                slot.ready = True
            elif kind == "note":
                slot.note = payload
            elif kind == "done":
                slot.index = None
                yield index, payload
            else:
                raise HarnessError(f"job {index} raised:\n{payload}")
    except (EOFError, OSError):
        pass  # the worker is gone: the caller sees it from the process
