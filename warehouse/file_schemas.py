"""The Parquet schema of every data file in the lake, each footer read once.

The catalog needs to know whether the files of a table all share one schema: only if they do
not (files written before a column was added) must its view read them by name, at a cost that
grows with the number of files. Reading every footer at every catalog build would grow the same
way, so the schemas are kept in the catalog itself (table ``catalog_files``), keyed by path,
size and modification time, and only new or rewritten files are read.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path

import duckdb
import pyarrow as pa
import pyarrow.parquet as pq

from warehouse.lake import DataFile

CACHE_TABLE = "catalog_files"
_HASH_VERSION = "1"  # bump when _schema_hash changes, so that older fingerprints are not used


def _schema_hash(path: Path) -> str:
    """A fingerprint of a file's Parquet schema (column names and physical/logical types)."""
    schema = pq.read_metadata(path).schema
    columns = [(c.path, c.physical_type, str(c.logical_type)) for c in schema]
    return f"{_HASH_VERSION}-{hashlib.sha256(repr(columns).encode()).hexdigest()[:16]}"


@dataclass
class FileSchemas:
    """Schema fingerprints of data files, carried from one catalog build to the next."""

    root: Path
    known: dict[DataFile, str] = field(default_factory=dict)
    seen: dict[DataFile, str] = field(default_factory=dict)

    @classmethod
    def of_rows(cls, root: Path, rows: list[tuple[str, int, int, str]]) -> FileSchemas:
        """From the rows (path, size, mtime_ns, schema_hash) of an earlier :meth:`save`."""
        return cls(root, {DataFile(p, s, m): h for p, s, m, h in rows
                          if h.startswith(f"{_HASH_VERSION}-")})

    def hash_of(self, file: DataFile) -> str:
        if file not in self.seen:
            known = self.known.get(file)
            self.seen[file] = known if known is not None else _schema_hash(self.root / file.path)
        return self.seen[file]

    def differ(self, files: list[DataFile]) -> bool:
        """Whether ``files`` do not all share one schema."""
        return len({self.hash_of(f) for f in files}) > 1

    def save(self, con: duckdb.DuckDBPyConnection) -> None:
        """Write the fingerprints of the files seen in this build into the new catalog."""
        seen = sorted(self.seen.items(), key=lambda item: item[0].path)
        table = pa.table({
            "path": pa.array([f.path for f, _ in seen], pa.string()),
            "size": pa.array([f.size for f, _ in seen], pa.int64()),
            "mtime_ns": pa.array([f.mtime_ns for f, _ in seen], pa.int64()),
            "schema_hash": pa.array([h for _, h in seen], pa.string()),
        })
        con.register("_files", table)
        con.execute(f"CREATE TABLE {CACHE_TABLE} AS SELECT * FROM _files")
        con.unregister("_files")
