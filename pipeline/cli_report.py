"""``awh report``: the night's report, the experiments report and the index of all reports.

``pipeline.cli`` registers this group, so nothing here imports ``pipeline.cli``: the date option
comes from :mod:`pipeline.cli_options` and the CLI state arrives through ``click.pass_obj``.
"""

from __future__ import annotations

import click

from pipeline.cli_options import parse_date


def _open(state):
    from pipeline.workspace import open_warehouse

    return open_warehouse(state.root)


@click.group(invoke_without_command=True)
@click.option("--date", "date", callback=parse_date, default=None, metavar="YYYY-MM-DD",
              help="Write the report of this night, YYYY-MM-DD.")
@click.pass_context
def report(ctx: click.Context, date) -> None:
    """HTML reports: a night's (--date D), the experiments', the index."""
    if ctx.invoked_subcommand is not None:
        if date is not None:
            raise click.UsageError("--date belongs to `awh report` itself, not to its "
                                   "subcommands")
        return
    if date is None:
        raise click.UsageError("give --date D for a night's report, or a subcommand "
                               "(`awh report experiments`, `awh report index`)")
    from pipeline.reporting import write_daily_report
    from reports.index import index_path

    warehouse, config = _open(ctx.obj)
    path = write_daily_report(warehouse, config, date)
    click.echo(f"wrote the report of {date}: {path}")
    click.echo(f"  index: {index_path(warehouse)}")


@report.command("experiments")
@click.pass_obj
def report_experiments(state) -> None:
    """Tables 1 to 3, the sensitivity table and the figures, beside the paper's."""
    from pipeline.reporting import write_experiments_report
    from reports.index import index_path

    warehouse, config = _open(state)
    path = write_experiments_report(warehouse, config)
    click.echo(f"wrote the experiments report: {path}")
    click.echo(f"  index: {index_path(warehouse)}")


@report.command("index")
@click.pass_obj
def report_index(state) -> None:
    """Rewrite the index page of every report on disk."""
    from pipeline.reporting import write_index

    warehouse, config = _open(state)
    click.echo(f"wrote the index: {write_index(warehouse, config)}")
