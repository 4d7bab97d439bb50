"""The index page: every report in the warehouse, newest night first, with one line each."""

from __future__ import annotations

import datetime as dt
import hashlib
from pathlib import Path

from warehouse.lake import Warehouse

from . import html
from .context import ReportSettings, lit, provenance_section, rows

DAILY_DIR = "daily"
EXPERIMENTS_FILE = "experiments.html"
INDEX_FILE = "index.html"


def daily_path(warehouse: Warehouse, date: dt.date) -> Path:
    """Where the report of night ``date`` lives: ``reports/daily/<D>.html``."""
    return warehouse.reports_dir / DAILY_DIR / f"{date.isoformat()}.html"


def experiments_path(warehouse: Warehouse) -> Path:
    return warehouse.reports_dir / EXPERIMENTS_FILE


def index_path(warehouse: Warehouse) -> Path:
    return warehouse.reports_dir / INDEX_FILE


def daily_dates(warehouse: Warehouse) -> list[dt.date]:
    """Dates of the daily reports on disk, newest first."""
    folder = warehouse.reports_dir / DAILY_DIR
    dates = []
    for path in folder.glob("*.html") if folder.is_dir() else ():
        try:
            dates.append(dt.date.fromisoformat(path.stem))
        except ValueError:
            continue
    return sorted(dates, reverse=True)


def index_page(warehouse: Warehouse, settings: ReportSettings) -> str:
    """The HTML of the index of every report on disk."""
    dates = daily_dates(warehouse)
    facts: dict[dt.date, dict] = {}
    if dates:
        listed = ", ".join(lit(d) for d in dates)
        for r in rows(warehouse, f"""
            SELECT o.date, count(*) AS observations,
                   (SELECT count(*) FROM activities a WHERE a.date = o.date) AS activities
            FROM observations o WHERE o.date IN ({listed}) AND o.status = 'ok'
            GROUP BY o.date ORDER BY o.date"""):
            facts[r["date"]] = r
        for r in rows(warehouse, f"""
            SELECT date, topic_name, count(*) AS n,
                   row_number() OVER (PARTITION BY date ORDER BY count(*) DESC, topic_id) AS k
            FROM activities WHERE date IN ({listed}) GROUP BY date, topic_id, topic_name
            QUALIFY k = 1 ORDER BY date"""):
            facts.setdefault(r["date"], {})["top"] = r["topic_name"]
    nightly = [[html.Cell(f'<a href="{DAILY_DIR}/{d.isoformat()}.html">{d.isoformat()}</a>'),
                html.num(facts.get(d, {}).get("observations", 0)),
                html.num(facts.get(d, {}).get("activities", 0)),
                (facts.get(d, {}).get("top") or "").replace("_", " ")] for d in dates]
    sections = [html.Section("nights", "Nights", html.table(
        ["night", "observations", "activities", "most common activity"], nightly)
        if nightly else html.para("No daily reports yet: `awh report --date D`.", "note"))]
    if experiments_path(warehouse).is_file():
        body = html.Cell(f'<a href="{EXPERIMENTS_FILE}">Experiments: ours beside the '
                         "paper's</a>").html
        sections.append(html.Section("experiments", "Experiments", f"<p>{body}</p>"))
    else:
        sections.append(html.Section("experiments", "Experiments", html.para(
            "No experiments report yet: `awh report experiments`.", "note")))
    listed = [daily_path(warehouse, d) for d in dates]
    if experiments_path(warehouse).is_file():
        listed.append(experiments_path(warehouse))
    inputs = [(f"report {p.relative_to(warehouse.reports_dir)}",
               "sha256 " + hashlib.sha256(p.read_bytes()).hexdigest()[:16], "") for p in listed]
    sections.append(provenance_section(settings, inputs))
    return html.page("Activity warehouse reports",
                     f"{len(dates)} nightly reports"
                     + (", and the experiments" if experiments_path(warehouse).is_file()
                        else "") + ".", sections, footer="activity warehouse: the index")
