"""``awh experiment ...``: the paper's Experiments 1 and 2 and the sensitivity study.

The commands parse, run one function of :mod:`pipeline.experiments` (or
:mod:`pipeline.experiments_sensitivity`) under the warehouse lock, and print the figures, the
paper's beside ours. Heavy imports happen inside the commands. ``pipeline.cli`` imports this
module at its end, so nothing here imports ``pipeline.cli`` at import time (``python -m
pipeline.cli`` would import it a second time, half-initialised); the CLI state object arrives
through ``click.pass_obj`` and the shared options come from :mod:`pipeline.cli_options`.
"""

from __future__ import annotations

import click

from pipeline.cli_options import executor_options, executor_spec


def _open(state):
    from pipeline.workspace import open_warehouse

    return open_warehouse(state.root)


def _echo_lines(lines: list[str]) -> None:
    for line in lines:
        click.echo(line)


@click.group()
def experiment() -> None:
    """The paper's experiments: exp1 (Table 1), exp2a, exp2b, sensitivity (Table 2)."""


@experiment.command("exp1")
@click.option("--objects", type=click.Choice(["manual", "learned"]), default=None,
              help="Key objects to encode with (default: objects.source; another set is "
              "encoded in memory).")
@executor_options
@click.pass_obj
def exp1(state, objects: str | None, workers: int, executor_kind: str,
         scheduler: str | None) -> None:
    """Table 1: random, k-means, LSA, LDA and SVM on the annotated clips."""
    from pipeline.experiments import run_exp1
    from pipeline.experiments_report import exp1_lines
    from pipeline.workspace import stage_run

    warehouse, config = _open(state)
    with stage_run(warehouse, "experiment_exp1") as run:
        result = run_exp1(run, config, objects, executor_spec(executor_kind, workers, scheduler))
    _echo_lines(exp1_lines(result))


@experiment.command("exp2a")
@click.pass_obj
def exp2a(state) -> None:
    """Clip versus concat documents: topics matched by the Hungarian method on cosine."""
    from pipeline.experiments import run_exp2a
    from pipeline.experiments_report import exp2a_lines
    from pipeline.workspace import stage_run

    warehouse, config = _open(state)
    with stage_run(warehouse, "experiment_exp2a") as run:
        result = run_exp2a(run, config)
    _echo_lines(exp2a_lines(result))


@experiment.command("exp2b")
@click.option("--low-pass", "filters", type=click.IntRange(min=1), multiple=True,
              default=(10, 15), show_default=True, help="Low-pass filters f (repeatable).")
@click.pass_obj
def exp2b(state, filters: tuple[int, ...]) -> None:
    """Whole observations: LDA topics against the annotated labels (consistency matrix)."""
    from pipeline.experiments import run_exp2b
    from pipeline.experiments_report import exp2b_lines
    from pipeline.workspace import stage_run

    warehouse, config = _open(state)
    with stage_run(warehouse, "experiment_exp2b") as run:
        result = run_exp2b(run, config, tuple(filters))
    _echo_lines(exp2b_lines(result))


@experiment.command("sensitivity")
@click.option("--grid", "grid_name", type=click.Choice(["paper", "quick"]), default="paper",
              show_default=True, help="paper: every row of Table 2 plus QTC quantisation; "
              "quick: a few rows per group.")
@executor_options
@click.pass_obj
def sensitivity(state, grid_name: str, workers: int, executor_kind: str,
                scheduler: str | None) -> None:
    """Table 2: V-measure of LSA, LDA and SVM over a grid of encoder parameters."""
    from pipeline.experiments_report import sensitivity_lines
    from pipeline.experiments_sensitivity import run_sensitivity
    from pipeline.workspace import stage_run

    warehouse, config = _open(state)
    with stage_run(warehouse, "experiment_sensitivity") as run:
        result = run_sensitivity(run, config, grid_name,
                                 executor_spec(executor_kind, workers, scheduler))
    _echo_lines(sensitivity_lines(result, config))


@experiment.command("exp3")
@click.pass_obj
def exp3(state) -> None:
    """Table 3: incremental VB (Gibbs seed on day 1) against batch LDA and the SVM bound."""
    from pipeline.experiment3 import exp3_lines, run_exp3
    from pipeline.workspace import stage_run

    warehouse, config = _open(state)
    with stage_run(warehouse, "experiment_exp3") as run:
        result = run_exp3(run, config)
    _echo_lines(exp3_lines(result))
