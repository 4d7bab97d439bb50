"""What every report needs besides the warehouse: settings, provenance, and running its SQL."""

from __future__ import annotations

import datetime as dt
import json
from dataclasses import dataclass
from typing import Any

from warehouse.catalog import CatalogReader, query
from warehouse.lake import Warehouse
from warehouse.ledger import fingerprint

from . import html


@dataclass(frozen=True)
class ReportSettings:
    """How reports are built, from the warehouse's configuration (``pipeline.reporting``).

    Attributes
    ----------
    config_toml : str
        The configuration the warehouse was built with, as TOML (shown for provenance).
    code_version : str
        The code version that renders the report.
    time_zone : str
        IANA zone the hours of the timeline are read in.
    objects_source : str
        ``manual`` or ``learned``: which key objects the map shows.
    """

    config_toml: str
    code_version: str
    time_zone: str = "UTC"
    objects_source: str = "manual"


def lit(value: str | dt.date) -> str:
    """A SQL literal: a quoted string or a ``DATE``."""
    if isinstance(value, dt.date):
        return f"DATE '{value.isoformat()}'"
    return "'" + str(value).replace("'", "''") + "'"


def rows(db: Warehouse | CatalogReader, sql: str) -> list[dict[str, Any]]:
    """The rows of a read-only query over the catalog, as dicts (the query orders them):
    through ``db``'s connection when it is a reader, else through a connection of its own."""
    if isinstance(db, CatalogReader):
        return db.query(sql).to_pylist()
    return query(db, sql).to_pylist()


def provenance_section(settings: ReportSettings, inputs: list[tuple[str, str, str]],
                       anchor: str = "provenance") -> html.Section:
    """The configuration, the code version and the fingerprints of the inputs.

    ``inputs`` holds (what, fingerprint, code version that wrote it), sorted here.
    """
    ordered = sorted(inputs)
    combined = fingerprint(settings.config_toml, ordered)
    body = [
        html.table([], [
            ["rendered by code version", html.Cell(f"<code>{html.esc(settings.code_version)}"
                                                   "</code>")],
            ["fingerprint of all inputs", html.Cell(f"<code>{combined}</code>")],
            ["time zone of the hours", settings.time_zone],
        ]),
        "<h3>Inputs</h3>",
        html.table(["input", "fingerprint", "written by code version"],
                   [[what, html.Cell(f"<code>{html.esc(fp)}</code>"), version]
                    for what, fp, version in ordered], wide=True)
        if ordered else html.para("No recorded inputs.", "note"),
        "<h3>Configuration (awh.toml)</h3>",
        html.pre(settings.config_toml),
    ]
    return html.Section(anchor, "Provenance", "\n".join(body))


def params_of(text: str | None) -> dict[str, Any]:
    """A ``model_runs.params`` JSON object, empty when missing or unreadable."""
    if not text:
        return {}
    try:
        value = json.loads(text)
    except ValueError:
        return {}
    return value if isinstance(value, dict) else {}
