"""The night's report: what the robot saw on one date and what the model learned from it.

Every number and figure comes from a query over the catalog (one
:class:`~warehouse.catalog.CatalogReader` for the page), read for one ``date`` partition, sorted,
and rendered without any clock: the same warehouse gives the same bytes.
"""

from __future__ import annotations

import datetime as dt
import json
import os
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from warehouse.catalog import CatalogReader
from warehouse.lake import Warehouse

from . import figures, html
from .context import ReportSettings, lit, params_of, provenance_section, rows
from .errors import NoNightError
from .words import codeword_sentence

TOP_ACTIVITIES = 10
TIMELINE_STACKS = 8
EXAMPLE_CODEWORDS = 3
NEW_CODEWORDS_SHOWN = 12
MAP_CELL_M = 0.25
MAP_DATES_PER_QUERY = 8
RECENT_DAYS = 31
HAND_JOINTS = ("left_hand", "right_hand")
SECTIONS = (
    ("overview", "The night in numbers"),
    ("timeline", "Activity timeline by hour"),
    ("activities", "Top activities"),
    ("map", "Where people stood and where hands went"),
    ("topics", "Topics added and pruned"),
    ("codewords", "New codewords"),
    ("warnings", "Warnings"),
    ("provenance", "Provenance"),
)
"""(anchor, heading) of each section, in page order."""


def _nights(warehouse: Warehouse) -> list[dt.date]:
    """The dates with observations or documents: the lake's partitions, which is what the
    catalog's views read (a query would open a footer of every partition)."""
    return sorted(set(warehouse.partitions("observations")) |
                  set(warehouse.partitions("documents")))


def _overview(db: CatalogReader, d: dt.date) -> tuple[str, dict[str, Any]]:
    obs = rows(db, f"SELECT status, count(*) AS n, coalesce(sum(n_frames), 0) AS frames "
                   f"FROM night.observations WHERE date = {lit(d)} GROUP BY status "
                   "ORDER BY status")
    docs = rows(db, f"SELECT segmentation, count(*) AS n FROM night.documents "
                    f"WHERE date = {lit(d)} GROUP BY segmentation ORDER BY segmentation")
    sources = rows(db, f"SELECT count(*) AS n, coalesce(sum(size), 0) AS bytes "
                       f"FROM night.raw_files WHERE date = {lit(d)}")[0]
    model = rows(db, f"SELECT topics, vocabulary_size, n_documents FROM night.model_runs "
                     f"WHERE date = {lit(d)} AND run_id = {lit('vb:' + d.isoformat())} "
                     "ORDER BY run_id")
    by_status = {r["status"]: r for r in obs}
    ok = by_status.get("ok", {"n": 0, "frames": 0})
    failed = sum(r["n"] for s, r in by_status.items() if s != "ok")
    facts = {"observations": ok["n"], "failed": failed}
    items = [("observations", f"{ok['n']:,}"), ("failed observations", f"{failed:,}"),
             ("frames", f"{ok['frames']:,}")]
    items += [(f"{r['segmentation']} documents", f"{r['n']:,}") for r in docs]
    items.append(("source files", f"{sources['n']:,}"))
    if model:
        items += [("topics tonight", f"{model[0]['topics']:,}"),
                  ("model vocabulary", f"{model[0]['vocabulary_size']:,}")]
    body = html.cards(items)
    if not model:
        body += html.para(f"No nightly model run for {d} (run_id vb:{d}): run "
                          f"`awh nightly --date {d}`.", "note")
    return body, facts


def _activities_sql(d: dt.date, tz: str) -> str:
    return f"""
        SELECT topic_id, topic_name, proportion, key_objects,
               hour(timezone({lit(tz)}, start_time)) AS hour, doc_id
        FROM activities WHERE date = {lit(d)} ORDER BY doc_id"""


def _ranked_topics(activities: list[dict[str, Any]]) -> list[tuple[int, str, int]]:
    """(topic id, name, documents) by documents, most first, ties by topic id."""
    counts = Counter(r["topic_id"] for r in activities)
    names = {r["topic_id"]: r["topic_name"] for r in activities}
    return sorted(((t, names[t], n) for t, n in counts.items()), key=lambda x: (-x[2], x[0]))


