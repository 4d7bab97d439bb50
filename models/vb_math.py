"""The mathematics of online VB LDA (Hoffman, Blei & Bach 2010): pure functions on tensors.

`models.vb.OnlineLDA` orchestrates these; they are kept apart so that each can be read, tested
and timed on its own. Notation and numerics are explained in `models.vb`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
import torch

from models.errors import BadCorpusError, ModelError

DTYPE = torch.float64
_TINY = torch.finfo(DTYPE).tiny
DEVICES = ("auto", "cpu", "cuda")

# --------------------------------------------------------------------------------------------
# The math: pure functions on tensors.
# --------------------------------------------------------------------------------------------

def dirichlet_expectation(concentration: torch.Tensor) -> torch.Tensor:
    """E[log x] under x ~ Dirichlet(c), row-wise: ψ(c) - ψ(Σ c).

    Parameters
    ----------
    concentration : tensor of shape (n_rows, n_components), float64, > 0

    Returns
    -------
    tensor of shape (n_rows, n_components), float64
    """
    return torch.digamma(concentration) - torch.digamma(concentration.sum(1, keepdim=True))


def shifted_exp(log_values: torch.Tensor, dim: int = -1) -> torch.Tensor:
    """exp(x - max(x)) along `dim`: values in (0, 1], the largest of each slice exactly 1.

    Used for exp(E[log θ]) (per document, over topics) and exp(E[log β]) (per codeword, over
    topics); the shift cancels in φ's normalisation.
    """
    return torch.exp(log_values - log_values.amax(dim, keepdim=True))


def learning_rate(t: int, tau0: float, kappa: float) -> float:
    """ρ_t = (τ0 + t)^-κ, the weight of the t-th mini-batch (t = 1, 2, ...)."""
    return float((tau0 + t) ** -kappa)


# Padded (docs, codewords, topics) elements per document block: small enough on CPU to stay in
# cache while a block iterates, large on CUDA to fill the device.
BLOCK_ELEMENTS = {"cpu": 1 << 17, "cuda": 1 << 25}


@dataclass(frozen=True)
class TokenBlock:
    """Documents of a batch, each as a padded row of its distinct codewords and their counts.

    Attributes
    ----------
    docs : tensor of shape (n_docs,), int64
        The documents' rows in the batch.
    cols : tensor of shape (n_docs, n_slots), int64
        Batch-codeword index of each (document, slot); padding slots hold 0.
    counts : tensor of shape (n_docs, n_slots), float64
        n_dw of each slot; padding slots hold 0, so they add nothing.
    """

    docs: torch.Tensor
    cols: torch.Tensor
    counts: torch.Tensor


def token_blocks(X: sp.csr_matrix, n_topics: int, device: torch.device,
                 max_elements: int | None = None) -> list[TokenBlock]:
    """Split a batch into blocks of documents of similar length (padding stays small).

    Documents are sorted by their number of distinct codewords and cut into blocks whose padded
    tensor (n_docs x n_slots x n_topics) holds at most `max_elements` (default
    ``BLOCK_ELEMENTS[device.type]``); a longer document gets a block of its own.

    Parameters
    ----------
    X : sparse matrix of shape (n_docs, n_words)
        Counts over the batch's active codewords (CSR, no explicit zeros).
    n_topics : int
    device : torch.device
    max_elements : int, optional

    Returns
    -------
    list of TokenBlock
        Covering every document once (empty documents included).
    """
    budget = max_elements or BLOCK_ELEMENTS.get(device.type, BLOCK_ELEMENTS["cuda"])
    lengths = np.diff(X.indptr)
    order = np.argsort(lengths, kind="stable")
    blocks: list[TokenBlock] = []
    start = 0
    while start < order.shape[0]:
        stop = start + 1
        while (stop < order.shape[0]
               and (stop + 1 - start) * max(int(lengths[order[stop]]), 1) * n_topics <= budget):
            stop += 1
        docs = order[start:stop]
        rows = X[docs]
        row_lengths = np.diff(rows.indptr)
        row_of = np.repeat(np.arange(docs.shape[0]), row_lengths)
        slot_of = np.arange(rows.nnz) - np.repeat(rows.indptr[:-1], row_lengths)
        cols = np.zeros((docs.shape[0], max(int(row_lengths.max()), 1)), dtype=np.int64)
        counts = np.zeros(cols.shape, dtype=np.float64)
        cols[row_of, slot_of] = rows.indices
        counts[row_of, slot_of] = rows.data
        blocks.append(TokenBlock(torch.as_tensor(docs, device=device),
                                 torch.as_tensor(cols, device=device),
                                 torch.as_tensor(counts, device=device)))
        start = stop
    return blocks


def e_step(block: TokenBlock, word_topic: torch.Tensor, alpha: float, gamma: torch.Tensor,
           tolerance: float, max_iterations: int) -> torch.Tensor:
    """Fit γ for every document of a block, each until its own mean change is under `tolerance`.

    Iterates γ_d = α + exp(E[log θ_d]) ⊙ Σ_w n_dw exp(E[log β_w]) / Σ_k (...) (Hoffman et al.,
    Algorithm 2) as two batched matrix-vector products per iteration; a document whose
    mean_k |Δγ_dk| falls under `tolerance` stops and leaves the block, so each document is treated
    exactly as in scikit-learn's per-document loop.

    Parameters
    ----------
    block : TokenBlock
        The documents' codewords and counts.
    word_topic : tensor of shape (n_topics, n_words), float64
        exp(E[log β]) of the batch's codewords, shifted per codeword (`shifted_exp`).
    alpha : float
        α.
    gamma : tensor of shape (n_docs, n_topics), float64
        The starting γ of the block's documents (not modified).
    tolerance : float
        Stop a document when mean_k |γ_dk - γ'_dk| < tolerance.
    max_iterations : int
        The most iterations per document.

    Returns
    -------
    gamma : tensor of shape (n_docs, n_topics), float64
    """
    gamma = gamma.clone()
    # exp(E log β) of every slot, in both layouts: a batched row-vector x matrix product is the
    # fast one on CPU, and each product below reads one layout once.
    slot_topic = word_topic.T[block.cols]  # (n_docs, n_slots, n_topics)
    topic_slot = slot_topic.transpose(1, 2).contiguous()  # (n_docs, n_topics, n_slots)
    counts = block.counts
    docs = torch.arange(gamma.shape[0], device=gamma.device)  # the working set's documents
    running = torch.ones_like(docs, dtype=torch.bool)  # ... of which those not yet stopped
    current = gamma
    # exp(E log θ) up to a per-document factor, which cancels: ψ(Σ_k γ_dk) is not needed.
    theta = shifted_exp(torch.digamma(current))
    for _ in range(max_iterations):
        # φ's normaliser Σ_k exp(E log θ_dk) exp(E log β_kw) at every slot, then
        # Σ_w n_dw exp(E log β_kw) / normaliser.
        norm = torch.bmm(theta.unsqueeze(1), topic_slot).squeeze(1).clamp_(min=_TINY)
        expected = torch.bmm((counts / norm).unsqueeze(1), slot_topic).squeeze(1)
        updated = theta.mul_(expected).add_(alpha)  # θ is recomputed from γ below
        # mean_k |Δγ_dk| < tolerance, as a sum against tolerance · n_topics
        change = (updated - current).abs_().sum(1)
        current = updated
        theta = shifted_exp(torch.digamma(current))
        stopped = running & (change < tolerance * current.shape[1])
        if not bool(stopped.any()):
            continue
        # A stopped document's γ is final; its row keeps being computed (and ignored) until a
        # quarter of the working set has stopped, then the working set is compacted: copying
        # the (docs, slots, topics) tensor at every stop would cost more.
        gamma[docs[stopped]] = current[stopped]
        running &= ~stopped
        n_running = int(running.sum())
        if n_running == 0:
            return gamma
        if n_running <= 0.75 * running.shape[0]:
            docs, current, theta = docs[running], current[running], theta[running]
            slot_topic, topic_slot = slot_topic[running], topic_slot[running]
            counts = counts[running]
            running = torch.ones_like(docs, dtype=torch.bool)
    gamma[docs[running]] = current[running]
    return gamma


def sufficient_statistics(block: TokenBlock, word_topic: torch.Tensor,
                          gamma: torch.Tensor) -> torch.Tensor:
    """Σ_d n_dw φ_dwk over a block's documents, with φ from their fitted γ.

    Parameters
    ----------
    block : TokenBlock
    word_topic : tensor of shape (n_topics, n_words), float64
        Shifted exp(E[log β]) of the batch's codewords.
    gamma : tensor of shape (n_docs, n_topics), float64
        The block's fitted γ.

    Returns
    -------
    tensor of shape (n_topics, n_words), float64
        Sums to the block's token count.
    """
    theta = shifted_exp(torch.digamma(gamma))  # exp(E log θ) up to a per-document factor
    slot_topic = word_topic.T[block.cols]
    norm = torch.bmm(slot_topic, theta.unsqueeze(2)).squeeze(2).clamp_(min=_TINY)
    weights = (block.counts / norm).unsqueeze(2) * theta.unsqueeze(1)  # (n_docs, n_slots, K)
    per_word = torch.zeros_like(word_topic.T).index_add_(
        0, block.cols.reshape(-1), weights.reshape(-1, theta.shape[1]))
    return per_word.T * word_topic


def fit_gamma(X: sp.csr_matrix, word_topic: torch.Tensor, alpha: float, gamma: torch.Tensor,
              tolerance: float, max_iterations: int, *,
              statistics: torch.Tensor | None = None) -> torch.Tensor:
    """The E-step over a whole batch, block by block (`token_blocks`).

    Parameters
    ----------
    X : sparse matrix of shape (n_docs, n_words)
        Counts over the batch's active codewords.
    word_topic : tensor of shape (n_topics, n_words), float64
        Shifted exp(E[log β]) of those codewords.
    alpha, tolerance, max_iterations
        As in `e_step`.
    gamma : tensor of shape (n_docs, n_topics), float64
        The starting γ.
    statistics : tensor of shape (n_topics, n_words), float64, optional
        When given (for an update), the sufficient statistics Σ_d n_dw φ_dwk are added to it.

    Returns
    -------
    gamma : tensor of shape (n_docs, n_topics), float64
    """
    fitted = torch.empty_like(gamma)
    for block in token_blocks(X, word_topic.shape[0], word_topic.device):
        block_gamma = e_step(block, word_topic, alpha, gamma[block.docs], tolerance,
                             max_iterations)
        fitted[block.docs] = block_gamma
        if statistics is not None:
            statistics += sufficient_statistics(block, word_topic, block_gamma)
    return fitted


def document_bound(rows: torch.Tensor, cols: torch.Tensor, counts: torch.Tensor,
                   elog_beta: torch.Tensor, gamma: torch.Tensor, alpha: float) -> torch.Tensor:
    """The evidence lower bound of each document, with φ at its optimum (nats).

    E_q[log p(w_d | θ_d, β)] + E_q[log p(θ_d | α)] - E_q[log q(θ_d | γ_d)], where the first term
    with the optimal φ is Σ_w n_dw log Σ_k exp(E[log θ_dk] + E[log β_kw]).

    Parameters
    ----------
    rows, cols : tensor of shape (nnz,), int64
        The document (sorted) and batch-codeword index of each non-zero count.
    counts : tensor of shape (nnz,), float64
        n_dw.
    elog_beta : tensor of shape (n_topics, n_words), float64
        E[log β] of the batch's codewords (not shifted).
    gamma : tensor of shape (n_docs, n_topics), float64
    alpha : float

    Returns
    -------
    tensor of shape (n_docs,), float64
    """
    elog_theta = dirichlet_expectation(gamma)
    n_docs, n_topics = gamma.shape
    token_log = torch.logsumexp(elog_theta[rows] + elog_beta.T[cols], dim=1)
    words = torch.zeros(n_docs, dtype=DTYPE, device=gamma.device).index_add_(
        0, rows, counts * token_log)
    theta_kl = (math.lgamma(n_topics * alpha) - n_topics * math.lgamma(alpha)
                + ((alpha - gamma) * elog_theta + torch.lgamma(gamma)).sum(1)
                - torch.lgamma(gamma.sum(1)))
    return words + theta_kl


def perplexity_of(lam: np.ndarray, X: sp.csr_matrix, alpha: float, *,
                  tolerance: float = 1e-3, max_iterations: int = 100) -> float:
    """Held-out perplexity of any λ (ours or scikit-learn's ``components_``) on documents X.

    exp(-Σ_d bound_d / Σ_d n_d), with γ fitted from ones (no random start) and the
    `document_bound` per document; the columns of X are λ's columns. The same estimator for every
    model makes comparisons fair.

    Parameters
    ----------
    lam : ndarray of shape (n_topics, n_codewords), float64
    X : sparse matrix of shape (n_docs, n_codewords)
    alpha : float

    Returns
    -------
    float
    """
    lam_t = torch.as_tensor(np.asarray(lam, dtype=np.float64))
    X = sp.csr_matrix(X, dtype=np.float64)
    elog_beta = dirichlet_expectation(lam_t)
    gamma0 = torch.ones(X.shape[0], lam_t.shape[0], dtype=DTYPE)
    gamma = fit_gamma(X, shifted_exp(elog_beta, dim=0), alpha, gamma0, tolerance,
                      max_iterations)
    rows, cols, counts = _coo_tensors(X, torch.device("cpu"))
    bound = document_bound(rows, cols, counts, elog_beta, gamma, alpha)
    return float(torch.exp(-bound.sum() / counts.sum()))


def _coo_tensors(X: sp.csr_matrix, device: torch.device
                 ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(rows, cols, counts) of a CSR matrix's stored entries, as tensors on `device`."""
    rows = np.repeat(np.arange(X.shape[0], dtype=np.int64), np.diff(X.indptr))
    return (torch.as_tensor(rows, device=device),
            torch.as_tensor(X.indices.astype(np.int64), device=device),
            torch.as_tensor(X.data, dtype=DTYPE, device=device))


def check_corpus(X: Any, vocabulary: Any, whom: str) -> tuple[sp.csr_matrix, np.ndarray]:
    """Validate a batch: CSR float64 counts >= 0 and one unique int64 codeword id per column.

    Raises
    ------
    BadCorpusError
        With the problem and the value.
    """
    try:
        X = sp.csr_matrix(X, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise BadCorpusError(f"{whom}: X is not a 2-D count matrix ({err})") from err
    vocabulary = np.asarray(vocabulary)
    if vocabulary.ndim != 1 or not np.issubdtype(vocabulary.dtype, np.integer):
        raise BadCorpusError(f"{whom}: vocabulary should be a 1-D array of int64 codeword ids, "
                             f"got dtype {vocabulary.dtype} and shape {vocabulary.shape}")
    if vocabulary.shape[0] != X.shape[1]:
        raise BadCorpusError(f"{whom}: X has {X.shape[1]} columns but vocabulary has "
                             f"{vocabulary.shape[0]} ids; give one codeword id per column")
    vocabulary = vocabulary.astype(np.int64)
    if np.unique(vocabulary).shape[0] != vocabulary.shape[0]:
        raise BadCorpusError(f"{whom}: vocabulary has repeated codeword ids; sum their columns")
    X.sum_duplicates()
    if X.nnz and (not np.all(np.isfinite(X.data)) or X.data.min() < 0):
        raise BadCorpusError(f"{whom}: X has a negative or non-finite count "
                             f"(min {X.data.min()!r}); counts should be >= 0")
    X.eliminate_zeros()
    return X, vocabulary


def resolve_device(name: str) -> torch.device:
    """The torch device of a `VBParams.device` value."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise ModelError("VBParams: device='cuda' but torch sees no CUDA device; "
                         "use device='auto' or 'cpu'")
    return torch.device(name)


