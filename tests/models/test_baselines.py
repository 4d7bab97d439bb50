"""The baselines, and the paper's ordering random < k-means <= LSA, LDA <= SVM on a hard corpus."""

from __future__ import annotations

import numpy as np
import pytest

from models.baselines import kmeans_baseline, random_baseline, svm_baseline
from models.corpus import InvalidParameterError, MissingLabelsError, TooFewDocumentsError
from models.evaluation import score_topics
from models.gibbs import GibbsLDA
from models.lsa import LSA
from models.topics import sample_corpus


@pytest.fixture(scope="module")
def easy():
    return sample_corpus(n_topics=4, n_codewords=200, n_documents=120, dominance=0.9, seed=5)


@pytest.fixture(scope="module")
def hard():
    """Like the paper's data: broad, overlapping topics and short documents over many codewords.

    On such a corpus k-means on tf-idf rows falls well behind the topic models, as in the
    paper's Table 1. (On an easy corpus, with sharp topics and long documents, k-means does as
    well as LDA and better than LSA: the ordering is a property of the data, not of the methods.)
    """
    return sample_corpus(n_topics=8, n_codewords=1000, n_documents=240, dominance=0.7,
                         word_concentration=0.2, tokens=(20, 60), seed=1)


def test_the_papers_ordering_holds_on_a_hard_corpus(hard) -> None:
    random = random_baseline(hard.labels, seed=0).scores.v_measure
    kmeans = kmeans_baseline(hard.matrix, hard.labels, seed=0).scores.v_measure
    lsa = score_topics(hard.labels, LSA().fit(hard.matrix).doc_topic_, threshold=None).v_measure
    lda = {
        backend: score_topics(
            hard.labels,
            GibbsLDA(n_topics=8, iterations=100, backend=backend).fit(hard.matrix).doc_topic_,
        ).v_measure
        for backend in ("tomotopy", "lda")
    }
    svm = svm_baseline(hard.matrix, hard.labels, seed=0).scores.v_measure
    assert random < 0.1
    assert random < kmeans <= lsa
    for value in lda.values():
        assert kmeans <= value <= svm
    assert lsa <= svm


def test_random_assignment_is_near_zero_and_repeats(easy) -> None:
    result = random_baseline(easy.labels, seed=3)
    assert result.n_clusters == 4
    assert len(result.runs) == 10
    assert result.scores.v_measure < 0.1
    assert result.scores.v_measure == pytest.approx(np.mean([r.v_measure for r in result.runs]))
    assert random_baseline(easy.labels, seed=3) == result
    assert random_baseline(easy.labels, seed=4).scores != result.scores
    assert random_baseline(easy.labels, n_clusters=7, n_runs=2).n_clusters == 7


def test_kmeans_picks_k_at_the_elbow_of_the_inertia(easy) -> None:
    result = kmeans_baseline(easy.matrix, easy.labels, max_clusters=10, seed=0)
    assert result.n_clusters == 4
    assert result.elbow is not None and result.elbow.found
    assert result.ks.tolist() == list(range(1, 11))
    assert np.all(np.diff(result.inertia) < 0)
    assert len(result.runs) == 10
    assert result.assignment.shape == (120,)
    assert result.scores.v_measure > 0.8


def test_kmeans_with_a_given_k_repeats_under_a_seed(easy) -> None:
    first = kmeans_baseline(easy.matrix, easy.labels, n_clusters=3, n_runs=3, seed=2)
    second = kmeans_baseline(easy.matrix, easy.labels, n_clusters=3, n_runs=3, seed=2)
    assert first.n_clusters == 3 and first.elbow is None and first.ks.size == 0
    assert first.scores == second.scores
    assert np.array_equal(first.assignment, second.assignment)


def test_svm_cross_validated_predictions(easy) -> None:
    result = svm_baseline(easy.matrix, easy.labels, seed=0)
    assert result.n_folds == 5
    assert result.predictions.shape == (120,)
    assert result.accuracy == pytest.approx(np.mean(result.predictions == easy.labels))
    assert result.accuracy > 0.9
    assert result.scores.v_measure > 0.8
    again = svm_baseline(easy.matrix, easy.labels, seed=0)
    assert np.array_equal(again.predictions, result.predictions)


def test_svm_takes_string_labels(easy) -> None:
    names = np.array(["sink", "fridge", "printer", "kettle"])[easy.labels]
    result = svm_baseline(easy.matrix, names, n_folds=3, seed=1)
    assert set(result.predictions) <= set(names)


def test_errors(easy) -> None:
    with pytest.raises(MissingLabelsError, match="the SVM baseline needs ground-truth labels"):
        svm_baseline(easy.matrix, None)
    with pytest.raises(MissingLabelsError, match="k-means"):
        kmeans_baseline(easy.matrix, None)
    with pytest.raises(MissingLabelsError):
        random_baseline(None)
    labels = np.array([0] * 118 + [1, 1])
    with pytest.raises(InvalidParameterError, match="n_folds=5 is not valid: expected at most 2"):
        svm_baseline(easy.matrix, labels)
    with pytest.raises(InvalidParameterError, match="at least 2 distinct labels"):
        svm_baseline(easy.matrix, np.zeros(120))
    with pytest.raises(TooFewDocumentsError, match="fewer than n_clusters=200"):
        kmeans_baseline(easy.matrix, easy.labels, n_clusters=200)
    with pytest.raises(InvalidParameterError, match="n_runs=0"):
        random_baseline(easy.labels, n_runs=0)
