"""The paper's experiments on a warehouse: the corpora, the methods, and what a run records.

Experiment 1 (:func:`run_exp1`, the paper's Table 1) learns activities from annotated *clip*
documents with random assignment, k-means, LSA, collapsed Gibbs LDA and a supervised SVM.
Experiment 2A (:func:`run_exp2a`) compares the topics learned from clips with those learned
from *concat* documents (an observation's clips joined), matched one-to-one by the Hungarian
method on cosine similarity. Experiment 2B (:func:`run_exp2b`) learns from *whole*
observations under two low-pass filters and maps the topics onto the annotated labels. The
sensitivity study (Table 2) is :mod:`pipeline.experiments_sensitivity`.

Topic counts (a decision; the paper says "the optimal values found [at the elbow] are ... 11 for
the Mobile Robot Dataset", which is also its number of classes): LDA gets K = the number of
distinct annotated labels among the clip documents, so that LDA is judged on its topics rather
than on a rank estimate; the LSA rank is picked at the elbow as the paper does
(``models.lsa_rank`` fixes the rank instead), and the elbow's scree data are reported. k-means
clusters the rows of the term-frequency matrix with k = that rank, the paper's baseline ("the
number of clusters is set to the optimum number found using the eigenvalue decomposition").
The random baseline draws from K clusters too.

Where runs are stored (a rule): experiments are not tied to one night, so each run is written
under the partition date of the *latest* data date used, i.e. the newest ``documents``
partition among the documents of the corpus. The run id is ``<experiment>:<method>:<fp>`` with
``fp`` the fingerprint of the input corpus (documents, codewords, counts) and the method's
parameters, so a rerun on the same inputs replaces its rows and a run on other inputs (more
days, another filter, another grid point) is kept beside it. Rows of other runs in the same
partitions (the nightly VB run, object-map evaluations) are kept: an experiment reads each gold
partition, drops only its own run ids, and writes the partition back
(:meth:`warehouse.lake.Warehouse.replace_rows`, which the nightly model stage uses too).

Experiment 2A compares topics over the union of the two corpora's vocabularies (after each
corpus's own low-pass filter), a codeword missing from one side weighing 0 there; the LSA rank
of the concat corpus is fixed to the clip corpus's elbow rank, so the two sets have the same
size. Experiment 2B's labels of a whole observation are those of the clips with its obs_id.

What each method writes to the gold tables: see :mod:`pipeline.experiments_core`;
``evaluations`` also gets ``matched_cosine`` for experiment 2A (on the concat run, with the
clip run and the pairs in ``detail``) and the consistency matrix of 2B in ``detail``.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import json
import logging
from dataclasses import dataclass
from typing import Any

import numpy as np
import pyarrow as pa
from numpy.typing import NDArray

from models.corpus import Corpus, low_pass
from models.evaluation import ClusterScores, score_topics
from pipeline.config import Config
from pipeline.experiments_core import (
    METHODS,
    FitSettings,
    MethodResult,
    NoAnnotatedDocumentsError,
    RunRows,
    TooFewForTopicsError,
    check_corpus,
    clip_labels,
    corpus_fingerprint,
    fit_method,
    latest_date,
    load_documents,
    stored_corpus,
)
from pipeline.progress import StageProgress
from pipeline.workspace import StageRun
from warehouse.lake import Warehouse
from warehouse.ledger import fingerprint

log = logging.getLogger(__name__)

# The shared parts are re-exported for the other experiments (pipeline.experiment3).
__all__ = ["METHODS", "PAPER_EXP2A", "PAPER_TABLE1", "Consistency", "Exp1Result",
           "Exp2aResult", "Exp2bResult", "FitSettings", "MethodResult",
           "NoAnnotatedDocumentsError", "RunRows", "TooFewForTopicsError", "check_corpus",
           "clip_labels", "consistency_matrix", "corpus_fingerprint", "fit_method",
           "latest_date", "load_documents", "run_exp1", "run_exp2a", "run_exp2b",
           "stored_corpus"]


PAPER_TABLE1 = {
    # metric -> method -> (learned objects, manual objects); None where the paper has none.
    "n_classified": {"random": (493, 493), "kmeans": (493, 493), "lsa": (493, 493),
                     "lda": (487, 487), "svm": (493, 493)},
    "v_measure": {"random": (0.05, 0.05), "kmeans": (0.30, 0.41), "lsa": (0.68, 0.65),
                  "lda": (0.63, 0.71), "svm": (0.71, 0.73)},
    "mutual_info": {"random": (0.12, 0.12), "kmeans": (0.31, 0.80), "lsa": (1.46, 1.42),
                    "lda": (1.40, 1.51), "svm": (1.59, 1.63)},
    "nmi": {"random": (0.05, 0.05), "kmeans": (0.54, 0.41), "lsa": (0.68, 0.64),
            "lda": (0.63, 0.71), "svm": (0.71, 0.73)},
    "accuracy": {"random": (0.12, 0.12), "svm": (0.78, 0.80)},
}
"""The Mobile Robot Dataset half of the paper's Table 1."""

