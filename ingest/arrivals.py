"""When a source in the inbox is ready to read: the arrival rules (DESIGN §6).

Logs reach the inbox while they are still being recorded or copied. Three rules keep a half
written file out of the warehouse, each a pure decision over names or ``stat`` results:

- a *temporary name* (``x.mcap.part``, ``x.mcap.active``, rsync's ``.x.mcap.Ab12Cd``...) is a
  file or folder that its writer will rename when it is complete: never read;
- a *quiet period*: a source whose newest file changed less than ``quiet_period_s`` ago may
  still be growing, so it is left for a later run;
- a *stable read*: the files are stat'ed before they are hashed and again after they are read;
  a source whose stats moved in between was read while a copy resumed, and what was read is
  discarded.

A source left by these rules is *waiting*: not an error, it is looked at again on the next run.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

# Suffixes that downloaders, copiers and recorders give a file until it is complete.
TEMPORARY_SUFFIXES = (".part", ".tmp", ".active", ".crdownload", ".partial")
TEMPORARY_REASON = "temporary name, still being copied or written: left for a later run"
CHANGED_DURING_READ = "changed while it was read (a copy resumed?): left for a later run"


def is_temporary_name(name: str) -> bool:
    """Whether a file or folder name is one a writer uses until the content is complete.

    Names ending in one of :data:`TEMPORARY_SUFFIXES` (any case), and names starting with
    ``.`` (rsync writes ``.name.XXXXXX`` and renames it at the end; other tools hide files
    the same way while they work).
    """
    return name.startswith(".") or name.lower().endswith(TEMPORARY_SUFFIXES)


@dataclass(frozen=True, order=True)
class FileStat:
    """What a file's ``stat`` says about its content: where, how large, when last changed.

    Attributes
    ----------
    path : str
    size : int
        Bytes.
    mtime_ns : int
        Modification time, nanoseconds since the epoch.
    """

    path: str
    size: int
    mtime_ns: int


def stat_files(files: list[Path]) -> tuple[FileStat, ...]:
    """The :class:`FileStat` of each file, sorted by path; a file gone since it was listed
    is left out (so that its disappearance shows as a change)."""
    stats = []
    for path in files:
        try:
            st = os.stat(path)
        except OSError:
            continue
        stats.append(FileStat(str(path), st.st_size, st.st_mtime_ns))
    return tuple(sorted(stats))


def newest_change_ns(stats: tuple[FileStat, ...]) -> int | None:
    """The latest modification time among ``stats`` (ns), None for no files."""
    return max((s.mtime_ns for s in stats), default=None)


def quiet_wait_reason(stats: tuple[FileStat, ...], now_ns: int,
                      quiet_period_s: float) -> str | None:
    """Why a source must wait for its quiet period, or None when it is ready.

    Parameters
    ----------
    stats : tuple of FileStat
        The source's files.
    now_ns : int
        The current time, nanoseconds since the epoch.
    quiet_period_s : float
        Seconds a source's files must have been left unchanged; 0 reads everything now.

    A modification time in the future (a clock ahead of ours, or ``touch -d``) counts as a
    change that has not yet stopped: the source waits until that time plus the quiet period.
    """
    newest = newest_change_ns(stats)
    if quiet_period_s <= 0 or newest is None:
        return None
    age_s = (now_ns - newest) / 1e9
    if age_s >= quiet_period_s:
        return None
    when = f"changed {age_s:.0f} s ago" if age_s >= 0 else \
        f"has a modification time {-age_s:.0f} s in the future"
    return f"{when} (ingest.quiet_period_s = {quiet_period_s:g}): left for a later run"


def changed_during_read(before: tuple[FileStat, ...], after: tuple[FileStat, ...]) -> bool:
    """Whether a source's files moved between the stat before hashing and the one after
    reading: a size, a modification time, or the set of files differs."""
    return before != after
