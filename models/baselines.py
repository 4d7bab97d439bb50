"""The lower and upper bounds the learned activities are compared with (the paper's Table 1).

- **Random** assignment: each document gets a cluster uniformly at random; the metrics are the
  mean of 10 runs. It is the floor: V-measure near 0 on a large corpus.
- **k-means** on the rows of the term-frequency matrix, as in the paper: the "simple" method,
  which weighs every codeword alike and sees a long observation far from a short one of the same
  activity. The experiments set k to LSA's rank, "the optimum number found using the eigenvalue
  decomposition" (the paper); here k is otherwise the elbow of the inertia against k. The mean of
  10 runs, each from its own random initialisation. ``features="tfidf"`` clusters unit tf-idf
  rows instead (spherical k-means in effect): a much stronger baseline than the paper's, which
  on the simulated week beats LSA (V-measure 0.80 against 0.70, where raw rows give 0.51).
- **Linear SVM**, supervised, the ceiling: ``LinearSVC`` on tf-idf rows, 5-fold stratified
  cross-validation; each document's prediction comes from the fold that did not train on it.
  The tf-idf weighting is fitted inside each fold (a pipeline), so the held-out documents do not
  leak into the idf. The code book itself is shared by all folds, as in the paper.

Every function takes a seed; a run's seed is ``seed + run`` so runs differ but repeat.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray
from sklearn.cluster import KMeans
from sklearn.feature_extraction.text import TfidfTransformer
from sklearn.model_selection import StratifiedKFold, cross_val_predict
from sklearn.pipeline import make_pipeline
from sklearn.svm import LinearSVC

from models.corpus import (
    InvalidParameterError,
    MissingLabelsError,
    TooFewDocumentsError,
    check_labels,
    check_matrix,
    tfidf,
)
from models.evaluation import ClusterScores, accuracy, mean_scores, score_assignment
from models.selection import Elbow, elbow

__all__ = [
    "KMeansResult",
    "RandomResult",
    "SvmResult",
    "kmeans_baseline",
    "random_baseline",
    "svm_baseline",
]


@dataclass(frozen=True)
class RandomResult:
    """Random assignment, averaged over runs.

    Parameters
    ----------
    scores : ClusterScores
        The mean of each metric over the runs.
    runs : tuple of ClusterScores
        Each run's metrics.
    n_clusters : int
    """

    scores: ClusterScores
    runs: tuple[ClusterScores, ...]
    n_clusters: int


# eq=False: it holds arrays, which == compares element-wise.
@dataclass(frozen=True, eq=False)
class KMeansResult:
    """k-means, k at the elbow of the inertia, averaged over runs.

    Parameters
    ----------
    scores : ClusterScores
        The mean of each metric over the runs.
    runs : tuple of ClusterScores
    n_clusters : int
        The k used.
    ks : ndarray of shape (n_ks,), int64
        The k values tried for the elbow (empty when k was given).
    inertia : ndarray of shape (n_ks,), float64
        The within-cluster sum of squares at each k (the elbow plot's data).
    elbow : Elbow or None
        None when k was given.
    assignment : ndarray of shape (n_documents,), intp
        The clusters of the first run.
    """

    scores: ClusterScores
    runs: tuple[ClusterScores, ...]
    n_clusters: int
    ks: NDArray[np.int64]
    inertia: NDArray[np.float64]
    elbow: Elbow | None
    assignment: NDArray[np.intp]


# eq=False: it holds arrays, which == compares element-wise.
@dataclass(frozen=True, eq=False)
class SvmResult:
    """The supervised upper bound: a linear SVM under stratified cross-validation.

    Parameters
    ----------
    accuracy : float
        The share of documents whose cross-validated prediction is their label.
    predictions : ndarray of shape (n_documents,)
        Each document's label as predicted by the fold that held it out.
    scores : ClusterScores
        The cluster metrics of the predictions (so the SVM sits in the same table).
    n_folds : int
    """

    accuracy: float
    predictions: NDArray
    scores: ClusterScores
    n_folds: int


def random_baseline(labels: ArrayLike | None, *, n_clusters: int | None = None,
                    n_runs: int = 10, seed: int = 0) -> RandomResult:
    """Assign each document a cluster uniformly at random, and score it, ``n_runs`` times.

    Parameters
    ----------
    labels : array-like of shape (n_documents,)
        Ground truth.
    n_clusters : int, optional
        By default the number of distinct labels.
    n_runs : int, default 10
    seed : int, default 0
    """
    if labels is None:
        raise MissingLabelsError("the random baseline")
    labels = check_labels(labels, len(labels), what="the random baseline")
    k = len(np.unique(labels)) if n_clusters is None else n_clusters
    if k < 1:
        raise InvalidParameterError("n_clusters", k, "an integer >= 1")
    _check_runs(n_runs)
    runs = tuple(
        score_assignment(labels, np.random.default_rng(seed + run).integers(0, k, len(labels)))
        for run in range(n_runs)
    )
    return RandomResult(scores=mean_scores(list(runs)), runs=runs, n_clusters=k)


def kmeans_baseline(X: sp.spmatrix | NDArray, labels: ArrayLike | None, *,
                    n_clusters: int | None = None, max_clusters: int = 20, n_runs: int = 10,
                    features: str = "counts", seed: int = 0) -> KMeansResult:
    """k-means on the term-frequency rows, scored over ``n_runs`` runs.

    Parameters
    ----------
    X : sparse matrix or ndarray of shape (n_documents, n_codewords)
        Term frequencies.
    labels : array-like of shape (n_documents,)
    n_clusters : int, optional
        k; by default the elbow of the inertia over k = 1 ... max_clusters.
    features : {"counts", "tfidf"}, default "counts"
        What is clustered: the rows of counts (the paper's baseline) or the unit tf-idf rows.
    max_clusters : int, default 20
        The largest k tried for the elbow (capped at the number of documents).
    n_runs : int, default 10
    seed : int, default 0
    """
    if features not in ("counts", "tfidf"):
        raise InvalidParameterError("features", features, '"counts" or "tfidf"')
    weighted = tfidf(X) if features == "tfidf" else check_matrix(X)
    n_documents = weighted.shape[0]
    labels = check_labels(labels, n_documents, what="the k-means baseline")
    _check_runs(n_runs)
    if n_clusters is None:
        if max_clusters < 1:
            raise InvalidParameterError("max_clusters", max_clusters, "an integer >= 1")
        ks = np.arange(1, min(max_clusters, n_documents) + 1, dtype=np.int64)
        # Three starts per k: a single bad start at one k would show as a false bend.
        inertia = np.array([
            KMeans(n_clusters=int(k), n_init=3, random_state=seed).fit(weighted).inertia_
            for k in ks
        ])
        bend: Elbow | None = elbow(inertia, x=ks)
        k = int(bend.x)
    else:
        if n_clusters < 1:
            raise InvalidParameterError("n_clusters", n_clusters, "an integer >= 1")
        if n_clusters > n_documents:
            raise TooFewDocumentsError(n_documents, n_clusters, "n_clusters")
        ks, inertia, bend, k = np.zeros(0, np.int64), np.zeros(0), None, n_clusters
    assignments = [
        KMeans(n_clusters=k, n_init=1, init="random", random_state=seed + run)
        .fit_predict(weighted).astype(np.intp)
        for run in range(n_runs)
    ]
    runs = tuple(score_assignment(labels, assignment) for assignment in assignments)
    return KMeansResult(scores=mean_scores(list(runs)), runs=runs, n_clusters=k, ks=ks,
                        inertia=inertia.astype(np.float64), elbow=bend,
                        assignment=assignments[0])


def svm_baseline(X: sp.spmatrix | NDArray, labels: ArrayLike | None, *, n_folds: int = 5,
                 C: float = 1.0, seed: int = 0) -> SvmResult:
    """A linear SVM on tf-idf rows, its predictions from stratified k-fold cross-validation.

    Parameters
    ----------
    X : sparse matrix or ndarray of shape (n_documents, n_codewords)
        Term frequencies.
    labels : array-like of shape (n_documents,)
        Ground truth; every label needs at least ``n_folds`` documents.
    n_folds : int, default 5
    C : float, default 1.0
        The SVM's regularisation (larger fits the training folds harder).
    seed : int, default 0
        Shuffles the documents before they are split into folds.
    """
    counts = check_matrix(X)
    labels = check_labels(labels, counts.shape[0], what="the SVM baseline")
    if n_folds < 2:
        raise InvalidParameterError("n_folds", n_folds, "an integer >= 2")
    values, sizes = np.unique(labels, return_counts=True)
    if len(values) < 2:
        raise InvalidParameterError("labels", values.tolist(), "at least 2 distinct labels")
    if sizes.min() < n_folds:
        rare = values[np.argmin(sizes)].item()
        raise InvalidParameterError(
            "n_folds", n_folds,
            f"at most {sizes.min()}, the documents of the rarest label {rare!r} (or merge it "
            "into another label)",
        )
    folds = StratifiedKFold(n_splits=n_folds, shuffle=True, random_state=seed)
    model = make_pipeline(TfidfTransformer(), LinearSVC(C=C, random_state=seed))
    predictions = cross_val_predict(model, counts, labels, cv=folds)
    # Cluster metrics need integer clusters; the predicted label's position among the labels is one.
    clusters = np.searchsorted(values, predictions).astype(np.intp)
    return SvmResult(accuracy=accuracy(labels, predictions), predictions=predictions,
                     scores=score_assignment(labels, clusters), n_folds=n_folds)


def _check_runs(n_runs: int) -> None:
    if n_runs < 1:
        raise InvalidParameterError("n_runs", n_runs, "an integer >= 1")
