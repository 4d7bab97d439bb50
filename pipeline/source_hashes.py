"""Remembered source hashes, so that a night does not re-read every file left in the inbox.

Ingest skips a source already in ``raw_files`` by its SHA-256, which means reading every byte of
every source handed over, every night: with an inbox that keeps its files, the cost of a night
would grow with the history. Like git's index, this cache keeps each source's hash beside the
``stat`` of its files: path, size, modification and status-change times (ns), inode and device.
A source whose files all stat the same as when it was hashed keeps its hash; any other source is
hashed again. The status-change time cannot be set from user space (``touch``, ``cp -p`` and
``rsync -t`` set only the modification time), so a file rewritten in place with its old size
and modification time still misses the cache.

The key is taken before the hash is computed; a file that grows while it is hashed gets an entry
that pairs its old stat with a hash of neither content. That entry can never be hit again (the
file no longer stats that way), and the ingest stage, which finds the change when it stats the
source after reading it, drops it (:meth:`SourceHashes.forget`). Sources still in their quiet
period are not hashed at all.

The cache is an optimisation only: deleting it costs one full hashing pass, nothing else. It is
written atomically (``cache/source_hashes.parquet`` under the warehouse root) by the ingest
stage, which holds the warehouse lock.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from ingest.sources import Source
from warehouse.atomic import atomic_write_with
from warehouse.lake import Warehouse

SCHEMA = pa.schema([("path", pa.string()), ("stat_key", pa.string()), ("sha256", pa.string())])


def stat_key(source: Source) -> str:
    """A digest of the ``stat`` of every file of ``source`` (see the module docstring).

    Empty when a file cannot be stat'ed (gone since it was found): such a source is hashed,
    and fails there with the reason.
    """
    digest = hashlib.sha256()
    try:
        for path in source.files():
            st = path.stat()
            digest.update(f"{path}\0{st.st_size}\0{st.st_mtime_ns}\0{st.st_ctime_ns}\0"
                          f"{st.st_ino}\0{st.st_dev}\n".encode())
    except OSError:
        return ""
    return digest.hexdigest()


class SourceHashes:
    """The cache of one warehouse: path -> (stat key, SHA-256), one entry per source path."""

    def __init__(self, warehouse: Warehouse) -> None:
        self.path: Path = warehouse.root / "cache" / "source_hashes.parquet"
        self._known: dict[str, tuple[str, str]] = {}
        if self.path.is_file():
            table = pq.read_table(self.path, schema=SCHEMA)
            self._known = {path: (key, sha) for path, key, sha in zip(
                table["path"].to_pylist(), table["stat_key"].to_pylist(),
                table["sha256"].to_pylist(), strict=True)}
        self._changed = False

    def get(self, source: Source, key: str) -> str | None:
        """The remembered hash of ``source`` if its files still stat as ``key``."""
        entry = self._known.get(str(source.path))
        return entry[1] if key and entry is not None and entry[0] == key else None

    def put(self, source: Source, key: str, sha256: str) -> None:
        if key and self._known.get(str(source.path)) != (key, sha256):
            self._known[str(source.path)] = (key, sha256)
            self._changed = True

    def forget(self, source: Source) -> None:
        """Drop the entry of ``source``: it was hashed while its files changed."""
        if self._known.pop(str(source.path), None) is not None:
            self._changed = True

    def save(self) -> None:
        """Write the cache if it changed (the caller holds the warehouse lock)."""
        if not self._changed:
            return
        paths = sorted(self._known)
        table = pa.table({"path": paths,
                          "stat_key": [self._known[p][0] for p in paths],
                          "sha256": [self._known[p][1] for p in paths]}, schema=SCHEMA)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_with(self.path, lambda tmp: pq.write_table(table, tmp))
        self._changed = False
