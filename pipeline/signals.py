"""SIGTERM and SIGHUP as a clean stop, and worker processes that leave stopping to their parent.

Python's default SIGTERM ends a process at once: no ``finally`` block runs, so a stage's ledger
row stays ``running`` and its pool workers are left behind. While :func:`stop_on_signals` is
active, SIGTERM and SIGHUP raise :class:`Stopped` instead, which unwinds like
``KeyboardInterrupt``: the stage's row ends ``interrupted``, the pool is stopped, the lock is
released, and the command line prints one line saying where the stop fell and how to resume.

Pool workers (:func:`quiet_worker`) ignore those signals and Ctrl-C, which a terminal or a
service manager sends to the whole process group: their parent stops them, and a worker whose
parent was killed (SIGKILL, which nothing can catch) dies with it instead of writing on after the
parent's lock is gone.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import datetime as dt
import os
import signal
import sys
import threading
from collections.abc import Iterator
from types import FrameType

STOP_SIGNALS = (signal.SIGTERM, signal.SIGHUP)
"""Signals that stop a command cleanly; SIGINT stays Python's ``KeyboardInterrupt``."""

_PR_SET_PDEATHSIG = 1


class Stopped(BaseException):
    """A stop signal arrived; raised in the main thread wherever it was.

    A ``BaseException``, like ``KeyboardInterrupt``, so that no ``except Exception`` takes it
    for an error of the work it interrupted. The layers it passes through say where it fell.

    Attributes
    ----------
    signum : int
        The signal.
    stage, partition_date : str and datetime.date, or None
        The stage that was running (:func:`pipeline.workspace.stage_run`) and its date.
    night : datetime.date or None
        The night that was running (:func:`pipeline.nightly.run_night`).
    resume : str or None
        The command that resumes the interrupted work; None: run the same command again.
    """

    def __init__(self, signum: int) -> None:
        self.signum = signum
        self.stage: str | None = None
        self.partition_date: dt.date | None = None
        self.night: dt.date | None = None
        self.resume: str | None = None
        super().__init__(f"stopped by {self.signal_name}")

    @property
    def signal_name(self) -> str:
        return signal.Signals(self.signum).name

    @property
    def exit_status(self) -> int:
        """128 + the signal number, as a shell reports a process the signal ended."""
        return 128 + self.signum

    def in_stage(self, stage: str, partition_date: dt.date | None) -> None:
        """Record the stage the stop fell in; the innermost stage is the one that counts."""
        if self.stage is None:
            self.stage, self.partition_date = stage, partition_date

    def message(self, command: str) -> str:
        """One line: what stopped, where, and what to do; ``command`` is the one that ran."""
        where = ""
        if self.stage is not None:
            where = f" in stage {self.stage}"
            if self.night is not None:
                where += f" of night {self.night}"
            elif self.partition_date is not None:
                where += f" of {self.partition_date}"
        elif self.night is not None:
            where = f" in night {self.night}"
        return f"{self}{where}; run `{self.resume or command}` again"


def _raise_stopped(signum: int, _frame: FrameType | None) -> None:
    # A second signal must not cut the cleanup of the first short: ignore the rest (SIGKILL
    # remains for a cleanup that hangs).
    for other in STOP_SIGNALS:
        signal.signal(other, signal.SIG_IGN)
    raise Stopped(signum)


@contextlib.contextmanager
def stop_on_signals() -> Iterator[None]:
    """Turn SIGTERM and SIGHUP into :class:`Stopped` while the block runs (main thread only).

    A signal that was ignored when the process started (``nohup``) stays ignored; the previous
    handlers come back afterwards, so that a signal during interpreter exit does not raise into
    ``atexit`` functions.
    """
    if threading.current_thread() is not threading.main_thread():
        yield  # Python delivers signals to the main thread only
        return
    previous = {}
    for signum in STOP_SIGNALS:
        if signal.getsignal(signum) is signal.SIG_DFL:
            previous[signum] = signal.signal(signum, _raise_stopped)
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def die_with_parent() -> None:
    """Ask Linux to SIGKILL this process when its parent dies (elsewhere, do nothing)."""
    if not sys.platform.startswith("linux"):
        return
    name = ctypes.util.find_library("c")
    if name is None:
        return
    libc = ctypes.CDLL(name, use_errno=True)
    libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)


def quiet_worker(parent_pid: int) -> None:
    """Initializer of a pool worker: its parent alone stops it.

    Ctrl-C, SIGTERM and SIGHUP sent to the process group are ignored (the parent, stopping,
    ends its workers, and a worker would only print a traceback); the worker dies with its
    parent, so that a killed parent leaves no worker writing to the warehouse.
    """
    for signum in (signal.SIGINT, *STOP_SIGNALS):
        signal.signal(signum, signal.SIG_IGN)
    die_with_parent()
    if os.getppid() != parent_pid:
        # The parent died before the request above was made.
        os._exit(1)
