"""``awh experiment ...``: the paper's Experiments 1 to 3, the sensitivity study, the VB study.

The commands parse, run one function of :mod:`pipeline.experiments` under the warehouse lock,
and print the figures, the paper's beside ours (:mod:`pipeline.experiments.report`). Heavy
imports happen inside the commands. ``pipeline.cli`` imports this module at its end, so nothing
here imports ``pipeline.cli`` at import time (``python -m pipeline.cli`` would import it a
second time, half-initialised); the CLI state object arrives through ``click.pass_obj`` and the
shared options come from :mod:`pipeline.cli_options`.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import click

from pipeline.cli_options import executor_options, executor_spec


def _open(state):
    from pipeline.workspace import open_warehouse

    return open_warehouse(state.root)


def _echo_lines(lines: list[str]) -> None:
    for line in lines:
        click.echo(line)


def _parse_seeds(_ctx: click.Context, _param: click.Parameter, value: str | None
                 ) -> tuple[int, ...] | None:
    """``0,1,2`` to (0, 1, 2); None (the configured seed alone) when not given."""
    if value is None:
        return None
    try:
        seeds = tuple(int(part) for part in value.split(","))
    except ValueError:
        raise click.BadParameter(f"{value!r} is not a list of seeds; write it as 0,1,2"
                                 ) from None
    if len(set(seeds)) != len(seeds) or min(seeds) < 0:
        raise click.BadParameter(f"{value!r}: give distinct seeds >= 0, e.g. 0,1,2")
    return seeds


def seeds_option(command: Callable[..., None]) -> Callable[..., None]:
    """``--seeds 0,1,2``: fit every stochastic method once per model seed."""
    return click.option("--seeds", "seeds", callback=_parse_seeds, default=None,
                        metavar="S1,S2,...",
                        help="Model seeds, comma-separated: every stochastic method runs once "
                        "per seed and the figures show mean ± sd (default: warehouse.seed "
                        "alone).")(command)


@click.group()
def experiment() -> None:
    """The paper's experiments: exp1 (Table 1), refined (Table 1 on refined joints), exp2a,
    exp2b, exp3 (Table 3), sensitivity (Table 2), and vbstudy (the settings of Table 3's
    online VB)."""


@experiment.command("exp1")
@click.option("--objects", type=click.Choice(["manual", "learned", "tracked"]), default=None,
              help="Key objects to encode with (default: objects.source; another set is "
              "encoded in memory; tracked: only each clip's moving objects).")
@click.option("--config", "config_name", metavar="NAME|FILE", default=None,
              help="Run under a named configuration (cad120: the paper's CAD-120 settings, "
              "beside its CAD-120 row of Table 1) or an awh.toml; clips are encoded again in "
              "memory where its encoder differs from the warehouse's.")
@seeds_option
@executor_options
@click.pass_obj
def exp1(state, objects: str | None, config_name: str | None, seeds: tuple[int, ...] | None,
         workers: int, executor_kind: str, scheduler: str | None) -> None:
    """Table 1: random, k-means, LSA, LDA and SVM on the annotated clips."""
    from pipeline.experiments.exp1 import run_exp1
    from pipeline.experiments.report import exp1_lines
    from pipeline.named_configs import resolve_config
    from pipeline.workspace import stage_run

    named = None
    if config_name is not None:
        settings, name = resolve_config(config_name)
        named = (name or Path(config_name).stem, settings)
    warehouse, config = _open(state)
    with stage_run(warehouse, "experiment_exp1") as run:
        result = run_exp1(run, config, objects, executor_spec(executor_kind, workers, scheduler),
                          seeds=seeds, named=named)
    _echo_lines(exp1_lines(result))


@experiment.command("refined")
@click.option("--truth", type=click.Path(exists=True, dir_okay=False, path_type=Path),
              default=None, metavar="FILE", help="The simulator's ground_truth/joints_2d.parquet:"
              " also measure the refined joints' 2D error against the true joints.")
@seeds_option
@executor_options
@click.pass_obj
def refined(state, truth: Path | None, seeds: tuple[int, ...] | None, workers: int,
            executor_kind: str, scheduler: str | None) -> None:
    """Table 1 on the tracker's joints beside Table 1 on the refined joints (`awh refine`)."""
    from pipeline.experiments.joints import run_exp1_joints
    from pipeline.experiments.report import joints_lines
    from pipeline.workspace import stage_run

    warehouse, config = _open(state)
    with stage_run(warehouse, "experiment_refined") as run:
        result = run_exp1_joints(run, config, executor_spec(executor_kind, workers, scheduler),
                                 seeds=seeds, truth=truth)
    _echo_lines(joints_lines(result))


