"""The mathematics of online VB LDA (Hoffman, Blei & Bach 2010): pure functions on tensors.

`models.vb.OnlineLDA` and the E-step (`models.vb.estep`) are built of these; they are kept apart
so that each can be read, tested and timed on its own. Notation and numerics are explained in
`models.vb`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import scipy.sparse as sp
import torch

from models.errors import BadCorpusError, ModelError

DTYPE = torch.float64
DEVICES = ("auto", "cpu", "cuda")
E_STEP_DTYPES = {"float64": torch.float64, "float32": torch.float32}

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


def elog_beta_columns(gathered: torch.Tensor, row_sums: torch.Tensor) -> torch.Tensor:
    """E[log β] at some of λ's columns: ψ(λ_kw) - ψ(Σ_w λ_kw), shape of ``gathered``.

    Parameters
    ----------
    gathered : tensor of shape (n_topics, n), float64
        λ at the columns (`models.vb.lazy_lambda.LazyLambda.columns`).
    row_sums : tensor of shape (n_topics,), float64
        Σ_w λ_kw over every column, which normalises each one.
    """
    return torch.digamma(gathered) - torch.digamma(row_sums)[:, None]


def shifted_exp(log_values: torch.Tensor, dim: int = -1) -> torch.Tensor:
    """exp(x - max(x)) along `dim`: values in (0, 1], the largest of each slice exactly 1.

    Used for exp(E[log θ]) (per document, over topics) and exp(E[log β]) (per codeword, over
    topics); the shift cancels in φ's normalisation.
    """
    return torch.exp(log_values - log_values.amax(dim, keepdim=True))


def learning_rate(t: int, tau0: float, kappa: float) -> float:
    """ρ_t = (τ0 + t)^-κ, the weight of the t-th mini-batch (t = 1, 2, ...)."""
    return float((tau0 + t) ** -kappa)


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


def _coo_tensors(X: sp.csr_matrix, device: torch.device
                 ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(rows, cols, counts) of a CSR matrix's stored entries, as tensors on `device`."""
    rows = np.repeat(np.arange(X.shape[0], dtype=np.int64), np.diff(X.indptr))
    return (torch.as_tensor(rows, device=device),
            torch.as_tensor(X.indices.astype(np.int64), device=device),
            torch.as_tensor(X.data, dtype=DTYPE, device=device))


def active_columns(X: sp.csr_matrix) -> tuple[sp.csr_matrix, np.ndarray]:
    """X on the columns that hold a stored count, and those columns (sorted).

    Equal to ``X[:, active]`` with ``active = np.unique(X.indices)``, without scipy's general
    column indexing (several times slower on a mini-batch).
    """
    present = np.bincount(X.indices, minlength=X.shape[1]) > 0
    new_index = np.cumsum(present) - 1  # of each active column, among the active ones
    active = np.flatnonzero(present)
    return sp.csr_matrix((X.data, new_index[X.indices], X.indptr),
                         shape=(X.shape[0], active.shape[0])), active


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


