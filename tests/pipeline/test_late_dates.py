"""Which dates a late source makes stale: its own, those whose margin reads it, and every day
of its recording when it holds the recording's static transforms."""

from __future__ import annotations

import datetime as dt
from dataclasses import replace

import pyarrow as pa

from pipeline.config import Config, WarehouseSection
from pipeline.day_inputs import dates_reading, local_midnight_ns
from warehouse.lake import Warehouse
from warehouse.tables import TABLES

ZONE = "Asia/Tokyo"
D = dt.date(2026, 12, 7)
S = 1_000_000_000


def _source(wh: Warehouse, file_id: str, recording: str, first_ns: int, last_ns: int,
            static: int = 0) -> None:
    row = {name: None for name in TABLES["raw_files"].schema.names}
    row |= {"file_id": file_id, "path": f"/logs/{file_id}.mcap", "status": "ok",
            "first_time_ns": first_ns, "last_time_ns": last_ns, "recording": recording,
            "static_transforms": static, "topic_counts": []}
    first_day = dt.datetime.fromtimestamp(first_ns / S, dt.timezone(dt.timedelta(hours=9)))
    wh.write_source("raw_files", first_day.date(), file_id,
                    pa.Table.from_pylist([row], schema=TABLES["raw_files"].schema))


def test_dates_reading_a_source(warehouse: Warehouse) -> None:
    config = replace(Config(), warehouse=WarehouseSection(time_zone=ZONE))
    midnight = local_midnight_ns(D + dt.timedelta(days=1), ZONE)
    noon = local_midnight_ns(D, ZONE) + 12 * 3600 * S
    _source(warehouse, "noon", "r/a", noon, noon + 600 * S)
    # Starts 10 s after midnight: the day before reads it within its 30 s margin.
    _source(warehouse, "early", "r/a", midnight + 10 * S, midnight + 600 * S)
    # Ends 10 s before midnight: the next day reads it too.
    _source(warehouse, "late", "r/b", midnight - 600 * S, midnight - 10 * S)
    _source(warehouse, "far", "r/b", midnight + 3 * 86_400 * S, midnight + 3 * 86_400 * S)
    # The first piece of recording r/c, with its static transforms, and a piece days later.
    _source(warehouse, "first", "r/c", noon, noon + 60 * S, static=4)
    _source(warehouse, "later", "r/c", noon + 2 * 86_400 * S, noon + 2 * 86_400 * S + 60 * S)
    day = dt.timedelta(days=1)
    assert dates_reading(warehouse, config, ["noon"]) == {D}
    assert dates_reading(warehouse, config, ["early"]) == {D, D + day}
    assert dates_reading(warehouse, config, ["late"]) == {D, D + day}
    assert dates_reading(warehouse, config, ["first"]) == {D, D + 2 * day}
    assert dates_reading(warehouse, config, ["later"]) == {D + 2 * day}
    assert dates_reading(warehouse, config, ["unknown"]) == set()
