"""The gold rows of an experiment's runs, gathered per run and written per partition.

What each method writes: ``model_runs`` always; ``topic_words`` for LSA (concept weights), LDA
(φ) and VB (E[β]), the top codewords of each topic by absolute weight; ``document_topics`` for
LSA (U's weights), LDA (θ), VB, the first k-means run and the SVM's cross-validated predictions
(proportion 1 on the cluster, or on the label's index among the sorted labels); the random
baseline writes no rows there. ``evaluations`` gets the cluster metrics of every run,
``accuracy`` for the SVM and ``perplexity`` (held-out, per token) where it was scored.

Run ids (see :mod:`pipeline.experiments`): ``<experiment>:<method>:<fp>`` for a run under one
model seed, ``fp`` the fingerprint of the corpus and the parameters, seed included. A run over
several model seeds writes one run per seed, ``<experiment>:<method>:<fp>:seed<s>``, where
``fp`` fingerprints the parameters with the list of seeds in place of the seed: the seeds of
one run share the prefix (:func:`seed_group` gives it back), so the reports can gather them and
show their mean and spread.
"""

from __future__ import annotations

import datetime as dt
import json
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pyarrow as pa
from numpy.typing import NDArray

from models.corpus import Corpus
from pipeline.experiments.core import MethodResult, corpus_fingerprint
from pipeline.workspace import StageRun
from warehouse.ledger import code_version, fingerprint
from warehouse.tables import TABLES

TOP_WORDS = 200
"""Codewords kept per topic in ``topic_words``."""
MODEL_KIND = {"random": "random", "kmeans": "kmeans", "lsa": "lsa", "lda": "lda_gibbs",
              "svm": "svm", "vb": "vb"}
GOLD = ("model_runs", "topic_words", "document_topics", "evaluations")
_SEED_SUFFIX = re.compile(r":seed\d+$")


def seed_group(run_id: str) -> str:
    """The run id without its ``:seed<s>`` suffix: the same for every seed of one run."""
    return _SEED_SUFFIX.sub("", run_id)


def run_id_of(experiment: str, result: MethodResult, corpus: Corpus,
              params: dict[str, Any], seeds: Sequence[int] = ()) -> str:
    """The run id of one fitted method (see the module docstring)."""
    inputs = corpus_fingerprint(corpus)
    if len(seeds) > 1 and result.seed is not None:
        shared = {k: v for k, v in params.items() if k != "seed"} | {"seeds": list(seeds)}
        return (f"{experiment}:{result.method}:{fingerprint(inputs, result.method, shared)}"
                f":seed{result.seed}")
    return f"{experiment}:{result.method}:{fingerprint(inputs, result.method, params)}"


@dataclass
class RunRows:
    """The gold rows of the runs of one experiment, gathered before they are written."""

    tables: dict[str, list[pa.Table]] = field(default_factory=lambda: {t: [] for t in GOLD})
    run_ids: list[str] = field(default_factory=list)

    def add(self, experiment: str, result: MethodResult, corpus: Corpus,
            extra: dict[str, Any] | None = None, detail: str | None = None,
            seeds: Sequence[int] = ()) -> str:
        """Add one method's rows (``detail``: JSON for its evaluations; ``seeds``: every model
        seed of the run, when there are several); returns its run id."""
        params = result.params | (extra or {})
        run_id = run_id_of(experiment, result, corpus, params, seeds)
        if len(seeds) > 1:
            params = params | {"seeds": list(seeds)}
        self.run_ids.append(run_id)
        shown = params | result.learned | {"scree": result.scree, "note": result.note}
        self.tables["model_runs"].append(pa.Table.from_pylist([{
            "run_id": run_id, "model_kind": MODEL_KIND[result.method],
            "experiment": experiment,
            "params": json.dumps(shown, sort_keys=True, default=str),
            "topics": result.topics, "vocabulary_size": corpus.shape[1],
            "n_documents": corpus.shape[0], "input_fingerprint": corpus_fingerprint(corpus),
            "code_version": code_version()}], schema=TABLES["model_runs"].schema))
        if result.topic_word is not None:
            self.tables["topic_words"].append(_topic_words(run_id, result.topic_word,
                                                           corpus.codeword_ids))
        if result.doc_topic is not None:
            self.tables["document_topics"].append(_document_topics(run_id, result.doc_topic,
                                                                   corpus.doc_ids))
        metrics: dict[str, float] = {}
        if result.scores is not None:
            metrics = result.scores.as_dict()
        if result.accuracy is not None:
            metrics["accuracy"] = result.accuracy
        if result.perplexity is not None:
            metrics["perplexity"] = result.perplexity
        self.evaluate(run_id, metrics, detail)
        return run_id

    def evaluate(self, run_id: str, metrics: dict[str, float], detail: str | None = None
                 ) -> None:
        if not metrics:
            return
        values = list(metrics.values())
        self.tables["evaluations"].append(pa.table({
            "run_id": pa.array([run_id] * len(metrics), pa.string()),
            "metric": pa.array(list(metrics), pa.string()),
            "value": pa.array(values, pa.float64(), mask=np.isnan(values)),
            "detail": pa.array([detail] * len(metrics), pa.string())}))

    def write(self, run: StageRun, date: dt.date) -> None:
        """Replace these run ids' rows in the gold partitions of ``date``, keeping the others."""
        mine = sorted(set(self.run_ids))
        for table in GOLD:
            schema = TABLES[table].schema
            new = [part.cast(schema) for part in self.tables[table]]
            run.warehouse.replace_rows(table, date, "run_id", mine,
                                       pa.concat_tables(new) if new else schema.empty_table())
            run.wrote(table, sum(part.num_rows for part in new))


def _topic_words(run_id: str, topic_word: NDArray, codeword_ids: NDArray) -> pa.Table:
    parts = []
    for k in range(topic_word.shape[0]):
        top = np.argsort(-np.abs(topic_word[k]), kind="stable")[:TOP_WORDS]
        parts.append(pa.table({
            "run_id": pa.array([run_id] * len(top), pa.string()),
            "topic_id": np.full(len(top), k, np.int32),
            "codeword_id": codeword_ids[top].astype(np.int64),
            "weight": topic_word[k, top].astype(np.float64)}))
    return pa.concat_tables(parts) if parts else TABLES["topic_words"].schema.empty_table()


def _document_topics(run_id: str, doc_topic: NDArray, doc_ids: NDArray) -> pa.Table:
    n_docs, n_topics = doc_topic.shape
    return pa.table({
        "run_id": pa.array([run_id] * (n_docs * n_topics), pa.string()),
        "doc_id": pa.array(np.repeat(doc_ids.astype(object), n_topics).tolist(), pa.string()),
        "topic_id": np.tile(np.arange(n_topics, dtype=np.int32), n_docs),
        "proportion": np.asarray(doc_topic, np.float64).ravel()})
