"""The term-frequency matrix of a corpus, its low-pass filter and vocabulary alignment (DESIGN §9).

A *corpus* is the ``codeword_counts`` table seen as a sparse matrix: one row per document (an
observation, a clip or a concatenation of clips), one column per codeword, the count of each
codeword in each document as the entry. Rows are sorted by document id and columns by codeword
id, so the same counts always give the same matrix, whatever order the table rows came in.

This module also holds what every batch model shares: the checks of a corpus and of its labels
(with the errors they raise) and the tf-idf weighting that LSA, k-means and the SVM all use.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from models.errors import (  # re-exported: the models' modules import them from here
    EmptyCorpusError,
    InvalidParameterError,
    LengthMismatchError,
    MissingLabelsError,
    TooFewDocumentsError,
)

__all__ = [
    "Corpus",
    "EmptyCorpusError",
    "InvalidParameterError",
    "LengthMismatchError",
    "MissingLabelsError",
    "TooFewDocumentsError",
    "align_columns",
    "build_corpus",
    "check_labels",
    "check_matrix",
    "low_pass",
    "tfidf",
]


# -- the corpus ----------------------------------------------------------------------------------


# eq=False: it holds arrays, which == compares element-wise.
@dataclass(frozen=True, eq=False)
class Corpus:
    """A term-frequency matrix with its row and column labels.

    Parameters
    ----------
    matrix : scipy.sparse.csr_matrix of shape (n_documents, n_codewords), int64
        ``matrix[d, w]`` is the count of codeword ``codeword_ids[w]`` in document ``doc_ids[d]``.
    doc_ids : ndarray of shape (n_documents,), str
        Sorted, unique.
    codeword_ids : ndarray of shape (n_codewords,), int64
        Sorted, unique.
    """

    matrix: sp.csr_matrix
    doc_ids: NDArray[np.str_]
    codeword_ids: NDArray[np.int64]

    def __post_init__(self) -> None:
        n_docs, n_words = self.matrix.shape
        if len(self.doc_ids) != n_docs:
            raise LengthMismatchError("doc_ids", len(self.doc_ids), "the matrix's rows", n_docs)
        if len(self.codeword_ids) != n_words:
            raise LengthMismatchError(
                "codeword_ids", len(self.codeword_ids), "the matrix's columns", n_words
            )

    @property
    def shape(self) -> tuple[int, int]:
        """(n_documents, n_codewords)."""
        return self.matrix.shape

    @property
    def n_tokens(self) -> int:
        """The total count of codeword occurrences."""
        return int(self.matrix.sum())


def build_corpus(
    doc_ids: ArrayLike,
    codeword_ids: ArrayLike,
    counts: ArrayLike,
    *,
    documents: Sequence[str] | None = None,
) -> Corpus:
    """Build the term-frequency matrix from long-form counts (the ``codeword_counts`` table).

    Parameters
    ----------
    doc_ids : array-like of shape (n_rows,), str
    codeword_ids : array-like of shape (n_rows,), int64
    counts : array-like of shape (n_rows,), int
        Non-negative. A (document, codeword) pair given twice has its counts summed.
    documents : sequence of str, optional
        Every document of the corpus, including those without a single codeword (they become
        empty rows; a document with no codeword has no row in the long form). Must contain every
        id of ``doc_ids``. By default the distinct ``doc_ids``.

    Returns
    -------
    Corpus
        Rows sorted by document id, columns by codeword id; entries int64, explicit zeros removed.
    """
    doc_ids = np.asarray(doc_ids).astype(str)
    codeword_ids = np.asarray(codeword_ids, dtype=np.int64)
    counts = np.asarray(counts)
    for name, array in (("codeword_ids", codeword_ids), ("counts", counts)):
        if array.shape != doc_ids.shape:
            raise LengthMismatchError(name, array.size, "doc_ids", doc_ids.size)
    if counts.size and not np.issubdtype(counts.dtype, np.integer):
        if not np.all(np.mod(counts, 1) == 0):
            raise InvalidParameterError("counts", counts.dtype, "whole numbers of occurrences")
        counts = counts.astype(np.int64)
    if counts.size and counts.min() < 0:
        raise InvalidParameterError("counts", int(counts.min()), "counts >= 0")

    if documents is None:
        rows_labels, rows = np.unique(doc_ids, return_inverse=True)
    else:
        rows_labels = np.unique(np.asarray(documents).astype(str))
        unknown = np.setdiff1d(doc_ids, rows_labels)
        if unknown.size:
            raise InvalidParameterError(
                "doc_ids", unknown[0].item(), "an id listed in documents"
            )
        rows = np.searchsorted(rows_labels, doc_ids)
    cols_labels, cols = np.unique(codeword_ids, return_inverse=True)
    # COO -> CSR sums duplicate (row, column) pairs, which is what a repeated pair means.
    matrix = sp.csr_matrix(
        (counts.astype(np.int64), (rows, cols)), shape=(len(rows_labels), len(cols_labels))
    )
    matrix.eliminate_zeros()
    matrix.sort_indices()
    return Corpus(matrix=matrix, doc_ids=rows_labels, codeword_ids=cols_labels)


def low_pass(corpus: Corpus, *, min_documents: int = 5) -> tuple[Corpus, NDArray[np.intp]]:
    """Keep the codewords present in at least ``min_documents`` documents (the paper's filter).

    Parameters
    ----------
    corpus : Corpus
    min_documents : int, default 5
        f: the least number of documents a codeword must occur in (count > 0) to be kept.

    Returns
    -------
    filtered : Corpus
        The same documents (some may now be empty rows), the kept codewords only.
    kept : ndarray of shape (n_kept,), intp
        The positions of the kept columns in ``corpus``, increasing.
    """
    if min_documents < 1:
        raise InvalidParameterError("min_documents", min_documents, "an integer >= 1")
    matrix = corpus.matrix
    # Count only the entries above zero: a matrix built by hand may hold explicit zeros.
    document_frequency = np.bincount(matrix.indices[matrix.data > 0], minlength=matrix.shape[1])
    kept = np.flatnonzero(document_frequency >= min_documents)
    filtered = Corpus(
        matrix=matrix[:, kept].tocsr(),
        doc_ids=corpus.doc_ids,
        codeword_ids=corpus.codeword_ids[kept],
    )
    return filtered, kept


def align_columns(
    matrix: sp.spmatrix | NDArray, columns: ArrayLike, vocabulary: ArrayLike, *, fill: float = 0
) -> sp.csr_matrix | NDArray:
    """Re-express a matrix over another vocabulary (for a model fitted on one, applied to another).

    Columns of codewords outside ``vocabulary`` are dropped; codewords of ``vocabulary`` the
    matrix lacks get a column of ``fill``.

    Parameters
    ----------
    matrix : sparse matrix or ndarray of shape (n_rows, n_columns)
        A term-frequency matrix or a topic-codeword matrix.
    columns : array-like of shape (n_columns,), int64
        The codeword id of each column of ``matrix``; unique.
    vocabulary : array-like of shape (n_vocabulary,), int64
        The codeword ids wanted, in the wanted order; unique.
    fill : float, default 0
        The value of a missing codeword's column (a sparse matrix only takes 0).

    Returns
    -------
    sparse CSR matrix or ndarray of shape (n_rows, n_vocabulary)
        Sparse in, sparse out.
    """
    columns = np.asarray(columns, dtype=np.int64)
    vocabulary = np.asarray(vocabulary, dtype=np.int64)
    if len(columns) != matrix.shape[1]:
        raise LengthMismatchError("columns", len(columns), "the matrix's columns", matrix.shape[1])
    for name, ids in (("columns", columns), ("vocabulary", vocabulary)):
        if np.unique(ids).size != ids.size:
            raise InvalidParameterError(name, f"{ids.size - np.unique(ids).size} repeated ids",
                                        "unique codeword ids")
    # source[i] is the column of `matrix` that becomes column target[i] of the result.
    _, source, target = np.intersect1d(
        columns, vocabulary, assume_unique=True, return_indices=True
    )
    if sp.issparse(matrix):
        if fill != 0:
            raise InvalidParameterError("fill", fill, "0 for a sparse matrix")
        # Renumber the columns of the nonzero entries; entries of dropped codewords go.
        renumber = np.full(matrix.shape[1], -1)
        renumber[source] = target
        coo = sp.coo_matrix(matrix)
        new_col = renumber[coo.col]
        keep = new_col >= 0
        return sp.csr_matrix(
            (coo.data[keep], (coo.row[keep], new_col[keep])),
            shape=(matrix.shape[0], len(vocabulary)),
        )
    dense = np.asarray(matrix)
    out = np.full((dense.shape[0], len(vocabulary)), fill, dtype=np.result_type(dense, fill))
    out[:, target] = dense[:, source]
    return out


# -- shared checks and weighting ------------------------------------------------------------------


def check_matrix(matrix: sp.spmatrix | NDArray, *, n_topics: int | None = None,
                 what: str = "n_topics") -> sp.csr_matrix:
    """Check a term-frequency matrix and return a copy as a CSR matrix of float64, no stored zeros.

    Parameters
    ----------
    matrix : sparse matrix or ndarray of shape (n_documents, n_codewords)
        Non-negative counts (or weights).
    n_topics : int, optional
        When given, the matrix must have at least this many documents.
    what : str, default "n_topics"
        The parameter ``n_topics`` stands for, as the error names it (e.g. "n_clusters").

    Raises
    ------
    EmptyCorpusError
        No documents, no codewords or no counts.
    TooFewDocumentsError
        Fewer documents than ``n_topics``.
    """
    csr = sp.csr_matrix(matrix, dtype=np.float64, copy=True)
    csr.eliminate_zeros()  # so that a stored entry is an occurrence (models count rows by entries)
    if csr.nnz and (csr.data.min() < 0 or not np.all(np.isfinite(csr.data))):
        raise InvalidParameterError("matrix", "negative or non-finite entries", "counts >= 0")
    total = float(csr.sum())
    if 0 in csr.shape or total == 0:
        raise EmptyCorpusError(csr.shape, int(total))
    if n_topics is not None:
        if n_topics < 1:
            raise InvalidParameterError(what, n_topics, "an integer >= 1")
        if csr.shape[0] < n_topics:
            raise TooFewDocumentsError(csr.shape[0], n_topics, what)
    return csr


def check_labels(labels: ArrayLike | None, n_documents: int, *, what: str) -> NDArray:
    """Check that there is one ground-truth label per document and return them as an array.

    Parameters
    ----------
    labels : array-like of shape (n_documents,) or None
    n_documents : int
    what : str
        What needs the labels, as the error names it (e.g. "the SVM baseline").
    """
    if labels is None:
        raise MissingLabelsError(what)
    array = np.asarray(labels)
    if array.ndim != 1 or len(array) != n_documents:
        raise LengthMismatchError("labels", array.size, "the corpus (documents)", n_documents)
    if n_documents == 0:
        raise MissingLabelsError(what)
    return array


def tfidf(matrix: sp.spmatrix | NDArray) -> sp.csr_matrix:
    """The tf-idf weighting of a term-frequency matrix, rows scaled to unit length.

    scikit-learn's defaults: idf = ln((1 + n) / (1 + df)) + 1 (smoothed, so a codeword found in
    every document keeps a weight), then each row divided by its Euclidean norm, so that long and
    short observations are comparable.

    Parameters
    ----------
    matrix : sparse matrix or ndarray of shape (n_documents, n_codewords)

    Returns
    -------
    scipy.sparse.csr_matrix of shape (n_documents, n_codewords), float64
    """
    # Imported here: scikit-learn takes a second to import, and the nightly model stage, which
    # imports this module, never weights by tf-idf.
    from sklearn.feature_extraction.text import TfidfTransformer

    return sp.csr_matrix(TfidfTransformer().fit_transform(check_matrix(matrix)))
