"""Writing the reports (:mod:`reports`) into the warehouse: ``<warehouse>/reports/...``.

``write_daily_report`` is the nightly run's last step; ``awh report`` calls the same functions.
Every report is written atomically and the index is refreshed after each, so a reader never
sees a half-written page. The paper's figures live with the experiments
(:mod:`pipeline.experiments.paper`) and are handed to the report from here.
"""

from __future__ import annotations

import datetime as dt
import logging
from pathlib import Path

from pipeline.config import Config, to_toml
from reports.context import ReportSettings
from reports.daily import daily_report
from reports.experiments import PaperFigures, experiments_report
from reports.index import daily_path, experiments_path, index_page, index_path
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
    from pipeline.experiments.paper import PAPER_EXP2A, PAPER_TABLE1, PAPER_TABLE2, PAPER_TABLE3

    return PaperFigures(table1=PAPER_TABLE1, exp2a=PAPER_EXP2A, table2=PAPER_TABLE2,
                        table3=PAPER_TABLE3)


def _write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(path, text.encode("utf-8"))
    log.info("wrote %s", path)
    return path


def write_index(warehouse: Warehouse, config: Config) -> Path:
    """Rewrite ``reports/index.html`` from the reports on disk; return its path."""
    return _write(index_path(warehouse), index_page(warehouse, report_settings(config)))


def write_daily_report(warehouse: Warehouse, config: Config, date: dt.date) -> Path:
    """Write ``reports/daily/<date>.html`` and refresh the index; return the report's path."""
    path = _write(daily_path(warehouse, date),
                  daily_report(warehouse, date, report_settings(config)))
    write_index(warehouse, config)
    return path


def write_experiments_report(warehouse: Warehouse, config: Config) -> Path:
    """Write ``reports/experiments.html`` and refresh the index; return the report's path."""
    path = _write(experiments_path(warehouse),
                  experiments_report(warehouse, report_settings(config), paper_figures()))
    write_index(warehouse, config)
    return path
