"""The paper's Experiment 3: incremental learning against batch learning, on clip documents.

As the paper's Table 3: topics are seeded by collapsed Gibbs sampling on the first day's clips
(α = 0.005, β = 0.01, as many topics as key objects), then updated day by day by online VB in
mini-batches of 5, one topic added per day and unused topics pruned. The paper ran it with no
low-pass filter (its vocabulary grew to 22,829 codewords); here VB runs the nightly model's
online filter (``vb.min_documents``: a codeword enters once seen in f clips, its tokens until
then kept), and its priors and new-topic rule come from the study of ``python -m
benchmarks.vb_study`` (README, Experiments). The comparison: batch collapsed Gibbs LDA on
every clip at once (the paper's standard LDA: α = 0.5, β = 0.03, low-pass filter f, K = the
number of labels) and the supervised SVM bound. Each is scored on every clip: # classified
(largest topic proportion above the threshold), V-measure, mutual information and NMI; each
stochastic one once per model seed (the Gibbs seed and VB under night seeds derived from the
model seed and the first day, as the nightly model derives them from the configured seed).

Held-out perplexity (:mod:`.heldout`): 20 % of the clips, a split seeded by the configured
seed, are held out; VB is run again day by day on the other clips of each day, batch LDA
fitted again on them, and both score the same held-out clips by document completion over the
low-pass vocabulary (VB's topics are aligned to it, a codeword VB lacks at its prior η), so
the two compare on equal terms.

Runs are stored as experiment 1's are (:mod:`pipeline.experiments`): under the partition of
the latest data date used, run ids ``exp3:<method>:<fingerprint>`` (``...:seed<s>`` under
several seeds).
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import logging
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pyarrow as pa
from numpy.typing import NDArray

from models.corpus import Corpus, align_columns, low_pass
from models.evaluation import score_topics
from models.gibbs import GibbsLDA
from models.perplexity import held_out_perplexity, vb_topics
from models.vb import OnlineLDA
from pipeline.config import Config
from pipeline.experiments.core import (
    FitSettings,
    MethodResult,
    TooFewForTopicsError,
    check_corpus,
    clip_labels,
    fit_seeds,
    latest_date,
    load_documents,
    model_seeds,
    stored_corpus,
)
from pipeline.experiments.heldout import HELD_OUT, HeldOutSplit, held_out_split
from pipeline.experiments.records import RunRows
from pipeline.model import night_seed, torch_threads, vb_params
from pipeline.objects import key_objects_for
from pipeline.progress import StageProgress
from pipeline.workspace import StageRun
from warehouse.lake import Warehouse

log = logging.getLogger(__name__)

METHODS3 = ("lda", "vb", "svm")


@dataclass(frozen=True)
class Exp3Result:
    """Per method (lda, vb, svm), one result per model seed, and the corpus's facts."""

    results: dict[str, tuple[MethodResult, ...]]
    days: list[dt.date]
    vocabulary: int
    n_documents: int
    seeds: tuple[int, ...] = (0,)
    held_out: float = HELD_OUT
    run_ids: dict[str, tuple[str, ...]] = dataclasses.field(default_factory=dict)


@dataclass(frozen=True)
class ClipDays:
    """The clip corpus by day: each row's date, the days in order, the seed topic count."""

    corpus: Corpus
    row_dates: NDArray
    days: list[dt.date]
    n_seed_topics: int


def incremental(days: ClipDays, config: Config, seed: int, rows: NDArray[np.intp]
                 ) -> tuple[OnlineLDA, list[int]]:
    """Seed on the first day's ``rows`` by Gibbs, then update by online VB day by day on the
    later days' ``rows``; the model and its topic count after each day."""
    corpus, first_day = days.corpus, days.days[0]
    first = rows[days.row_dates[rows] == first_day]
    if len(first) < days.n_seed_topics:
        raise TooFewForTopicsError(f"experiment 3's first day ({first_day})", len(first),
                                   days.n_seed_topics)
    gibbs = GibbsLDA(n_topics=days.n_seed_topics, alpha=config.vb.seed_alpha,
                     beta=config.vb.seed_beta, iterations=config.models.gibbs_iterations,
                     seed=night_seed(seed, first_day))
    # vb_params derives VB's seed from the configured seed: put the model seed there.
    seeded = dataclasses.replace(config, warehouse=dataclasses.replace(config.warehouse,
                                                                       seed=seed))
    model = OnlineLDA(vb_params(seeded, first_day, days.n_seed_topics))
    # As the nightly model: the first day's codewords through the online low-pass filter.
    model.seed_night(corpus.matrix[first], corpus.codeword_ids,
                     lambda passed: gibbs.fit(passed).topic_word_counts_)
    topics_per_day = [model.n_topics]
    for day in days.days[1:]:
        model.nightly_update(corpus.matrix[rows[days.row_dates[rows] == day]],
                             corpus.codeword_ids)
        topics_per_day.append(model.n_topics)
    return model, topics_per_day


