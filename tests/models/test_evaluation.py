"""Cluster metrics, confusion matrices and topic matching (models.evaluation, models.topics).

Small cases are computed by hand; larger ones against scikit-learn.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from sklearn import metrics

from models.corpus import InvalidParameterError, LengthMismatchError, MissingLabelsError
from models.evaluation import (
    UNCLASSIFIED,
    ClusterScores,
    accuracy,
    confusion,
    dominant_topics,
    mean_scores,
    score_assignment,
    score_topics,
)
from models.topics import cosine_similarities, match_topics, sample_corpus


def test_a_perfect_clustering_under_other_names_scores_one() -> None:
    scores = score_assignment(["a", "a", "b", "b"], [7, 7, 3, 3])
    assert scores.v_measure == pytest.approx(1.0)
    assert scores.homogeneity == pytest.approx(1.0)
    assert scores.completeness == pytest.approx(1.0)
    assert scores.nmi == pytest.approx(1.0)
    assert scores.mutual_info == pytest.approx(math.log(2))  # one bit, in nats
    assert (scores.n_classified, scores.n_documents) == (4, 4)


def test_one_cluster_for_everything_is_complete_but_not_homogeneous() -> None:
    scores = score_assignment(["a", "a", "b", "b"], [0, 0, 0, 0])
    assert scores.homogeneity == pytest.approx(0.0)
    assert scores.completeness == pytest.approx(1.0)
    assert scores.v_measure == pytest.approx(0.0)
    assert scores.mutual_info == pytest.approx(0.0)


def test_hand_computed_mutual_information() -> None:
    # labels a a b b, clusters 0 0 0 1: p(a,0)=1/2, p(b,0)=1/4, p(b,1)=1/4.
    # MI = 1/2 ln(1/2 / (1/2*3/4)) + 1/4 ln(1/4 / (1/2*3/4)) + 1/4 ln(1/4 / (1/2*1/4))
    expected = 0.5 * math.log(4 / 3) + 0.25 * math.log(2 / 3) + 0.25 * math.log(2)
    scores = score_assignment(["a", "a", "b", "b"], [0, 0, 0, 1])
    assert scores.mutual_info == pytest.approx(expected)
    # H(labels) = ln 2, H(clusters) = -(3/4 ln 3/4 + 1/4 ln 1/4); homogeneity = MI / H(labels).
    h_clusters = -(0.75 * math.log(0.75) + 0.25 * math.log(0.25))
    assert scores.homogeneity == pytest.approx(expected / math.log(2))
    assert scores.completeness == pytest.approx(expected / h_clusters)


def test_metrics_agree_with_sklearn() -> None:
    rng = np.random.default_rng(0)
    labels = rng.integers(0, 5, 300)
    clusters = np.where(rng.random(300) < 0.6, labels, rng.integers(0, 7, 300))
    scores = score_assignment(labels, clusters)
    assert scores.v_measure == pytest.approx(metrics.v_measure_score(labels, clusters))
    assert scores.homogeneity == pytest.approx(metrics.homogeneity_score(labels, clusters))
    assert scores.completeness == pytest.approx(metrics.completeness_score(labels, clusters))
    assert scores.mutual_info == pytest.approx(metrics.mutual_info_score(labels, clusters))
    assert scores.nmi == pytest.approx(metrics.normalized_mutual_info_score(labels, clusters))
    assert scores.nmi == pytest.approx(scores.v_measure)  # arithmetic NMI is the V-measure


def test_dominant_topics_and_the_classification_threshold() -> None:
    doc_topic = np.array([[0.7, 0.2, 0.1],
                          [0.3, 0.3, 0.4],
                          [0.34, 0.33, 0.33],
                          [0.3, 0.3, 0.3]])  # not above 0.3: unclassified
    assert dominant_topics(doc_topic).tolist() == [0, 2, 0, UNCLASSIFIED]
    assert dominant_topics(doc_topic, threshold=0.5).tolist() == [0, -1, -1, -1]
    assert dominant_topics(doc_topic, threshold=None).tolist() == [0, 2, 0, 0]
    with pytest.raises(InvalidParameterError):
        dominant_topics(np.zeros(3))


def test_unclassified_documents_are_left_out_of_the_metrics() -> None:
    doc_topic = np.array([[0.9, 0.1], [0.1, 0.9], [0.5, 0.5], [0.2, 0.8]])
    scores = score_topics(["x", "y", "x", "x"], doc_topic, threshold=0.6)
    assert (scores.n_classified, scores.n_documents) == (3, 4)
    assert scores.v_measure == pytest.approx(metrics.v_measure_score(["x", "y", "x"], [0, 1, 1]))
    nothing = score_topics(["x", "y"], np.full((2, 2), 0.5), threshold=0.6)
    assert nothing.n_classified == 0
    assert math.isnan(nothing.v_measure)


def test_scores_as_the_evaluations_table_names_them() -> None:
    row = score_assignment([0, 1], [0, 1]).as_dict()
    assert set(row) == {"v_measure", "homogeneity", "completeness", "mutual_info", "nmi",
                        "n_classified"}
    assert row["n_classified"] == 2.0


def test_mean_scores() -> None:
    runs = [ClusterScores(0.2, 0.1, 0.3, 0.4, 0.2, 10, 10),
            ClusterScores(0.4, 0.3, 0.5, 0.6, 0.4, 10, 10)]
    mean = mean_scores(runs)
    assert mean.v_measure == pytest.approx(0.3)
    assert mean.mutual_info == pytest.approx(0.5)
    assert mean.n_classified == 10
    with pytest.raises(InvalidParameterError):
        mean_scores([])


def test_accuracy() -> None:
    assert accuracy(["a", "b", "c", "a"], ["a", "b", "a", "a"]) == pytest.approx(0.75)
    with pytest.raises(MissingLabelsError):
        accuracy(None, ["a"])
    with pytest.raises(LengthMismatchError):
        accuracy(["a"], ["a", "b"])


def test_confusion_is_normalised_by_label_and_by_topic() -> None:
    labels = ["wash", "wash", "wash", "print", "print", "tea"]
    assignment = [2, 2, 5, 5, 5, UNCLASSIFIED]
    table = confusion(labels, assignment)
    assert table.label_values.tolist() == ["print", "wash"]  # "tea" was never classified
    assert table.topics.tolist() == [2, 5]
    assert table.counts.tolist() == [[0, 2], [2, 1]]
    assert np.allclose(table.by_label, [[0, 1], [2 / 3, 1 / 3]])
    assert np.allclose(table.by_topic, [[0, 2 / 3], [1, 1 / 3]])
    assert np.allclose(table.by_label.sum(axis=1), 1)
    assert np.allclose(table.by_topic.sum(axis=0), 1)


def test_evaluation_needs_labels() -> None:
    with pytest.raises(MissingLabelsError, match="evaluation needs ground-truth labels"):
        score_assignment(None, [0, 1])
    with pytest.raises(LengthMismatchError):
        score_assignment([0], [0, 1])


def test_cosine_similarities() -> None:
    first = np.array([[1.0, 0.0], [1.0, 1.0], [0.0, 0.0]])
    second = np.array([[2.0, 0.0], [0.0, 3.0]])
    expected = [[1, 0], [1 / math.sqrt(2), 1 / math.sqrt(2)], [0, 0]]
    assert np.allclose(cosine_similarities(first, second), expected)
    with pytest.raises(LengthMismatchError):
        cosine_similarities(first, np.ones((2, 3)))


def test_hungarian_matching_recovers_a_permutation() -> None:
    rng = np.random.default_rng(1)
    topics = rng.dirichlet(np.full(50, 0.1), size=6)
    permutation = rng.permutation(6)
    noisy = topics[permutation] + rng.uniform(0, 0.002, (6, 50))
    match = match_topics(topics, noisy)
    # Topic permutation[j] of the first set is topic j of the second.
    assert match.pairs[:, 0].tolist() == list(range(6))
    assert match.pairs[:, 1].tolist() == np.argsort(permutation).tolist()
    assert match.mean_similarity > 0.99
    assert match.matrix.shape == (6, 6)


def test_matching_takes_the_greatest_total_not_the_greedy_choice() -> None:
    # Unit vectors at angles: cosine = cos(difference of angles).
    def at(*angles: float) -> np.ndarray:
        return np.array([[math.cos(a), math.sin(a)] for a in angles])

    first, second = at(0.0, 1.0), at(0.3, -0.9)
    # Similarities [[0.955, 0.622], [0.765, -0.323]]: greedy takes (0, 0) first and is left with
    # (1, 1), 0.632 in all; the best total is (0, 1) and (1, 0), 1.387.
    match = match_topics(first, second)
    assert match.pairs.tolist() == [[0, 1], [1, 0]]
    assert match.mean_similarity == pytest.approx((math.cos(0.9) + math.cos(0.7)) / 2)


def test_matching_sets_of_different_sizes_pairs_the_smaller_set() -> None:
    topics = np.eye(4)
    match = match_topics(topics[[2, 0]], topics)
    assert match.pairs.tolist() == [[0, 2], [1, 0]]
    assert match.mean_similarity == pytest.approx(1.0)


def test_sampled_corpus_has_its_dominant_topic_as_label() -> None:
    corpus = sample_corpus(n_topics=4, n_codewords=40, n_documents=41, dominance=0.8, seed=2)
    assert corpus.matrix.shape == (41, 40)
    assert np.bincount(corpus.labels).tolist() == [11, 10, 10, 10]
    assert np.array_equal(corpus.doc_topic.argmax(axis=1), corpus.labels)
    assert np.allclose(corpus.doc_topic.sum(axis=1), 1)
    assert np.allclose(corpus.topic_word.sum(axis=1), 1)
    lengths = np.asarray(corpus.matrix.sum(axis=1)).ravel()
    assert lengths.min() >= 50 and lengths.max() <= 200
    again = sample_corpus(n_topics=4, n_codewords=40, n_documents=41, dominance=0.8, seed=2)
    assert (again.matrix != corpus.matrix).nnz == 0
