"""``make demo``: the product end to end on simulated robot logs, one real `awh` command at a time.

Each step prints the command it runs, so what the demo does a user can do by hand. The demo
warehouse and logs live under ``./demo`` (``DEMO_DIR`` to move them), recreated on every run.

Run with ``python -m pipeline.demo``.
"""

from __future__ import annotations

import datetime as dt
import os
import shlex
import shutil
import sys
from pathlib import Path

import click

from pipeline.cli import main as awh
from simulate.cad120_set import RECORDING_DAYS

START = dt.date(2026, 12, 7)
DAYS = 7
TIME_ZONE = "America/New_York"

ACTIVITY_SUMMARY = (
    "SELECT topic_id, any_value(topic_name) AS activity, count(*) AS documents, "
    "round(avg(proportion), 2) AS mean_share, min(date) AS first_night "
    "FROM activities GROUP BY topic_id ORDER BY documents DESC")

EXAMPLE_QUERIES = (
    ("Activities at each key object by hour of day",
     "SELECT o AS key_object, hour(start_time) AS hour, count(*) AS activities "
     "FROM activities, unnest(key_objects) AS t(o) GROUP BY ALL ORDER BY key_object, hour "
     "LIMIT 20"),
    ("Time spent near each key object per day (minutes)",
     "SELECT o.date, i.object, round(sum((i.end_frame - i.start_frame + 1) * "
     "(o.end_ns - o.start_ns) / greatest(o.n_frames - 1, 1)) / 60e9, 1) AS minutes "
     "FROM qsr_intervals i JOIN documents d USING (doc_id) "
     "JOIN observations o USING (obs_id) WHERE i.graph = 'map' AND i.subject = 'torso' "
     "AND (i.value LIKE 'touch|%' OR i.value LIKE 'near|%') AND d.segmentation = 'whole' "
     "GROUP BY ALL ORDER BY o.date, minutes DESC LIMIT 20"),
    ("Topics added or pruned this week",
     "WITH nightly AS (SELECT DISTINCT date, topic_id FROM topic_words "
     "WHERE run_id LIKE 'vb:%') "
     "SELECT n.date, 'added' AS change, n.topic_id FROM nightly n WHERE NOT EXISTS "
     "(SELECT 1 FROM nightly p WHERE p.date = n.date - 1 AND p.topic_id = n.topic_id) "
     "AND n.date > (SELECT min(date) FROM nightly) "
     "UNION ALL SELECT p.date + 1, 'pruned', p.topic_id FROM nightly p WHERE NOT EXISTS "
     "(SELECT 1 FROM nightly n WHERE n.date = p.date + 1 AND n.topic_id = p.topic_id) "
     "AND p.date < (SELECT max(date) FROM nightly) ORDER BY 1, 2, 3"),
)


def _step(title: str, *args: str) -> None:
    click.echo(f"\n== {title}\n$ awh {shlex.join(args)}")
    status = awh(list(args))
    if status != 0:
        click.echo(f"demo: `awh {shlex.join(args)}` failed (exit {status})", err=True)
        sys.exit(status)


def _cad120(folder: Path) -> None:
    """The paper's first benchmark on a CAD-120-shaped set: ingest it as the real dataset would
    be, encode it under the paper's CAD-120 settings, and run Table 1's CAD-120 row."""
    data, w = folder / "data", ("--warehouse", str(folder / "warehouse"))
    _step("Simulate a CAD-120-shaped dataset (4 subjects, the 10 activities once each, objects "
          "that move)", "simulate", "--format", "cad120", "--out", str(data),
          "--videos-per-activity", "1")
    _step("A warehouse with the paper's CAD-120 settings", *w, "init", "--config", "cad120")
    _step("Ingest the dataset's folders", *w, "ingest", str(data), "--quiet-period", "0")
    # A video's id is its start time, so each simulated subject's videos fall on their day.
    for day in sorted(RECORDING_DAYS.values()):
        _step(f"Encode the videos of {day} against their moving objects", *w, "transform",
              "--date", day.isoformat())
    _step("Experiment 1 on CAD-120: the paper's Table 1, CAD-120 row", *w, "experiment", "exp1")


def run_demo(demo_dir: Path) -> None:
    """Recreate ``demo_dir`` and run every stage that exists on it."""
    if demo_dir.exists():
        shutil.rmtree(demo_dir)
    demo_dir.mkdir(parents=True)
    logs, warehouse = demo_dir / "logs", demo_dir / "warehouse"
    w = ("--warehouse", str(warehouse))
    _step("Simulate a robot watching a kitchen for a week, as its recorder logs it: a recording "
          "a day from the morning sweep past midnight, split every 10 minutes, in New York",
          "simulate", "--out", str(logs), "--days", str(DAYS), "--start-date", START.isoformat(),
          "--layout", "deployment", "--time-zone", TIME_ZONE, "--split-minutes", "10")
    config = demo_dir / "awh.toml"
    config.write_text(f'[warehouse]\ntime_zone = "{TIME_ZONE}"\n', encoding="utf-8")
    _step("Create a warehouse with the paper's parameters, its days in New York time", *w,
          "init", "--config", str(config))
    _step("Import the 12 manual key objects", *w, "objects", "import",
          str(logs / "ground_truth" / "key_objects.yaml"), "--date", START.isoformat())
    for day in range(DAYS):
        date = (START + dt.timedelta(days=day)).isoformat()
        _step(f"Night {date}: ingest what is new, encode the day, update the activity model",
              *w, "nightly", "--date", date, "--inbox", str(logs), "--quiet-period", "0")
    _step("What is in the warehouse", *w, "status")
    _step("The activities the robot learned this week", *w, "sql", ACTIVITY_SUMMARY)
    for title, query in EXAMPLE_QUERIES:
        _step(title, *w, "sql", query)
    _step("Experiment 1: the paper's Table 1 on the annotated clips", *w, "experiment", "exp1")
    _step("Experiment 3: incremental against batch learning", *w, "experiment", "exp3")
    _step("Online VB under the paper's settings and the configured ones", *w, "experiment",
          "vbstudy", "--grid", "quick")
    _step("The experiments report", *w, "report", "experiments")
    _cad120(demo_dir / "cad120")
    click.echo(f"\nQuery the warehouse yourself with: awh --warehouse {warehouse} sql 'SELECT ...'")
    click.echo(f"Reports (open in a browser): {warehouse / 'reports' / 'index.html'}")


if __name__ == "__main__":
    run_demo(Path(os.environ.get("DEMO_DIR", "demo")).absolute())
