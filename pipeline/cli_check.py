"""``awh check``: read every file of the warehouse and list the damaged ones, with what to do.

``pipeline.cli`` registers this command, so nothing here imports ``pipeline.cli``: the CLI state
arrives through ``click.pass_obj``, and damage is reported by raising a
:class:`~pipeline.check.DamageFoundError`, which the command line turns into its error status.
"""

from __future__ import annotations

import click


@click.command()
@click.option("--quick", "depth", flag_value="quick",
              help="Footers and schemas only; of a model snapshot only its zip directory.")
@click.option("--deep", "depth", flag_value="deep",
              help="Also decode every row group of every Parquet file (reads every byte).")
@click.pass_obj
def check(state, depth: str | None) -> None:
    """Check every file of the warehouse: lake, run ledger, model snapshots, catalog.

    By default the Parquet footers and schemas are read (no data pages) and every model
    snapshot is loaded. Each damaged file gets one line: the file, what is wrong, and the
    command that writes it again. Exits non-zero when anything is damaged.
    """
    from pipeline.check import DamageFoundError, Depth, check_warehouse
    from pipeline.workspace import open_warehouse

    warehouse, _ = open_warehouse(state.root)
    report = check_warehouse(warehouse, Depth(depth or Depth.FOOTERS))
    for damage in report.damage:
        click.echo(damage.line())
    click.echo(report.summary())
    if report.damage:
        raise DamageFoundError(len(report.damage))
