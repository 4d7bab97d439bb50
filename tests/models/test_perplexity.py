"""Tests of held-out perplexity by document completion (`models.perplexity`)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from models.corpus import InvalidParameterError, LengthMismatchError
from models.gibbs import GibbsLDA
from models.perplexity import (
    fold_in,
    gibbs_topics,
    held_out_perplexity,
    split_documents,
    vb_topics,
)
from models.topics import sample_corpus
from models.vb import OnlineLDA, VBParams

K, V = 5, 120


@pytest.fixture(scope="module")
def planted():
    return sample_corpus(n_topics=K, n_codewords=V, n_documents=300, seed=3)


def test_the_split_is_deterministic_and_halves_each_document(planted) -> None:
    observed, completion = split_documents(planted.matrix, seed=4)
    np.testing.assert_array_equal((observed + completion).toarray(), planted.matrix.toarray())
    lengths = np.asarray(planted.matrix.sum(1)).ravel()
    np.testing.assert_array_equal(np.asarray(observed.sum(1)).ravel(), lengths // 2)
    again, _ = split_documents(planted.matrix, seed=4)
    np.testing.assert_array_equal(again.toarray(), observed.toarray())
    other, _ = split_documents(planted.matrix, seed=5)
    assert (other != observed).nnz  # another seed, another split


def test_a_uniform_model_scores_the_vocabulary_size(planted) -> None:
    uniform = np.full((K, V), 1.0 / V)
    assert held_out_perplexity(uniform, 0.1, planted.matrix) == pytest.approx(V, rel=1e-9)


def test_the_planted_topics_beat_random_ones(planted) -> None:
    rng = np.random.default_rng(0)
    true = held_out_perplexity(planted.topic_word, 0.1, planted.matrix)
    for concentration in (0.05, 1.0):
        random = rng.dirichlet(np.full(V, concentration), K)
        assert true < 0.5 * held_out_perplexity(random, 0.1, planted.matrix)
    assert true < 0.5 * V


def test_fold_in_finds_the_topic_of_a_one_topic_document(planted) -> None:
    beta = planted.topic_word
    rng = np.random.default_rng(1)
    X = sp.csr_matrix(np.stack([rng.multinomial(200, beta[k]) for k in range(K)]))
    theta = fold_in(beta, 0.01, X)
    np.testing.assert_allclose(theta.sum(1), 1.0)
    np.testing.assert_array_equal(theta.argmax(1), np.arange(K))
    assert theta.max(1).min() > 0.9
    empty = fold_in(beta, np.arange(1.0, K + 1), sp.csr_matrix((1, V)))
    np.testing.assert_allclose(empty[0], np.arange(1.0, K + 1) / np.arange(1.0, K + 1).sum())


def test_gibbs_and_vb_give_their_topics_and_prior(planted) -> None:
    gibbs = GibbsLDA(n_topics=K, iterations=200, seed=0).fit(planted.matrix)
    topic_word, alpha = gibbs_topics(gibbs)
    assert topic_word.shape == (K, V) and alpha == 0.5
    assert held_out_perplexity(topic_word, alpha, planted.matrix) < 0.5 * V

    ids = np.arange(V, dtype=np.int64) + 500
    vb = OnlineLDA(VBParams(device="cpu", alpha=0.1, n_topics=K, seed=0))
    vb.partial_fit(planted.matrix[:, :-1], ids[:-1])  # the last codeword stays unseen
    topic_word, alpha = vb_topics(vb, ids)
    assert topic_word.shape == (K, V) and alpha == 0.1
    np.testing.assert_allclose(topic_word.sum(1), 1.0)
    lam = vb.lambda_
    # The unseen codeword sits at the prior η, normalised with the rest.
    np.testing.assert_allclose(topic_word[:, -1], 0.01 / (lam.sum(1) + 0.01))
    assert np.isfinite(held_out_perplexity(topic_word, alpha, planted.matrix))


def test_bad_input_is_refused(planted) -> None:
    with pytest.raises(LengthMismatchError):
        held_out_perplexity(np.full((K, V + 1), 1.0 / (V + 1)), 0.1, planted.matrix)
    with pytest.raises(InvalidParameterError, match="no tokens"):
        held_out_perplexity(np.full((K, V), 1.0 / V), 0.1, sp.csr_matrix((3, V)))
    with pytest.raises(InvalidParameterError, match="whole"):
        split_documents(sp.csr_matrix(np.array([[0.5, 1.0]])))
    with pytest.raises(InvalidParameterError, match="alpha"):
        fold_in(np.full((K, V), 1.0 / V), 0.0, planted.matrix)
