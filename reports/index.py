"""The index page: every report in the warehouse, newest night first, with one line each."""

from __future__ import annotations

import datetime as dt
import hashlib
import json
import re
from dataclasses import dataclass
from html import unescape
from pathlib import Path
from typing import Any

from warehouse.lake import Warehouse

from . import html
from .context import ReportSettings, lit, provenance_section, rows

DAILY_DIR = "daily"
EXPERIMENTS_FILE = "experiments.html"
INDEX_FILE = "index.html"
_HEAD_BYTES = 4096  # the facts' <meta> is in a page's head, before its styles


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


@dataclass(frozen=True)
class ReportFile:
    """What the index needs of one report on disk: its digest and the facts it embeds.

    ``stamp`` is (size, mtime_ns, inode): a report is rewritten by a rename, so an unchanged
    stamp means unchanged bytes, and the index need not read the file again.
    """

    stamp: tuple[int, int, int]
    sha256: str
    facts: dict[str, Any] | None
    """The page's ``awh-facts`` (observations, activities, top); None for a page without."""

    def as_json(self) -> dict[str, Any]:
        return {"stamp": list(self.stamp), "sha256": self.sha256, "facts": self.facts}

    @staticmethod
    def from_json(value: Any) -> ReportFile | None:
        try:
            return ReportFile(tuple(int(x) for x in value["stamp"]), str(value["sha256"]),
                              value["facts"] if isinstance(value["facts"], dict) else None)
        except (KeyError, TypeError, ValueError):
            return None


_FACTS = re.compile(rf'<meta name="{html.FACTS_META}" content="([^"]*)">')


def _stamp(path: Path) -> tuple[int, int, int]:
    info = path.stat()
    return info.st_size, info.st_mtime_ns, info.st_ino


def read_report_file(path: Path) -> ReportFile:
    """Digest and embedded facts of one report, read from the file."""
    stamp = _stamp(path)
    data = path.read_bytes()
    found = _FACTS.search(data[:_HEAD_BYTES].decode("utf-8", "replace"))
    facts = None
    if found:
        try:
            value = json.loads(unescape(found.group(1)))
        except ValueError:
            value = None
        facts = value if isinstance(value, dict) else None
    return ReportFile(stamp, hashlib.sha256(data).hexdigest(), facts)


def report_files(paths: list[Path], known: dict[str, ReportFile]) -> dict[str, ReportFile]:
    """:class:`ReportFile` of each of ``paths`` by name, from ``known`` where its stamp still
    holds, else read from disk: refreshing the index reads only the reports that changed."""
    out = {}
    for path in paths:
        cached = known.get(path.name)
        out[path.name] = (cached if cached is not None and cached.stamp == _stamp(path)
                          else read_report_file(path))
    return out


def index_page(warehouse: Warehouse, settings: ReportSettings,
               known: dict[str, ReportFile] | None = None) -> str:
    """The HTML of the index of every report on disk.

    Each night's line is what its report says of itself (the facts in its head); ``known``
    holds what an earlier refresh read (:func:`report_files`). Reports written before pages
    carried their facts are counted with SQL.
    """
    dates = daily_dates(warehouse)
    files = report_files([daily_path(warehouse, d) for d in dates], known or {})
    facts: dict[dt.date, dict] = {d: dict(files[daily_path(warehouse, d).name].facts)
                                  for d in dates
                                  if files[daily_path(warehouse, d).name].facts is not None}
    older = [d for d in dates if d not in facts]
    if older:
        listed = ", ".join(lit(d) for d in older)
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
    listed = [(daily_path(warehouse, d), files[daily_path(warehouse, d).name].sha256)
              for d in dates]
    if experiments_path(warehouse).is_file():
        listed.append((experiments_path(warehouse),
                       read_report_file(experiments_path(warehouse)).sha256))
    inputs = [(f"report {p.relative_to(warehouse.reports_dir)}", "sha256 " + sha[:16], "")
              for p, sha in listed]
    sections.append(provenance_section(settings, inputs))
    return html.page("Activity warehouse reports",
                     f"{len(dates)} nightly reports"
                     + (", and the experiments" if experiments_path(warehouse).is_file()
                        else "") + ".", sections, footer="activity warehouse: the index")
