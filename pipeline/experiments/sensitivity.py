"""The sensitivity study of Experiment 1 (the paper's Table 2), re-encoding clips in memory.

Each grid point is a variant of the encoder's parameters (:class:`.encoding.Variant`): the
calculi used, the QDC thresholds Δ, the QSTAG path parameters (η, ρ), and the QTC quantisation
factor (DESIGN §10: the paper gives none, its default is picked from this study). The clip
documents are encoded again for every variant (:func:`.encoding.encode_clips`), then LSA, LDA
and the SVM are fitted on each variant's corpus, as in Experiment 1 (LDA and the SVM once per
model seed), and their runs are written to the gold tables with the variant's parameters (run
ids ``sensitivity:<method>:<fingerprint>``, ``...:seed<s>`` under several seeds).

Work is spread on the executor twice: encoding, one task per observation, then fitting, one
task per variant (all its seeds in the task).

Two of the paper's rows cannot be encoded here: QTC alone and QTC with TPCC ("- QDC"), because
the map graph's intervals exist only where a joint is within a QDC region of an object (the
encoder refuses QTC without QDC). They are listed with a note instead of figures.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import logging
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from models.corpus import Corpus, low_pass
from pipeline.config import Config
from pipeline.executor import ExecutorSpec, open_executor
from pipeline.experiments.core import (
    ExperimentError,
    FitSettings,
    MethodResult,
    NoAnnotatedDocumentsError,
    check_corpus,
    clip_labels,
    fit_seeds,
    latest_date,
    load_documents,
    model_seeds,
)
from pipeline.experiments.encoding import Variant, encode_clips
from pipeline.experiments.records import RunRows
from pipeline.experiments.summary import metric_values
from pipeline.progress import StageProgress
from pipeline.workspace import StageRun

log = logging.getLogger(__name__)

SENSITIVITY_METHODS = ("lsa", "lda", "svm")
QTC_QUANTISATIONS = (0.01, 0.1, 0.0)


def grid(config: Config, name: str = "paper") -> list[Variant]:
    """The grid points: ``paper`` (every row of Table 2, plus QTC quantisation) or ``quick``."""
    if name not in ("paper", "quick"):
        raise ExperimentError(f"unknown grid {name!r}; use paper or quick")
    q = config.qsr
    qtc = q.qtc_variant
    v = Variant.from_config
    rows = [v("default", "configured", config)]
    single = [("qdc", ["qdc"]), ("tpcc", ["tpcc"]), (qtc, [qtc])]
    excluded = [("- qdc", ["tpcc", qtc]), ("- tpcc", ["qdc", qtc]), (f"- {qtc}", ["tpcc", "qdc"])]
    deltas = [(0.15, 0.5, 1.0), (0.4, 0.5, 1.0), (0.25, 0.35, 1.0), (0.25, 0.75, 1.0),
              (0.25, 0.5, 0.75), (0.25, 0.5, 1.25)]
    paths = [(3, 1), (5, 1), (3, 2), (4, 3)]
    quants = [x for x in QTC_QUANTISATIONS if x != q.qtc_quantisation_m]
    if name == "quick":
        single, excluded = single[:2], excluded[1:]
        deltas, paths = deltas[:2], paths[::2][:1] + paths[2:3]
    rows += [v("calculus", label, config, calculi=c) for label, c in single]
    rows += [v("excluded", label, config, calculi=c) for label, c in excluded]
    rows += [v("qdc_delta", "[" + ", ".join(f"{x:g}" for x in d) + "]", config,
               qdc_boundaries=d) for d in deltas]
    rows += [v("eta_rho", f"eta={e}, rho={r}", config, paths={"max_length": e, "max_rows": r})
             for e, r in paths]
    rows += [v("qtc_quantisation", f"{x:g} m", config, qtc_quantisation=x) for x in quants]
    return rows


# -- the study -------------------------------------------------------------------------------


@dataclass(frozen=True)
class FitTask:
    """One variant's fits, picklable for the executor."""

    corpus: Corpus
    labels: NDArray
    settings: FitSettings
    seeds: tuple[int, ...]


def fit_variant(task: FitTask) -> list[tuple[MethodResult, ...]]:
    """Per method of the study, its results over the task's seeds."""
    return [fit_seeds(m, task.corpus, task.labels, task.settings, task.seeds)
            for m in SENSITIVITY_METHODS]


@dataclass
class SensitivityRow:
    """One grid point: its codebook sizes and, per method, one result per model seed."""

    variant: Variant
    codebook: int = 0
    vocabulary: int = 0
    results: dict[str, tuple[MethodResult, ...]] = dataclasses.field(default_factory=dict)


@dataclass
class SensitivityResult:
    date: dt.date
    grid: str
    n_documents: int
    n_labels: int
    rows: list[SensitivityRow]
    best_quantisation: float | None
    seeds: tuple[int, ...] = (0,)


def run_sensitivity(run: StageRun, config: Config, grid_name: str = "paper",
                    executor: ExecutorSpec | None = None, *,
                    seeds: Sequence[int] | None = None) -> SensitivityResult:
    """Every grid point's LSA, LDA and SVM V-measure with its codebook size, under each model
    seed; writes the runs."""
    chosen = model_seeds(config, seeds)
    warehouse = run.warehouse
    documents = load_documents(warehouse, "clip")
    if documents.num_rows == 0:
        raise NoAnnotatedDocumentsError("clip")
    variants = grid(config, grid_name)
    encodable = [v for v in variants if v.qsr is not None]
    corpora = encode_clips(warehouse, documents, encodable, executor)
    f = config.models.low_pass_min_docs
    filtered = [low_pass(c, min_documents=f)[0] for c in corpora]
    labels = clip_labels(documents, filtered[0])
    n_labels = len(np.unique(labels))
    for corpus in filtered:
        check_corpus("clip", corpus, n_labels)
    settings = FitSettings.from_config(config, n_labels)
    tasks = [FitTask(c, labels, settings, chosen) for c in filtered]
    rows = {id(v): SensitivityRow(v) for v in variants}
    records = RunRows()
    with StageProgress("fit variants", len(tasks), "variants") as progress, \
            open_executor(executor or ExecutorSpec(workers=1), tasks=len(tasks)) as pool:
        for variant, full, corpus, results in zip(encodable, corpora, filtered,
                                                  pool.imap(fit_variant, tasks), strict=True):
            row = rows[id(variant)]
            row.codebook, row.vocabulary = full.shape[1], corpus.shape[1]
            for per_seed in results:
                row.results[per_seed[0].method] = per_seed
                for result in per_seed:
                    records.add("sensitivity", result, corpus,
                                {"variant": variant.describe(), "low_pass": f}, seeds=chosen)
            progress.advance(detail=f"{variant.group} {variant.value}")
    date = latest_date(documents)
    records.write(run, date)
    table = [rows[id(v)] for v in variants]
    return SensitivityResult(date, grid_name, len(labels), n_labels, table,
                             best_quantisation(table, config), chosen)


def best_quantisation(rows: list[SensitivityRow], config: Config) -> float | None:
    """The QTC quantisation whose V-measure, averaged over the seeds and then over LSA, LDA
    and the SVM, is highest."""
    scores = {}
    for row in rows:
        if row.variant.qsr is None or not row.results:
            continue
        if row.variant.group in ("qtc_quantisation", "default"):
            means = [metric_values(r, "v_measure").mean for r in row.results.values()]
            scores[row.variant.qsr.qtc_quantisation] = float(np.nanmean(means))
    if not scores:
        return None
    return max(scores, key=lambda x: (scores[x], x == config.qsr.qtc_quantisation_m))
