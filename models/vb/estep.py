"""The E-step of online VB LDA (Hoffman, Blei & Bach 2010, Algorithm 2): γ and φ of documents.

`models.vb.OnlineLDA` calls `fit_gamma`, and `perplexity_of` scores any λ with it; notation and
numerics are explained in `models.vb`, the layout of documents in `models.vb.layout`.

Per document d and iteration, with θ_d = exp(E[log θ_d]) and β_w = exp(E[log β_w]) (K-vectors):

    normaliser_dw = θ_d · β_w                          at each of the document's codewords w
    γ_d = α + θ_d ⊙ Σ_w (n_dw / normaliser_dw) β_w

The two sums are batched products over the documents of a working set; φ_dwk = θ_dk β_kw /
normaliser_dw is never formed. Each document stops on its own, when the mean absolute change of
its γ falls under the tolerance or after the iteration cap, exactly as in scikit-learn's
per-document loop; the sufficient statistics Σ_d n_dw φ_dwk use the φ of its final γ, in one pass
over the block after the iterations.
"""

from __future__ import annotations

import warnings

import numpy as np
import scipy.sparse as sp
import torch

from models.vb.layout import (
    WORKING_BYTES,
    TokenBlock,
    WorkingSet,
    slot_table,
    token_blocks,
)
from models.vb.numerics import (
    DTYPE,
    _coo_tensors,
    dirichlet_expectation,
    document_bound,
    shifted_exp,
)

# The floor of log θ_dk (shifted as in `e_step`) in each E-step dtype: far above the dtype's
# smallest normal number (e^-708, e^-87), so that n_dw / normaliser stays finite, and far below
# its precision (e^-36, e^-16), so that the floor changes nothing that can be seen.
LOG_THETA_FLOOR = {torch.float64: -600.0, torch.float32: -60.0}

# torch warns once per process that CSR tensors are in beta; the statistics use only their
# stable part (construction and a CSR x dense product). Take the warning here, where it says
# nothing.
with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    torch.sparse_csr_tensor(torch.zeros(2, dtype=torch.int32), torch.zeros(0, dtype=torch.int32),
                            torch.zeros(0, dtype=DTYPE), size=(1, 1), check_invariants=False)


def theta_of(gamma: torch.Tensor, shift: torch.Tensor | None, *,
             out: torch.Tensor | None = None) -> torch.Tensor:
    """exp(E[log θ]) up to a per-document factor, which cancels in φ.

    exp(ψ(γ)) when `shift` is None, else exp(max(ψ(γ) - shift, floor)) with `shift`
    one value per document, broadcasting against `gamma`, and floor ``LOG_THETA_FLOOR`` of
    `gamma`'s dtype (see `e_step` for which and why).
    `out` may be a tensor of `gamma`'s shape, and is returned.
    """
    log_theta = torch.digamma(gamma, out=out)
    if shift is not None:
        log_theta.sub_(shift).clamp_min_(LOG_THETA_FLOOR[gamma.dtype])
    return log_theta.exp_()


