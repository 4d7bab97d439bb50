"""Writes the operating system refuses (a full disk, no permission), as errors that say what to do.

The writers of the warehouse write whole files under temporary names and rename them into place
(:mod:`warehouse.atomic`), so a refused write changes nothing already there; what a person
needs is the file it was for and the fix. :func:`reported_writes` turns the ``OSError`` of a
write into :class:`WriteFailedError` with both.
"""

from __future__ import annotations

import contextlib
import errno
from collections.abc import Iterator
from pathlib import Path

from warehouse.errors import WarehouseError

_FIXES = {
    errno.ENOSPC: "free some space on its disk",
    errno.EDQUOT: "free some space within this user's disk quota",
    errno.EACCES: "give this user permission to write there",
    errno.EPERM: "give this user permission to write there",
    errno.EROFS: "mount its file system read-write",
    errno.ENOENT: "check that the warehouse was not moved or deleted meanwhile",
}


class WriteFailedError(WarehouseError):
    """The operating system refused to write ``path``; ``errno`` says why."""

    def __init__(self, path: Path, error: OSError) -> None:
        self.path = path
        self.errno = error.errno
        self.reason = error.strerror or str(error) or type(error).__name__
        fix = _FIXES.get(error.errno, "fix that")
        super().__init__(f"could not write {str(path)!r}: {self.reason}; nothing there was "
                         f"changed; {fix}, then run the command again")

    def __reduce__(self) -> tuple[type, tuple[Path, OSError]]:
        # Whole across a process pool: a worker's refused write reaches the command line.
        return type(self), (self.path, OSError(self.errno, self.reason))


@contextlib.contextmanager
def reported_writes(path: Path) -> Iterator[None]:
    """Run a block that writes ``path``; an ``OSError`` in it becomes :class:`WriteFailedError`."""
    try:
        yield
    except OSError as err:
        raise WriteFailedError(path, err) from err
