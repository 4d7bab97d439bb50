"""The ``awh`` command line. It parses options and hands over to one function per command.

Every error the project raises on purpose (:class:`warehouse.errors.AwhError`) is printed as one
line on stderr with exit status 1; anything else is a bug, printed as one line too unless
``--debug`` asks for the traceback. Ctrl-C exits with 130, and SIGTERM or SIGHUP stop the command
cleanly (:mod:`pipeline.signals`) with 128 + the signal's number.
"""

from __future__ import annotations

import logging
import shlex
import sys
from pathlib import Path

import click

from pipeline.cli_options import executor_options, parse_date, quiet_period_option
from pipeline.cli_options import executor_spec as _executor_spec
from pipeline.signals import Stopped, stop_on_signals
from warehouse.errors import AwhError

EXIT_ERROR = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130


class CliState:
    """What the group's options leave for the commands."""

    def __init__(self, warehouse: str | None, debug: bool) -> None:
        self.warehouse_option = warehouse
        self.debug = debug

    @property
    def root(self) -> Path:
        from pipeline.workspace import resolve_root

        return resolve_root(self.warehouse_option)


pass_state = click.make_pass_decorator(CliState)


def _print_version(ctx: click.Context, _param: click.Parameter, value: bool) -> None:
    if not value or ctx.resilient_parsing:
        return
    import importlib.metadata

    from warehouse.ledger import code_version

    click.echo(f"awh {importlib.metadata.version('activity-warehouse')} ({code_version()})")
    ctx.exit()


@click.group(context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100})
@click.option("--warehouse", "-w", metavar="DIR", envvar="AWH_WAREHOUSE", show_envvar=True,
              help="Warehouse root (default ./warehouse).")
@click.option("--debug", is_flag=True, help="Show tracebacks and debug logs.")
@click.option("--verbose", "-v", is_flag=True, help="Show info logs.")
@click.option("--version", is_flag=True, expose_value=False, is_eager=True,
              callback=_print_version, help="Show the version and exit.")
@click.pass_context
def cli(ctx: click.Context, warehouse: str | None, debug: bool, verbose: bool) -> None:
    """activity-warehouse: robot logs in, human activities out, queryable in SQL."""
    level = logging.DEBUG if debug else logging.INFO if verbose else logging.WARNING
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s", force=True)
    # Progress lines are the plain-text progress bar: always on (DESIGN §13).
    logging.getLogger("awh.progress").setLevel(logging.DEBUG if debug else logging.INFO)
    ctx.obj = CliState(warehouse, debug)


@cli.command()
@click.option("--config", "config_file", metavar="FILE|NAME",
              help="awh.toml to build the warehouse with, or a named configuration (cad120: "
              "the paper's CAD-120 settings); default: the paper's parameters.")
@pass_state
def init(state: CliState, config_file: str | None) -> None:
    """Create a warehouse with its configuration."""
    from pipeline.config import Config
    from pipeline.named_configs import resolve_config
    from pipeline.workspace import init_warehouse

    config = resolve_config(config_file)[0] if config_file else Config()
    result = init_warehouse(state.root, config)
    if result.created:
        click.echo(f"created warehouse {result.warehouse.root}")
        click.echo(f"  configuration: {result.warehouse.config_path}")
        click.echo(f"  catalog:       {result.warehouse.catalog_path}")
    else:
        click.echo(f"warehouse {result.warehouse.root} already exists with this configuration")


@cli.command()
@click.option("--partitions", is_flag=True, help="List every partition, not only totals.")
@pass_state
def status(state: CliState, partitions: bool) -> None:
    """Partitions per table, the last runs, model snapshots."""
    from pipeline.status import status_lines, warehouse_status
    from pipeline.workspace import open_warehouse

    warehouse, _ = open_warehouse(state.root)
    for line in status_lines(warehouse_status(warehouse), partitions=partitions):
        click.echo(line)


@cli.command()
@click.argument("query")
@click.option("--format", "fmt", type=click.Choice(["table", "csv", "json"]), default="table",
              show_default=True, help="Output format.")
@click.option("--allow-files", "allow_files", multiple=True,
              type=click.Path(exists=True, file_okay=False, path_type=Path),
              help="Also let the query read the files under DIR (repeatable; never written).")
@pass_state
def sql(state: CliState, query: str, fmt: str, allow_files: tuple[Path, ...]) -> None:
    """Run a read-only SQL QUERY against the catalog (DuckDB).

    The query reads the lake and the catalog's views, and nothing else: no file outside them
    (unless --allow-files opens a directory), no write of any kind, no settings, extensions
    or attached databases.
    """
    from pipeline.output import render
    from pipeline.workspace import open_warehouse
    from warehouse.catalog import query as run_query

    warehouse, config = open_warehouse(state.root)
    click.echo(render(run_query(warehouse, query, config.warehouse.time_zone,
                                allow_files=allow_files), fmt))


