"""Key objects in the warehouse: the manual set, the learned set, and the set the encoder uses.

A manual file is YAML (a list of ``{name, x, y, z}`` in metres, map frame, optionally
``extent: [dx, dy, dz]``) or CSV (columns ``name,x,y,z`` and optionally
``extent_x,extent_y,extent_z``). The set is stored in ``key_objects`` with ``source = manual``
under the import date.

The learned set (DESIGN §7, :func:`pipeline.objects_learn.learn_objects`) comes from the day's
sweeps and the poses:
``key_objects`` keeps, per map date, every candidate the learner tracks (``source =
candidate``, ``support`` = its accumulated interaction count) and the learned key objects among
them (``source = learned``), with ids ``learned:<n>`` and names ``object_<n>`` that stay with an
object from night to night; :mod:`pipeline.objects_learn` also scores a learned set against a
manual file.
"""

from __future__ import annotations

import csv
import datetime as dt
import logging
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import pyarrow as pa
import pyarrow.compute as pc
import yaml

from pipeline.config import TRACKED
from pipeline.errors import PipelineError
from pipeline.workspace import StageRun
from warehouse.lake import Warehouse
from warehouse.tables import TABLES

if TYPE_CHECKING:
    pass  # loads Open3D: only where it is used

log = logging.getLogger(__name__)


class KeyObjectFileError(PipelineError):
    def __init__(self, path: Path, problem: str) -> None:
        super().__init__(f"{str(path)!r}: {problem}")


class NoKeyObjectsError(PipelineError):
    def __init__(self, source: str, date: dt.date) -> None:
        hint = ("import them with `awh objects import FILE`" if source == "manual"
                else "learn them with `awh objects --date D` or set objects.source = 'manual'")
        super().__init__(f"no {source} key objects for {date}; {hint}")


@dataclass(frozen=True)
class KeyObject:
    name: str
    x: float
    y: float
    z: float
    extent: tuple[float, float, float] = (0.0, 0.0, 0.0)


def _number(path: Path, where: str, value: object) -> float:
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise KeyObjectFileError(path, f"{where} is {value!r}, not a number") from None
    if not math.isfinite(number):
        raise KeyObjectFileError(path, f"{where} is {value!r}, not a finite number")
    return number


def read_key_object_file(path: Path) -> list[KeyObject]:
    """Parse a manual key-object file (YAML or CSV); errors name the entry and the field."""
    if not path.is_file():
        raise KeyObjectFileError(path, "no such file")
    if path.suffix.lower() == ".csv":
        with open(path, encoding="utf-8", newline="") as handle:
            entries = list(csv.DictReader(handle))
    else:
        try:
            entries = yaml.safe_load(path.read_text(encoding="utf-8"))
        except yaml.YAMLError as err:
            raise KeyObjectFileError(path, f"invalid YAML: {str(err).splitlines()[0]}") from err
    if not isinstance(entries, list) or not entries:
        raise KeyObjectFileError(path, "expected a non-empty list of {name, x, y, z} entries")
    objects, names = [], set()
    for k, entry in enumerate(entries, start=1):
        if not isinstance(entry, dict) or "name" not in entry:
            raise KeyObjectFileError(path, f"entry {k} has no name")
        name = str(entry["name"]).strip()
        if not name or name in names:
            raise KeyObjectFileError(path, f"entry {k}: name {name!r} is empty or repeated")
        names.add(name)
        x, y, z = (_number(path, f"{name}.{axis}", entry.get(axis)) for axis in "xyz")
        raw_extent = entry.get("extent") or [entry.get(f"extent_{a}", 0.0) or 0.0 for a in "xyz"]
        extent = tuple(_number(path, f"{name}.extent", v) for v in raw_extent)
        if len(extent) != 3:
            raise KeyObjectFileError(path, f"{name}.extent must have 3 values")
        objects.append(KeyObject(name, x, y, z, extent))  # type: ignore[arg-type]
    return objects


def import_manual_objects(run: StageRun, path: Path, date: dt.date) -> list[KeyObject]:
    """Store the manual key objects of ``path`` as the manual set of ``date``."""
    objects = read_key_object_file(path)
    rows = [{"object_id": f"manual:{o.name}", "name": o.name, "x": o.x, "y": o.y, "z": o.z,
             "extent_x": o.extent[0], "extent_y": o.extent[1], "extent_z": o.extent[2],
             "source": "manual", "support": 0} for o in objects]
    table = pa.Table.from_pylist(rows, schema=TABLES["key_objects"].schema)
    existing = run.warehouse.read_partition("key_objects", date)
    others = existing.filter(pc.not_equal(existing["source"], "manual"))
    run.warehouse.write_partition("key_objects", date, pa.concat_tables([others, table]))
    run.wrote("key_objects", table.num_rows)
    return objects


def key_objects_for(warehouse: Warehouse, source: str, date: dt.date) -> list[KeyObject]:
    """The key objects the encoder uses on ``date``.

    The newest set of ``source`` dated on or before ``date``; for the manual set, which does
    not change with the data, the oldest one when none is that old. The ``tracked`` source
    has no static objects: the encoder relates each observation to its own moving objects
    (``object_poses``) alone.
    """
    if source == TRACKED:
        return []
    candidates = []
    for day in warehouse.partitions("key_objects"):
        table = warehouse.read_partition("key_objects", day)
        chosen = table.filter(pc.equal(table["source"], source))
        if chosen.num_rows:
            candidates.append((day, chosen))
    usable = [c for c in candidates if c[0] <= date]
    if not usable and source == "manual" and candidates:
        usable = candidates[:1]
    if not usable:
        raise NoKeyObjectsError(source, date)
    _, table = usable[-1]
    return [KeyObject(r["name"], r["x"], r["y"], r["z"],
                      (r["extent_x"], r["extent_y"], r["extent_z"]))
            for r in table.sort_by("name").to_pylist()]


# Learning the key objects from the sweeps and the poses (DESIGN §7) ------------------------
