"""Atomic writes: a file or a whole directory appears complete or not at all (DESIGN §3).

A file is written under a temporary name in its own directory, flushed to disk and renamed over
the target. A directory (a partition) is built under the warehouse's staging area and swapped
into place. On Linux the swap is one ``renameat2(RENAME_EXCHANGE)`` call, so at every instant the
target path holds either the old or the new directory. Where that call is missing, the swap is
two renames with a journal written first, and :func:`recover_staging` finishes an interrupted swap
the next time someone takes the warehouse lock.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import errno
import json
import os
import shutil
import uuid
from collections.abc import Callable
from pathlib import Path

from warehouse.errors import WarehouseError

_AT_FDCWD = -100
_RENAME_EXCHANGE = 2


class AtomicWriteError(WarehouseError):
    def __init__(self, path: Path, reason: str) -> None:
        self.path = path
        self.reason = reason
        super().__init__(f"could not write {str(path)!r}: {reason}; nothing was changed there")


def fsync_directory(path: Path) -> None:
    """Flush a directory entry (a rename or a new file) to disk."""
    fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _temporary_sibling(path: Path) -> Path:
    return path.with_name(f".{path.name}.tmp-{uuid.uuid4().hex[:12]}")


def atomic_write_with(path: Path, write: Callable[[Path], None]) -> None:
    """Let ``write(tmp_path)`` produce a file (a Parquet writer, say), then move it to ``path``.

    The file is written under a hidden temporary name beside ``path``, fsynced and renamed over
    ``path``; if ``write`` fails the temporary file is removed and ``path`` is left as it was.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = _temporary_sibling(path)
    try:
        write(tmp)
        with open(tmp, "rb+") as handle:
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    fsync_directory(path.parent)


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    atomic_write_with(path, lambda tmp: tmp.write_bytes(data))


def _load_renameat2() -> Callable[..., int] | None:
    name = ctypes.util.find_library("c")
    if name is None:
        return None
    libc = ctypes.CDLL(name, use_errno=True)
    function = getattr(libc, "renameat2", None)
    if function is None:
        return None
    function.argtypes = [
        ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint,
    ]
    function.restype = ctypes.c_int
    return function


_renameat2 = _load_renameat2()


def exchange_paths(a: Path, b: Path) -> bool:
    """Swap two existing paths atomically; return False where the system cannot."""
    if _renameat2 is None:
        return False
    result = _renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE)
    if result == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):
        return False
    raise OSError(err, os.strerror(err), str(a))


class StagingArea:
    """A directory inside the warehouse where partitions are built before they are swapped in.

    It sits outside ``lake/`` so that no reader's glob ever sees a half-built partition, and on
    the same file system so that the swap is a rename.
    """

    def __init__(self, root: Path) -> None:
        self.root = root

    def new_directory(self, label: str) -> Path:
        """Return a fresh, empty directory to build one partition in."""
        path = self.root / f"{label}.{uuid.uuid4().hex[:12]}"
        path.mkdir(parents=True)
        return path

    def _journal_path(self, target: Path) -> Path:
        return self.root / f"swap-{uuid.uuid5(uuid.NAMESPACE_URL, str(target)).hex}.json"

    def install(self, staged: Path, target: Path) -> None:
        """Move the complete directory ``staged`` to ``target``, replacing what is there."""
        for child in staged.iterdir():
            with open(child, "rb") as handle:
                os.fsync(handle.fileno())
        fsync_directory(staged)
        target.parent.mkdir(parents=True, exist_ok=True)
        if not target.exists():
            os.rename(staged, target)
            fsync_directory(target.parent)
            return
        if exchange_paths(staged, target):
            # `staged` now holds the old partition.
            fsync_directory(target.parent)
            shutil.rmtree(staged)
            return
        self._install_by_two_renames(staged, target)

    def _install_by_two_renames(self, staged: Path, target: Path) -> None:
        old = self.root / f"old.{uuid.uuid4().hex[:12]}"
        journal = self._journal_path(target)
        atomic_write_bytes(
            journal,
            json.dumps({"target": str(target), "staged": str(staged), "old": str(old)}).encode(),
        )
        os.rename(target, old)
        os.rename(staged, target)
        fsync_directory(target.parent)
        journal.unlink()
        shutil.rmtree(old)

    def recover(self) -> list[Path]:
        """Finish swaps a crash interrupted and delete half-built partitions.

        Call only while holding the warehouse lock. Returns the targets that were repaired.
        """
        if not self.root.exists():
            return []
        repaired = []
        for journal in sorted(self.root.glob("swap-*.json")):
            plan = json.loads(journal.read_text())
            target, staged, old = Path(plan["target"]), Path(plan["staged"]), Path(plan["old"])
            if not target.exists():
                # The crash fell between the two renames: the staged copy is complete.
                os.rename(staged if staged.exists() else old, target)
                repaired.append(target)
            journal.unlink()
        for leftover in self.root.iterdir():
            if leftover.is_dir():
                shutil.rmtree(leftover)
            else:
                leftover.unlink()
        return repaired
