"""Benchmark of the batch models on a synthetic corpus about the size of the paper's.

Samples a corpus from known topics (500 documents, 3,000 codewords, 200-2,000 codeword
occurrences per document, 11 activities, as in the paper's Mobile Robot Dataset), then prints:

- collapsed Gibbs sampling side by side, tomotopy and the ``lda`` package with the same
  parameters: tokens per second (tokens x sweeps / seconds, median of the repeats), whether two
  runs with the same seed gave identical counts, and the V-measure against the known labels;
  tomotopy is also run on every core, which it does not promise to be deterministic;
- LSA's and each baseline's time (median of the repeats) and V-measure.

It prints; it asserts nothing.

    python -m benchmarks.models [--documents 500] [--codewords 3000] [--sweeps 100]
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.sparse as sp

from models.baselines import kmeans_baseline, random_baseline, svm_baseline
from models.evaluation import score_topics
from models.gibbs import (
    GibbsParams,
    GibbsSample,
    estimates,
    sample_lda,
    sample_tomotopy,
)
from models.lsa import LSA
from models.topics import sample_corpus


def timed(function: Callable[[], Any], repeats: int) -> tuple[float, list[Any]]:
    """The median wall time of ``repeats`` calls, seconds, and every call's result."""
    seconds, results = [], []
    for _ in range(repeats):
        start = time.perf_counter()
        results.append(function())
        seconds.append(time.perf_counter() - start)
    return statistics.median(seconds), results


def same_counts(samples: list[GibbsSample]) -> bool:
    """Whether every sample has the counts of the first."""
    first = samples[0]
    return all(
        np.array_equal(other.topic_word, first.topic_word)
        and np.array_equal(other.doc_topic, first.doc_topic)
        for other in samples[1:]
    )


def gibbs_rows(counts: sp.csr_matrix, labels: np.ndarray, params: GibbsParams,
               repeats: int) -> None:
    samplers: dict[str, Callable[[], GibbsSample]] = {
        "tomotopy (1 worker)": lambda: sample_tomotopy(counts, params),
        "lda": lambda: sample_lda(counts, params),
        "tomotopy (all cores)": lambda: sample_tomotopy(counts, params, workers=0),
    }
    tokens = int(counts.sum()) * params.iterations
    print(f"{'sampler':<22} {'seconds':>8} {'tokens/s':>12} {'same under seed':>16} "
          f"{'V-measure':>10}")
    for name, sample in samplers.items():
        with warnings.catch_warnings():
            # tomotopy warns that workers != 1 may differ under a fixed seed: we measure that.
            warnings.simplefilter("ignore", RuntimeWarning)
            # At least two runs, so that "same under seed" compares something.
            seconds, samples = timed(sample, max(2, repeats))
        _, theta = estimates(samples[0], alpha=params.alpha, beta=params.beta)
        v_measure = score_topics(labels, theta).v_measure
        print(f"{name:<22} {seconds:>8.2f} {tokens / seconds:>12,.0f} "
              f"{'yes' if same_counts(samples) else 'NO':>16} {v_measure:>10.3f}")


def other_rows(counts: sp.csr_matrix, labels: np.ndarray, n_topics: int, repeats: int) -> None:
    def lsa() -> float:
        model = LSA().fit(counts)
        return score_topics(labels, model.doc_topic_, threshold=None).v_measure

    rows: dict[str, Callable[[], float]] = {
        "LSA (rank at elbow)": lsa,
        "random (10 runs)": lambda: random_baseline(labels).scores.v_measure,
        "k-means (elbow, 10 runs)": lambda: kmeans_baseline(counts, labels).scores.v_measure,
        f"k-means (k={n_topics}, 10 runs)": lambda: kmeans_baseline(
            counts, labels, n_clusters=n_topics).scores.v_measure,
        "linear SVM (5-fold)": lambda: svm_baseline(counts, labels).scores.v_measure,
    }
    print(f"\n{'model':<26} {'seconds':>8} {'V-measure':>10}")
    for name, run in rows.items():
        seconds, results = timed(run, repeats)
        print(f"{name:<26} {seconds:>8.2f} {results[0]:>10.3f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--documents", type=int, default=500)
    parser.add_argument("--codewords", type=int, default=3000)
    parser.add_argument("--topics", type=int, default=11)
    parser.add_argument("--sweeps", type=int, default=100, help="Gibbs iterations")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    corpus = sample_corpus(n_topics=args.topics, n_codewords=args.codewords,
                           n_documents=args.documents, tokens=(200, 2000),
                           word_concentration=0.5, dominance=0.6, seed=args.seed)
    counts = corpus.matrix
    print(f"corpus: {counts.shape[0]} documents x {counts.shape[1]} codewords, "
          f"{int(counts.sum()):,} tokens, {args.topics} topics; median of {args.repeats} runs\n")
    params = GibbsParams(n_topics=args.topics, iterations=args.sweeps, seed=args.seed)
    print(f"collapsed Gibbs: alpha={params.alpha}, beta={params.beta}, "
          f"{params.iterations} sweeps, seed={params.seed}")
    gibbs_rows(counts, corpus.labels, params, args.repeats)
    other_rows(counts, corpus.labels, args.topics, args.repeats)


if __name__ == "__main__":
    main()
