"""Writing the reports (:mod:`reports`) into the warehouse: ``<warehouse>/reports/...``.

``write_daily_report`` is the nightly run's last step; ``awh report`` calls the same functions.
Every report is written atomically and the index is refreshed after each, so a reader never
sees a half-written page. The paper's figures live with the experiments
(:mod:`pipeline.experiments.paper`) and are handed to the report from here.
"""

from __future__ import annotations

import datetime as dt
import json
import logging
from pathlib import Path

from pipeline.config import Config, to_toml
from pipeline.snapshots import TEXTS_FILE, snapshot_dir
from reports.context import ReportSettings
from reports.daily import daily_report
from reports.experiments import PaperFigures, experiments_report
from reports.index import (
    ReportFile,
    daily_dates,
    daily_path,
    experiments_path,
    index_page,
    index_path,
    report_files,
)
from warehouse.atomic import atomic_write_bytes
from warehouse.lake import Warehouse
from warehouse.ledger import code_version

log = logging.getLogger(__name__)


def report_settings(config: Config) -> ReportSettings:
    """The reports' settings from the warehouse's configuration."""
    return ReportSettings(config_toml=to_toml(config), code_version=code_version(),
                          time_zone=config.warehouse.time_zone,
                          objects_source=config.objects.source)


def paper_figures() -> PaperFigures:
    """The paper's Tables 1 to 3 and Experiment 2A's similarities, as the experiments hold them."""
    from pipeline.experiments.paper import (
        PAPER_EXP2A,
        PAPER_TABLE1,
        PAPER_TABLE1_CAD120,
        PAPER_TABLE2,
        PAPER_TABLE3,
    )

    return PaperFigures(table1=PAPER_TABLE1, exp2a=PAPER_EXP2A, table2=PAPER_TABLE2,
                        table3=PAPER_TABLE3, table1_cad120=PAPER_TABLE1_CAD120)


def _write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(path, text.encode("utf-8"))
    log.info("wrote %s", path)
    return path


INDEX_CACHE = ".index.json"
"""Beside the reports: what the last refresh of the index read of each (derived, disposable)."""


def write_index(warehouse: Warehouse, config: Config) -> Path:
    """Rewrite ``reports/index.html`` from the reports on disk; return its path.

    What it reads of each report (its digest, its facts) is kept in ``INDEX_CACHE``, so that a
    refresh reads only the reports written since: a year of them would be a year of reading
    every night. A missing or unreadable cache only means reading them all again.
    """
    cache = warehouse.reports_dir / INDEX_CACHE
    files = report_files([daily_path(warehouse, d) for d in daily_dates(warehouse)],
                         _load_index_cache(cache))
    path = _write(index_path(warehouse), index_page(warehouse, report_settings(config), files))
    atomic_write_bytes(cache, json.dumps({name: f.as_json() for name, f in files.items()},
                                         sort_keys=True).encode("utf-8"))
    return path


def _load_index_cache(path: Path) -> dict[str, ReportFile]:
    try:
        value = json.loads(path.read_bytes())
    except (OSError, ValueError):
        return {}
    if not isinstance(value, dict):
        return {}
    found = {name: ReportFile.from_json(entry) for name, entry in value.items()}
    return {name: f for name, f in found.items() if f is not None}


def write_daily_report(warehouse: Warehouse, config: Config, date: dt.date) -> Path:
    """Write ``reports/daily/<date>.html`` and refresh the index; return the report's path."""
    texts = snapshot_dir(warehouse, date) / TEXTS_FILE
    path = _write(daily_path(warehouse, date),
                  daily_report(warehouse, date, report_settings(config),
                               texts if texts.is_file() else None))
    write_index(warehouse, config)
    return path


def write_experiments_report(warehouse: Warehouse, config: Config) -> Path:
    """Write ``reports/experiments.html`` and refresh the index; return the report's path."""
    path = _write(experiments_path(warehouse),
                  experiments_report(warehouse, report_settings(config), paper_figures()))
    write_index(warehouse, config)
    return path
