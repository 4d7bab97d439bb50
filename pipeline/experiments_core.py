"""What the experiments share: their errors, corpora, the methods, and the rows a run writes.

:mod:`pipeline.experiments` says where runs are stored and why; this module builds the rows.
What each method writes: ``model_runs`` always; ``topic_words`` for LSA (concept weights) and
LDA (φ), the top codewords of each topic by absolute weight; ``document_topics`` for LSA (U's
weights), LDA (θ), the first k-means run and the SVM's cross-validated predictions (proportion
1 on the cluster, or on the label's index among the sorted labels); the random baseline writes
no rows there. ``evaluations`` gets the cluster metrics of every run and ``accuracy`` for the
SVM.
"""

from __future__ import annotations

import datetime as dt
import hashlib
import json
import logging
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
from numpy.typing import NDArray

from models.corpus import Corpus, build_corpus
from models.evaluation import ClusterScores, dominant_topics, score_assignment, score_topics
from pipeline.config import Config
from pipeline.errors import PipelineError
from pipeline.workspace import StageRun
from warehouse.lake import Warehouse
from warehouse.ledger import code_version, fingerprint
from warehouse.tables import TABLES

log = logging.getLogger(__name__)

TOP_WORDS = 200
"""Codewords kept per topic in ``topic_words``."""

METHODS = ("random", "kmeans", "lsa", "lda", "svm")
MODEL_KIND = {"random": "random", "kmeans": "kmeans", "lsa": "lsa", "lda": "lda_gibbs",
              "svm": "svm", "vb": "vb"}
GOLD = ("model_runs", "topic_words", "document_topics", "evaluations")
class ExperimentError(PipelineError):
    """An experiment that cannot run on what the warehouse holds."""


class NoAnnotatedDocumentsError(ExperimentError):
    def __init__(self, segmentation: str) -> None:
        super().__init__(
            f"no annotated {segmentation} documents in the warehouse; ingest logs with ground "
            "truth (e.g. `awh simulate` output, its annotations) and run `awh transform --date D` "
            "for their dates")


class TooFewForTopicsError(ExperimentError):
    def __init__(self, what: str, n_documents: int, n_topics: int) -> None:
        super().__init__(
            f"{what}: {n_documents} documents, fewer than the {n_topics} topics (one per "
            "annotated label); transform more days before running the experiment")

# -- corpora ---------------------------------------------------------------------------------


def load_documents(warehouse: Warehouse, segmentation: str) -> pa.Table:
    """Every document of one segmentation, all dates, with its partition ``date`` (date32)."""
    parts = []
    for day in warehouse.partitions("documents"):
        table = warehouse.read_partition("documents", day)
        table = table.filter(pc.equal(table["segmentation"], segmentation))
        if table.num_rows:
            parts.append(table.append_column("date", pa.array([day] * table.num_rows,
                                                              pa.date32())))
    if not parts:
        schema = TABLES["documents"].schema.append(pa.field("date", pa.date32()))
        return schema.empty_table()
    return pa.concat_tables(parts).sort_by("doc_id")


def latest_date(documents: pa.Table) -> dt.date:
    """The partition an experiment on these documents is stored under (see the module doc)."""
    return max(documents["date"].to_pylist())


def stored_corpus(warehouse: Warehouse, documents: pa.Table) -> Corpus:
    """The term-frequency matrix of ``documents`` from ``codeword_counts`` (no filter yet)."""
    doc_ids = documents["doc_id"].to_pylist()
    wanted = pa.array(doc_ids, pa.string())
    parts = []
    for day in sorted(set(documents["date"].to_pylist())):
        counts = warehouse.read_partition("codeword_counts", day)
        parts.append(counts.filter(pc.is_in(counts["doc_id"], value_set=wanted)))
    counts = pa.concat_tables(parts) if parts else TABLES["codeword_counts"].schema.empty_table()
    return build_corpus(counts["doc_id"].to_numpy(zero_copy_only=False),
                        counts["codeword_id"].to_numpy(), counts["count"].to_numpy(),
                        documents=doc_ids)


def corpus_fingerprint(corpus: Corpus) -> str:
    """A hash of a corpus's documents, codewords and counts: the inputs of a model run."""
    digest = hashlib.sha256()
    matrix = corpus.matrix
    for array in (matrix.indptr, matrix.indices, matrix.data, corpus.codeword_ids):
        digest.update(np.ascontiguousarray(array, dtype=np.int64).tobytes())
    digest.update("\n".join(corpus.doc_ids.tolist()).encode())
    return digest.hexdigest()[:16]


def clip_labels(documents: pa.Table, corpus: Corpus) -> NDArray[np.str_]:
    """The label of each row of a clip corpus."""
    by_id = dict(zip(documents["doc_id"].to_pylist(), documents["label"].to_pylist(),
                     strict=True))
    return np.array([by_id[d] for d in corpus.doc_ids.tolist()])


def check_corpus(what: str, corpus: Corpus, n_topics: int) -> None:
    if corpus.shape[0] == 0:
        raise NoAnnotatedDocumentsError(what)
    if corpus.shape[0] < n_topics:
        raise TooFewForTopicsError(what, corpus.shape[0], n_topics)


# -- methods ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class FitSettings:
    """What every method of an experiment is fitted with (from ``[models]`` and the labels)."""

    n_topics: int
    lsa_rank: int | None = None
    alpha: float = 0.5
    beta: float = 0.03
    iterations: int = 1000
    threshold: float = 0.3
    seed: int = 0
    n_folds: int = 5

    @classmethod
    def from_config(cls, config: Config, n_topics: int, **overrides: Any) -> FitSettings:
        m = config.models
        values = dict(n_topics=n_topics, lsa_rank=m.lsa_rank or None, alpha=m.alpha,
                      beta=m.beta, iterations=m.gibbs_iterations,
                      threshold=m.classification_threshold, seed=config.warehouse.seed)
        return cls(**(values | overrides))


