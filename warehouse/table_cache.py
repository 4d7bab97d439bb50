"""Every row of a per-source table, read through a cache so that a night's cost stays flat.

``raw_files`` keeps one small file per source and partition, and every night needs all of its
rows (which sources are known, which recording each belongs to). Reading thousands of tiny
files each night would make the night's cost grow with the history, so the rows are kept
together in ``cache/<table>.parquet``, each beside the identity of the lake file it came from
(:class:`warehouse.lake.DataFile`: path, size, modification time). A read lists the lake's
files, keeps the cached rows of those unchanged, reads the new or rewritten ones, drops those
gone, and writes the cache back when anything changed.

The cache is derived data: deleting it costs one full read. It is replaced atomically; two
readers racing to write it each write a complete, correct snapshot, and a read checks every
row's file against the lake, so a stale cache costs a re-read, never a wrong answer.
"""

from __future__ import annotations

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from warehouse.atomic import atomic_write_with
from warehouse.damage import read_lake_file
from warehouse.lake import DataFile, Warehouse
from warehouse.tables import table_spec

_FILE_COLUMNS = [("_path", pa.string()), ("_size", pa.int64()), ("_mtime_ns", pa.int64())]


def _key(path: str, size: int, mtime_ns: int) -> str:
    return f"{path}\0{size}\0{mtime_ns}"


def _cache_schema(table: str) -> pa.Schema:
    return pa.schema([*table_spec(table).schema, *_FILE_COLUMNS])


def _read_file(warehouse: Warehouse, table: str, file: DataFile) -> pa.Table:
    schema = table_spec(table).schema
    data = read_lake_file(warehouse.root / file.path, schema)
    n = data.num_rows
    return data.append_column("_path", pa.array([file.path] * n, pa.string())) \
        .append_column("_size", pa.array([file.size] * n, pa.int64())) \
        .append_column("_mtime_ns", pa.array([file.mtime_ns] * n, pa.int64()))


def _cached(path, schema: pa.Schema) -> pa.Table:
    if not path.is_file():
        return schema.empty_table()
    try:
        return pq.read_table(path, schema=schema)
    except (OSError, pa.ArrowInvalid):  # a damaged cache is rebuilt from the lake
        return schema.empty_table()


def read_all(warehouse: Warehouse, table: str, columns: list[str]) -> pa.Table:
    """Every row of per-source ``table`` (all partitions), the given columns only.

    Rows come grouped by lake file, files sorted by path.
    """
    schema = _cache_schema(table)
    path = warehouse.root / "cache" / f"{table}.parquet"
    cached = _cached(path, schema)
    files = warehouse.data_files(table)
    # Cached rows whose file is still there, unchanged.
    current = pa.array([_key(f.path, f.size, f.mtime_ns) for f in files], pa.string())
    cached_keys = pc.binary_join_element_wise(
        cached["_path"], pc.cast(cached["_size"], pa.string()),
        pc.cast(cached["_mtime_ns"], pa.string()), "\0")
    kept = cached.filter(pc.is_in(cached_keys, value_set=current))
    have = set(pc.unique(kept["_path"]).to_pylist())
    new = [_read_file(warehouse, table, f) for f in files if f.path not in have]
    if new or kept.num_rows != cached.num_rows:
        whole = pa.concat_tables([kept, *new]).sort_by("_path")
        atomic_write_with(path, lambda tmp: pq.write_table(whole, tmp, compression="zstd"))
    else:
        whole = kept.sort_by("_path")
    return whole.select(columns)