def _timeline(activities: list[dict[str, Any]], tz: str, sql: str) -> str:
    if not activities:
        return html.para("No activities on this night.", "note")
    ranked = _ranked_topics(activities)
    shown = [t for t, _, _ in ranked[:TIMELINE_STACKS]]
    hours = list(range(24))
    series = []
    for t, name, _ in ranked[:TIMELINE_STACKS]:
        values = np.zeros(24)
        for r in activities:
            if r["topic_id"] == t:
                values[r["hour"]] += 1
        series.append((f"{t}: {name}", values))
    rest = np.zeros(24)
    for r in activities:
        if r["topic_id"] not in shown:
            rest[r["hour"]] += 1
    if rest.any():
        series.append(("other activities", rest))
    png = figures.timeline(hours, series)
    busiest = max(range(24), key=lambda h: (sum(v[h] for _, v in series), -h))
    return html.figure(png, "stacked bars of observations per hour of the day, by activity",
                       f"Observations by the hour they started ({tz}), coloured by their "
                       f"dominant activity; the busiest hour was {busiest:02d}:00."
                       ) + html.sql_block(sql)


def _examples(db: CatalogReader, d: dt.date, topics: list[int],
              texts: Path | None) -> dict[int, list[str]]:
    """The heaviest codewords of each of ``topics`` in night ``d``'s model, naming a key object
    first. Their texts come from ``texts`` (the model's vocabulary that night, a small file)
    when there is one: the codebook holds every codeword of every night."""
    if not topics:
        return {}
    wanted = ", ".join(str(t) for t in topics)
    words = (f"(SELECT codeword_id, text FROM read_parquet({lit(str(texts))}))"
             if texts is not None else "codebook")
    found = rows(db, f"""
        WITH ranked AS (
          SELECT w.topic_id, w.codeword_id, w.weight, c.text,
                 row_number() OVER (PARTITION BY w.topic_id
                                    ORDER BY (c.text LIKE 'map:%' OR c.text LIKE '% map:%')
                                             DESC, w.weight DESC, w.codeword_id) AS k
          FROM topic_words w JOIN {words} c USING (codeword_id)
          WHERE w.date = {lit(d)} AND w.run_id = {lit("vb:" + d.isoformat())}
            AND w.topic_id IN ({wanted}))
        SELECT topic_id, text FROM ranked WHERE k <= {EXAMPLE_CODEWORDS}
        ORDER BY topic_id, k""")
    out: dict[int, list[str]] = {}
    for r in found:
        out.setdefault(r["topic_id"], []).append(r["text"])
    return out


def _activities_section(db: CatalogReader, d: dt.date, activities: list[dict[str, Any]],
                        texts: Path | None) -> str:
    if not activities:
        return html.para("No activities on this night.", "note")
    ranked = _ranked_topics(activities)[:TOP_ACTIVITIES]
    examples = _examples(db, d, [t for t, _, _ in ranked], texts)
    table_rows = []
    for t, name, n in ranked:
        mine = [r for r in activities if r["topic_id"] == t]
        share = float(np.mean(sorted(r["proportion"] for r in mine)))
        objects = Counter(o for r in mine for o in (r["key_objects"] or []))
        top_objects = ", ".join(o.replace("_", " ") for o, _ in
                                sorted(objects.items(), key=lambda kv: (-kv[1], kv[0]))[:3])
        sentences = "".join(f"<li>{html.esc(codeword_sentence(text))}</li>"
                            for text in examples.get(t, []))
        table_rows.append([html.num(t), html.cell(name.replace("_", " ")), html.num(n),
                           html.num(share), top_objects or "none",
                           html.Cell(f"<ul>{sentences}</ul>" if sentences else "")])
    png = figures.hbars([f"{t}: {name}" for t, name, _ in ranked], [n for *_, n in ranked],
                        "observations")
    return (html.figure(png, "bars of observations per activity",
                        "Observations whose dominant topic is each activity.")
            + html.table(["topic", "activity", "observations", "mean share",
                          "key objects involved",
                          "what it looks like (its heaviest codewords naming a key object)"],
                         table_rows, wide=True))


