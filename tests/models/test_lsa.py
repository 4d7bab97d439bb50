"""LSA on corpora sampled from known topics."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from models.corpus import (
    EmptyCorpusError,
    InvalidParameterError,
    LengthMismatchError,
    TooFewDocumentsError,
)
from models.errors import NotFittedError
from models.evaluation import score_topics
from models.lsa import LSA
from models.topics import sample_corpus


@pytest.fixture(scope="module")
def easy():
    return sample_corpus(n_topics=6, n_codewords=300, n_documents=240, dominance=0.9, seed=1)


def test_the_rank_at_the_elbow_is_the_number_of_topics(easy) -> None:
    model = LSA().fit(easy.matrix)
    assert model.rank_ == 6
    assert model.elbow_ is not None and model.elbow_.found
    assert model.components_.shape == (6, 300)
    assert model.doc_topic_.shape == (240, 6)


@pytest.mark.parametrize(("n_topics", "n_codewords", "seed"), [(3, 200, 2), (10, 1500, 3)])
def test_the_elbow_finds_other_numbers_of_topics(n_topics: int, n_codewords: int,
                                                 seed: int) -> None:
    corpus = sample_corpus(n_topics=n_topics, n_codewords=n_codewords, n_documents=200,
                           dominance=0.8, seed=seed)
    assert LSA().fit(corpus.matrix).rank_ == n_topics


def test_lsa_recovers_the_labels_of_an_easy_corpus(easy) -> None:
    model = LSA().fit(easy.matrix)
    scores = score_topics(easy.labels, model.doc_topic_, threshold=None)
    assert scores.v_measure > 0.8
    assert scores.n_classified == 240


def test_scree_data(easy) -> None:
    model = LSA(max_components=20).fit(easy.matrix)
    values = model.singular_values_
    assert values.shape == (20,)
    assert np.all(np.diff(values) <= 1e-12)
    # ||C||_F^2 of unit tf-idf rows is the number of documents; the error falls by σ^2 a step.
    assert model.approximation_error_[0] == pytest.approx(240 - values[0] ** 2)
    assert np.allclose(-np.diff(model.approximation_error_), values[1:] ** 2)


def test_concepts_are_orthonormal_and_documents_unit_columns(easy) -> None:
    model = LSA(n_components=4).fit(easy.matrix)
    assert model.rank_ == 4 and model.elbow_ is None
    assert np.allclose(model.components_ @ model.components_.T, np.eye(4), atol=1e-8)
    assert np.allclose(model.doc_topic_.T @ model.doc_topic_, np.eye(4), atol=1e-8)


def test_transform_folds_in_the_fitted_documents_to_their_weights(easy) -> None:
    model = LSA().fit(easy.matrix)
    assert np.allclose(model.transform(easy.matrix), model.doc_topic_)
    assert np.allclose(model.transform(easy.matrix[:5].toarray()), model.doc_topic_[:5])


def test_a_fixed_seed_gives_the_same_result(easy) -> None:
    first = LSA(seed=3).fit(easy.matrix)
    second = LSA(seed=3).fit(sp.csr_matrix(easy.matrix.toarray()))
    assert np.array_equal(first.components_, second.components_)
    assert np.array_equal(first.doc_topic_, second.doc_topic_)


def test_errors() -> None:
    with pytest.raises(EmptyCorpusError):
        LSA().fit(sp.csr_matrix((4, 5)))
    with pytest.raises(TooFewDocumentsError, match="fewer than n_components=5"):
        LSA(n_components=5).fit(np.ones((3, 10)))
    with pytest.raises(InvalidParameterError, match="n_components=8"):
        LSA(n_components=8, max_components=5).fit(np.eye(20))
    with pytest.raises(InvalidParameterError, match="n_components=0"):
        LSA(n_components=0).fit(np.eye(4))
    with pytest.raises(InvalidParameterError, match="at least 2 documents"):
        LSA().fit(np.ones((1, 10)))
    with pytest.raises(NotFittedError, match="call fit"):
        LSA().transform(np.ones((2, 2)))
    model = LSA(n_components=1).fit(np.eye(4) + 1)
    with pytest.raises(LengthMismatchError):
        model.transform(np.ones((2, 3)))
