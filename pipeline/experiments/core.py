"""What the experiments share: their errors, corpora, seeds, and the methods they fit.

:mod:`pipeline.experiments` says where runs are stored and why; :mod:`.records` builds the rows.

Seeds (a decision): every stochastic method (random assignment, k-means, collapsed Gibbs LDA,
online VB, the SVM's cross-validation split) is fitted once per *model seed* on the same corpus;
by default the configured seed alone, ``--seeds 0,1,2`` for several. LSA is deterministic (the
truncated SVD, with ARPACK's start seeded) and is fitted once, with the first seed. The random
and k-means baselines average 10 runs each; under model seed s their runs are seeded
10 s ... 10 s + 9, so the runs of two model seeds never share a random stream (seed 0, the
default, is today's 0 ... 9).
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import hashlib
import logging
from collections.abc import Sequence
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
from warehouse.lake import Warehouse
from warehouse.tables import TABLES

log = logging.getLogger(__name__)

METHODS = ("random", "kmeans", "lsa", "lda", "svm")
DETERMINISTIC = frozenset({"lsa"})
"""Methods fitted once whatever the seeds (see the module docstring)."""
BASELINE_RUNS = 10
"""Runs the random and k-means baselines average (the paper's "mean of 10 runs")."""
MAX_SEED = 10**8
"""Model seeds lie in [0, MAX_SEED): 10 s + 9 must stay a 32-bit seed for scikit-learn."""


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


class BadSeedsError(ExperimentError):
    def __init__(self, seeds: Sequence[int]) -> None:
        self.seeds = tuple(seeds)
        super().__init__(
            f"seeds {list(self.seeds)!r}: give distinct integers in [0, {MAX_SEED:,}), e.g. "
            "`--seeds 0,1,2`")


def model_seeds(config: Config, seeds: Sequence[int] | None = None) -> tuple[int, ...]:
    """The model seeds of a run: ``seeds`` as given, or the configured seed alone."""
    chosen = (config.warehouse.seed,) if not seeds else tuple(int(s) for s in seeds)
    if len(set(chosen)) != len(chosen) or not all(0 <= s < MAX_SEED for s in chosen):
        raise BadSeedsError(chosen)
    return chosen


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
    """What every method of an experiment is fitted with (from ``[models]`` and the labels).

    ``seed`` is the model seed of one fit (see the module docstring); ``held_out`` is the share
    of documents LDA's held-out perplexity is scored on (0: not scored), the split and the
    document-completion halves seeded by ``split_seed``, the configured seed, so that every
    model seed is scored on the same held-out documents.
    """

    n_topics: int
    lsa_rank: int | None = None
    alpha: float = 0.5
    beta: float = 0.03
    iterations: int = 1000
    threshold: float = 0.3
    seed: int = 0
    n_folds: int = 5
    held_out: float = 0.0
    split_seed: int = 0

    @classmethod
    def from_config(cls, config: Config, n_topics: int, **overrides: Any) -> FitSettings:
        m = config.models
        values = dict(n_topics=n_topics, lsa_rank=m.lsa_rank or None, alpha=m.alpha,
                      beta=m.beta, iterations=m.gibbs_iterations,
                      threshold=m.classification_threshold, seed=config.warehouse.seed,
                      split_seed=config.warehouse.seed)
        return cls(**(values | overrides))

    def with_seed(self, seed: int) -> FitSettings:
        """The same settings under another model seed."""
        return dataclasses.replace(self, seed=seed)


# eq=False: it holds arrays.
@dataclass(frozen=True, eq=False)
class MethodResult:
    """One method fitted on one corpus under one model seed.

    ``topic_word`` is (n_topics, n_codewords) over the corpus's codewords, ``doc_topic``
    (n_documents, n_topics); either may be None (see :mod:`.records`). ``perplexity`` is the
    held-out perplexity per token (LDA and VB, where scored). ``learned`` holds outcomes that
    ``model_runs.params`` shows but that are no input of the run (e.g. VB's topics per day),
    so they stay out of the run id.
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
    perplexity: float | None = None
    learned: dict[str, Any] = field(default_factory=dict)

    @property
    def seed(self) -> int | None:
        """The model seed it was fitted under, where it has one."""
        return self.params.get("seed")


def fit_seeds(method: str, corpus: Corpus, labels: NDArray | None, settings: FitSettings,
              seeds: Sequence[int]) -> tuple[MethodResult, ...]:
    """``method`` fitted once per model seed (once in all for a deterministic method)."""
    chosen = seeds[:1] if method in DETERMINISTIC else seeds
    return tuple(fit_method(method, corpus, labels, settings.with_seed(s)) for s in chosen)


def fit_method(method: str, corpus: Corpus, labels: NDArray | None,
               settings: FitSettings) -> MethodResult:
    """Fit one method on a (filtered) corpus and score it against ``labels`` when given."""
    from models.baselines import kmeans_baseline, random_baseline, svm_baseline
    from models.gibbs import GibbsLDA
    from models.lsa import LSA

    X = corpus.matrix
    seed = settings.seed
    if method == "random":
        result = random_baseline(labels, n_clusters=settings.n_topics, n_runs=BASELINE_RUNS,
                                 seed=seed * BASELINE_RUNS)
        return MethodResult("random", {"n_clusters": result.n_clusters,
                                       "n_runs": BASELINE_RUNS, "seed": seed},
                            result.n_clusters, result.scores)
    if method == "kmeans":
        # The paper's k: "the optimum number found using the eigenvalue decomposition", LSA's.
        rank = LSA(n_components=settings.lsa_rank, seed=seed).fit(X).rank_
        km = kmeans_baseline(X, labels, n_clusters=rank, n_runs=BASELINE_RUNS,
                             seed=seed * BASELINE_RUNS)
        params = {"n_clusters": km.n_clusters, "n_runs": BASELINE_RUNS, "seed": seed,
                  "features": "counts", "elbow": "LSA rank"}
        return MethodResult("kmeans", params, km.n_clusters, km.scores,
                            doc_topic=np.eye(km.n_clusters)[km.assignment])
    if method == "lsa":
        lsa = LSA(n_components=settings.lsa_rank, seed=seed).fit(X)
        scores = (score_assignment(labels, dominant_topics(lsa.doc_topic_, threshold=None))
                  if labels is not None else None)
        scree = {"singular_values": lsa.singular_values_.tolist(),
                 "approximation_error": lsa.approximation_error_.tolist()}
        params = {"rank": lsa.rank_, "seed": seed,
                  "elbow": lsa.elbow_.reason if lsa.elbow_ else "fixed"}
        return MethodResult("lsa", params, lsa.rank_, scores, topic_word=lsa.components_,
                            doc_topic=lsa.doc_topic_, scree=scree)
    if method == "lda":
        def sampler() -> GibbsLDA:
            return GibbsLDA(n_topics=settings.n_topics, alpha=settings.alpha,
                            beta=settings.beta, iterations=settings.iterations, seed=seed)

        lda = sampler().fit(X)
        scores = (score_topics(labels, lda.doc_topic_, threshold=settings.threshold)
                  if labels is not None else None)
        params = {"n_topics": settings.n_topics, "alpha": settings.alpha,
                  "beta": settings.beta, "iterations": settings.iterations,
                  "seed": seed, "threshold": settings.threshold}
        perplexity = None
        if settings.held_out > 0:
            from pipeline.experiments.heldout import gibbs_perplexity, held_out_split

            split = held_out_split(X.shape[0], settings.held_out, settings.split_seed)
            perplexity = gibbs_perplexity(sampler(), X, split)
            params |= {"held_out": settings.held_out, "split_seed": settings.split_seed}
        return MethodResult("lda", params, settings.n_topics, scores,
                            topic_word=lda.topic_word_, doc_topic=lda.doc_topic_,
                            perplexity=perplexity)
    if method == "svm":
        sizes = np.unique(labels, return_counts=True)[1]
        folds = int(min(settings.n_folds, sizes.min()))
        if folds < 2 or len(sizes) < 2:
            return MethodResult("svm", {"n_folds": folds, "seed": seed}, 0, None,
                                note="skipped: needs 2 labels with 2 documents each")
        svm = svm_baseline(X, labels, n_folds=folds, seed=seed)
        values = np.unique(labels)
        predicted = np.searchsorted(values, svm.predictions)
        return MethodResult("svm", {"n_folds": folds, "C": 1.0, "seed": seed,
                                    "labels": values.tolist()}, len(values), svm.scores,
                            accuracy=svm.accuracy, doc_topic=np.eye(len(values))[predicted])
    raise ExperimentError(f"unknown method {method!r}; use one of {', '.join(METHODS)}")