def _objects(db: CatalogReader, d: dt.date, source: str) -> list[dict[str, Any]]:
    """The key objects of the newest map on or before ``d`` from ``source``, else from either
    source (the configured one may have no map yet). The map dates are looked up newest first,
    a few partitions at a time: a learned map may be dated every night."""
    dates = sorted((p for p in db.warehouse.partitions("key_objects") if p <= d), reverse=True)
    for which in (f"source = {lit(source)}", "true"):
        for start in range(0, len(dates), MAP_DATES_PER_QUERY):
            listed = ", ".join(lit(p) for p in dates[start:start + MAP_DATES_PER_QUERY])
            newest = rows(db, f"SELECT max(date) AS d FROM key_objects "
                              f"WHERE date IN ({listed}) AND {which}")[0]["d"]
            if newest is not None:
                return rows(db, f"""
                    SELECT name, x, y, extent_x, extent_y, source, date FROM key_objects
                    WHERE date = {lit(newest)} AND {which} ORDER BY name, object_id""")
    return []


# The tables the night's own queries read as ``night.<table>`` (reports.context.CatalogReader).
NIGHT_TABLES = ("observations", "documents", "raw_files", "model_runs", "dead_letters")


def _bins_sql(d: dt.date, joints: tuple[str, ...]) -> str:
    names = ", ".join(lit(j) for j in joints)
    return f"""
        SELECT floor(x / {MAP_CELL_M}) AS gx, floor(y / {MAP_CELL_M}) AS gy, count(*) AS n
        FROM poses WHERE date = {lit(d)} AND joint IN ({names})
          AND x IS NOT NULL AND y IS NOT NULL AND isfinite(x) AND isfinite(y)
        GROUP BY ALL ORDER BY gx, gy"""


def _bins(db: CatalogReader, d: dt.date, joints: tuple[str, ...]) -> tuple[Any, Any, Any]:
    found = rows(db, _bins_sql(d, joints))
    gx = np.array([r["gx"] for r in found], float) * MAP_CELL_M
    gy = np.array([r["gy"] for r in found], float) * MAP_CELL_M
    return gx, gy, np.array([r["n"] for r in found], float)


def _map_section(db: CatalogReader, d: dt.date, settings: ReportSettings) -> str:
    objects = _objects(db, d, settings.objects_source)
    stand = _bins(db, d, ("torso",))
    hands = _bins(db, d, HAND_JOINTS)
    robot = rows(db, f"SELECT DISTINCT robot_x, robot_y FROM night.observations "
                     f"WHERE date = {lit(d)} AND robot_x IS NOT NULL "
                     "ORDER BY robot_x, robot_y")
    if not objects and not len(stand[0]):
        return html.para("No key objects and no poses for this night.", "note")
    png = figures.floor_map(
        [(o["name"], o["x"], o["y"], o["extent_x"] or 0.0, o["extent_y"] or 0.0)
         for o in objects], stand, hands, MAP_CELL_M,
        (np.array([r["robot_x"] for r in robot]), np.array([r["robot_y"] for r in robot])))
    where = (f"{objects[0]['source']} key objects of {objects[0]['date']}" if objects
             else "no key objects")
    return (html.figure(png, "top-down map of the key objects with heat maps of torso and hand "
                             "positions",
                        f"Map frame, metres, {MAP_CELL_M:g} m cells; numbered outlines: {where} "
                        "(the table below names them); triangles: where the robot stood.")
            + html.sql_block(_bins_sql(d, HAND_JOINTS))
            + html.table(["#", "key object", "x (m)", "y (m)", "source"],
                         [[html.num(k), o["name"].replace("_", " "), html.num(o["x"]),
                           html.num(o["y"]), o["source"]]
                          for k, o in enumerate(objects, start=1)]))


