"""Clustering metrics of learned activities against annotations (DESIGN §9, the paper's Table 1).

A topic model gives each document a vector of topic proportions; as in the paper, a document is
*classified* into its largest topic when that proportion exceeds a threshold (0.3), and the
metrics are computed over the classified documents only ("# classified" says how many). Hard
clusterings (random, k-means, LSA's largest concept, the SVM's predictions) classify every
document. An assignment of -1 marks an unclassified document throughout this module.

The metrics are scikit-learn's: homogeneity (each topic holds one label), completeness (each
label falls in one topic), V-measure (their harmonic mean), mutual information in nats, and NMI
with the arithmetic-mean normalisation, which makes it equal to the V-measure (the paper's
Table 1 shows them nearly equal).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from sklearn import metrics

from models.corpus import InvalidParameterError, check_labels

__all__ = [
    "DEFAULT_THRESHOLD",
    "UNCLASSIFIED",
    "ClusterScores",
    "Confusion",
    "accuracy",
    "confusion",
    "dominant_topics",
    "mean_scores",
    "score_assignment",
    "score_topics",
]

UNCLASSIFIED = -1
"""The assignment of a document whose largest topic proportion is not above the threshold."""

DEFAULT_THRESHOLD = 0.3
"""The paper's "# classified" threshold on a document's largest topic proportion."""


@dataclass(frozen=True)
class ClusterScores:
    """The paper's cluster metrics of one assignment against ground-truth labels.

    Parameters
    ----------
    v_measure, homogeneity, completeness : float
        In [0, 1]; NaN when no document is classified.
    mutual_info : float
        Mutual information, nats.
    nmi : float
        Normalised mutual information (arithmetic mean of the two entropies).
    n_classified : int
        The documents the metrics were computed over.
    n_documents : int
        All documents, classified or not.
    """

    v_measure: float
    homogeneity: float
    completeness: float
    mutual_info: float
    nmi: float
    n_classified: int
    n_documents: int

    def as_dict(self) -> dict[str, float]:
        """The metrics as the ``evaluations`` table names them (metric -> value)."""
        values = asdict(self)
        del values["n_documents"]
        return {name: float(value) for name, value in values.items()}


def dominant_topics(doc_topic: ArrayLike, *, threshold: float | None = DEFAULT_THRESHOLD
                    ) -> NDArray[np.intp]:
    """Each document's largest topic, or :data:`UNCLASSIFIED` where it is not above the threshold.

    Parameters
    ----------
    doc_topic : array-like of shape (n_documents, n_topics)
        Topic proportions (rows sum to 1), or LSA document-concept weights.
    threshold : float or None, default 0.3
        A document is classified when its largest value is strictly greater. None classifies
        every document (for LSA's weights, which are not proportions).

    Returns
    -------
    ndarray of shape (n_documents,), intp
        Ties go to the lower topic index.
    """
    weights = np.asarray(doc_topic, dtype=np.float64)
    if weights.ndim != 2 or weights.shape[1] == 0:
        raise InvalidParameterError("doc_topic", weights.shape, "shape (n_documents, n_topics)")
    assignment = np.argmax(weights, axis=1).astype(np.intp)
    if threshold is not None:
        largest = weights[np.arange(len(weights)), assignment]
        assignment[largest <= threshold] = UNCLASSIFIED
    return assignment


def score_assignment(labels: ArrayLike | None, assignment: ArrayLike) -> ClusterScores:
    """Cluster metrics of a hard assignment; :data:`UNCLASSIFIED` documents are left out.

    Parameters
    ----------
    labels : array-like of shape (n_documents,)
        Ground-truth labels (any hashable values: activity names, ints).
    assignment : array-like of shape (n_documents,), int
        Topic or cluster of each document, -1 for unclassified.

    Returns
    -------
    ClusterScores
    """
    assignment = np.asarray(assignment)
    labels = check_labels(labels, len(assignment), what="evaluation")
    classified = assignment != UNCLASSIFIED
    n_classified = int(classified.sum())
    if n_classified == 0:
        nan = float("nan")
        return ClusterScores(nan, nan, nan, nan, nan, 0, len(assignment))
    truth, predicted = labels[classified], assignment[classified]
    homogeneity, completeness, v_measure = metrics.homogeneity_completeness_v_measure(
        truth, predicted
    )
    return ClusterScores(
        v_measure=float(v_measure),
        homogeneity=float(homogeneity),
        completeness=float(completeness),
        mutual_info=float(metrics.mutual_info_score(truth, predicted)),
        nmi=float(metrics.normalized_mutual_info_score(truth, predicted)),
        n_classified=n_classified,
        n_documents=len(assignment),
    )


def score_topics(labels: ArrayLike | None, doc_topic: ArrayLike, *,
                 threshold: float | None = DEFAULT_THRESHOLD) -> ClusterScores:
    """Cluster metrics of topic proportions: :func:`dominant_topics`, then :func:`score_assignment`.

    Parameters
    ----------
    labels : array-like of shape (n_documents,)
    doc_topic : array-like of shape (n_documents, n_topics)
    threshold : float or None, default 0.3
    """
    return score_assignment(labels, dominant_topics(doc_topic, threshold=threshold))


def mean_scores(runs: list[ClusterScores]) -> ClusterScores:
    """The mean of each metric over repeated runs (the random and k-means baselines' 10 runs).

    ``n_classified`` is rounded to the nearest document.
    """
    if not runs:
        raise InvalidParameterError("runs", runs, "at least one run")
    values = {name: [getattr(run, name) for run in runs] for name in asdict(runs[0])}
    return ClusterScores(
        v_measure=float(np.mean(values["v_measure"])),
        homogeneity=float(np.mean(values["homogeneity"])),
        completeness=float(np.mean(values["completeness"])),
        mutual_info=float(np.mean(values["mutual_info"])),
        nmi=float(np.mean(values["nmi"])),
        n_classified=round(float(np.mean(values["n_classified"]))),
        n_documents=runs[0].n_documents,
    )


def accuracy(labels: ArrayLike | None, predictions: ArrayLike) -> float:
    """The share of documents whose predicted label is their true label (the SVM's accuracy).

    Parameters
    ----------
    labels, predictions : array-like of shape (n_documents,)
    """
    predictions = np.asarray(predictions)
    labels = check_labels(labels, len(predictions), what="accuracy")
    return float(np.mean(labels == predictions))


# eq=False: it holds arrays, which == compares element-wise.
@dataclass(frozen=True, eq=False)
class Confusion:
    """Labels against topics, as counts and normalised both ways (the paper's Fig. 11).

    Parameters
    ----------
    counts : ndarray of shape (n_labels, n_topics), int64
        ``counts[i, j]`` documents of label ``label_values[i]`` assigned topic ``topics[j]``.
    by_label : ndarray of shape (n_labels, n_topics), float64
        Each row divided by its sum: where each label's documents went.
    by_topic : ndarray of shape (n_labels, n_topics), float64
        Each column divided by its sum: what each topic is made of.
    label_values : ndarray of shape (n_labels,)
        Sorted distinct labels of the classified documents.
    topics : ndarray of shape (n_topics,), intp
        Sorted distinct topics assigned.
    """

    counts: NDArray[np.int64]
    by_label: NDArray[np.float64]
    by_topic: NDArray[np.float64]
    label_values: NDArray
    topics: NDArray[np.intp]


def confusion(labels: ArrayLike | None, assignment: ArrayLike) -> Confusion:
    """The confusion matrix of labels against assigned topics; unclassified documents left out.

    Parameters
    ----------
    labels : array-like of shape (n_documents,)
    assignment : array-like of shape (n_documents,), int
        Topic of each document, -1 for unclassified.
    """
    assignment = np.asarray(assignment)
    labels = check_labels(labels, len(assignment), what="the confusion matrix")
    classified = assignment != UNCLASSIFIED
    label_values, rows = np.unique(labels[classified], return_inverse=True)
    topics, cols = np.unique(assignment[classified], return_inverse=True)
    counts = np.zeros((len(label_values), len(topics)), dtype=np.int64)
    np.add.at(counts, (rows, cols), 1)

    def normalise(axis: int) -> NDArray[np.float64]:
        totals = counts.sum(axis=axis, keepdims=True)
        return np.divide(counts, totals, out=np.zeros(counts.shape), where=totals > 0)

    return Confusion(counts=counts, by_label=normalise(1), by_topic=normalise(0),
                     label_values=label_values, topics=topics.astype(np.intp))