PAPER_EXP2A = {"lda": 0.90, "lsa": 0.56}


# -- experiment 1 ----------------------------------------------------------------------------


@dataclass
class Exp1Result:
    objects: str
    date: dt.date
    n_documents: int
    n_labels: int
    codebook: int
    vocabulary: int
    results: dict[str, MethodResult]
    run_ids: dict[str, str]


def clip_corpus(warehouse: Warehouse, config: Config, objects: str | None,
                executor: Any = None) -> tuple[pa.Table, Corpus]:
    """The clip documents and their (unfiltered) corpus, stored or re-encoded for ``objects``."""
    documents = load_documents(warehouse, "clip")
    if documents.num_rows == 0:
        raise NoAnnotatedDocumentsError("clip")
    if objects is None or objects == config.objects.source:
        return documents, stored_corpus(warehouse, documents)
    from pipeline.experiments_sensitivity import Variant, encode_clips

    variant = Variant.from_config("objects", objects, config, objects=objects)
    return documents, encode_clips(warehouse, documents, [variant], executor)[0]


def run_exp1(run: StageRun, config: Config, objects: str | None = None,
             executor: Any = None) -> Exp1Result:
    """The paper's Table 1 on the clip documents; writes every method's run."""
    source = objects or config.objects.source
    documents, full = clip_corpus(run.warehouse, config, objects, executor)
    corpus, _ = low_pass(full, min_documents=config.models.low_pass_min_docs)
    labels = clip_labels(documents, corpus)
    n_labels = len(np.unique(labels))
    check_corpus("clip", corpus, n_labels)
    settings = FitSettings.from_config(config, n_labels)
    rows, results, run_ids = RunRows(), {}, {}
    extra = {"objects": source, "low_pass": config.models.low_pass_min_docs}
    with StageProgress("exp1", len(METHODS), "methods") as progress:
        for method in METHODS:
            results[method] = fit_method(method, corpus, labels, settings)
            run_ids[method] = rows.add("exp1", results[method], corpus, extra)
            progress.advance(detail=method)
    date = latest_date(documents)
    rows.write(run, date)
    run.input_fingerprint = corpus_fingerprint(corpus)
    return Exp1Result(source, date, corpus.shape[0], n_labels, full.shape[1], corpus.shape[1],
                      results, run_ids)


# -- experiment 2A ---------------------------------------------------------------------------


@dataclass
class Exp2aResult:
    date: dt.date
    shapes: dict[str, tuple[int, int]]
    n_topics: int
    matches: dict[str, Any]  # method -> models.topics.TopicMatch
    run_ids: dict[str, dict[str, str]]
    shared_codewords: int = 0


def run_exp2a(run: StageRun, config: Config) -> Exp2aResult:
    """Clip versus concat topics, for LDA and LSA, matched by the Hungarian method."""
    from models.corpus import align_columns
    from models.topics import match_topics

    warehouse, f = run.warehouse, config.models.low_pass_min_docs
    clips = load_documents(warehouse, "clip")
    concats = load_documents(warehouse, "concat")
    if clips.num_rows == 0 or concats.num_rows == 0:
        raise NoAnnotatedDocumentsError("clip and concat")
    corpora = {name: low_pass(stored_corpus(warehouse, docs), min_documents=f)[0]
               for name, docs in (("clip", clips), ("concat", concats))}
    labels = clip_labels(clips, corpora["clip"])
    n_topics = len(np.unique(labels))
    for name, corpus in corpora.items():
        check_corpus(name, corpus, n_topics)
    settings = FitSettings.from_config(config, n_topics)
    rows = RunRows()
    matches, run_ids = {}, {}
    vocabulary = np.union1d(corpora["clip"].codeword_ids, corpora["concat"].codeword_ids)
    with StageProgress("exp2a", 4, "fits") as progress:
        for method in ("lda", "lsa"):
            fitted, ids = {}, {}
            for name, corpus in corpora.items():
                with_labels = labels if name == "clip" else None
                # LSA: the rank of the clip corpus's elbow for both, so the topic sets compare.
                if method == "lsa" and name == "concat":
                    settings_here = dataclasses.replace(settings, lsa_rank=fitted["clip"].topics)
                else:
                    settings_here = settings
                fitted[name] = fit_method(method, corpus, with_labels, settings_here)
                ids[name] = rows.add("exp2a", fitted[name], corpus,
                                     {"documents": name, "low_pass": f})
                progress.advance(detail=f"{method} {name}")
            aligned = [align_columns(fitted[n].topic_word, corpora[n].codeword_ids, vocabulary)
                       for n in ("clip", "concat")]
            match = match_topics(*aligned)
            detail = json.dumps({"clip_run": ids["clip"], "pairs": match.pairs.tolist(),
                                 "similarities": match.similarities.tolist()})
            rows.evaluate(ids["concat"], {"matched_cosine": match.mean_similarity}, detail)
            matches[method], run_ids[method] = match, ids
    date = max(latest_date(clips), latest_date(concats))
    rows.write(run, date)
    run.input_fingerprint = fingerprint([corpus_fingerprint(c) for c in corpora.values()])
    shared = len(np.intersect1d(corpora["clip"].codeword_ids, corpora["concat"].codeword_ids))
    return Exp2aResult(date, {n: c.shape for n, c in corpora.items()}, n_topics, matches,
                       run_ids, shared)