def _topic_changes(db: CatalogReader, d: dt.date) -> str:
    # Tonight's run and the one before it, looked for in the last weeks first: the partitions
    # a query reads are the ones its date filter names.
    recent = d - dt.timedelta(days=RECENT_DAYS)
    runs = []
    for since in (f"AND date >= {lit(recent)}", ""):
        runs = rows(db, f"SELECT date, run_id, params FROM model_runs "
                        f"WHERE run_id LIKE 'vb:%' AND date <= {lit(d)} {since} "
                        "ORDER BY date DESC, run_id LIMIT 2")
        if len(runs) == 2 or (runs and runs[0]["date"] != d):
            break
    if not runs or runs[0]["date"] != d:
        return html.para(f"No nightly model run for {d}.", "note")
    now = params_of(runs[0]["params"]).get("topic_names", {})
    topics_now = {int(k): v for k, v in now.items()}
    if len(runs) == 1:
        return html.para(f"The first night: {len(topics_now)} topics seeded by Gibbs "
                         "sampling; nothing added or pruned.")
    before = {int(k): v for k, v in params_of(runs[1]["params"]).get("topic_names",
                                                                      {}).items()}
    added = sorted(set(topics_now) - set(before))
    pruned = sorted(set(before) - set(topics_now))
    lines = [["added", html.num(t), topics_now[t].replace("_", " ")] for t in added]
    lines += [["pruned", html.num(t), before[t].replace("_", " ")] for t in pruned]
    text = html.para(f"Against the model of {runs[1]['date']}: {len(added)} added, "
                     f"{len(pruned)} pruned; {len(topics_now)} topics now.")
    if not lines:
        return text
    return text + html.table(["change", "topic", "name"], lines)


def _codewords(db: CatalogReader, d: dt.date) -> str:
    # The partition date is the first_seen date (filtering on it reads only that partition).
    total = rows(db, f"SELECT count(*) FILTER (WHERE date = {lit(d)}) AS new, "
                     f"count(*) AS total FROM codebook WHERE date <= {lit(d)}")[0]
    top = rows(db, f"""
        SELECT c.codeword_id, c.text, c.length, sum(n.count) AS occurrences,
               count(DISTINCT n.doc_id) AS documents
        FROM codebook c JOIN codeword_counts n ON n.codeword_id = c.codeword_id
             AND n.date = {lit(d)}
        WHERE c.date = {lit(d)}
        GROUP BY ALL ORDER BY occurrences DESC, documents DESC, c.codeword_id
        LIMIT {NEW_CODEWORDS_SHOWN}""")
    body = html.para(f"{total['new']:,} codewords were seen for the first time on this night; "
                     f"the codebook holds {total['total']:,} up to it.")
    if top:
        body += html.table(
            ["in plain words", "canonical text", "length", "occurrences", "documents"],
            [[codeword_sentence(r["text"]), html.Cell(f"<code>{html.esc(r['text'])}</code>"),
              html.num(int(r["length"])), html.num(int(r["occurrences"])),
              html.num(int(r["documents"]))] for r in top], wide=True)
    return body


def _warnings(db: CatalogReader, d: dt.date) -> tuple[str, int]:
    partial = rows(db, f"SELECT path, format, status, error FROM night.raw_files "
                       f"WHERE date = {lit(d)} AND status <> 'ok' ORDER BY path")
    dead = rows(db, f"""
        SELECT file_id, topic, msgtype, error, count(*) AS n FROM night.dead_letters
        WHERE date = {lit(d)} GROUP BY ALL ORDER BY n DESC, 1, 2, 3, 4""")
    if dead:
        # A source's row may be in any earlier partition: only looked up when needed.
        ids = ", ".join(lit(i) for i in sorted({r["file_id"] for r in dead}))
        paths = {r["file_id"]: r["path"] for r in rows(db, f"""
            SELECT DISTINCT file_id, path FROM raw_files WHERE file_id IN ({ids})
            ORDER BY 1, 2""")}
        dead = sorted(({**r, "path": paths.get(r["file_id"])} for r in dead),
                      key=lambda r: (-r["n"], r["path"] or "", r["topic"] or "",
                                     r["msgtype"] or "", r["error"] or ""))
    failed = rows(db, f"SELECT obs_id, error FROM night.observations "
                      f"WHERE date = {lit(d)} AND status <> 'ok' ORDER BY obs_id")
    parts, count = [], len(partial) + len(dead) + len(failed)
    parts.append("<h3>Sources not read in full</h3>")
    parts.append(html.table(["source", "format", "status", "error"],
                            [[os.path.basename(r["path"] or ""), r["format"],
                              html.cell(r["status"], "bad" if r["status"] == "failed"
                                        else "warn"), r["error"] or ""] for r in partial],
                            wide=True)
                 if partial else html.para("None: every source was read in full.", "ok"))
    parts.append("<h3>Dead letters (messages that failed to decode)</h3>")
    parts.append(html.table(["source", "topic", "message type", "error", "messages"],
                            [[os.path.basename(r["path"] or ""), r["topic"], r["msgtype"],
                              r["error"], html.num(int(r["n"]))] for r in dead], wide=True)
                 if dead else html.para("None.", "ok"))
    parts.append("<h3>Failed observations</h3>")
    parts.append(html.table(["observation", "error"],
                            [[r["obs_id"], r["error"] or ""] for r in failed])
                 if failed else html.para("None.", "ok"))
    lead = (html.para(f"{count} warnings on this night.", "warn") if count
            else html.para("No warnings on this night.", "ok"))
    return lead + "\n".join(parts), count


