"""Options shared by several ``awh`` commands (in their own module so that command groups
defined elsewhere can use them without importing ``pipeline.cli``)."""

from __future__ import annotations

import datetime as dt

import click

from pipeline.executor import ExecutorSpec


def executor_options(command):
    """``--executor``, ``--scheduler`` and ``--workers``, for the commands that fan out."""
    command = click.option("--scheduler", metavar="ADDRESS", default=None,
                           help="Address of a `dask scheduler` (tcp://HOST:PORT), whose "
                                "workers see the warehouse and the logs at the same paths "
                                "(default: a local cluster).")(command)
    command = click.option("--executor", "executor_kind", type=click.Choice(["local", "dask"]),
                           default="local", show_default=True,
                           help="Where per-source and per-document work runs.")(command)
    return click.option("--workers", "-j", type=click.IntRange(min=0), default=0,
                        help="Worker processes (0: one per core; with --scheduler, the "
                             "cluster's workers).")(command)


def quiet_period_option(command):
    """``--quiet-period SECONDS``: ``ingest.quiet_period_s`` for this run only."""
    return click.option("--quiet-period", "quiet_period", type=click.FloatRange(min=0),
                        default=None, metavar="SECONDS",
                        help="Read sources whose files have not changed for this long "
                             "(default: ingest.quiet_period_s; 0: read everything now).")(command)


def executor_spec(kind: str, workers: int, scheduler: str | None) -> ExecutorSpec:
    return ExecutorSpec(kind=kind, workers=workers, scheduler=scheduler)


def parse_date(_ctx: click.Context, _param: click.Parameter, value: str | None
               ) -> dt.date | None:
    """A click callback: ``YYYY-MM-DD`` to a date, or a usage error that says the format."""
    if value is None:
        return None
    try:
        return dt.date.fromisoformat(value)
    except ValueError:
        raise click.BadParameter(f"{value!r} is not a date; write it as YYYY-MM-DD") from None
