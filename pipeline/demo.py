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

START = dt.date(2026, 12, 7)
DAYS = 7

EXAMPLE_QUERIES = (
    ("Observations and documents per day",
     "SELECT o.date, count(DISTINCT o.obs_id) AS observations, "
     "count(*) FILTER (WHERE d.segmentation = 'clip') AS clips, "
     "sum(o.n_frames) FILTER (WHERE d.segmentation = 'whole') AS frames "
     "FROM observations o JOIN documents d USING (obs_id) GROUP BY o.date ORDER BY o.date"),
    ("Which key object do hands touch most, by hour of day",
     "SELECT hour(o.start_time) AS hour, i.object, count(*) AS touches "
     "FROM qsr_intervals i JOIN documents d USING (doc_id) JOIN observations o USING (obs_id) "
     "WHERE i.graph = 'map' AND i.value LIKE 'touch|%' AND d.segmentation = 'whole' "
     "GROUP BY 1, 2 QUALIFY row_number() OVER (PARTITION BY hour ORDER BY touches DESC) = 1 "
     "ORDER BY hour"),
    ("The most frequent codewords of the week",
     "SELECT c.text, sum(n.count) AS occurrences, count(DISTINCT n.doc_id) AS documents "
     "FROM codeword_counts n JOIN codebook c USING (codeword_id) "
     "WHERE n.doc_id LIKE '%/whole' GROUP BY c.text ORDER BY documents DESC LIMIT 5"),
)


def _step(title: str, *args: str) -> None:
    click.echo(f"\n== {title}\n$ awh {shlex.join(args)}")
    status = awh(list(args))
    if status != 0:
        click.echo(f"demo: `awh {shlex.join(args)}` failed (exit {status})", err=True)
        sys.exit(status)


def run_demo(demo_dir: Path) -> None:
    """Recreate ``demo_dir`` and run every stage that exists on it."""
    if demo_dir.exists():
        shutil.rmtree(demo_dir)
    demo_dir.mkdir(parents=True)
    logs, warehouse = demo_dir / "logs", demo_dir / "warehouse"
    w = ("--warehouse", str(warehouse))
    _step("Simulate a robot watching a kitchen for a week", "simulate", "--out", str(logs),
          "--days", str(DAYS), "--start-date", START.isoformat())
    _step("Create a warehouse with the paper's parameters", *w, "init")
    _step("Ingest the logs and the ground-truth annotations", *w, "ingest", str(logs))
    _step("Import the 12 manual key objects", *w, "objects", "import",
          str(logs / "ground_truth" / "key_objects.yaml"), "--date", START.isoformat())
    for day in range(DAYS):
        date = (START + dt.timedelta(days=day)).isoformat()
        _step(f"Encode {date}: observations, poses, QSRs, interval graphs, codewords", *w,
              "transform", "--date", date)
    _step("What is in the warehouse", *w, "status")
    for title, query in EXAMPLE_QUERIES:
        _step(title, *w, "sql", query)
    click.echo(
        "\nThe topic models, the nightly run and the reports are not built yet: the demo stops "
        "after the encoding.\nQuery the warehouse yourself with: "
        f"awh --warehouse {warehouse} sql 'SELECT ...'"
    )


if __name__ == "__main__":
    run_demo(Path(os.environ.get("DEMO_DIR", "demo")).absolute())
