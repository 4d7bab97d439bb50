"""Checking what the lake, the run ledger and the catalog hold against what they should.

Every Parquet file of the lake is checked against its table's spec (:mod:`warehouse.tables`):
its footer must parse, its columns must be the table's, each of a type that reads as the
table's. A file written before a column was added lacks that column; that is no damage, since
the catalog reads such a table by name and the missing column reads as nulls
(:mod:`warehouse.file_schemas`). Footers only by default (a few hundred microseconds a file);
``deep`` also decodes every row group, which reads every byte.

Nothing here changes a file; each problem comes back as a :class:`~warehouse.damage.Damage`
saying which command writes the file again.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import duckdb
import pyarrow as pa
import pyarrow.parquet as pq

from warehouse.damage import (
    ARCHIVE_REMEDY,
    LEDGER_REMEDY,
    UNREADABLE,
    Damage,
    DamagedFileError,
    lake_remedy,
    read_footer,
)
from warehouse.lake import PARTITION_FILE, Warehouse
from warehouse.ledger import ARCHIVE_DIR, RUN_SCHEMA
from warehouse.tables import TABLES, TableSpec

CATALOG_REMEDY = "rebuild it with `awh catalog` (the next `awh sql` rebuilds it too)"


@dataclass
class FileCheck:
    """What a check of some files found: how many it read, and the damaged ones."""

    files: int = 0
    tables: int = 0
    damage: list[Damage] = field(default_factory=list)


def readable_as(found: pa.DataType, wanted: pa.DataType) -> bool:
    """Whether a column stored as ``found`` reads as ``wanted`` without loss.

    Dictionary-encoded strings read as strings (the writers keep them encoded), and a
    narrower integer or float as a wider one (as in a file written before a type was widened).
    """
    if found == wanted:
        return True
    if pa.types.is_dictionary(found):
        return readable_as(found.value_type, wanted)
    if pa.types.is_integer(found) and pa.types.is_integer(wanted):
        signed, into_signed = (pa.types.is_signed_integer(t) for t in (found, wanted))
        if signed == into_signed:
            return found.bit_width <= wanted.bit_width
        return into_signed and found.bit_width < wanted.bit_width  # unsigned into signed
    if pa.types.is_floating(found) and pa.types.is_floating(wanted):
        return found.bit_width <= wanted.bit_width
    return False


def schema_problems(found: pa.Schema, wanted: pa.Schema) -> list[str]:
    """What keeps a file of schema ``found`` from reading as a table of schema ``wanted``."""
    problems = []
    unknown = [name for name in found.names if name not in wanted.names]
    if unknown:
        problems.append(f"columns {unknown} are not the table's")
    for column in wanted:
        if column.name in found.names:  # absent: written before the column was added
            have = found.field(column.name).type
            if not readable_as(have, column.type):
                problems.append(f"column {column.name!r} is {have}, the table's is "
                                f"{column.type}")
    return problems


def check_file(path: Path, spec: TableSpec | None, deep: bool = False,
               remedy: str | None = None) -> Damage | None:
    """The damage of one Parquet file (None if it is sound), against ``spec``'s schema (or
    :data:`~warehouse.ledger.RUN_SCHEMA` for a run record); ``remedy`` defaults to
    :func:`~warehouse.damage.lake_remedy`, worked out only for a damaged file. A file gone
    since it was listed (a writer replaced or removed it) is no damage."""
    wanted = spec.schema if spec is not None else RUN_SCHEMA
    try:
        metadata = read_footer(path, remedy)
        problems = schema_problems(metadata.schema.to_arrow_schema(), wanted)
    except DamagedFileError as err:
        return err.damage
    except FileNotFoundError:
        return None
    except UNREADABLE as err:
        problems = [f"its schema cannot be read ({_first_line(err)})"]
    else:
        if spec is not None and not spec.per_source and path.name != PARTITION_FILE:
            problems.append(f"a {spec.name} partition holds one file, {PARTITION_FILE}; this "
                            "one is read beside it")
        if not problems and deep:
            problems = _undecodable_row_groups(path, metadata.num_row_groups)
    if problems:
        return Damage(path, "; ".join(problems), remedy or lake_remedy(path))
    return None


def _undecodable_row_groups(path: Path, row_groups: int) -> list[str]:
    """Decode every row group of a file; what fails, as a problem (at most one)."""
    index = 0
    try:
        reader = pq.ParquetFile(path)
        for index in range(row_groups):
            reader.read_row_group(index)
    except FileNotFoundError:
        return []
    except UNREADABLE as err:
        return [f"row group {index} of {row_groups} cannot be read ({_first_line(err)})"]
    return []


def check_lake(warehouse: Warehouse, deep: bool = False) -> FileCheck:
    """Every data file of every table of the lake (``tables`` counts those with files)."""
    result = FileCheck()
    for name, spec in TABLES.items():
        files = warehouse.data_files(name)
        if not files:
            continue
        result.tables += 1
        for file in files:
            result.files += 1
            damage = check_file(warehouse.root / file.path, spec, deep)
            if damage is not None:
                result.damage.append(damage)
    return result


def check_ledger(warehouse: Warehouse, deep: bool = False) -> FileCheck:
    """Every record of the run ledger (``runs/*.parquet`` and the months' files under
    ``runs/archive/``)."""
    result = FileCheck()
    files = sorted(warehouse.runs_dir.rglob("*.parquet")) if warehouse.runs_dir.is_dir() else []
    for path in files:
        result.files += 1
        archived = path.parent.name == ARCHIVE_DIR
        damage = check_file(path, None, deep, ARCHIVE_REMEDY if archived else LEDGER_REMEDY)
        if damage is not None:
            result.damage.append(damage)
    result.tables = 1 if files else 0
    return result


def check_catalog(warehouse: Warehouse) -> Damage | None:
    """Whether ``catalog.duckdb`` opens and says where it was built; a missing one is fine
    (the next query builds it)."""
    path = warehouse.catalog_path
    if not path.is_file():
        return None
    try:
        con = duckdb.connect(str(path), read_only=True)
    except duckdb.Error as err:
        return Damage(path, f"DuckDB cannot open it ({_first_line(err)})", CATALOG_REMEDY)
    try:
        con.execute("SELECT warehouse_root FROM catalog_info").fetchall()
    except duckdb.Error as err:
        return Damage(path, f"it holds no catalog ({_first_line(err)})", CATALOG_REMEDY)
    finally:
        con.close()
    return None


def _first_line(err: BaseException) -> str:
    return (str(err).strip().splitlines() or [type(err).__name__])[0]
