"""``awh objects``: learn the key objects of a date from its sweeps, evaluate them, or import
the manual set.

``pipeline.cli`` registers this group, so nothing here imports ``pipeline.cli``: the date option
comes from :mod:`pipeline.cli_options` and the CLI state arrives through ``click.pass_obj``.
"""

from __future__ import annotations

from pathlib import Path

import click

from pipeline.cli_options import parse_date


@click.group(invoke_without_command=True)
@click.option("--date", "date", callback=parse_date, default=None,
              help="Learn the key objects of this date, YYYY-MM-DD.")
@click.option("--evaluate", "evaluate_file", type=click.Path(path_type=Path), metavar="FILE",
              default=None, help="Then compare the learned set with this manual file (YAML or "
              "CSV) and keep the figures in `evaluations`.")
@click.pass_context
def objects(ctx: click.Context, date, evaluate_file: Path | None) -> None:
    """Key objects: learn them (--date D), evaluate them, or import the manual set."""
    if ctx.invoked_subcommand is not None:
        if date is not None or evaluate_file is not None:
            raise click.UsageError("--date and --evaluate belong to `awh objects` itself; "
                                   "give the subcommand its own options")
        return
    if date is None:
        raise click.UsageError("give --date D to learn the key objects of D, or a subcommand "
                               "(`awh objects import FILE`)")
    from pipeline.objects_learn import evaluate_objects, learn_objects
    from pipeline.workspace import open_warehouse, stage_run

    state = ctx.obj
    warehouse, config_ = open_warehouse(state.root)
    with stage_run(warehouse, "objects", date) as run:
        summary = learn_objects(run, config_, date)
        result = evaluate_objects(run, config_, date, evaluate_file) if evaluate_file else None
    for reason in summary.skipped_clouds:
        click.echo(f"  skipped: {reason}")
    if summary.kept_map_of is not None:
        click.echo(f"no usable sweeps on {date}: kept the learned map of {summary.kept_map_of}")
    else:
        click.echo(f"learned key objects of {date}: {summary.clouds} clouds, "
                   f"{summary.fused_points:,} points ({summary.downsampled_points:,} after the "
                   f"voxel grid), {summary.planes} planes removed, {summary.candidates} "
                   f"candidates ({summary.new_ids} new, {summary.carried} carried over, "
                   f"{summary.merged} merges dropped), {summary.kept} kept; "
                   f"{summary.hand_samples:,} hand samples from "
                   f"{summary.poses_from}; {summary.seconds:.1f} s")
    if result is not None:
        error = (f"{result.position_error_m:.3f} m" if result.matched else "n/a")
        click.echo(f"evaluated against {evaluate_file}: {result.matched} of "
                   f"{result.n_reference} matched within {config_.objects.evaluation_radius_m} "
                   f"m; precision {result.precision:.2f}, recall {result.recall:.2f}, mean "
                   f"position error {error}")


@objects.command("import")
@click.argument("file", type=click.Path(path_type=Path))
@click.option("--date", "date", callback=parse_date, default=None,
              help="Map date of the set (default: today).")
@click.pass_obj
def objects_import(state, file: Path, date) -> None:
    """Import a YAML or CSV file of named key objects as the manual set."""
    import datetime as dt

    from pipeline.objects import import_manual_objects
    from pipeline.workspace import open_warehouse, stage_run

    warehouse, _ = open_warehouse(state.root)
    date = date or dt.datetime.now(dt.UTC).date()
    with stage_run(warehouse, "objects_import", date) as run:
        imported = import_manual_objects(run, file, date)
    click.echo(f"imported {len(imported)} manual key objects for {date}: "
               + ", ".join(o.name for o in imported))
