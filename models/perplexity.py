"""Held-out perplexity of a topic model by document completion, the same for every kind of model.

A topic model is scored here by what it says about documents it has not seen, with only two of
its parts: its topics as distributions over codewords (topic_word, β, shape (K, V)) and its
document-topic prior (α). Document completion (Wallach et al. 2009, "Evaluation methods for
topic models", §4.3; Rosen-Zvi et al. 2004):

1. each held-out document's tokens are split at random into an *observed* half and a
   *completion* half (`split_documents`: floor(n_d / 2) observed, deterministic for a seed);
2. the document's topic proportions θ_d are estimated from the observed half alone, with the
   topics fixed (`fold_in`: the fixed point of θ_dk = (α_k + Σ_w n_dw φ_dwk) / (N_d + Σ_k α_k),
   φ_dwk ∝ θ_dk β_kw, the posterior mean under the point estimate of β);
3. the completion half is scored: log p(w | θ_d, β) = Σ_w n_dw log Σ_k θ_dk β_kw (nats), and
   perplexity = exp(-Σ_d log p / Σ_d N_d^completion), the inverse geometric mean per-token
   likelihood. A model that knows nothing (β uniform) scores V; lower is better.

Estimating θ from the same tokens that are scored would reward overfitting; the split keeps the
two apart, and needs no sampler of the model's own kind, so Gibbs LDA, online VB and any other
model that yields (topic_word, alpha) compare on equal terms. `gibbs_topics` and `vb_topics` give
them for the two LDA models here.

Every model must be scored over the same vocabulary (the held-out matrix's columns): align the
topic-word rows to it first (`vb_topics` does; `models.corpus.align_columns` for others).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from models.corpus import InvalidParameterError, LengthMismatchError, align_columns

__all__ = ["fold_in", "gibbs_topics", "held_out_perplexity", "split_documents", "vb_topics"]

# Documents folded in at a time: bounds the (tokens x topics) work array of one block.
_BLOCK_ENTRIES = 1 << 22


def split_documents(X: sp.spmatrix | NDArray, *, seed: int = 0
                    ) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Split each document's tokens at random into an observed and a completion half.

    Each token (one occurrence of a codeword) is drawn into the observed half without
    replacement until floor(n_d / 2) are, the rest form the completion half: the two halves sum
    to X. The same X and seed give the same split.

    Parameters
    ----------
    X : sparse matrix or ndarray of shape (n_docs, n_codewords)
        Whole, non-negative token counts.
    seed : int, default 0

    Returns
    -------
    observed, completion : csr_matrix of shape (n_docs, n_codewords), int64
    """
    counts = sp.csr_matrix(X)
    counts.sum_duplicates()
    if counts.nnz and (counts.data.min() < 0 or not np.all(np.mod(counts.data, 1) == 0)):
        raise InvalidParameterError("X", "negative or fractional counts", "whole token counts")
    counts = counts.astype(np.int64)
    n_tokens = counts.data
    entry = np.repeat(np.arange(counts.nnz), n_tokens)  # the stored entry of every token
    doc = np.repeat(np.repeat(np.arange(counts.shape[0]), np.diff(counts.indptr)), n_tokens)
    # A random order of each document's tokens: sort by (document, random key).
    order = np.lexsort((np.random.default_rng(seed).random(entry.shape[0]), doc))
    lengths = np.bincount(doc, minlength=counts.shape[0])
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    rank = np.arange(entry.shape[0]) - np.repeat(starts, lengths)  # position in its document
    observed_tokens = entry[order][rank < np.repeat(lengths // 2, lengths)]
    observed = counts.copy()
    observed.data = np.bincount(observed_tokens, minlength=counts.nnz).astype(np.int64)
    completion = counts.copy()
    completion.data = counts.data - observed.data
    observed.eliminate_zeros()
    completion.eliminate_zeros()
    return observed, completion


def _check_model(topic_word: ArrayLike, alpha: ArrayLike | float
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    beta = np.asarray(topic_word, dtype=np.float64)
    if beta.ndim != 2 or beta.shape[0] < 1:
        raise InvalidParameterError("topic_word", beta.shape, "a (n_topics, n_codewords) array")
    if not np.all(np.isfinite(beta)) or beta.min() < 0:
        raise InvalidParameterError("topic_word", "negative or non-finite entries",
                                    "rows that are distributions over codewords")
    alpha = np.broadcast_to(np.asarray(alpha, dtype=np.float64), (beta.shape[0],)).copy()
    if not np.all(alpha > 0):
        raise InvalidParameterError("alpha", alpha.min(), "> 0 for every topic")
    return beta, alpha


def fold_in(topic_word: ArrayLike, alpha: ArrayLike | float, X: sp.spmatrix | NDArray, *,
            max_iterations: int = 200, tolerance: float = 1e-6) -> NDArray[np.float64]:
    """Topic proportions of documents with the topics fixed (the fixed point in the module
    docstring), starting from uniform proportions.

    Parameters
    ----------
    topic_word : array-like of shape (n_topics, n_codewords)
        β; rows sum to 1.
    alpha : float or array-like of shape (n_topics,)
        The document-topic Dirichlet prior.
    X : sparse matrix or ndarray of shape (n_docs, n_codewords)
        Token counts over β's columns.
    max_iterations : int, default 200
    tolerance : float, default 1e-6
        A block of documents stops when no proportion changed by more than this.

    Returns
    -------
    ndarray of shape (n_docs, n_topics), float64
        θ, rows sum to 1; a document without tokens gets the prior mean α / Σα.
    """
    beta, alpha = _check_model(topic_word, alpha)
    counts = sp.csr_matrix(X, dtype=np.float64)
    if counts.shape[1] != beta.shape[1]:
        raise LengthMismatchError("X's columns", counts.shape[1], "topic_word's codewords",
                                  beta.shape[1])
    n_topics = beta.shape[0]
    theta = np.empty((counts.shape[0], n_topics))
    entries_per_doc = max(1, counts.nnz // max(counts.shape[0], 1))
    per_block = max(1, _BLOCK_ENTRIES // (n_topics * entries_per_doc))
    for first in range(0, counts.shape[0], per_block):
        block = counts[first:first + per_block]
        theta[first:first + block.shape[0]] = _fold_in_block(beta, alpha, block,
                                                             max_iterations, tolerance)
    return theta


def _fold_in_block(beta: NDArray[np.float64], alpha: NDArray[np.float64], X: sp.csr_matrix,
                   max_iterations: int, tolerance: float) -> NDArray[np.float64]:
    rows = np.repeat(np.arange(X.shape[0]), np.diff(X.indptr))
    beta_at = beta.T[X.indices]  # (nnz, K): β of each stored entry's codeword
    lengths = np.asarray(X.sum(axis=1)).ravel()
    theta = np.full((X.shape[0], beta.shape[0]), 1.0 / beta.shape[0])
    for _ in range(max_iterations):
        # n_dw / Σ_k θ_dk β_kw at every entry; a codeword no topic gives mass adds nothing.
        norm = np.einsum("ik,ik->i", theta[rows], beta_at)
        ratio = np.divide(X.data, norm, out=np.zeros_like(norm), where=norm > 0)
        expected = np.zeros_like(theta)
        np.add.at(expected, rows, ratio[:, None] * beta_at)
        new = (alpha + theta * expected) / (lengths[:, None] + alpha.sum())
        done = np.abs(new - theta).max(initial=0.0) < tolerance
        theta = new
        if done:
            break
    return theta


def held_out_perplexity(topic_word: ArrayLike, alpha: ArrayLike | float,
                        X: sp.spmatrix | NDArray, *, seed: int = 0, max_iterations: int = 200,
                        tolerance: float = 1e-6) -> float:
    """Held-out perplexity by document completion (see the module docstring).

    Parameters
    ----------
    topic_word : array-like of shape (n_topics, n_codewords), float
        The model's topics β_k as distributions over the codewords of X's columns (rows sum to
        1; renormalised if they do not). Every codeword of a completion half needs a positive
        probability in some topic, as smoothed estimates give; otherwise the result is inf.
    alpha : float or array-like of shape (n_topics,)
        The model's document-topic Dirichlet prior, used to fold the observed halves in.
    X : sparse matrix or ndarray of shape (n_docs, n_codewords)
        Held-out documents: whole token counts, columns those of `topic_word`.
    seed : int, default 0
        Of the split into halves (`split_documents`); compare models under the same seed.
    max_iterations, tolerance
        Of the fold-in (`fold_in`).

    Returns
    -------
    float
        exp(-Σ log p(completion tokens) / their number), per token; V for uniform topics.

    Raises
    ------
    InvalidParameterError
        If X holds no token (a document of n >= 1 tokens completes ceil(n / 2) of them), or the
        model's arrays are malformed.
    """
    beta, alpha = _check_model(topic_word, alpha)
    beta = beta / beta.sum(axis=1, keepdims=True)
    observed, completion = split_documents(X, seed=seed)
    if completion.shape[1] != beta.shape[1]:
        raise LengthMismatchError("X's columns", completion.shape[1], "topic_word's codewords",
                                  beta.shape[1])
    n_tokens = completion.sum()
    if n_tokens == 0:
        raise InvalidParameterError("X", "no tokens to complete", "documents with tokens")
    theta = fold_in(beta, alpha, observed, max_iterations=max_iterations, tolerance=tolerance)
    rows = np.repeat(np.arange(completion.shape[0]), np.diff(completion.indptr))
    probability = np.einsum("ik,ik->i", theta[rows], beta.T[completion.indices])
    with np.errstate(divide="ignore"):
        log_likelihood = float(np.dot(completion.data, np.log(probability)))
    return float(np.exp(-log_likelihood / n_tokens))


def gibbs_topics(model: Any) -> tuple[NDArray[np.float64], float]:
    """(topic_word, alpha) of a fitted `models.gibbs.GibbsLDA`: its smoothed φ (K, V) over the
    columns it was fitted on, and its α."""
    return np.asarray(model.topic_word_, dtype=np.float64), float(model.alpha)


def vb_topics(model: Any, vocabulary: ArrayLike) -> tuple[NDArray[np.float64], float]:
    """(topic_word, alpha) of a `models.vb.OnlineLDA` over the codeword ids `vocabulary`.

    topic_word is E[β] = λ normalised per topic, with λ aligned to `vocabulary` (the held-out
    matrix's column ids): a codeword the model does not hold (never seen, or held back by the
    low-pass filter) gets a column at the prior η, as a fresh codeword would, before the rows
    are normalised; a codeword of the model that `vocabulary` lacks is left out.

    Parameters
    ----------
    model : OnlineLDA
        Fitted.
    vocabulary : array-like of shape (n_codewords,), int64
        Unique codeword ids, one per column of the held-out documents.

    Returns
    -------
    topic_word : ndarray of shape (n_topics, n_codewords), float64
        Rows sum to 1.
    alpha : float
        The model's α.
    """
    lam = align_columns(model.lambda_, model.vocabulary_, vocabulary, fill=model.params.eta)
    return lam / lam.sum(axis=1, keepdims=True), float(model.params.alpha)
