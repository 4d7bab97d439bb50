"""The term-frequency matrix, the low-pass filter, vocabulary alignment and the shared checks."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from models.corpus import (
    Corpus,
    EmptyCorpusError,
    InvalidParameterError,
    LengthMismatchError,
    MissingLabelsError,
    TooFewDocumentsError,
    align_columns,
    build_corpus,
    check_labels,
    check_matrix,
    low_pass,
    tfidf,
)
from models.errors import BadCorpusError, ModelError


def test_build_sorts_rows_and_columns_and_sums_repeated_pairs() -> None:
    corpus = build_corpus(
        ["b", "a", "b", "a", "b"],
        np.array([30, -5, 30, 7, -5], dtype=np.int64),
        [1, 2, 3, 4, 5],
    )
    assert corpus.doc_ids.tolist() == ["a", "b"]
    assert corpus.codeword_ids.tolist() == [-5, 7, 30]
    assert corpus.matrix.dtype == np.int64
    assert corpus.matrix.toarray().tolist() == [[2, 4, 0], [5, 0, 4]]
    assert corpus.n_tokens == 15


def test_build_does_not_depend_on_the_order_of_the_rows() -> None:
    rng = np.random.default_rng(0)
    docs = rng.choice(["d1", "d2", "d3", "d4"], 40)
    words = rng.integers(-(2**62), 2**62, 40)
    counts = rng.integers(1, 9, 40)
    order = rng.permutation(40)
    first = build_corpus(docs, words, counts)
    second = build_corpus(docs[order], words[order], counts[order])
    assert (first.matrix != second.matrix).nnz == 0
    assert np.array_equal(first.doc_ids, second.doc_ids)
    assert np.array_equal(first.codeword_ids, second.codeword_ids)


def test_documents_without_codewords_become_empty_rows() -> None:
    corpus = build_corpus(["b"], [1], [3], documents=["c", "a", "b"])
    assert corpus.doc_ids.tolist() == ["a", "b", "c"]
    assert corpus.matrix.toarray().tolist() == [[0], [3], [0]]


def test_build_rejects_bad_input() -> None:
    with pytest.raises(LengthMismatchError, match="counts has 1 entries but doc_ids has 2"):
        build_corpus(["a", "b"], [1, 2], [1])
    with pytest.raises(InvalidParameterError, match="counts >= 0"):
        build_corpus(["a"], [1], [-1])
    with pytest.raises(InvalidParameterError, match="an id listed in documents"):
        build_corpus(["a", "z"], [1, 2], [1, 1], documents=["a"])


def test_corpus_checks_its_labels_match_the_matrix() -> None:
    with pytest.raises(LengthMismatchError):
        Corpus(matrix=sp.csr_matrix((2, 3)), doc_ids=np.array(["a"]),
               codeword_ids=np.arange(3, dtype=np.int64))


def test_low_pass_keeps_codewords_in_at_least_f_documents() -> None:
    #              c0 c1 c2 c3
    dense = np.array([[1, 5, 0, 1],
                      [1, 0, 0, 1],
                      [1, 0, 2, 0],
                      [0, 0, 9, 1]])
    corpus = Corpus(matrix=sp.csr_matrix(dense), doc_ids=np.array(list("abcd")),
                    codeword_ids=np.array([10, 20, 30, 40], dtype=np.int64))
    filtered, kept = low_pass(corpus, min_documents=3)
    # c1 occurs in one document and c2 in two (a large count does not make up for it).
    assert kept.tolist() == [0, 3]
    assert filtered.codeword_ids.tolist() == [10, 40]
    assert filtered.matrix.toarray().tolist() == dense[:, [0, 3]].tolist()
    assert filtered.doc_ids.tolist() == list("abcd")
    _, everything = low_pass(corpus, min_documents=1)
    assert everything.tolist() == [0, 1, 2, 3]
    with pytest.raises(InvalidParameterError):
        low_pass(corpus, min_documents=0)


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 6), st.integers(0, 2**32 - 1))
def test_low_pass_matches_a_document_frequency_count(min_documents: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    dense = rng.integers(0, 3, (8, 12)) * (rng.random((8, 12)) < 0.4)
    corpus = Corpus(matrix=sp.csr_matrix(dense), doc_ids=np.array([f"d{i}" for i in range(8)]),
                    codeword_ids=np.arange(12, dtype=np.int64))
    filtered, kept = low_pass(corpus, min_documents=min_documents)
    expected = np.flatnonzero((dense > 0).sum(axis=0) >= min_documents)
    assert kept.tolist() == expected.tolist()
    assert np.array_equal(filtered.matrix.toarray(), dense[:, expected])


def test_align_columns_reorders_drops_and_fills() -> None:
    dense = np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]])
    columns = [30, 10, 20]
    vocabulary = [10, 99, 30]  # 20 is dropped, 99 is new
    out = align_columns(dense, columns, vocabulary, fill=0.5)
    assert out.tolist() == [[2.0, 0.5, 1.0], [5.0, 0.5, 4.0]]
    sparse = align_columns(sp.csr_matrix(dense), columns, vocabulary)
    assert sp.issparse(sparse)
    assert sparse.toarray().tolist() == [[2.0, 0.0, 1.0], [5.0, 0.0, 4.0]]
    with pytest.raises(InvalidParameterError):
        align_columns(sp.csr_matrix(dense), columns, vocabulary, fill=1.0)
    with pytest.raises(LengthMismatchError):
        align_columns(dense, [1, 2], vocabulary)
    with pytest.raises(InvalidParameterError, match="1 repeated ids"):
        align_columns(dense, [10, 10, 20], vocabulary)


def test_check_matrix_errors_name_the_values() -> None:
    with pytest.raises(EmptyCorpusError, match=r"shape \(0, 4\)"):
        check_matrix(np.zeros((0, 4)))
    with pytest.raises(EmptyCorpusError, match="0 codeword occurrences"):
        check_matrix(sp.csr_matrix((3, 4)))
    with pytest.raises(TooFewDocumentsError, match="3 documents, fewer than n_topics=5"):
        check_matrix(np.ones((3, 4)), n_topics=5)
    with pytest.raises(InvalidParameterError, match="counts >= 0"):
        check_matrix(np.array([[1.0, -1.0]]))
    assert check_matrix(np.ones((2, 2))).dtype == np.float64


def test_check_labels() -> None:
    with pytest.raises(MissingLabelsError, match="the SVM needs ground-truth labels"):
        check_labels(None, 3, what="the SVM")
    message = r"labels has 2 entries but the corpus \(documents\) has 3"
    with pytest.raises(LengthMismatchError, match=message):
        check_labels(["a", "b"], 3, what="x")
    assert check_labels(["a", "b"], 2, what="x").tolist() == ["a", "b"]


def test_errors_inherit_from_the_package_roots_and_are_one_line() -> None:
    errors = [EmptyCorpusError((0, 0), 0), TooFewDocumentsError(1, 2, "n_topics"),
              MissingLabelsError("x"), LengthMismatchError("a", 1, "b", 2),
              InvalidParameterError("alpha", -1, "a number > 0")]
    for error in errors:
        assert isinstance(error, ModelError)
        assert "\n" not in str(error)
    assert isinstance(errors[0], BadCorpusError)
    assert isinstance(errors[1], BadCorpusError)


def test_tfidf_rows_have_unit_length_and_rare_codewords_weigh_more() -> None:
    weighted = tfidf(np.array([[1, 1], [1, 0], [1, 0]]))
    assert np.allclose(np.linalg.norm(weighted.toarray(), axis=1), 1.0)
    assert weighted[0, 1] > weighted[0, 0]


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_aligning_to_a_superset_and_back_gives_the_matrix_again(seed: int) -> None:
    rng = np.random.default_rng(seed)
    columns = rng.choice(np.arange(-50, 50), 10, replace=False)
    vocabulary = rng.permutation(np.concatenate([columns, np.arange(100, 105)]))
    dense = rng.integers(0, 4, (5, 10))
    for matrix in (dense, sp.csr_matrix(dense)):
        wide = align_columns(matrix, columns, vocabulary)
        back = align_columns(wide, vocabulary, columns)
        back = back.toarray() if sp.issparse(back) else back
        assert np.array_equal(back, dense)