@cli.command()
@pass_state
def catalog(state: CliState) -> None:
    """Rebuild catalog.duckdb from the lake."""
    from pipeline.workspace import open_warehouse, stage_run
    from warehouse.catalog import build_catalog

    warehouse, _ = open_warehouse(state.root)
    with stage_run(warehouse, "catalog", refresh_catalog=False):
        summary = build_catalog(warehouse, force=True)
    click.echo(f"catalog {summary.path}: views over the lake for {len(summary.views)} tables, "
               f"empty tables for {len(summary.empty_tables)} without data yet")


@cli.command()
@click.argument("paths", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("--force", is_flag=True, help="Read sources again even if already ingested.")
@quiet_period_option
@executor_options
@pass_state
def ingest(state: CliState, paths: tuple[Path, ...], force: bool, quiet_period: float | None,
           workers: int, executor_kind: str, scheduler: str | None) -> None:
    """Ingest robot logs (MCAP, ROS 1 bags, rosbag2 folders, Leeds folders) and CAD-120
    dataset folders under PATHS."""
    from pipeline.cli_summaries import ingest_lines
    from pipeline.config import with_quiet_period
    from pipeline.errors import PipelineError
    from pipeline.ingest import run_ingest
    from pipeline.workspace import open_warehouse, stage_run

    warehouse, config_ = open_warehouse(state.root)
    config_ = with_quiet_period(config_, quiet_period)
    spec = _executor_spec(executor_kind, workers or config_.ingest.workers, scheduler)
    from pipeline.late_data import mark_late_data, touched_by_ingest

    with stage_run(warehouse, "ingest") as run:
        summary = run_ingest(run, config_, list(paths), executor=spec, force=force)
        late = mark_late_data(warehouse, touched_by_ingest(warehouse, config_, summary))
    for line in ingest_lines(summary, late):
        click.echo(line)
    failed = summary.count("failed")
    if failed:
        raise PipelineError(f"{failed} of {len(summary.outcomes)} sources failed (listed above); "
                            "the others were ingested; fix or remove those and run again")


@cli.command()
@click.option("--out", type=click.Path(path_type=Path), required=True,
              help="Folder to write the logs and ground truth into (must be empty).")
@click.option("--days", type=click.IntRange(min=1), default=7, show_default=True)
@click.option("--start-date", callback=parse_date, default="2026-12-07", show_default=True,
              help="First day, YYYY-MM-DD.")
@click.option("--seed", type=int, default=0, show_default=True)
@click.option("--format", "fmt",
              type=click.Choice(["mcap", "rosbag2", "rosbag1", "leeds", "cad120"]),
              default="mcap", show_default=True,
              help="Robot logs, or cad120: a CAD-120-shaped dataset in its own layout (of the "
                   "other options only --seed and --videos-per-activity apply).")
@click.option("--robots", type=click.IntRange(min=1), default=1, show_default=True)
@click.option("--people-per-day", type=click.IntRange(min=1), default=None,
              help="Visitors per day (default: the paper's deployment).")
@click.option("--time-zone", metavar="ZONE", default="UTC", show_default=True,
              help="IANA time zone of the deployment (schedules and dates are local).")
@click.option("--layout", type=click.Choice(["daily", "deployment"]), default="daily",
              show_default=True,
              help="One file per robot and day, or split recordings as a deployed recorder "
                   "writes them.")
@click.option("--split-minutes", type=click.FloatRange(min=0), default=10.0, show_default=True,
              help="Deployment: start a new file after this much log time (0: never).")
@click.option("--split-mb", type=click.FloatRange(min=0), default=0.0,
              help="Deployment: start a new file before this many MB of messages (0: never).")
@click.option("--around-the-clock", is_flag=True,
              help="Deployment: one recording for the whole run, active through the night.")
@click.option("--difficulty", "difficulty_spec", default="all", show_default=True,
              metavar="SOURCES",
              help="What makes people hard to read: all, none, or sources joined by commas, "
                   "-name to leave one out (jitter, left_right_swap, edge_loss, hand_snap, "
                   "object_merge, shared_objects, interruptions, partial_views, "
                   "boundary_noise).")
@click.option("--videos-per-activity", type=click.IntRange(1, 20), default=3, show_default=True,
              help="cad120: videos of each activity per subject.")
@click.option("--tracker", type=click.Choice(["skeleton", "openni", "azure"]),
              default="skeleton", show_default=True,
              help="How the logs publish people: the STRANDS skeleton message, openni_tracker's "
                   "tf frames, or the Azure Kinect driver's body markers.")
@click.option("--images", is_flag=True,
              help="Also log the camera's RGB frames (JPEG, one per skeleton frame, drawn from "
                   "the true bodies) and their 2D ground truth; robot log formats only, and "
                   "much slower.")
def simulate(out: Path, days: int, start_date, seed: int, fmt: str, robots: int,
             people_per_day: int | None, difficulty_spec: str, videos_per_activity: int,
             **deployment: object) -> None:
    """Simulate robots watching a kitchen; write real robot logs with ground truth."""
    from simulate.api import DEFAULT_PEOPLE_PER_DAY, SimulationParams
    from simulate.api import simulate as run_simulation
    from simulate.difficulty import Difficulty

    # 0 on the command line is "no limit", None in SimulationParams.
    for key in ("split_minutes", "split_mb"):
        deployment[key] = deployment[key] or None
    params = SimulationParams(out=out, days=days, start_date=start_date, seed=seed, format=fmt,
                              robots=robots,
                              people_per_day=people_per_day or DEFAULT_PEOPLE_PER_DAY,
                              difficulty=Difficulty.parse(difficulty_spec),
                              videos_per_activity=videos_per_activity,
                              **deployment)  # type: ignore[arg-type]
    summary = run_simulation(params)
    if fmt == "cad120":
        click.echo(f"simulated a CAD-120 set into {out}: {summary.observations} videos of "
                   f"{summary.people_observed} subjects, {summary.skeleton_messages:,} frames "
                   f"(mean {summary.poses_per_observation_mean:.0f} per video)")
        for label, count in summary.label_counts.items():
            click.echo(f"    {label:<28} {count:>4}")
        return
    click.echo(f"simulated {summary.days} days x {summary.robots} robot(s) into {out}")
    click.echo(f"  people observed     {summary.people_observed} (of {summary.people_visited} "
               "visitors)")
    click.echo(f"  observations        {summary.observations}: poses mean "
               f"{summary.poses_per_observation_mean:.0f}, sd "
               f"{summary.poses_per_observation_std:.0f}")
    click.echo(f"  annotated clips     {summary.clips}: poses mean "
               f"{summary.poses_per_clip_mean:.0f}, sd {summary.poses_per_clip_std:.0f}")
    click.echo(f"  no activity         {summary.no_activity_share:.0%} of people observed")
    click.echo(f"  skeleton messages   {summary.skeleton_messages:,}; cloud points "
               f"{summary.cloud_points:,}; files {len(summary.files)}")
    for label, count in sorted(summary.label_counts.items(), key=lambda kv: -kv[1]):
        click.echo(f"    {label:<28} {count:>4}")
    click.echo(f"  difficulty          {summary.difficulty}")


@cli.command()
@click.option("--date", "date", callback=parse_date, required=True, help="Partition, YYYY-MM-DD.")
@executor_options
@pass_state
def transform(state: CliState, date, workers: int, executor_kind: str,
              scheduler: str | None) -> None:
    """Observations, map poses, documents, QSR intervals and codewords of one date."""
    from pipeline.transform import run_transform
    from pipeline.workspace import open_warehouse, stage_run

    warehouse, config_ = open_warehouse(state.root)
    spec = _executor_spec(executor_kind, workers, scheduler)
    with stage_run(warehouse, "transform", date) as run:
        summary = run_transform(run, config_, date, executor=spec)
    docs = ", ".join(f"{n} {kind}" for kind, n in sorted(summary.documents.items()))
    click.echo(f"transformed {date}: {summary.observations} observations "
               f"({summary.failed_observations} failed), {summary.frames:,} frames, "
               f"documents {docs or 'none'}; {summary.codewords:,} codewords "
               f"({summary.new_codewords:,} new) in {summary.seconds:.1f} s")
    for table, rows in sorted(run.output_rows.items()):
        click.echo(f"  {table:<16} {rows:>12,} rows")


@cli.command()
@click.option("--date", "date", callback=parse_date, required=True, help="The night, YYYY-MM-DD.")
@click.option("--inbox", type=click.Path(path_type=Path), default=None,
              help="Folder of new logs (default: warehouse.inbox, else <warehouse>/inbox).")
@quiet_period_option
@executor_options
@pass_state
def nightly(state: CliState, date, inbox: Path | None, quiet_period: float | None, workers: int,
            executor_kind: str, scheduler: str | None) -> None:
    """Every stage of one night: ingest, transform, model, activities, catalog."""
    from pipeline.cli_summaries import night_lines
    from pipeline.config import with_quiet_period
    from pipeline.nightly import NightFailedError, run_night
    from pipeline.workspace import open_warehouse

    warehouse, config_ = open_warehouse(state.root)
    config_ = with_quiet_period(config_, quiet_period)
    try:
        night = run_night(warehouse, config_, date, inbox,
                          _executor_spec(executor_kind, workers, scheduler))
    except NightFailedError as err:
        # What the stages before the failure did (sources left waiting, late data) still
        # matters to whoever reruns the night.
        if err.summary is not None and err.summary.stages:
            for line in night_lines(err.summary):
                click.echo(line)
        raise
    for line in night_lines(night):
        click.echo(line)


@cli.command()
@click.option("--start", "start", callback=parse_date, required=True, help="First night.")
@click.option("--end", "end", callback=parse_date, required=True, help="Last night (inclusive).")
@click.option("--inbox", type=click.Path(path_type=Path), default=None)
@quiet_period_option
@executor_options
@pass_state
def backfill(state: CliState, start, end, inbox: Path | None, quiet_period: float | None,
             workers: int, executor_kind: str, scheduler: str | None) -> None:
    """Run the nights START..END in order."""
    from pipeline.cli_summaries import night_lines
    from pipeline.config import with_quiet_period
    from pipeline.nightly import run_backfill
    from pipeline.workspace import open_warehouse

    warehouse, config_ = open_warehouse(state.root)
    config_ = with_quiet_period(config_, quiet_period)

    def show(night) -> None:
        for line in night_lines(night):
            click.echo(line)

    nights = run_backfill(warehouse, config_, start, end, inbox,
                          _executor_spec(executor_kind, workers, scheduler), on_night=show)
    click.echo(f"backfilled {len(nights)} nights, {start} .. {end}")


@cli.group()
def config() -> None:
    """Show the configuration."""


@config.command("show")
@click.option("--defaults", is_flag=True, help="Show the defaults instead of the warehouse's.")
@pass_state
def config_show(state: CliState, defaults: bool) -> None:
    """Print the warehouse's configuration as TOML."""
    from pipeline.config import Config, to_toml
    from pipeline.workspace import open_warehouse

    config_ = Config() if defaults else open_warehouse(state.root)[1]
    click.echo(to_toml(config_), nl=False)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``awh`` console script; returns the exit status."""
    args = sys.argv[1:] if argv is None else argv
    debug = "--debug" in args
    try:
        with stop_on_signals():
            cli.main(args=args, prog_name="awh", standalone_mode=False)
    except Stopped as stop:
        # A stop is no bug: one line, even with --debug, and the cleanup has run.
        click.echo(f"awh: {stop.message(shlex.join(['awh', *args]))}", err=True)
        return stop.exit_status
    except click.exceptions.Abort:
        click.echo("awh: interrupted", err=True)
        return EXIT_INTERRUPTED
    except click.ClickException as err:
        err.show()
        return EXIT_USAGE if isinstance(err, click.UsageError) else EXIT_ERROR
    except click.exceptions.Exit as err:
        return err.exit_code
    except AwhError as err:
        if debug:
            raise
        click.echo(f"awh: error: {err}", err=True)
        return EXIT_ERROR
    except KeyboardInterrupt:
        click.echo("awh: interrupted", err=True)
        return EXIT_INTERRUPTED
    except Exception as err:
        if debug:
            raise
        where = err.__traceback__
        while where is not None and where.tb_next is not None:
            where = where.tb_next
        place = f" at {where.tb_frame.f_code.co_filename}:{where.tb_lineno}" if where else ""
        first_line = (str(err).splitlines() or [""])[0]
        click.echo(f"awh: internal error: {type(err).__name__}: {first_line}{place} "
                   "(a bug; rerun with --debug for the traceback)", err=True)
        return EXIT_ERROR
    return 0


def _register_command_groups() -> None:
    """Command groups that live in their own modules (their heavy imports stay lazy)."""
    from pipeline.cli_check import check
    from pipeline.cli_experiment import experiment
    from pipeline.cli_export import export
    from pipeline.cli_objects import objects
    from pipeline.cli_pose import pose
    from pipeline.cli_refine import refine
    from pipeline.cli_report import report

    cli.add_command(check)
    cli.add_command(experiment)
    cli.add_command(export)
    cli.add_command(objects)
    cli.add_command(pose)
    cli.add_command(refine)
    cli.add_command(report)


_register_command_groups()

if __name__ == "__main__":
    sys.exit(main())
