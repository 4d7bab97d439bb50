"""``make demo``: the product end to end on simulated robot logs, one real `awh` command at a time.

Each step prints the command it runs, so what the demo does a user can do by hand. The demo
warehouse and logs live under ``./demo`` (``DEMO_DIR`` to move them), recreated on every run.

Run with ``python -m pipeline.demo``.
"""

from __future__ import annotations

import os
import shlex
import shutil
import sys
from pathlib import Path

import click

from pipeline.cli import main as awh

EXAMPLE_QUERIES = (
    ("Tables of the warehouse and their row counts",
     "SELECT table_name, estimated_size AS rows FROM duckdb_tables() "
     "UNION ALL SELECT view_name, NULL FROM duckdb_views() WHERE NOT internal "
     "ORDER BY table_name"),
    ("Stage runs recorded in the ledger",
     "SELECT stage, status, started FROM runs ORDER BY started"),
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
    warehouse = str(demo_dir / "warehouse")
    _step("Create a warehouse with the paper's parameters", "--warehouse", warehouse, "init")
    _step("What is in it", "--warehouse", warehouse, "status")
    for title, query in EXAMPLE_QUERIES:
        _step(title, "--warehouse", warehouse, "sql", query)
    click.echo(
        "\nThe simulator, ingest and the nightly pipeline are not built yet: the demo stops "
        "after the warehouse core.\nQuery it yourself with: "
        f"awh --warehouse {warehouse} sql 'SELECT ...'"
    )


if __name__ == "__main__":
    run_demo(Path(os.environ.get("DEMO_DIR", "demo")).absolute())