def _inputs(db: CatalogReader, d: dt.date) -> list[tuple[str, str, str]]:
    stages = rows(db, f"""
        SELECT stage, input_fingerprint, code_version FROM (
          SELECT stage, input_fingerprint, code_version,
                 row_number() OVER (PARTITION BY stage ORDER BY started_ns DESC, run_id DESC)
                   AS k
          FROM runs WHERE partition_date = {lit(d)} AND status = 'ok')
        WHERE k = 1 AND input_fingerprint IS NOT NULL ORDER BY stage""")
    sources = rows(db, f"SELECT path, sha256, code_version FROM night.raw_files "
                       f"WHERE date = {lit(d)} ORDER BY path, sha256")
    found = [(f"stage {r['stage']} of {d}", r["input_fingerprint"], r["code_version"] or "")
             for r in stages]
    found += [(f"source {os.path.basename(r['path'] or '')}", f"sha256 {r['sha256'][:16]}",
               r["code_version"] or "") for r in sources]
    model = rows(db, f"SELECT run_id, input_fingerprint, code_version FROM night.model_runs "
                     f"WHERE date = {lit(d)} AND run_id = {lit('vb:' + d.isoformat())}")
    found += [(f"model run {r['run_id']}", r["input_fingerprint"] or "", r["code_version"] or "")
              for r in model]
    return found


def daily_report(warehouse: Warehouse, date: dt.date, settings: ReportSettings,
                 texts: Path | None = None) -> str:
    """The HTML of night ``date``'s report.

    ``texts``, when given, is a Parquet file of (codeword_id, text) holding the texts of night
    ``date``'s model vocabulary (the model stage keeps one beside its snapshot).

    Raises :class:`~reports.errors.NoNightError` when the warehouse holds nothing for ``date``.
    """
    nights = _nights(warehouse)
    if date not in nights:
        raise NoNightError(date, nights)
    # The night's own queries read ``night.<table>``, its partitions alone; the SQL a report
    # shows its reader names the catalog's views, which `awh sql` has.
    with CatalogReader(warehouse, allow_files=[texts.parent] if texts else (),
                       night=date, night_tables=NIGHT_TABLES) as db:
        overview, facts = _overview(db, date)
        activities_sql = _activities_sql(date, settings.time_zone)
        activities = rows(db, activities_sql)
        warnings, n_warnings = _warnings(db, date)
        bodies = {
            "overview": overview,
            "timeline": _timeline(activities, settings.time_zone, activities_sql),
            "activities": _activities_section(db, date, activities, texts),
            "map": _map_section(db, date, settings),
            "topics": _topic_changes(db, date),
            "codewords": _codewords(db, date),
            "warnings": warnings,
        }
        inputs = _inputs(db, date)
    sections = [html.Section(a, t, bodies[a]) for a, t in SECTIONS if a in bodies]
    sections.append(provenance_section(settings, inputs))
    lead = (f"{facts['observations']:,} people observed, {len(activities):,} activities, "
            f"{n_warnings} warnings.")
    ranked = _ranked_topics(activities)
    index_facts = {"observations": facts["observations"], "activities": len(activities),
                   "top": ranked[0][1] if ranked else None}
    return html.page(f"Night of {date.isoformat()}", lead, sections,
                     footer="activity warehouse: the night's report",
                     back_link="../index.html",
                     facts=json.dumps(index_facts, sort_keys=True))
