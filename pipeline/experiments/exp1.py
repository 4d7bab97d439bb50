"""Experiment 1, the paper's Table 1: activities learned from the annotated clip documents.

Random assignment, k-means, LSA, collapsed Gibbs LDA and a supervised SVM are fitted on the
clips' term-frequency matrix (after the low-pass filter f) and scored against the labels; every
stochastic method once per model seed (:mod:`.core`). LDA is also scored by held-out perplexity
(:mod:`.heldout`: 20 % of the clips held out by a split seeded with the configured seed).
"""

from __future__ import annotations

import datetime as dt
import logging
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pyarrow as pa

from models.corpus import Corpus, low_pass
from pipeline.config import Config
from pipeline.experiments.core import (
    DETERMINISTIC,
    METHODS,
    FitSettings,
    MethodResult,
    NoAnnotatedDocumentsError,
    check_corpus,
    clip_labels,
    corpus_fingerprint,
    fit_seeds,
    latest_date,
    load_documents,
    model_seeds,
    stored_corpus,
)
from pipeline.experiments.heldout import HELD_OUT
from pipeline.experiments.records import RunRows
from pipeline.progress import StageProgress
from pipeline.workspace import StageRun
from warehouse.lake import Warehouse

log = logging.getLogger(__name__)

@dataclass
class Exp1Result:
    """Table 1: per method, one result per model seed (one for LSA), and their run ids."""

    objects: str
    date: dt.date
    n_documents: int
    n_labels: int
    codebook: int
    vocabulary: int
    results: dict[str, tuple[MethodResult, ...]]
    run_ids: dict[str, tuple[str, ...]]
    seeds: tuple[int, ...] = (0,)
    held_out: float = HELD_OUT


def clip_corpus(warehouse: Warehouse, config: Config, objects: str | None,
                executor: Any = None) -> tuple[pa.Table, Corpus]:
    """The clip documents and their (unfiltered) corpus, stored or re-encoded for ``objects``."""
    documents = load_documents(warehouse, "clip")
    if documents.num_rows == 0:
        raise NoAnnotatedDocumentsError("clip")
    if objects is None or objects == config.objects.source:
        return documents, stored_corpus(warehouse, documents)
    from pipeline.experiments.encoding import Variant, encode_clips

    variant = Variant.from_config("objects", objects, config, objects=objects)
    return documents, encode_clips(warehouse, documents, [variant], executor)[0]


def run_exp1(run: StageRun, config: Config, objects: str | None = None,
             executor: Any = None, *, seeds: Sequence[int] | None = None) -> Exp1Result:
    """The paper's Table 1 on the clip documents, under each model seed (default: the
    configured seed); writes every method's runs."""
    chosen = model_seeds(config, seeds)
    source = objects or config.objects.source
    documents, full = clip_corpus(run.warehouse, config, objects, executor)
    corpus, _ = low_pass(full, min_documents=config.models.low_pass_min_docs)
    labels = clip_labels(documents, corpus)
    n_labels = len(np.unique(labels))
    check_corpus("clip", corpus, n_labels)
    settings = FitSettings.from_config(config, n_labels, held_out=HELD_OUT)
    rows, results, run_ids = RunRows(), {}, {}
    extra = {"objects": source, "low_pass": config.models.low_pass_min_docs}
    fits = sum(1 if m in DETERMINISTIC else len(chosen) for m in METHODS)
    with StageProgress("exp1", fits, "fits") as progress:
        for method in METHODS:
            results[method] = fit_seeds(method, corpus, labels, settings, chosen)
            run_ids[method] = tuple(rows.add("exp1", r, corpus, extra, seeds=chosen)
                                    for r in results[method])
            progress.advance(len(results[method]), detail=method)
    date = latest_date(documents)
    rows.write(run, date)
    run.input_fingerprint = corpus_fingerprint(corpus)
    return Exp1Result(source, date, corpus.shape[0], n_labels, full.shape[1], corpus.shape[1],
                      results, run_ids, chosen, HELD_OUT)
