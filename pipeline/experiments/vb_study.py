"""The study behind Experiment 3's settings: online VB's κ, τ0, priors and topic rules.

Each grid point changes some ``[vb]`` keys from the configured ones; for each point,
Experiment 3's incremental run (:func:`.exp3.vb_result`: Gibbs seed on the first day, then
one online update a day, topics added and pruned, the online low-pass filter) is run on the
warehouse's clip documents under each model seed and scored as Experiment 3 scores it:
V-measure on every clip, topics at the end, held-out perplexity. Batch collapsed Gibbs LDA on
the same clips is the reference, fitted once per model seed. The configured values are what
such a study chose (``awh.toml``'s ``[vb]`` comments cite the figures); running it on a
warehouse's own clips shows whether they suit that warehouse's people too.

Grids (:func:`grid`): ``quick``, the paper's values and the configured ones; ``full``, also one
key at a time around the configured values, then a few combinations. ``python -m
benchmarks.vb_study`` runs the same grid over several simulated weeks.

Runs are stored as the other experiments' (:mod:`pipeline.experiments`), experiment
``vb_study``: one VB run per point and model seed with the point's name and changes in its
parameters, and the batch LDA runs. They write ``model_runs`` and ``evaluations`` only: a
study's many models would fill ``topic_words`` and ``document_topics`` for nothing.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from models.corpus import Corpus, low_pass
from pipeline.config import Config, VBSection
from pipeline.executor import ExecutorSpec, open_executor
from pipeline.experiments.core import (
    ExperimentError,
    FitSettings,
    MethodResult,
    fit_seeds,
    latest_date,
    model_seeds,
)
from pipeline.experiments.exp3 import ClipDays, clip_days, vb_result
from pipeline.experiments.heldout import HELD_OUT, HeldOutSplit, held_out_split
from pipeline.experiments.records import RunRows
from pipeline.model import torch_threads
from pipeline.progress import StageProgress
from pipeline.workspace import StageRun

EXPERIMENT = "vb_study"
GRIDS = ("quick", "full")
PAPER_VB: dict[str, Any] = {
    "kappa": 0.7, "tau0": 10.0, "alpha": 0.005, "eta": 0.01, "seed_alpha": 0.005,
    "seed_beta": 0.01, "prune_threshold": 0.01, "topics_added_per_night": 1,
    "new_topic_mass": 0.0, "min_documents": 1, "retire_below": 0.0}
"""The paper's values of the ``[vb]`` keys the grid varies: new topics at the prior, every
codeword learned (no filter) and kept."""
ONE_AT_A_TIME: tuple[tuple[str, float], ...] = (
    ("kappa", 0.55), ("kappa", 0.7), ("kappa", 0.9), ("tau0", 1.0), ("tau0", 10.0),
    ("tau0", 64.0), ("alpha", 0.005), ("alpha", 0.05), ("alpha", 0.5), ("eta", 0.01),
    ("eta", 0.03), ("eta", 0.1), ("seed_alpha", 0.005), ("seed_alpha", 0.05),
    ("seed_alpha", 0.5), ("seed_beta", 0.01), ("seed_beta", 0.03),
    ("prune_threshold", 0.0), ("prune_threshold", 0.01), ("prune_threshold", 0.03),
    ("topics_added_per_night", 0), ("topics_added_per_night", 1),
    ("new_topic_mass", 0.0), ("new_topic_mass", 0.1), ("new_topic_mass", 0.3),
    ("min_documents", 1), ("min_documents", 2), ("min_documents", 3), ("min_documents", 5),
    ("retire_below", 0.0), ("retire_below", 0.01), ("retire_below", 0.1),
)
"""(key, value) of the full grid's single changes; a value equal to the configured one is
skipped."""


@dataclass(frozen=True)
class Point:
    """One grid point: its name and the ``[vb]`` keys it sets."""

    name: str
    vb: dict[str, Any] = field(default_factory=dict)

    def config(self, base: Config) -> Config:
        """``base`` with the point's ``[vb]`` keys."""
        return dataclasses.replace(base, vb=dataclasses.replace(base.vb, **self.vb))

    def changes(self, base: VBSection) -> str:
        """What the point changes from ``base``, e.g. ``kappa = 0.9, eta = 0.1``."""
        changed = {k: v for k, v in self.vb.items() if getattr(base, k) != v}
        return ", ".join(f"{k} = {v:g}" for k, v in changed.items()) or "(none)"