# eq=False: it holds arrays.
@dataclass(frozen=True, eq=False)
class MethodResult:
    """One method fitted on one corpus.

    ``topic_word`` is (n_topics, n_codewords) over the corpus's codewords, ``doc_topic``
    (n_documents, n_topics); either may be None (see the module docstring).
    """

    method: str
    params: dict[str, Any]
    topics: int
    scores: ClusterScores | None
    accuracy: float | None = None
    topic_word: NDArray[np.float64] | None = None
    doc_topic: NDArray[np.float64] | None = None
    scree: dict[str, list[float]] = field(default_factory=dict)
    note: str = ""


def fit_method(method: str, corpus: Corpus, labels: NDArray | None,
               settings: FitSettings) -> MethodResult:
    """Fit one method on a (filtered) corpus and score it against ``labels`` when given."""
    from models.baselines import kmeans_baseline, random_baseline, svm_baseline
    from models.gibbs import GibbsLDA
    from models.lsa import LSA

    X = corpus.matrix
    if method == "random":
        result = random_baseline(labels, n_clusters=settings.n_topics, seed=settings.seed)
        return MethodResult("random", {"n_clusters": result.n_clusters, "n_runs": 10,
                                       "seed": settings.seed}, result.n_clusters, result.scores)
    if method == "kmeans":
        # The paper's k: "the optimum number found using the eigenvalue decomposition", LSA's.
        rank = LSA(n_components=settings.lsa_rank, seed=settings.seed).fit(X).rank_
        km = kmeans_baseline(X, labels, n_clusters=rank, seed=settings.seed)
        params = {"n_clusters": km.n_clusters, "n_runs": 10, "seed": settings.seed,
                  "features": "counts", "elbow": "LSA rank"}
        return MethodResult("kmeans", params, km.n_clusters, km.scores,
                            doc_topic=np.eye(km.n_clusters)[km.assignment])
    if method == "lsa":
        lsa = LSA(n_components=settings.lsa_rank, seed=settings.seed).fit(X)
        scores = (score_assignment(labels, dominant_topics(lsa.doc_topic_, threshold=None))
                  if labels is not None else None)
        scree = {"singular_values": lsa.singular_values_.tolist(),
                 "approximation_error": lsa.approximation_error_.tolist()}
        params = {"rank": lsa.rank_, "seed": settings.seed,
                  "elbow": lsa.elbow_.reason if lsa.elbow_ else "fixed"}
        return MethodResult("lsa", params, lsa.rank_, scores, topic_word=lsa.components_,
                            doc_topic=lsa.doc_topic_, scree=scree)
    if method == "lda":
        lda = GibbsLDA(n_topics=settings.n_topics, alpha=settings.alpha, beta=settings.beta,
                       iterations=settings.iterations, seed=settings.seed).fit(X)
        scores = (score_topics(labels, lda.doc_topic_, threshold=settings.threshold)
                  if labels is not None else None)
        params = {"n_topics": settings.n_topics, "alpha": settings.alpha,
                  "beta": settings.beta, "iterations": settings.iterations,
                  "seed": settings.seed, "threshold": settings.threshold}
        return MethodResult("lda", params, settings.n_topics, scores,
                            topic_word=lda.topic_word_, doc_topic=lda.doc_topic_)
    if method == "svm":
        sizes = np.unique(labels, return_counts=True)[1]
        folds = int(min(settings.n_folds, sizes.min()))
        if folds < 2 or len(sizes) < 2:
            return MethodResult("svm", {"n_folds": folds}, 0, None,
                                note="skipped: needs 2 labels with 2 documents each")
        svm = svm_baseline(X, labels, n_folds=folds, seed=settings.seed)
        values = np.unique(labels)
        predicted = np.searchsorted(values, svm.predictions)
        return MethodResult("svm", {"n_folds": folds, "C": 1.0, "seed": settings.seed,
                                    "labels": values.tolist()}, len(values), svm.scores,
                            accuracy=svm.accuracy, doc_topic=np.eye(len(values))[predicted])
    raise ExperimentError(f"unknown method {method!r}; use one of {', '.join(METHODS)}")


# -- recording -------------------------------------------------------------------------------


@dataclass
class RunRows:
    """The gold rows of the runs of one experiment, gathered before they are written."""

    tables: dict[str, list[pa.Table]] = field(default_factory=lambda: {t: [] for t in GOLD})
    run_ids: list[str] = field(default_factory=list)

    def add(self, experiment: str, result: MethodResult, corpus: Corpus,
            extra: dict[str, Any] | None = None, detail: str | None = None) -> str:
        """Add one method's rows (``detail``: JSON for its evaluations); returns its run id."""
        inputs = corpus_fingerprint(corpus)
        params = result.params | (extra or {})
        run_id = f"{experiment}:{result.method}:{fingerprint(inputs, result.method, params)}"
        self.run_ids.append(run_id)
        self.tables["model_runs"].append(pa.Table.from_pylist([{
            "run_id": run_id, "model_kind": MODEL_KIND[result.method],
            "experiment": experiment,
            "params": json.dumps(params | {"scree": result.scree, "note": result.note},
                                 sort_keys=True, default=str),
            "topics": result.topics, "vocabulary_size": corpus.shape[1],
            "n_documents": corpus.shape[0], "input_fingerprint": inputs,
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
