"""``awh refine``: a date's skeletons moved to a 2D pose model's pixels (``refined_joints``).

``pipeline.cli`` registers this command, so nothing here imports ``pipeline.cli``: the date
option comes from :mod:`pipeline.cli_options` and the CLI state arrives through
``click.pass_obj``.
"""

from __future__ import annotations

from pathlib import Path

import click

from pipeline.cli_options import parse_date


@click.command()
@click.option("--date", "date", callback=parse_date, required=True, help="Partition, YYYY-MM-DD.")
@click.option("--model", "model", type=click.Path(path_type=Path), default=None, metavar="FILE",
              help="Pose model file (ONNX or TorchScript); default: refine.model of awh.toml.")
@click.pass_obj
def refine(state, date, model: Path | None) -> None:
    """Run a 2D pose model on each tracked person's RGB crop and keep the joints it places,
    at the tracker's depth, in refined_joints (refine.use = true makes the encoder read them)."""
    from pipeline.refine import model_path_of, run_refine
    from pipeline.workspace import open_warehouse, stage_run

    warehouse, config = open_warehouse(state.root)
    path = model_path_of(config, model)  # before the lock: a missing model is no stage run
    with stage_run(warehouse, "refine", date) as run:
        s = run_refine(run, config, date, path)
    kept = s.kept_weak + s.kept_no_image + s.kept_untracked
    click.echo(f"refined {date} with model {s.model} on {s.device}: {s.messages:,} skeleton "
               f"messages, {s.with_image:,} with an image, in {s.seconds:.1f} s")
    click.echo(f"  joints refined  {s.refined:>10,} of {s.joints:,}")
    click.echo(f"  joints kept     {kept:>10,} (weak {s.kept_weak:,}, no image "
               f"{s.kept_no_image:,}, untracked {s.kept_untracked:,})")
    click.echo(f"  crops           {s.crops:>10,} ({s.crops_per_s:,.0f} crops/s)")
    if s.warnings:
        click.echo(f"  warnings        {len(s.warnings):>10,} (the first: {s.warnings[0]})")
