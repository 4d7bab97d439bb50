"""``awh export``: a night's warehouse content in formats other tools open (Foxglove).

``pipeline.cli`` registers this group, so nothing here imports ``pipeline.cli``: the date option
comes from :mod:`pipeline.cli_options` and the CLI state arrives through ``click.pass_obj``.
"""

from __future__ import annotations

from pathlib import Path

import click

from pipeline.cli_options import parse_date


@click.group()
def export() -> None:
    """Export a night for other tools (Foxglove)."""


@export.command("foxglove")
@click.option("--date", "date", callback=parse_date, required=True, help="The night, YYYY-MM-DD.")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), required=True,
              metavar="FILE", help="MCAP file to write (replaced if it exists); the layout is "
              "written beside it as <name>.layout.json.")
@click.option("--obs", "uuids", multiple=True, metavar="UUID",
              help="Only this tracked person (observations.uuid); repeat for several. "
                   "Default: everyone observed that night.")
@click.pass_obj
def export_foxglove_command(state, date, out: Path, uuids: tuple[str, ...]) -> None:
    """People as stick figures, their learned activities and the key objects of one night,
    as an MCAP file for Foxglove, at the log times of the robot's own recording."""
    from pipeline.export_foxglove import FoxgloveRequest, export_foxglove
    from pipeline.workspace import open_warehouse

    warehouse, config = open_warehouse(state.root)
    summary = export_foxglove(warehouse, config, FoxgloveRequest(date, out, tuple(uuids)))
    objects = ", ".join(f"{n} {source}" for source, n in summary.key_objects.items())
    click.echo(f"wrote the Foxglove export of {date}: {summary.path}")
    click.echo(f"  people      {summary.observations} observations, {summary.frames:,} frames")
    click.echo(f"  activities  {summary.activities} documents")
    click.echo(f"  key objects {objects}")
    click.echo(f"  layout      {summary.layout_path}")
