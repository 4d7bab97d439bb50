"""The Parquet schemas in each partition of the lake, each partition's footers read once.

The catalog needs to know whether the files of a table all share one schema: only if they do
not (files written before a column was added) must its view read them by name, at a cost that
grows with the number of files. Listing and reading every file at every catalog build would grow
the same way, so the schemas are kept in ``cache/catalog_partitions.parquet``, one row per
partition directory, keyed by the directory's modification time and inode. Adding, replacing or
removing a file in a partition (a rename into it, or a swap of the whole directory) changes that
key, so only the partitions written since the last build are listed and read. The cache is
derived data, replaced atomically: deleting it costs one read of every footer.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass, field
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from warehouse.atomic import atomic_write_with
from warehouse.damage import DamagedFileError, read_footer
from warehouse.lake import Warehouse, parse_partition_name

CACHE_FILE = "catalog_partitions.parquet"
DAMAGED = "damaged"
_HASH_VERSION = "1"  # bump when _schema_hash changes, so that older fingerprints are not used

PartitionKey = tuple[str, int, int]
"""A partition directory: its path relative to the warehouse root, mtime (ns) and inode."""


def _schema_hash(path: str) -> str:
    """A fingerprint of a file's Parquet schema (column names and physical/logical types).

    A file whose footer cannot be read gets :data:`DAMAGED`: the table's view is still made
    (a query of it then fails naming the file, and ``awh status`` and ``awh check`` say what
    rewrites it), and, lacking the version prefix, the mark is never reused by a later build.
    """
    try:
        schema = read_footer(Path(path)).schema
    except DamagedFileError:
        return DAMAGED
    columns = [(c.path, c.physical_type, str(c.logical_type)) for c in schema]
    return f"{_HASH_VERSION}-{hashlib.sha256(repr(columns).encode()).hexdigest()[:16]}"


@dataclass
class FileSchemas:
    """Schema fingerprints per partition, carried from one catalog build to the next."""

    root: Path
    known: dict[PartitionKey, tuple[str, ...]] = field(default_factory=dict)
    seen: dict[PartitionKey, tuple[str, ...]] = field(default_factory=dict)

    @classmethod
    def of_rows(cls, root: Path, rows: list[tuple[str, int, int, list[str]]]) -> FileSchemas:
        """From the rows (path, mtime_ns, inode, schema hashes) of an earlier :meth:`save`."""
        return cls(root, {(p, m, i): tuple(h) for p, m, i, h in rows
                          if all(x.startswith(f"{_HASH_VERSION}-") for x in h)})

    @classmethod
    def load(cls, warehouse: Warehouse) -> FileSchemas:
        """What the last build kept in :func:`cache_path` (nothing if missing or unreadable)."""
        try:
            table = pq.read_table(cache_path(warehouse))
            rows = list(zip(*(table[c].to_pylist() for c in
                              ("path", "mtime_ns", "inode", "schema_hashes")), strict=True))
        except (OSError, KeyError, pa.ArrowException):
            rows = []
        return cls.of_rows(warehouse.root, rows)

    def table_schemas(self, warehouse: Warehouse, table: str) -> set[str]:
        """The schema fingerprints of the table's data files (empty: it has none).

        A damaged file's schema is unknown, so it makes no difference of schemas (which would
        make the view read every footer when bound, the damaged one too); a table of damaged
        files only has :data:`DAMAGED`, so that its view is still made.
        """
        directory = warehouse.table_dir(table)
        if not directory.is_dir():
            return set()
        prefix = len(str(self.root)) + 1
        found: set[str] = set()
        with os.scandir(directory) as partitions:
            for partition in partitions:
                if parse_partition_name(partition.name) is None or not partition.is_dir():
                    continue
                info = partition.stat()
                key = (partition.path[prefix:], info.st_mtime_ns, info.st_ino)
                if key not in self.seen:
                    self.seen[key] = self.known.get(key) or _partition_hashes(partition.path)
                found.update(self.seen[key])
        return found - {DAMAGED} or found

    def save(self, warehouse: Warehouse) -> None:
        """Keep the fingerprints of the partitions seen in this build for the next one
        (written only when they differ from what was loaded)."""
        if self.seen.keys() == self.known.keys():
            return
        seen = sorted(self.seen.items())
        table = pa.table({
            "path": pa.array([k[0] for k, _ in seen], pa.string()),
            "mtime_ns": pa.array([k[1] for k, _ in seen], pa.int64()),
            "inode": pa.array([k[2] for k, _ in seen], pa.int64()),
            "schema_hashes": pa.array([list(h) for _, h in seen], pa.list_(pa.string())),
        })
        path = cache_path(warehouse)
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_with(path, lambda tmp: pq.write_table(table, tmp))


def cache_path(warehouse: Warehouse) -> Path:
    return warehouse.root / "cache" / CACHE_FILE


def _partition_hashes(directory: str) -> tuple[str, ...]:
    with os.scandir(directory) as entries:
        files = sorted(e.path for e in entries if e.name.endswith(".parquet") and e.is_file())
    return tuple(sorted({_schema_hash(path) for path in files}))
