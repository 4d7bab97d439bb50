"""Atomic writes: a file or a whole directory appears complete or not at all (DESIGN §3).

A file is written under a temporary name in its own directory, flushed to disk and renamed over
the target. A directory (a partition) is built under the warehouse's staging area and swapped
into place. On Linux the swap is one ``renameat2(RENAME_EXCHANGE)`` call, so at every instant the
target path holds either the old or the new directory. Where that call is missing, the swap is
two renames with a journal written first, and :meth:`StagingArea.recover` finishes an
interrupted swap the next time someone takes the warehouse lock.

What a swap replaces is not deleted at once but retired (:class:`RetiredFiles`): a reader may
still be on it, and it is deleted by a later writer once no query can still be running.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import errno
import json
import os
import shutil
import time
import uuid
from collections.abc import Callable
from pathlib import Path

_AT_FDCWD = -100
_RENAME_EXCHANGE = 2
RETIREMENT_GRACE_S = 3600.0
"""How long a replaced partition or removed source file is kept for the readers still on it."""


def fsync_directory(path: Path) -> None:
    """Flush a directory entry (a rename or a new file) to disk."""
    fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _temporary_sibling(path: Path) -> Path:
    return path.with_name(f".{path.name}.tmp-{uuid.uuid4().hex[:12]}")


def atomic_write_with(path: Path, write: Callable[[Path], None],
                      tmp_dir: Path | None = None) -> None:
    """Let ``write(tmp_path)`` produce a file (a Parquet writer, say), then move it to ``path``.

    The file is written under a hidden temporary name beside ``path`` (or in ``tmp_dir``, on
    the same file system), fsynced and renamed over ``path``; if ``write`` fails the temporary
    file is removed and ``path`` is left as it was.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = _temporary_sibling(path)
    if tmp_dir is not None:
        tmp_dir.mkdir(parents=True, exist_ok=True)
        tmp = tmp_dir / tmp.name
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


class RetiredFiles:
    """Replaced lake files and partitions, kept a while for the readers that may still use them.

    On a local file system a reader that has a file open reads on after the file is unlinked,
    but one that has listed it and not opened it yet (DuckDB opens a view's files as its scan
    reaches them) does not, nor does one on another machine of a network file system (NFS drops
    an unlinked file's handle). So a writer moves what it replaces here with one rename, which
    leaves an open handle valid everywhere, and a later writer deletes what is older than the
    grace period. Entries are named ``<retired at, ns>.<random>.<old name>``.
    """

    def __init__(self, root: Path, grace_s: float = RETIREMENT_GRACE_S) -> None:
        self.root = root
        self.grace_s = grace_s

    def new_path(self, name: str) -> Path:
        """A fresh path to move something called ``name`` to."""
        self.root.mkdir(parents=True, exist_ok=True)
        return self.root / f"{time.time_ns()}.{uuid.uuid4().hex[:8]}.{name}"

    def retire(self, path: Path, name: str) -> Path | None:
        """Move ``path`` (a file or a directory) here as ``name`` (what it was in the lake, say
        ``poses.date=2026-12-07``); None if it was already gone."""
        target = self.new_path(name)
        try:
            os.rename(path, target)
        except FileNotFoundError:
            return None
        return target

    def purge(self, now_ns: int | None = None) -> int:
        """Delete what was retired more than the grace period ago; return how many entries.

        Call only while holding the warehouse lock."""
        if not self.root.is_dir():
            return 0
        cutoff = (time.time_ns() if now_ns is None else now_ns) - int(self.grace_s * 1e9)
        purged = 0
        for entry in self.root.iterdir():
            stamp = entry.name.split(".", 1)[0]
            if stamp.isdigit() and int(stamp) >= cutoff:
                continue
            if entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry)
            else:
                entry.unlink()
            purged += 1
        return purged


class StagingArea:
    """A directory inside the warehouse where partitions are built before they are swapped in.

    It sits outside ``lake/`` so that no reader's glob ever sees a half-built partition, and on
    the same file system so that the swap is a rename.
    """

    def __init__(self, root: Path, retired: RetiredFiles) -> None:
        self.root = root
        self.retired = retired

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
            self.retired.retire(staged, lake_name(target))
            return
        self._install_by_two_renames(staged, target)

    def _install_by_two_renames(self, staged: Path, target: Path) -> None:
        old = self.retired.new_path(lake_name(target))
        journal = self._journal_path(target)
        atomic_write_bytes(
            journal,
            json.dumps({"target": str(target), "staged": str(staged), "old": str(old)}).encode(),
        )
        os.rename(target, old)
        os.rename(staged, target)
        fsync_directory(target.parent)
        journal.unlink()

    def recover(self) -> list[Path]:
        """Finish swaps a crash interrupted, delete half-built partitions, and purge what was
        retired long enough ago.

        Call only while holding the warehouse lock. Returns the targets that were repaired.
        """
        self.retired.purge()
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


def lake_name(path: Path) -> str:
    """``<table>.<partition>`` of a partition directory, ``<table>.<partition>.<file>`` of a
    file: what a retired entry is called after."""
    parts = path.parts[-3:] if path.suffix == ".parquet" else path.parts[-2:]
    return ".".join(parts)