# -- experiment 2B ---------------------------------------------------------------------------


@dataclass
class Consistency:
    """Topics against labels: ``matrix[i, k]`` sums θ_dk over the whole documents d whose
    labels include ``labels[i]``, counting only proportions above the threshold (0.5)."""

    low_pass: int
    shape: tuple[int, int]
    labels: list[str]
    label_documents: list[int]
    matrix: NDArray[np.float64]
    scores: ClusterScores | None
    run_id: str


@dataclass
class Exp2bResult:
    date: dt.date
    n_topics: int
    n_documents: int
    n_unlabelled: int
    filters: list[Consistency]


CONSISTENCY_THRESHOLD = 0.5


def consistency_matrix(doc_labels: list[set[str]], doc_topic: NDArray, labels: list[str],
                       threshold: float = CONSISTENCY_THRESHOLD) -> NDArray[np.float64]:
    """The paper's Fig. 14 mapping: per label, the summed proportions above ``threshold``."""
    kept = np.where(doc_topic > threshold, doc_topic, 0.0)
    matrix = np.zeros((len(labels), doc_topic.shape[1]))
    for i, label in enumerate(labels):
        rows = [d for d, have in enumerate(doc_labels) if label in have]
        if rows:
            matrix[i] = kept[rows].sum(axis=0)
    return matrix


def run_exp2b(run: StageRun, config: Config, filters: tuple[int, ...] = (10, 15)
              ) -> Exp2bResult:
    """LDA on whole observations under each low-pass filter; topics against labels."""
    warehouse = run.warehouse
    whole = load_documents(warehouse, "whole")
    clips = load_documents(warehouse, "clip")
    if clips.num_rows == 0:
        raise NoAnnotatedDocumentsError("clip")
    by_obs: dict[str, set[str]] = {}
    for obs_id, label in zip(clips["obs_id"].to_pylist(), clips["label"].to_pylist(),
                             strict=True):
        by_obs.setdefault(obs_id, set()).add(label)
    labels = sorted(set().union(*by_obs.values()))
    full = stored_corpus(warehouse, whole)
    obs_of = dict(zip(whole["doc_id"].to_pylist(), whole["obs_id"].to_pylist(), strict=True))
    doc_labels = [by_obs.get(obs_of[d], set()) for d in full.doc_ids.tolist()]
    settings = FitSettings.from_config(config, len(labels))
    rows, out = RunRows(), []
    with StageProgress("exp2b", len(filters), "filters") as progress:
        for f in filters:
            corpus, _ = low_pass(full, min_documents=f)
            check_corpus("whole", corpus, len(labels))
            result = fit_method("lda", corpus, None, settings)
            matrix = consistency_matrix(doc_labels, result.doc_topic, labels)
            single = np.array([len(s) == 1 for s in doc_labels])
            scores = None
            if single.any():
                one = np.array([next(iter(s)) if len(s) == 1 else "" for s in doc_labels])
                scores = score_topics(one[single], result.doc_topic[single],
                                      threshold=settings.threshold)
            result = MethodResult(result.method, result.params, result.topics, scores,
                                  topic_word=result.topic_word, doc_topic=result.doc_topic,
                                  note="scores over the whole documents with exactly one label")
            detail = json.dumps({"consistency_threshold": CONSISTENCY_THRESHOLD,
                                 "labels": labels, "matrix": matrix.round(4).tolist()})
            run_id = rows.add("exp2b", result, corpus, {"documents": "whole", "low_pass": f},
                              detail)
            out.append(Consistency(f, corpus.shape, labels,
                                   [sum(label in s for s in doc_labels) for label in labels],
                                   matrix, scores, run_id))
            progress.advance(detail=f"f = {f}")
    date = latest_date(whole)
    rows.write(run, date)
    run.input_fingerprint = corpus_fingerprint(full)
    return Exp2bResult(date, len(labels), full.shape[0],
                       sum(not s for s in doc_labels), out)