def e_step(block: TokenBlock, word_topic: torch.Tensor, alpha: float, gamma: torch.Tensor,
           tolerance: float, max_iterations: int, *, with_statistics: bool = False
           ) -> tuple[torch.Tensor, torch.Tensor | None]:
    """Fit γ for every document of a block, each until its own mean change is under `tolerance`.

    Iterates γ_d = α + exp(E[log θ_d]) ⊙ Σ_w n_dw exp(E[log β_w]) / Σ_k (...) (Hoffman et al.,
    Algorithm 2). A document whose mean_k |Δγ_dk| falls under `tolerance` keeps that γ and
    stops; one that has not stopped after `max_iterations` iterations keeps its last γ. The
    result does not depend on how the documents are grouped into working sets.

    Parameters
    ----------
    block : TokenBlock
        The documents' codewords and counts.
    word_topic : tensor of shape (n_topics, n_words), float64 or float32
        exp(E[log β]) of the batch's codewords, shifted per codeword (`shifted_exp`); its dtype
        is the E-step's (the block's counts have it too).
    alpha : float
        α.
    gamma : tensor of shape (n_docs, n_topics), `word_topic`'s dtype
        The starting γ of the block's documents (not modified).
    tolerance : float
        Stop a document when mean_k |γ_dk - γ'_dk| < tolerance.
    max_iterations : int
        The most iterations per document.
    with_statistics : bool
        Also return the sufficient statistics Σ_d n_dw φ_dwk, with φ from the fitted γ.

    Returns
    -------
    gamma : tensor of shape (n_docs, n_topics), `word_topic`'s dtype
    statistics : tensor of shape (n_topics, n_words), `word_topic`'s dtype, or None
        Sums to the block's token count.
    """
    n_topics, dtype = word_topic.shape[0], word_topic.dtype
    n_docs = block.cols.shape[0]
    device = word_topic.device
    table = slot_table(word_topic)  # (n_words + 1, K)
    # exp(E log θ_dk) = exp(ψ(γ_dk) - ψ(Σ_k γ_dk)) up to a per-document factor, which cancels
    # in φ, so θ is exp(ψ(γ_dk)). As γ_dk >= α, that is at least exp(ψ(α)); where ψ(α) is at
    # least the dtype's LOG_THETA_FLOOR (α >= ~0.0017 in float64, ~0.017 in float32) every
    # normaliser is then at least e^floor (each codeword's largest exp(E log β) is 1), and
    # n_dw / normaliser stays finite. A smaller α could underflow θ: then the factor is
    # exp(-ψ(α + N_d / K)) (after one update Σ_k γ_dk = Kα + N_d, so the largest γ_dk is at
    # least that mean and its θ at least 1), and log θ is floored. The random start gets its
    # own shift.
    shift = None
    if float(torch.digamma(torch.tensor(alpha, dtype=DTYPE))) < LOG_THETA_FLOOR[dtype]:
        shift = torch.digamma(block.counts.sum(1, keepdim=True) / n_topics + alpha).unsqueeze(1)
    typical = max(int(np.ceil(block.lengths.mean())), 1)
    capacity = WORKING_BYTES.get(device.type, WORKING_BYTES["cuda"]) // word_topic.element_size()
    capacity = min(n_docs, max(1, capacity // (n_topics * typical)))
    rows = WorkingSet(block, table, shift, gamma, capacity, max_iterations)
    fitted = torch.empty_like(gamma)
    alpha_t = torch.tensor(alpha, dtype=dtype, device=device)
    limit = tolerance * n_topics  # mean_k |Δγ_dk| < tolerance, as a sum
    while True:
        rows.rebuild()
        if not rows.n:
            break
        # Locals until the next rebuild: each attribute lookup costs as much as a small
        # tensor operation.
        slot_topic, topic_slot, counts, row_shift = (rows.slot_topic, rows.topic_slot,
                                                     rows.counts, rows.shift)
        buffer, steps, theta = rows.buffer, rows.steps, rows.theta
        sums = torch.empty_like(theta)
        due = False
        while not due:
            for gamma in steps:
                # n_dw / normaliser at every slot, then the update.
                norm = torch.bmm(theta, topic_slot, out=buffer)
                ratio = torch.div(counts, norm, out=norm)
                torch.addcmul(alpha_t, torch.bmm(ratio, slot_topic, out=sums), theta, out=gamma)
                theta_of(gamma, row_shift, out=theta)
            rows.t += len(steps)
            due = rows.check(limit, fitted)
    if not with_statistics:
        return fitted, None
    theta = theta_of(fitted, None if shift is None else shift.squeeze(1))  # as iterated
    return fitted, _statistics(block, word_topic, theta, rows.slot_ratios(theta))


def _statistics(block: TokenBlock, word_topic: torch.Tensor, theta: torch.Tensor,
                ratios: torch.Tensor) -> torch.Tensor:
    """Σ_d n_dw φ_dwk = β_kw Σ_d θ_dk n_dw / normaliser_dw: shape (n_topics, n_words).

    `theta` (n_docs, n_topics) comes from the fitted γ, and `ratios` (n_docs, n_slots) holds
    n_dw / normaliser_dw with that θ at every slot. The sum over documents is the transposed
    sparse (codewords x documents) product with θ.
    """
    by_word = torch.sparse_csr_tensor(block.word_ptr, block.word_docs,
                                      ratios.view(-1)[block.word_slots],
                                      size=(word_topic.shape[1], theta.shape[0]),
                                      check_invariants=False)
    return (by_word @ theta).T.mul_(word_topic)


def fit_gamma(X: sp.csr_matrix, word_topic: torch.Tensor, alpha: float, gamma: torch.Tensor,
              tolerance: float, max_iterations: int, *,
              statistics: torch.Tensor | None = None) -> torch.Tensor:
    """The E-step over a whole batch, block by block (`token_blocks`).

    Parameters
    ----------
    X : sparse matrix of shape (n_docs, n_words)
        Counts over the batch's active codewords.
    word_topic : tensor of shape (n_topics, n_words), float64 or float32
        Shifted exp(E[log β]) of those codewords; its dtype is the E-step's.
    alpha, tolerance, max_iterations
        As in `e_step`.
    gamma : tensor of shape (n_docs, n_topics)
        The starting γ (in any float dtype).
    statistics : tensor of shape (n_topics, n_words), float64, optional
        When given (for an update), the sufficient statistics Σ_d n_dw φ_dwk are added to it.

    Returns
    -------
    gamma : tensor of shape (n_docs, n_topics), `word_topic`'s dtype
    """
    gamma = gamma.to(word_topic.dtype)
    fitted = torch.empty_like(gamma)
    for block in token_blocks(X, word_topic.shape[0], word_topic.device,
                              dtype=word_topic.dtype):
        block_gamma, block_statistics = e_step(
            block, word_topic, alpha, gamma[block.docs], tolerance, max_iterations,
            with_statistics=statistics is not None)
        fitted[block.docs] = block_gamma
        if statistics is not None and block_statistics is not None:
            statistics += block_statistics
    return fitted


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
