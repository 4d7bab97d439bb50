"""Rendering Arrow query results for the terminal: an aligned table, CSV or JSON."""

from __future__ import annotations

import datetime as dt
import decimal
import io
import json
import math
import uuid
from typing import Any

import pyarrow as pa
import pyarrow.csv as pacsv

FORMATS = ("table", "csv", "json")
_MAX_CELL = 60


def _cell(value: Any) -> str:
    if value is None:
        return "NULL"
    if isinstance(value, float):
        return "NaN" if math.isnan(value) else f"{value:.6g}"
    if isinstance(value, dt.datetime | dt.date):
        return value.isoformat()
    if isinstance(value, pa.MonthDayNano):
        return _iso_duration(value.months, value.days, value.nanoseconds)
    text = str(value)
    return text if len(text) <= _MAX_CELL else text[: _MAX_CELL - 1] + "…"


def _json_value(value: Any) -> Any:
    if isinstance(value, dt.datetime | dt.date | dt.time):
        return value.isoformat()
    if isinstance(value, dt.timedelta):
        return value.total_seconds()
    if isinstance(value, decimal.Decimal):
        # DuckDB sums integers as HUGEINT / DECIMAL(38, 0): a whole number stays one.
        if not value.is_finite():
            return None
        return int(value) if value == value.to_integral_value() else float(value)
    if isinstance(value, uuid.UUID):
        return str(value)
    if isinstance(value, pa.MonthDayNano):  # a SQL INTERVAL
        return _iso_duration(value.months, value.days, value.nanoseconds)
    if isinstance(value, bytes):
        return value.hex()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, list):
        return [_json_value(v) for v in value]
    if isinstance(value, dict):
        return {k: _json_value(v) for k, v in value.items()}
    return value


def _iso_duration(months: int, days: int, nanoseconds: int) -> str:
    """An interval as ISO 8601 (``P1Y2M3DT4H5M6.5S``; ``PT0S`` when empty)."""
    seconds, nanos = divmod(nanoseconds, 10**9)
    hours, rest = divmod(seconds, 3600)
    minutes, seconds = divmod(rest, 60)
    fraction = f"{nanos / 1e9:.9f}".rstrip("0")[1:] if nanos else ""
    date = "".join(f"{n}{unit}" for n, unit in ((months // 12, "Y"), (months % 12, "M"),
                                               (days, "D")) if n)
    time = "".join(f"{n}{unit}" for n, unit in ((hours, "H"), (minutes, "M")) if n)
    if seconds or fraction:
        time += f"{seconds}{fraction}S"
    return f"P{date}T{time}" if time else (f"P{date}" if date else "PT0S")


def _python_ready(table: pa.Table) -> pa.Table:
    """Cast nanosecond times to microseconds: Python's datetime holds no finer resolution."""
    fields = []
    for f in table.schema:
        if pa.types.is_timestamp(f.type) and f.type.unit == "ns":
            fields.append(pa.field(f.name, pa.timestamp("us", tz=f.type.tz)))
        elif pa.types.is_time64(f.type) and f.type.unit == "ns":
            fields.append(pa.field(f.name, pa.time64("us")))
        elif pa.types.is_duration(f.type) and f.type.unit == "ns":
            fields.append(pa.field(f.name, pa.duration("us")))
        else:
            fields.append(f)
    return table.cast(pa.schema(fields), safe=False)


def format_table(table: pa.Table) -> str:
    """Columns aligned under their names, numbers right-aligned, and a row count."""
    names = table.column_names
    if not names:
        return "(no result)"
    numeric = [pa.types.is_integer(t) or pa.types.is_floating(t) or pa.types.is_decimal(t)
               for t in table.schema.types]
    rows = [[_cell(v) for v in row.values()] for row in _python_ready(table).to_pylist()]
    widths = [max([len(n)] + [len(r[i]) for r in rows]) for i, n in enumerate(names)]

    def line(cells: list[str]) -> str:
        return "  ".join(
            c.rjust(w) if num else c.ljust(w)
            for c, w, num in zip(cells, widths, numeric, strict=True)
        ).rstrip()

    out = [line(names), "  ".join("-" * w for w in widths)]
    out += [line(r) for r in rows]
    out.append(f"({table.num_rows} row{'s' if table.num_rows != 1 else ''})")
    return "\n".join(out)


def _csv_ready(table: pa.Table) -> pa.Table:
    """Columns Arrow's CSV writer cannot write, as text: lists, structs and maps as JSON,
    intervals as ISO 8601 durations."""
    for i, f in enumerate(table.schema):
        if pa.types.is_nested(f.type) or pa.types.is_interval(f.type):
            values = [_json_value(v) for v in _python_ready(table.select([i])).column(0)
                      .to_pylist()]
            text = [v if v is None or isinstance(v, str) else json.dumps(v, ensure_ascii=False)
                    for v in values]
            table = table.set_column(i, pa.field(f.name, pa.string()), pa.array(text, pa.string()))
    return table


def format_csv(table: pa.Table) -> str:
    if not table.column_names:
        return ""
    buffer = io.BytesIO()
    pacsv.write_csv(_csv_ready(table), buffer)
    return buffer.getvalue().decode("utf-8").rstrip("\n")


def format_json(table: pa.Table) -> str:
    records = [{k: _json_value(v) for k, v in row.items()}
               for row in _python_ready(table).to_pylist()]
    return json.dumps(records, indent=1, ensure_ascii=False)


def render(table: pa.Table, fmt: str) -> str:
    """``table`` rendered in one of :data:`FORMATS`."""
    return {"table": format_table, "csv": format_csv, "json": format_json}[fmt](table)


def human_bytes(size: int) -> str:
    value = float(size)
    for unit in ("B", "KiB", "MiB", "GiB"):
        if value < 1024 or unit == "GiB":
            return f"{value:.0f} {unit}" if unit == "B" else f"{value:.1f} {unit}"
        value /= 1024
    return f"{value:.1f} TiB"
