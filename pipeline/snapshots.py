"""Where the nightly model's snapshots live: ``models/vb/date=D/`` (DESIGN §3, §10).

A light module of its own (no torch), so that the stages that only find a snapshot's files
(the report, late data) need not import the model.
"""

from __future__ import annotations

import datetime as dt
from pathlib import Path

from warehouse.lake import Warehouse, parse_partition_name, partition_name

MODEL = "vb"
STATE_FILE = "state.npz"
STALE_FILE = "STALE"
TEXTS_FILE = "codewords.parquet"
"""Beside a snapshot: the texts of its vocabulary, for the next night's topic names."""


def snapshot_dir(warehouse: Warehouse, date: dt.date) -> Path:
    """The folder of night ``date``'s snapshot."""
    return warehouse.models_dir / MODEL / partition_name(date)


def snapshot_dates(warehouse: Warehouse) -> list[dt.date]:
    """The nights that have a snapshot, oldest first."""
    root = warehouse.models_dir / MODEL
    if not root.is_dir():
        return []
    dates = [parse_partition_name(p.name) for p in root.iterdir()
             if (p / STATE_FILE).is_file()]
    return sorted(d for d in dates if d is not None)
