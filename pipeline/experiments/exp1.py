"""Experiment 1, the paper's Table 1: activities learned from the annotated clip documents.

Random assignment, k-means, LSA, collapsed Gibbs LDA and a supervised SVM are fitted on the
clips' term-frequency matrix (after the low-pass filter f) and scored against the labels; every
stochastic method once per model seed (:mod:`.core`). LDA is also scored by held-out perplexity
(:mod:`.heldout`: 20 % of the clips held out by a split seeded with the configured seed).

Under a named configuration (``--config cad120``) the clips are encoded under its settings (in
memory, where they differ from the warehouse's), the models take its ``[models]`` values, the
runs are stored as experiment ``exp1_<name>``, and the figures stand beside that dataset's
row of the paper's Table 1.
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
from pipeline.config import Config, graph_path_params, qsr_params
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
    config_name: str | None = None  # the named configuration it ran under, if any


def _same_encoding(a: Config, b: Config, source: str) -> bool:
    return (qsr_params(a) == qsr_params(b) and graph_path_params(a) == graph_path_params(b)
            and source == b.objects.source)


def clip_corpus(warehouse: Warehouse, config: Config, objects: str | None,
                executor: Any = None, *, stored: Config | None = None,
                name: str | None = None) -> tuple[pa.Table, Corpus]:
    """The clip documents and their (unfiltered) corpus under ``config``'s encoder and
    ``objects`` (default: ``config``'s source): the stored one where the warehouse was encoded
    so (``stored``: its configuration, default ``config``), else encoded again in memory."""
    documents = load_documents(warehouse, "clip")
    if documents.num_rows == 0:
        raise NoAnnotatedDocumentsError("clip")
    source = objects or config.objects.source
    if _same_encoding(config, stored or config, source):
        return documents, stored_corpus(warehouse, documents)
    from pipeline.experiments.encoding import Variant, encode_clips

    group, value = ("config", name) if name else ("objects", source)
    variant = Variant.from_config(group, value, config, objects=source)
    return documents, encode_clips(warehouse, documents, [variant], executor)[0]


def run_exp1(run: StageRun, config: Config, objects: str | None = None,
             executor: Any = None, *, seeds: Sequence[int] | None = None,
             named: tuple[str, Config] | None = None) -> Exp1Result:
    """The paper's Table 1 on the clip documents, under each model seed (default: the
    configured seed); writes every method's runs.

    ``config`` is the warehouse's configuration; ``named`` a named configuration (name,
    settings) to run under instead, as ``--config NAME`` gives it.
    """
    stored = config
    name, config = named if named else (None, config)
    chosen = model_seeds(config, seeds)
    source = objects or config.objects.source
    documents, full = clip_corpus(run.warehouse, config, objects, executor, stored=stored,
                                  name=name)
    extra: dict[str, Any] = {"objects": source, "low_pass": config.models.low_pass_min_docs}
    if name:
        extra["config"] = name
    return fit_table(run, config, documents, full, f"exp1_{name}" if name else "exp1", extra,
                     chosen, source, name)


def fit_table(run: StageRun, config: Config, documents: pa.Table, full: Corpus,
              experiment: str, extra: dict[str, Any], chosen: tuple[int, ...], source: str,
              name: str | None = None) -> Exp1Result:
    """Table 1's methods on one clip corpus (low-pass filtered here), stored as ``experiment``
    runs with ``extra`` in their parameters."""
    corpus, _ = low_pass(full, min_documents=config.models.low_pass_min_docs)
    labels = clip_labels(documents, corpus)
    n_labels = len(np.unique(labels))
    check_corpus("clip", corpus, n_labels)
    settings = FitSettings.from_config(config, n_labels, held_out=HELD_OUT)
    rows, results, run_ids = RunRows(), {}, {}
    fits = sum(1 if m in DETERMINISTIC else len(chosen) for m in METHODS)
    with StageProgress(experiment, fits, "fits") as progress:
        for method in METHODS:
            results[method] = fit_seeds(method, corpus, labels, settings, chosen)
            run_ids[method] = tuple(rows.add(experiment, r, corpus, extra, seeds=chosen)
                                    for r in results[method])
            progress.advance(len(results[method]), detail=method)
    date = latest_date(documents)
    rows.write(run, date)
    run.input_fingerprint = corpus_fingerprint(corpus)
    return Exp1Result(source, date, corpus.shape[0], n_labels, full.shape[1], corpus.shape[1],
                      results, run_ids, chosen, HELD_OUT, name)