def grid(config: Config, name: str = "quick") -> list[Point]:
    """The points of grid ``name`` (see the module docstring), around ``config``'s ``[vb]``."""
    if name not in GRIDS:
        raise ExperimentError(f"unknown VB study grid {name!r}; use {' or '.join(GRIDS)}")
    configured = config.vb
    points = [Point("paper", dict(PAPER_VB)), Point("configured")]
    if name == "quick":
        return points
    points += [Point(f"{key} = {value:g}", {key: value}) for key, value in ONE_AT_A_TIME
               if getattr(configured, key) != value]
    filtered = PAPER_VB | {"min_documents": configured.min_documents}
    points += [
        Point("paper + filter", filtered),
        Point("paper + filter + new-topic mass",
              filtered | {"new_topic_mass": configured.new_topic_mass}),
        Point("no filter, kappa 0.9, eta 0.1", {"min_documents": 1, "kappa": 0.9, "eta": 0.1}),
        Point("kappa 0.9, eta 0.1", {"kappa": 0.9, "eta": 0.1}),
    ]
    return points


# eq=False: it holds arrays.
@dataclass(frozen=True, eq=False)
class PointTask:
    """One point's incremental runs, picklable for the executor."""

    point: Point
    config: Config
    days: ClipDays
    filtered: Corpus
    labels: NDArray
    split: HeldOutSplit
    seeds: tuple[int, ...]


def run_point(task: PointTask) -> tuple[MethodResult, ...]:
    """The point's incremental VB, once per model seed, without its topics (see the module
    docstring)."""
    config = task.point.config(task.config)
    with torch_threads(config.vb.threads):
        results = [vb_result(task.days, task.filtered, task.labels, config, seed, task.split)
                   for seed in task.seeds]
    return tuple(dataclasses.replace(r, topic_word=None, doc_topic=None) for r in results)


@dataclass(frozen=True)
class VBStudyResult:
    """Per point, VB's results over the model seeds; batch LDA's over the same seeds."""

    date: dt.date
    grid: str
    points: list[Point]
    vb: dict[str, tuple[MethodResult, ...]]
    lda: tuple[MethodResult, ...]
    n_documents: int
    configured: VBSection
    seeds: tuple[int, ...] = (0,)


def run_vb_study(run: StageRun, config: Config, grid_name: str = "quick",
                 executor: ExecutorSpec | None = None, *,
                 seeds: Sequence[int] | None = None) -> VBStudyResult:
    """Every point's incremental VB and the batch LDA reference on the warehouse's clips,
    under each model seed; writes the runs."""
    chosen = model_seeds(config, seeds)
    points = grid(config, grid_name)
    days, labels, documents = clip_days(run.warehouse, config)
    filtered, _ = low_pass(days.corpus, min_documents=config.models.low_pass_min_docs)
    settings = FitSettings.from_config(config, len(np.unique(labels)), held_out=HELD_OUT)
    split = held_out_split(days.corpus.shape[0], HELD_OUT, settings.split_seed)
    tasks = [PointTask(p, config, days, filtered, labels, split, chosen) for p in points]
    records = RunRows()
    vb: dict[str, tuple[MethodResult, ...]] = {}
    with StageProgress("VB study", len(points) + 1, "points") as progress:
        lda = fit_seeds("lda", filtered, labels, settings, chosen)
        for result in lda:
            records.add(EXPERIMENT, dataclasses.replace(result, topic_word=None,
                                                        doc_topic=None),
                        filtered, seeds=chosen)
        progress.advance(detail="batch LDA")
        with open_executor(executor or ExecutorSpec(workers=1), tasks=len(tasks)) as pool:
            for order, (point, results) in enumerate(zip(points, pool.imap(run_point, tasks),
                                                         strict=True)):
                vb[point.name] = results
                extra = {"point": point.name, "changes": point.changes(config.vb),
                         "order": order}
                for result in results:
                    records.add(EXPERIMENT, result, days.corpus, extra, seeds=chosen)
                progress.advance(detail=point.name)
    date = latest_date(documents)
    records.write(run, date)
    run.input_fingerprint = ",".join(records.run_ids)
    return VBStudyResult(date, grid_name, points, vb, lda, days.corpus.shape[0], config.vb,
                         chosen)
