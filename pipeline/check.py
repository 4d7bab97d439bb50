"""``awh check``: every file of a warehouse read enough to know it is sound (DESIGN §13).

The lake, the run ledger and the catalog are checked by :mod:`warehouse.verify`; the model
snapshots here, since loading one is the models' business (:mod:`models.vb.state`, which needs
neither torch nor the rest of the model to read a state). Three depths:

- ``quick``: Parquet footers and schemas; of a snapshot only its zip directory (a file cut
  short loses that first, since it sits at the end);
- ``footers`` (the default): the same, and every snapshot loaded whole, as the next night will
  load it (every array read, its CRC checked, its format and shapes checked);
- ``deep``: also every row group of every Parquet file decoded, which reads every byte.
"""

from __future__ import annotations

import datetime as dt
import time
import zipfile
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path

from models.vb.state import ARRAY_KEYS, BadStateError, read_state
from pipeline.errors import PipelineError
from warehouse.damage import Damage, snapshot_remedy
from warehouse.lake import Warehouse, parse_partition_name
from warehouse.verify import check_catalog, check_lake, check_ledger


class Depth(StrEnum):
    """How much of each file a check reads."""

    QUICK = "quick"
    FOOTERS = "footers"
    DEEP = "deep"


class DamageFoundError(PipelineError):
    def __init__(self, damaged: int) -> None:
        self.damaged = damaged
        super().__init__(f"{damaged} damaged file{'s' if damaged != 1 else ''} (listed above); "
                         "do what each line says, then run `awh check` again")


@dataclass(frozen=True)
class CheckReport:
    """What ``awh check`` read and found."""

    lake_files: int
    tables: int
    run_records: int
    snapshots: int
    catalog: bool
    damage: tuple[Damage, ...]
    seconds: float

    @property
    def files(self) -> int:
        return self.lake_files + self.run_records + self.snapshots + int(self.catalog)

    def summary(self) -> str:
        parts = [f"{self.lake_files} lake files", f"{self.run_records} run records",
                 f"{self.snapshots} model snapshots"] + (["the catalog"] if self.catalog else [])
        return (f"checked {self.files} files of {self.tables} tables: {len(self.damage)} "
                f"damaged ({', '.join(parts)}; {self.seconds:.1f} s)")


def snapshot_files(warehouse: Warehouse) -> list[tuple[dt.date | None, Path]]:
    """(night, path) of every model snapshot, ``models/<model>/date=D/state.*``, sorted."""
    if not warehouse.models_dir.is_dir():
        return []
    found = [(parse_partition_name(path.parent.name), path)
             for path in warehouse.models_dir.glob("*/*/state.*")]
    return sorted(found, key=lambda item: str(item[1]))


def snapshot_damage(path: Path, date: dt.date | None, whole: bool) -> Damage | None:
    """What is wrong with one snapshot, None if nothing; ``whole`` loads it as a night does,
    else only its zip directory is read."""
    try:
        if whole:
            read_state(path)
            return None
        with zipfile.ZipFile(path) as archive:
            names = set(archive.namelist())
    except BadStateError as err:
        return Damage(path, err.problem, snapshot_remedy(date))
    except (OSError, zipfile.BadZipFile) as err:
        return Damage(path, f"not a readable .npz file ({err})", snapshot_remedy(date))
    missing = [key for key in (*ARRAY_KEYS, "meta") if f"{key}.npy" not in names]
    if missing:
        return Damage(path, f"it lacks {missing}", snapshot_remedy(date))
    return None


def check_warehouse(warehouse: Warehouse, depth: Depth = Depth.FOOTERS) -> CheckReport:
    """Check every file of ``warehouse`` to ``depth``; changes nothing."""
    started = time.perf_counter()
    deep = depth is Depth.DEEP
    lake, ledger = check_lake(warehouse, deep), check_ledger(warehouse, deep)
    damage = [*lake.damage, *ledger.damage]
    snapshots = snapshot_files(warehouse)
    for date, path in snapshots:
        found = snapshot_damage(path, date, whole=depth is not Depth.QUICK)
        if found is not None:
            damage.append(found)
    catalog = check_catalog(warehouse)
    if catalog is not None:
        damage.append(catalog)
    models = {path.parent.parent.name for _, path in snapshots}
    return CheckReport(lake.files, lake.tables + ledger.tables + len(models), ledger.files,
                       len(snapshots), warehouse.catalog_path.is_file(), tuple(damage),
                       time.perf_counter() - started)
