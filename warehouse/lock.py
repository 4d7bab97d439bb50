"""The single-writer lock of a warehouse (DESIGN §3).

An advisory ``flock`` on ``<root>/.lock``: the kernel drops it when the holder exits, however it
exits, so a crashed run never leaves a stale lock behind. The holder writes who it is (pid,
command, start time, host) into the file, and a second writer that cannot take the lock fails at
once with those facts in its message.
"""

from __future__ import annotations

import datetime as dt
import fcntl
import json
import os
import socket
import sys
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType

from warehouse.errors import WarehouseError


@dataclass(frozen=True)
class LockHolder:
    """Who holds a warehouse lock."""

    pid: int
    command: str
    started: str
    host: str

    @classmethod
    def current(cls, command: str | None = None) -> LockHolder:
        started = dt.datetime.now(dt.UTC).isoformat(timespec="seconds")
        return cls(os.getpid(), command or " ".join(sys.argv), started, socket.gethostname())


class WarehouseLockedError(WarehouseError):
    def __init__(self, path: Path, holder: LockHolder | None) -> None:
        self.path = path
        self.holder = holder
        if holder is None:
            who = "another process (it has not written its name yet)"
        else:
            who = f"pid {holder.pid} on {holder.host} (`{holder.command}`, since {holder.started})"
        super().__init__(
            f"warehouse {str(path.parent)!r} is locked by {who}; "
            "wait for that run to finish, or stop it, then try again"
        )


class LockLostError(WarehouseError):
    def __init__(self, path: Path, holder: LockHolder | None) -> None:
        self.path = path
        self.holder = holder
        now = ("nobody holds it now" if holder is None else
               f"pid {holder.pid} on {holder.host} (`{holder.command}`) holds it now")
        super().__init__(
            f"the lock file {str(path)!r} was removed while this run held it, so another run "
            f"could start writing beside it ({now}); this run stopped; once no other run is "
            "writing, check the warehouse with `awh check` and run the command again")


class WarehouseLock:
    """Exclusive, non-blocking lock of one warehouse; a context manager.

    Parameters
    ----------
    path : Path
        The lock file, ``<root>/.lock``.
    command : str, optional
        What the holder is doing, shown to whoever is refused; defaults to ``sys.argv``.
    """

    def __init__(self, path: Path, command: str | None = None) -> None:
        self.path = path
        self.command = command
        self._fd: int | None = None

    @property
    def held(self) -> bool:
        return self._fd is not None

    def acquire(self) -> LockHolder:
        """Take the lock or raise :class:`WarehouseLockedError` at once."""
        if self._fd is not None:
            raise WarehouseError(f"lock {str(self.path)!r} is already held by this process")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise WarehouseLockedError(self.path, read_holder(self.path)) from None
        holder = LockHolder.current(self.command)
        os.ftruncate(fd, 0)
        os.pwrite(fd, json.dumps(holder.__dict__).encode(), 0)
        os.fsync(fd)
        self._fd = fd
        return holder

    def release(self) -> None:
        if self._fd is None:
            return
        fd, self._fd = self._fd, None
        try:
            os.ftruncate(fd, 0)
            fcntl.flock(fd, fcntl.LOCK_UN)
        finally:
            os.close(fd)

    def __enter__(self) -> WarehouseLock:
        self.acquire()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.release()


def require_held_here(path: Path) -> None:
    """Raise :class:`LockLostError` unless this process holds the lock at ``path``.

    The lock is on the file, not on its name: once the file is deleted (or the warehouse
    with it), another writer creates a new one and takes that. Who holds the file now at the
    name says whether it is still this process's.
    """
    holder = read_holder(path)
    if holder is None or (holder.pid, holder.host) != (os.getpid(), socket.gethostname()):
        raise LockLostError(path, holder)


def read_holder(path: Path) -> LockHolder | None:
    """The holder written in a lock file, or None if it is empty or unreadable."""
    try:
        fields = json.loads(path.read_text() or "null")
        return LockHolder(**fields) if fields else None
    except (OSError, ValueError, TypeError):
        return None
