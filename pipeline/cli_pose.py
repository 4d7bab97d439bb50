"""``awh pose``: the 2D pose network of the refinement stage (paper §3.2), trained here.

``pipeline.cli`` registers this group, so nothing here imports ``pipeline.cli``. Progress goes to
stderr through the ``awh.progress`` logger; the summary goes to stdout.
"""

from __future__ import annotations

import logging
from pathlib import Path

import click

progress_log = logging.getLogger("awh.progress")


@click.group()
def pose() -> None:
    """The 2D pose network that refines the tracker's skeletons from the camera images."""


@pose.command("train")
@click.option("--from", "dirs", multiple=True, required=True, metavar="DIR",
              type=click.Path(exists=True, file_okay=False, path_type=Path),
              help="A simulator output folder written with `awh simulate --images` (repeat for "
                   "several).")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), required=True,
              metavar="FILE", help="ONNX file to write (replaced if it exists); the TorchScript "
              "is written beside it as <name>.pt.")
@click.option("--epochs", type=click.IntRange(min=1), default=8, show_default=True)
@click.option("--seed", type=int, default=0, show_default=True)
@click.option("--device", type=click.Choice(["auto", "cpu", "cuda"]), default="auto",
              show_default=True, help="auto: CUDA when present.")
@click.option("--max-samples", type=click.IntRange(min=1), default=None, metavar="N",
              help="Train on at most N skeleton messages, drawn at random (default: all).")
@click.option("--width", type=click.IntRange(min=2, max=64), default=12, show_default=True,
              help="Channels of the network's first level (its size grows with the square).")
@click.option("--balance/--no-balance", default=True, show_default=True,
              help="Draw people facing the camera as often as people facing away.")
def pose_train(dirs: tuple[Path, ...], out: Path, epochs: int, seed: int, device: str,
               max_samples: int | None, width: int, balance: bool) -> None:
    """Train the heatmap network on images with known 2D joints; write ONNX and TorchScript.

    A tenth of the tracks is held out, and the tracker's and the model's 2D errors on them are
    printed: over every joint, and over the joints the tracker gets wrong (hands snapped onto
    objects, left and right exchanged).
    """
    from pose.train import train_pose_model

    report = train_pose_model(list(dirs), out, epochs=epochs, seed=seed, device=device,
                              max_samples=max_samples, width=width, balance=balance,
                              progress=progress_log.info)
    click.echo(f"trained the pose network on {report.samples:,} person crops from "
               f"{', '.join(map(str, dirs))}")
    click.echo(f"  {report.epochs} epochs in {report.seconds:.0f} s on {report.device}, "
               f"{report.parameters:,} parameters, final loss {report.final_loss:.3g}")
    click.echo(f"  held out {report.validation_samples:,} crops (whole tracks); mean 2D error, "
               "pixels:")
    _echo_errors(report.errors)
    click.echo(f"  wrote {report.model_path}")
    click.echo(f"  wrote {report.torchscript_path}")


@pose.command("evaluate")
@click.option("--model", "model_file", required=True, metavar="FILE",
              type=click.Path(exists=True, dir_okay=False, path_type=Path),
              help="ONNX or TorchScript pose model.")
@click.option("--from", "dirs", multiple=True, required=True, metavar="DIR",
              type=click.Path(exists=True, file_okay=False, path_type=Path),
              help="A simulator output folder written with `awh simulate --images` (repeat for "
                   "several); best one the model was not trained on.")
@click.option("--max-samples", type=click.IntRange(min=1), default=None, metavar="N",
              help="Measure at most N skeleton messages, drawn at random (default: all).")
@click.option("--seed", type=int, default=0, show_default=True, help="Seeds that draw.")
@click.option("--device", type=click.Choice(["auto", "cpu", "cuda"]), default="auto",
              show_default=True)
def pose_evaluate(model_file: Path, dirs: tuple[Path, ...], max_samples: int | None, seed: int,
                  device: str) -> None:
    """The tracker's and a model's mean 2D errors on simulated images, by group of joints."""
    from pose.train import evaluate_model_file

    n, errors = evaluate_model_file(model_file, list(dirs), max_samples=max_samples, seed=seed,
                                    device=device, progress=progress_log.info)
    click.echo(f"{model_file} on {n:,} person crops from {', '.join(map(str, dirs))}; mean 2D "
               "error, pixels:")
    _echo_errors(errors)


def _echo_errors(errors: dict) -> None:
    from pose.evaluation import GROUPS

    click.echo(f"    {'joints':<16} {'count':>7} {'tracker':>8} {'model':>8} {'reduction':>9}")
    for name in GROUPS:
        e = errors[name]
        click.echo(f"    {name:<16} {e.joints:>7,} {e.tracker_px:>8.1f} {e.model_px:>8.1f} "
                   f"{e.reduction:>9.0%}")
