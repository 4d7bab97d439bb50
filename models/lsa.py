"""Latent semantic analysis: tf-idf, then a truncated SVD, the rank at the scree's elbow (§9).

The paper's low-rank approximation C_r of the tf-idf weighted term-frequency matrix C: of all
rank-r matrices, the one closest to C in the Frobenius norm, given by the r largest singular
values. Its right singular vectors V are the *concepts* (the activity classes) as signed weights
over the codewords.

A document's weights on the concepts are its row of U, the left singular vectors, as in the
paper ("U ... specifies its latent activity class"), and its largest weight is its concept. Not
U Σ: tf-idf rows are not centred, so the first concept is the corpus's mean direction, and scaled
by its large σ_1 it would be nearly every document's largest weight.

The rank is picked at the elbow (Kneedle, :mod:`models.selection`) of the scree, unless it is
fixed. Kneedle runs on the scree in its cumulative form, the error of the rank-r approximation
||C - C_r||_F^2 = ||C||_F^2 - (σ_1^2 + ... + σ_r^2) against r: the quantity the paper minimises,
read like k-means inertia (the elbow *is* the rank). On the singular values themselves Kneedle
does poorly: σ_1 dwarfs the rest, and the activities give a plateau of similar values, a drop,
then a slow tail, a step that breaks Kneedle's convex-curve assumption. On corpora sampled from
3 to 16 known topics, the error curve over r <= 30 found the number of topics every time, where
the singular values (with or without σ_1) often gave 1 or 2. Kneedle depends on the range it
sees: ``max_components`` (default 30) should be about twice the largest rank expected. The
singular values are kept as the scree plot's data.

scikit-learn's ``TruncatedSVD`` with ARPACK computes the decomposition; it fixes the signs (each
concept's largest weight is positive) and seeds ARPACK, so a fixed seed gives the same result.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from sklearn.decomposition import TruncatedSVD
from sklearn.feature_extraction.text import TfidfTransformer
from sklearn.preprocessing import normalize

from models.corpus import InvalidParameterError, LengthMismatchError, check_matrix
from models.errors import NotFittedError
from models.selection import Elbow, elbow

__all__ = ["LSA"]


class LSA:
    """Latent semantic analysis of a term-frequency matrix.

    Parameters
    ----------
    n_components : int or None, default None
        The rank r. None picks it at the elbow of the approximation error.
    max_components : int, default 30
        How many singular values to compute for the scree and the elbow; capped at
        min(n_documents, n_codewords) - 1, which ARPACK needs.
    seed : int, default 0
        Seeds ARPACK's starting vector.

    Attributes
    ----------
    rank_ : int
        The rank chosen, r.
    singular_values_ : ndarray of shape (n_computed,), float64
        Decreasing; the scree plot's data (n_computed = the capped max_components).
    approximation_error_ : ndarray of shape (n_computed,), float64
        ``approximation_error_[r - 1]`` = ||C - C_r||_F^2 of the tf-idf matrix C, for r = 1 ...
        n_computed: the curve the elbow is found on.
    elbow_ : Elbow or None
        Where that curve bends (``elbow_.x`` is the rank); None when ``n_components`` was fixed.
    components_ : ndarray of shape (rank_, n_codewords), float64
        Concept-codeword weights (V^T's first r rows; unit rows, signed).
    doc_topic_ : ndarray of shape (n_documents, rank_), float64
        Document-concept weights U_r of the fitted documents (unit columns, signed).
    idf_ : ndarray of shape (n_codewords,), float64
        The inverse document frequencies learned, reused by :meth:`transform`.
    """

    def __init__(self, *, n_components: int | None = None, max_components: int = 30,
                 seed: int = 0) -> None:
        self.n_components = n_components
        self.max_components = max_components
        self.seed = seed

    def fit(self, X: sp.spmatrix | NDArray) -> LSA:
        """Fit the concepts of a corpus.

        Parameters
        ----------
        X : sparse matrix or ndarray of shape (n_documents, n_codewords)
            Term frequencies (counts).

        Returns
        -------
        self
        """
        if self.n_components is not None and self.n_components < 1:
            raise InvalidParameterError("n_components", self.n_components, "an integer >= 1")
        counts = check_matrix(X, n_topics=self.n_components, what="n_components")
        if self.max_components < 1:
            raise InvalidParameterError("max_components", self.max_components, "an integer >= 1")
        available = min(counts.shape) - 1
        if available < 1:
            raise InvalidParameterError(
                "corpus shape", counts.shape, "at least 2 documents and 2 codewords for an SVD"
            )
        n_computed = min(self.max_components, available)
        if self.n_components is not None and self.n_components > n_computed:
            raise InvalidParameterError(
                "n_components", self.n_components,
                f"at most {n_computed} (min(max_components, min(n_documents, n_codewords) - 1))",
            )

        weighting = TfidfTransformer()
        weighted = weighting.fit_transform(counts)
        svd = TruncatedSVD(n_components=n_computed, algorithm="arpack", random_state=self.seed)
        doc_topic = svd.fit_transform(weighted)
        self.singular_values_ = svd.singular_values_.astype(np.float64)

        # ||C||_F^2 is the sum of the squared entries; each component kept removes its σ^2.
        total = float(weighted.multiply(weighted).sum())
        self.approximation_error_ = total - np.cumsum(self.singular_values_**2)
        if self.n_components is None:
            ranks = np.arange(1, n_computed + 1)
            self.elbow_: Elbow | None = elbow(self.approximation_error_, x=ranks)
            self.rank_ = int(self.elbow_.x)
        else:
            self.elbow_ = None
            self.rank_ = self.n_components

        self.components_ = svd.components_[: self.rank_].astype(np.float64)
        # fit_transform returns U Σ; dividing by Σ leaves U.
        self.doc_topic_ = doc_topic[:, : self.rank_] / self.singular_values_[: self.rank_]
        self.idf_ = weighting.idf_.astype(np.float64)
        return self

    def transform(self, X: sp.spmatrix | NDArray) -> NDArray[np.float64]:
        """Place new documents among the fitted concepts (fold-in: u = x V_r Σ_r^-1).

        Parameters
        ----------
        X : sparse matrix or ndarray of shape (n_documents, n_codewords)
            Term frequencies over the fitted vocabulary (see
            :func:`models.corpus.align_columns`).

        Returns
        -------
        ndarray of shape (n_documents, rank_), float64
            For the fitted documents, ``doc_topic_``.
        """
        if not hasattr(self, "components_"):
            raise NotFittedError("LSA")
        counts = sp.csr_matrix(X, dtype=np.float64)
        if counts.shape[1] != len(self.idf_):
            raise LengthMismatchError(
                "X's codewords", counts.shape[1], "the fitted vocabulary", len(self.idf_)
            )
        # The same weighting as fit: counts times the learned idf, rows scaled to unit length.
        weighted = normalize(counts @ sp.diags(self.idf_), norm="l2")
        return np.asarray(weighted @ self.components_.T) / self.singular_values_[: self.rank_]
