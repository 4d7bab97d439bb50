"""The paper's Experiment 3: incremental learning against batch learning, on clip documents.

As the paper's Table 3: topics are seeded by collapsed Gibbs sampling on the first day's clips
(α = 0.005, β = 0.01, as many topics as key objects), then updated day by day by online VB in
mini-batches of 5, one topic added per day and unused topics pruned, with no low-pass filter
(the vocabulary only grows). The comparison: batch collapsed Gibbs LDA on every clip at once
(the paper's standard LDA: α = 0.5, β = 0.03, low-pass filter f, K = the number of labels) and
the supervised SVM bound. Each is scored on every clip: # classified (largest topic proportion
above the threshold), V-measure, mutual information and NMI.

Runs are stored as experiment 1's are (:mod:`pipeline.experiments`): under the partition of
the latest data date used, run ids ``exp3:<method>:<fingerprint>``.
"""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass

import numpy as np

from models.corpus import low_pass
from models.evaluation import ClusterScores, score_topics
from models.gibbs import GibbsLDA
from models.vb import OnlineLDA
from pipeline.config import Config
from pipeline.experiments import (
    FitSettings,
    MethodResult,
    RunRows,
    TooFewForTopicsError,
    check_corpus,
    clip_labels,
    fit_method,
    latest_date,
    load_documents,
    stored_corpus,
)
from pipeline.model import night_seed, torch_threads, vb_params
from pipeline.objects import key_objects_for
from pipeline.workspace import StageRun

PAPER = {"lda": 0.71, "vb": 0.66, "svm": 0.73}  # Table 3, V-measure, Mobile Robot Dataset


@dataclass(frozen=True)
class Exp3Result:
    """Scores of the incremental model, batch LDA and the SVM bound, and the topic history."""

    scores: dict[str, ClusterScores]
    svm_accuracy: float
    days: list[dt.date]
    topics_per_day: list[int]
    vocabulary: int
    n_documents: int


def run_exp3(run: StageRun, config: Config) -> Exp3Result:
    """Run Experiment 3 on every clip document of the warehouse."""
    with torch_threads(config.vb.threads):
        return _run_exp3(run, config)


def _run_exp3(run: StageRun, config: Config) -> Exp3Result:
    warehouse = run.warehouse
    documents = load_documents(warehouse, "clip")
    corpus = stored_corpus(warehouse, documents)
    labels = clip_labels(documents, corpus)
    days = sorted(set(documents["date"].to_pylist()))
    n_seed_topics = config.vb.initial_topics or len(
        key_objects_for(warehouse, config.objects.source, days[0] if days else dt.date.today()))
    check_corpus("experiment 3", corpus, n_seed_topics)
    date_of = dict(zip(documents["doc_id"].to_pylist(), documents["date"].to_pylist(),
                       strict=True))
    row_dates = np.array([date_of[d] for d in corpus.doc_ids.tolist()])

    first = np.flatnonzero(row_dates == days[0])
    if len(first) < n_seed_topics:
        raise TooFewForTopicsError(f"experiment 3's first day ({days[0]})", len(first),
                                   n_seed_topics)
    seed_rows = corpus.matrix[first]
    used = np.flatnonzero(np.asarray(seed_rows.sum(axis=0)).ravel() > 0)
    gibbs = GibbsLDA(n_topics=n_seed_topics, alpha=config.vb.seed_alpha,
                     beta=config.vb.seed_beta, iterations=config.models.gibbs_iterations,
                     seed=night_seed(config.warehouse.seed, days[0])).fit(seed_rows[:, used])
    model = OnlineLDA(vb_params(config, days[0], n_seed_topics))
    model.seed_from_counts(gibbs.topic_word_counts_, corpus.codeword_ids[used],
                           n_docs=len(first))
    topics_per_day = [model.n_topics]
    for day in days[1:]:
        rows = np.flatnonzero(row_dates == day)
        model.nightly_update(corpus.matrix[rows], corpus.codeword_ids)
        topics_per_day.append(model.n_topics)
    proportions = model.transform(corpus.matrix, corpus.codeword_ids)
    threshold = config.models.classification_threshold
    vb_scores = score_topics(labels, proportions, threshold=threshold)

    filtered, _ = low_pass(corpus, min_documents=config.models.low_pass_min_docs)
    settings = FitSettings.from_config(config, len(np.unique(labels)))
    batch = fit_method("lda", filtered, labels, settings)
    svm = fit_method("svm", filtered, labels, settings)

    rows_out = RunRows()
    vb_result = MethodResult(
        method="vb", params={"kappa": config.vb.kappa, "tau0": config.vb.tau0,
                             "batch_size": config.vb.batch_size,
                             "seed_alpha": config.vb.seed_alpha,
                             "seed_beta": config.vb.seed_beta,
                             "topics_per_day": topics_per_day},
        topics=model.n_topics, scores=vb_scores, doc_topic=proportions,
        topic_word=model.topic_word())
    rows_out.add("exp3", vb_result, corpus)
    rows_out.add("exp3", batch, filtered)
    rows_out.add("exp3", svm, filtered)
    rows_out.write(run, latest_date(documents))
    run.input_fingerprint = ",".join(rows_out.run_ids)
    return Exp3Result({"vb": vb_scores, "lda": batch.scores, "svm": svm.scores},
                      svm.accuracy or float("nan"), days, topics_per_day,
                      model.n_codewords, corpus.shape[0])


def exp3_lines(result: Exp3Result) -> list[str]:
    """Table 3, side by side with the paper's V-measures."""
    lines = [f"Experiment 3: {result.n_documents} clip documents over {len(result.days)} days; "
             f"topics per day {result.topics_per_day}; final vocabulary {result.vocabulary:,}",
             f"{'method':<18} {'# classified':>12} {'V-measure':>10} {'paper':>6} {'MI':>6} "
             f"{'NMI':>6}"]
    titles = {"lda": "standard LDA", "vb": "incremental VB", "svm": "SVM (supervised)"}
    for key in ("lda", "vb", "svm"):
        s = result.scores[key]
        if s is None:
            continue
        lines.append(f"{titles[key]:<18} {s.n_classified:>12} {s.v_measure:>10.2f} "
                     f"{PAPER[key]:>6.2f} {s.mutual_info:>6.2f} {s.nmi:>6.2f}")
    lines.append(f"SVM accuracy {result.svm_accuracy:.2f} (5-fold cross-validation)")
    return lines