@experiment.command("exp2a")
@click.option("--concat", "concat", type=click.Choice(["summed", "encoded"]), default="summed",
              show_default=True, help="Concat documents: each observation's clip bags summed "
              "(the clips' own encoding), or the stored encoding of the joined frames.")
@seeds_option
@click.pass_obj
def exp2a(state, concat: str, seeds: tuple[int, ...] | None) -> None:
    """Clip versus concat documents: topics matched by the Hungarian method on cosine."""
    from pipeline.experiments.exp2 import run_exp2a
    from pipeline.experiments.report import exp2a_lines
    from pipeline.workspace import stage_run

    warehouse, config = _open(state)
    with stage_run(warehouse, "experiment_exp2a") as run:
        result = run_exp2a(run, config, seeds=seeds, concat=concat)
    _echo_lines(exp2a_lines(result))


@experiment.command("exp2b")
@click.option("--low-pass", "filters", type=click.IntRange(min=1), multiple=True,
              default=(10, 15), show_default=True, help="Low-pass filters f (repeatable).")
@seeds_option
@click.pass_obj
def exp2b(state, filters: tuple[int, ...], seeds: tuple[int, ...] | None) -> None:
    """Whole observations: LDA topics against the annotated labels (consistency matrix)."""
    from pipeline.experiments.exp2 import run_exp2b
    from pipeline.experiments.report import exp2b_lines
    from pipeline.workspace import stage_run

    warehouse, config = _open(state)
    with stage_run(warehouse, "experiment_exp2b") as run:
        result = run_exp2b(run, config, tuple(filters), seeds=seeds)
    _echo_lines(exp2b_lines(result))


@experiment.command("sensitivity")
@click.option("--grid", "grid_name", type=click.Choice(["paper", "quick"]), default="paper",
              show_default=True, help="paper: every row of Table 2 plus QTC quantisation; "
              "quick: a few rows per group.")
@seeds_option
@executor_options
@click.pass_obj
def sensitivity(state, grid_name: str, seeds: tuple[int, ...] | None, workers: int,
                executor_kind: str, scheduler: str | None) -> None:
    """Table 2: V-measure of LSA, LDA and SVM over a grid of encoder parameters."""
    from pipeline.experiments.report import sensitivity_lines
    from pipeline.experiments.sensitivity import run_sensitivity
    from pipeline.workspace import stage_run

    warehouse, config = _open(state)
    with stage_run(warehouse, "experiment_sensitivity") as run:
        result = run_sensitivity(run, config, grid_name,
                                 executor_spec(executor_kind, workers, scheduler), seeds=seeds)
    _echo_lines(sensitivity_lines(result, config))


@experiment.command("exp3")
@seeds_option
@click.pass_obj
def exp3(state, seeds: tuple[int, ...] | None) -> None:
    """Table 3: incremental VB (Gibbs seed on day 1) against batch LDA and the SVM bound."""
    from pipeline.experiments.exp3 import run_exp3
    from pipeline.experiments.report import exp3_lines
    from pipeline.workspace import stage_run

    warehouse, config = _open(state)
    with stage_run(warehouse, "experiment_exp3") as run:
        result = run_exp3(run, config, seeds=seeds)
    _echo_lines(exp3_lines(result))


@experiment.command("vbstudy")
@click.option("--grid", "grid_name", type=click.Choice(["quick", "full"]), default="quick",
              show_default=True, help="quick: the paper's [vb] values and the configured ones; "
              "full: also one key at a time around the configured values, and combinations.")
@seeds_option
@executor_options
@click.pass_obj
def vbstudy(state, grid_name: str, seeds: tuple[int, ...] | None, workers: int,
            executor_kind: str, scheduler: str | None) -> None:
    """Experiment 3's online VB under a grid of [vb] settings, against batch LDA."""
    from pipeline.experiments.report import vb_study_lines
    from pipeline.experiments.vb_study import run_vb_study
    from pipeline.workspace import stage_run

    warehouse, config = _open(state)
    with stage_run(warehouse, "experiment_vb_study") as run:
        result = run_vb_study(run, config, grid_name,
                              executor_spec(executor_kind, workers, scheduler), seeds=seeds)
    _echo_lines(vb_study_lines(result))
