"""Collapsed Gibbs LDA, both back-ends, on corpora sampled from known topics."""

from __future__ import annotations

import logging

import numpy as np
import pytest
import scipy.sparse as sp

from models.corpus import (
    Corpus,
    EmptyCorpusError,
    InvalidParameterError,
    TooFewDocumentsError,
    align_columns,
    low_pass,
)
from models.evaluation import score_topics
from models.gibbs import BACKENDS, GibbsLDA, GibbsParams, GibbsSample, estimates
from models.topics import match_topics, sample_corpus

BACKEND_NAMES = sorted(BACKENDS)


@pytest.fixture(scope="module")
def easy():
    return sample_corpus(n_topics=5, n_codewords=200, n_documents=150, dominance=0.8,
                         tokens=(40, 120), seed=4)


@pytest.fixture(scope="module", params=BACKEND_NAMES)
def fitted(request, easy) -> GibbsLDA:
    return GibbsLDA(n_topics=5, iterations=80, seed=1, backend=request.param).fit(easy.matrix)


def test_defaults_are_the_papers() -> None:
    model = GibbsLDA(n_topics=3)
    assert (model.alpha, model.beta, model.backend) == (0.5, 0.03, "tomotopy")


def test_both_backends_recover_the_labels(fitted: GibbsLDA, easy) -> None:
    scores = score_topics(easy.labels, fitted.doc_topic_)
    assert scores.v_measure > 0.8
    assert scores.n_classified >= 140


def test_both_backends_recover_the_topics(fitted: GibbsLDA, easy) -> None:
    assert match_topics(fitted.topic_word_, easy.topic_word).mean_similarity > 0.9


def test_shapes_and_counts_add_up(fitted: GibbsLDA, easy) -> None:
    n_tokens = int(easy.matrix.sum())
    assert fitted.topic_word_.shape == (5, 200)
    assert fitted.doc_topic_.shape == (150, 5)
    assert np.allclose(fitted.topic_word_.sum(axis=1), 1)
    assert np.allclose(fitted.doc_topic_.sum(axis=1), 1)
    assert fitted.topic_word_counts_.dtype == np.int64
    assert fitted.topic_word_counts_.sum() == n_tokens
    # Every token of every codeword is assigned one topic; the same for every document.
    assert np.array_equal(fitted.topic_word_counts_.sum(axis=0),
                          np.asarray(easy.matrix.sum(axis=0)).ravel())
    assert np.array_equal(fitted.doc_topic_counts_.sum(axis=1),
                          np.asarray(easy.matrix.sum(axis=1)).ravel())


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_a_fixed_seed_gives_identical_counts(backend: str, easy) -> None:
    runs = [GibbsLDA(n_topics=5, iterations=20, seed=7, backend=backend).fit(easy.matrix)
            for _ in range(2)]
    assert np.array_equal(runs[0].topic_word_counts_, runs[1].topic_word_counts_)
    assert np.array_equal(runs[0].doc_topic_counts_, runs[1].doc_topic_counts_)
    other = GibbsLDA(n_topics=5, iterations=20, seed=8, backend=backend).fit(easy.matrix)
    assert not np.array_equal(other.doc_topic_counts_, runs[0].doc_topic_counts_)


def test_estimates_are_the_smoothed_counts() -> None:
    sample = GibbsSample(topic_word=np.array([[3, 0, 1], [0, 2, 0]]),
                         doc_topic=np.array([[4, 0], [0, 2]]))
    phi, theta = estimates(sample, alpha=0.5, beta=0.1)
    assert np.allclose(phi[0], np.array([3.1, 0.1, 1.1]) / 4.3)
    assert np.allclose(theta[1], np.array([0.5, 2.5]) / 3.0)


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_empty_documents_and_unused_codewords_get_the_prior(backend: str) -> None:
    dense = np.zeros((12, 6), dtype=np.int64)
    dense[:5, :2] = 4
    dense[5:10, 2:4] = 4  # rows 10, 11 and columns 4, 5 stay empty
    model = GibbsLDA(n_topics=2, iterations=30, backend=backend).fit(sp.csr_matrix(dense))
    assert np.allclose(model.doc_topic_[10:], 0.5)
    assert model.doc_topic_counts_[10:].sum() == 0
    assert model.topic_word_counts_[:, 4:].sum() == 0
    n_k = model.topic_word_counts_.sum(axis=1)
    assert np.allclose(model.topic_word_[:, 4], 0.03 / (n_k + 6 * 0.03))


def test_the_lda_package_leaves_the_root_logger_alone(easy) -> None:
    # lda calls logging.basicConfig, which only acts on a root logger without handlers: take
    # pytest's away for the call, so that the test would see a handler being added.
    root = logging.getLogger()
    saved = list(root.handlers)
    for handler in saved:
        root.removeHandler(handler)
    try:
        GibbsLDA(n_topics=5, iterations=2, backend="lda").fit(easy.matrix)
        assert root.handlers == []
    finally:
        for handler in saved:
            root.addHandler(handler)


def test_errors(easy) -> None:
    with pytest.raises(EmptyCorpusError):
        GibbsLDA(n_topics=2).fit(sp.csr_matrix((3, 3)))
    with pytest.raises(TooFewDocumentsError, match="3 documents, fewer than n_topics=4"):
        GibbsLDA(n_topics=4).fit(np.ones((3, 5)))
    with pytest.raises(InvalidParameterError, match="backend='gensim'"):
        GibbsLDA(n_topics=2, backend="gensim").fit(easy.matrix)
    with pytest.raises(InvalidParameterError, match="fractional"):
        GibbsLDA(n_topics=2).fit(np.full((3, 3), 0.5))
    for bad in ({"alpha": 0.0}, {"beta": -1.0}, {"iterations": 0}, {"n_topics": 0},
                {"seed": -1}, {"seed": 2**32}):
        with pytest.raises(InvalidParameterError):
            GibbsParams(**{"n_topics": 2, **bad})


def test_topics_learned_over_two_vocabularies_match_after_alignment() -> None:
    """The paper's Experiment 2 in small: two corpora from the same topics, each low-passed to
    its own vocabulary, give topics that match (cosine) once put over the union vocabulary."""
    first = sample_corpus(n_topics=4, n_codewords=300, n_documents=100, seed=11)
    second = sample_corpus(n_topics=4, n_codewords=300, n_documents=80, seed=12,
                           topics=first.topic_word)
    fitted = []
    for corpus in (first, second):
        n_documents = corpus.matrix.shape[0]
        whole = Corpus(matrix=corpus.matrix, doc_ids=np.arange(n_documents).astype(str),
                       codeword_ids=np.arange(300, dtype=np.int64))
        filtered, _ = low_pass(whole, min_documents=5)
        model = GibbsLDA(n_topics=4, iterations=60).fit(filtered.matrix)
        fitted.append((model.topic_word_, filtered.codeword_ids))
    assert not np.array_equal(fitted[0][1], fitted[1][1])  # the vocabularies differ
    union = np.union1d(fitted[0][1], fitted[1][1])
    aligned = [align_columns(topic_word, ids, union) for topic_word, ids in fitted]
    assert match_topics(*aligned).mean_similarity > 0.9


def test_explicit_zeros_do_not_make_a_document_non_empty() -> None:
    matrix = sp.csr_matrix(np.array([[3, 1], [1, 3], [2, 2]]))
    matrix.data[matrix.indptr[2]:] = 0  # row 2 keeps its entries, all stored zeros
    model = GibbsLDA(n_topics=2, iterations=5).fit(matrix)
    assert np.allclose(model.doc_topic_[2], 0.5)
