"""Ground-truth segments from a CSV (the simulator's ``annotations.csv``) into ``annotations``.

Columns used: ``uuid, label, start_ns, end_ns`` (inclusive stamps of the segment's first and
last frame) and, when present, ``start_frame, end_frame``. Other columns are ignored.
"""

from __future__ import annotations

import csv

import numpy as np
import pyarrow as pa

from ingest.results import IngestOptions, SourceResult, TopicCount, finish, local_dates
from warehouse.tables import TABLES

TOPIC = "ground_truth/annotations"


def _int_or_none(value: str | None) -> int | None:
    return int(value) if value not in (None, "") else None


def read_annotations_csv(result: SourceResult, options: IngestOptions) -> SourceResult:
    """Read one annotations CSV into ``result``'s ``annotations`` table."""
    result.format, result.profile = "annotations", "csv"
    rows, problems = [], []
    with open(result.source.path, encoding="utf-8", newline="") as handle:
        for number, record in enumerate(csv.DictReader(handle), start=2):
            try:
                rows.append({
                    "annotation_id": f"{result.file_id}-{len(rows)}",
                    "file_id": result.file_id, "uuid": record["uuid"],
                    "label": record["label"], "start_ns": int(record["start_ns"]),
                    "end_ns": int(record["end_ns"]),
                    "start_frame": _int_or_none(record.get("start_frame")),
                    "end_frame": _int_or_none(record.get("end_frame")),
                })
            except (KeyError, TypeError, ValueError) as err:
                problems.append(f"line {number}: {err}")
    result.topics = {TOPIC: TopicCount(TOPIC, "csv/annotation", "annotations", len(rows),
                                       len(problems))}
    dated = {}
    if rows:
        table = pa.Table.from_pylist(rows, schema=TABLES["annotations"].schema)
        starts = np.array([r["start_ns"] for r in rows], np.int64)
        result.first_time_ns, result.last_time_ns = int(starts.min()), int(
            max(r["end_ns"] for r in rows))
        dated["annotations"] = table.append_column("date", local_dates(starts,
                                                                       options.time_zone))
    if problems:
        result.status = "partial" if rows else "failed"
        result.error = "; ".join(problems[:3])
    return finish(result, {}, [], options, dated)