def vb_result(days: ClipDays, filtered: Corpus, labels: NDArray, config: Config, seed: int,
               split: HeldOutSplit) -> MethodResult:
    """The incremental model under one model seed, scored on every clip, and its held-out
    perplexity from a second run on the training clips."""
    everything = np.arange(days.corpus.shape[0], dtype=np.intp)
    model, topics_per_day = incremental(days, config, seed, everything)
    proportions = model.transform(days.corpus.matrix, days.corpus.codeword_ids)
    scores = score_topics(labels, proportions, threshold=config.models.classification_threshold)
    perplexity = None
    try:
        trained, _ = incremental(days, config, seed, split.train)
    except TooFewForTopicsError as err:
        log.warning("experiment 3: no held-out perplexity for VB under seed %d: %s", seed, err)
    else:
        topic_word, alpha = vb_topics(trained, filtered.codeword_ids)
        perplexity = held_out_perplexity(topic_word, alpha, filtered.matrix[split.test],
                                         seed=split.seed)
    v = config.vb
    params = {"kappa": v.kappa, "tau0": v.tau0, "batch_size": v.batch_size,
              "alpha": v.alpha, "eta": v.eta, "min_documents": v.min_documents,
              "new_topic_mass": v.new_topic_mass, "prune_threshold": v.prune_threshold,
              "seed_alpha": v.seed_alpha, "seed_beta": v.seed_beta,
              "retire_below": v.retire_below, "pending_nights": v.pending_nights, "seed": seed,
              "held_out": HELD_OUT, "split_seed": split.seed}
    # E[β]'s columns follow the model's own vocabulary; the rows written follow the corpus's.
    topic_word = align_columns(model.topic_word(), model.vocabulary_, days.corpus.codeword_ids)
    return MethodResult("vb", params, model.n_topics, scores, doc_topic=proportions,
                        topic_word=topic_word, perplexity=perplexity,
                        learned={"topics_per_day": topics_per_day,
                                 "final_vocabulary": model.n_codewords})


def run_exp3(run: StageRun, config: Config, *, seeds: Sequence[int] | None = None
             ) -> Exp3Result:
    """Run Experiment 3 on every clip document of the warehouse, under each model seed."""
    with torch_threads(config.vb.threads):
        return _run_exp3(run, config, model_seeds(config, seeds))


def clip_days(warehouse: Warehouse, config: Config) -> tuple[ClipDays, NDArray, pa.Table]:
    """Every clip document of the warehouse by day, its labels, and the documents table."""
    documents = load_documents(warehouse, "clip")
    corpus = stored_corpus(warehouse, documents)
    labels = clip_labels(documents, corpus)
    day_list = sorted(set(documents["date"].to_pylist()))
    n_seed_topics = config.vb.initial_topics or len(
        key_objects_for(warehouse, config.objects.source,
                        day_list[0] if day_list else dt.date.today()))
    check_corpus("experiment 3", corpus, n_seed_topics)
    date_of = dict(zip(documents["doc_id"].to_pylist(), documents["date"].to_pylist(),
                       strict=True))
    days = ClipDays(corpus, np.array([date_of[d] for d in corpus.doc_ids.tolist()]), day_list,
                    n_seed_topics)
    return days, labels, documents


def _run_exp3(run: StageRun, config: Config, seeds: tuple[int, ...]) -> Exp3Result:
    days, labels, documents = clip_days(run.warehouse, config)
    corpus, day_list = days.corpus, days.days

    filtered, _ = low_pass(corpus, min_documents=config.models.low_pass_min_docs)
    settings = FitSettings.from_config(config, len(np.unique(labels)), held_out=HELD_OUT)
    split = held_out_split(corpus.shape[0], HELD_OUT, settings.split_seed)
    results: dict[str, tuple[MethodResult, ...]] = {}
    with StageProgress("exp3", 3 * len(seeds), "fits") as progress:
        results["vb"] = tuple(vb_result(days, filtered, labels, config, s, split)
                              for s in seeds)
        progress.advance(len(seeds), detail="incremental VB")
        results["lda"] = fit_seeds("lda", filtered, labels, settings, seeds)
        progress.advance(len(seeds), detail="batch LDA")
        results["svm"] = fit_seeds("svm", filtered, labels, settings, seeds)
        progress.advance(len(seeds), detail="SVM")

    rows_out = RunRows()
    run_ids = {"vb": tuple(rows_out.add("exp3", r, corpus, seeds=seeds)
                           for r in results["vb"])}
    for method in ("lda", "svm"):
        run_ids[method] = tuple(rows_out.add("exp3", r, filtered, seeds=seeds)
                                for r in results[method])
    rows_out.write(run, latest_date(documents))
    run.input_fingerprint = ",".join(rows_out.run_ids)
    vocabulary = results["vb"][0].learned["final_vocabulary"]
    return Exp3Result(results, day_list, vocabulary, corpus.shape[0], seeds, HELD_OUT, run_ids)
