"""Tests of the online VB E-step (`models.vb.estep`, `models.vb.layout`): per-document stopping
as scikit-learn's loop, sufficient statistics against a dense reference, results independent of
how documents are grouped into working sets, empty documents."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import torch
from scipy.special import psi

from models.vb import OnlineLDA, VBParams
from models.vb import layout as vb_layout
from models.vb.estep import fit_gamma
from models.vb.numerics import active_columns, shifted_exp

pytestmark = pytest.mark.usefixtures("one_torch_thread")

K, V = 5, 60


@pytest.fixture(scope="module")
def batch() -> tuple[sp.csr_matrix, np.ndarray, np.ndarray]:
    """Counts (with an empty document), exp(E[log β]) shifted per codeword, and γ starts."""
    rng = np.random.default_rng(7)
    lam = rng.gamma(1.0, 20.0, (K, V)) + 0.01
    elog_beta = psi(lam) - psi(lam.sum(1, keepdims=True))
    word_topic = np.exp(elog_beta - elog_beta.max(0, keepdims=True))
    counts = rng.poisson(rng.gamma(0.3, 1.0, (90, V)))
    counts[17] = 0
    gamma0 = rng.gamma(100.0, 0.01, (90, K))
    return sp.csr_matrix(counts.astype(np.float64)), word_topic, gamma0


def reference_gamma(X: sp.csr_matrix, word_topic: np.ndarray, alpha: float, gamma0: np.ndarray,
                    tolerance: float, max_iterations: int) -> np.ndarray:
    """scikit-learn's per-document loop (`_update_doc_distribution`), without its 1e-16 guard."""
    fitted = gamma0.copy()
    for d in range(X.shape[0]):
        ids, cnts = X.indices[X.indptr[d]:X.indptr[d + 1]], X.data[X.indptr[d]:X.indptr[d + 1]]
        beta_d = word_topic[:, ids]
        gamma = gamma0[d].copy()
        theta = np.exp(psi(gamma))
        for _ in range(max_iterations):
            last = gamma
            gamma = alpha + theta * ((cnts / (theta @ beta_d)) @ beta_d.T)
            theta = np.exp(psi(gamma))
            if np.abs(gamma - last).mean() < tolerance:
                break
        fitted[d] = gamma
    return fitted


@pytest.mark.parametrize(("max_iterations", "alpha"), [(100, 0.1), (4, 0.1), (100, 1e-3)])
def test_each_document_stops_as_in_sklearn_loop(
        batch: tuple[sp.csr_matrix, np.ndarray, np.ndarray], max_iterations: int,
        alpha: float) -> None:
    """α = 1e-3 takes the shifted, floored θ of `e_step` (exp(ψ(α)) ≈ e^-1000 underflows)."""
    X, word_topic, gamma0 = batch
    fitted = fit_gamma(X, torch.as_tensor(word_topic), alpha, torch.as_tensor(gamma0), 1e-3,
                       max_iterations)
    expected = reference_gamma(X, word_topic, alpha, gamma0, 1e-3, max_iterations)
    assert np.isfinite(fitted.numpy()).all()
    np.testing.assert_allclose(fitted.numpy(), expected, rtol=1e-9)
    np.testing.assert_allclose(fitted[17].numpy(), alpha)  # no tokens: γ = α


@pytest.mark.parametrize("alpha", [0.1, 1e-3])
def test_statistics_match_a_dense_reference(
        batch: tuple[sp.csr_matrix, np.ndarray, np.ndarray], alpha: float) -> None:
    X, word_topic, gamma0 = batch
    statistics = torch.zeros(K, V, dtype=torch.float64)
    fitted = fit_gamma(X, torch.as_tensor(word_topic), alpha, torch.as_tensor(gamma0), 1e-3,
                       100, statistics=statistics).numpy()
    log_theta = psi(fitted)
    theta = np.exp(log_theta - log_theta.max(1, keepdims=True))  # a per-document factor cancels
    dense = X.toarray()
    expected = word_topic * (theta.T @ (dense / (theta @ word_topic)))  # Σ_d n_dw φ_dwk
    np.testing.assert_allclose(statistics.numpy(), expected, rtol=1e-10, atol=1e-12)
    assert statistics.sum().item() == pytest.approx(dense.sum(), rel=1e-12)


@pytest.mark.parametrize("budget", [1, 1 << 15, 1 << 43])
def test_working_set_size_does_not_change_the_result(
        monkeypatch: pytest.MonkeyPatch, budget: int,
        batch: tuple[sp.csr_matrix, np.ndarray, np.ndarray]) -> None:
    """One document at a time, a few, or all at once: the same γ and the same model."""
    X, word_topic, gamma0 = batch
    vocabulary = np.arange(V, dtype=np.int64)
    params = VBParams(alpha=0.1, n_topics=K, batch_size=45, device="cpu", seed=5)
    before = fit_gamma(X, shifted_exp(torch.as_tensor(np.log(word_topic)), dim=0), 0.1,
                       torch.as_tensor(gamma0), 1e-3, 100)
    model = OnlineLDA(params).partial_fit(X, vocabulary)
    monkeypatch.setitem(vb_layout.WORKING_BYTES, "cpu", budget)
    after = fit_gamma(X, shifted_exp(torch.as_tensor(np.log(word_topic)), dim=0), 0.1,
                      torch.as_tensor(gamma0), 1e-3, 100)
    np.testing.assert_allclose(after.numpy(), before.numpy(), rtol=1e-12)
    again = OnlineLDA(params).partial_fit(X, vocabulary)
    np.testing.assert_allclose(again.lambda_, model.lambda_, rtol=1e-12)
    np.testing.assert_allclose(again.transform(X, vocabulary), model.transform(X, vocabulary),
                               rtol=1e-12)


def test_token_blocks_cover_every_document_once(
        monkeypatch: pytest.MonkeyPatch,
        batch: tuple[sp.csr_matrix, np.ndarray, np.ndarray]) -> None:
    X = batch[0]
    monkeypatch.setitem(vb_layout.BLOCK_ELEMENTS, "cpu", 2000)
    blocks = vb_layout.token_blocks(X, K, torch.device("cpu"))
    assert len(blocks) > 1
    docs = np.concatenate([block.docs.numpy() for block in blocks])
    np.testing.assert_array_equal(np.sort(docs), np.arange(X.shape[0]))
    for block in blocks:
        rows = X[block.docs.numpy()]
        assert block.counts.sum().item() == rows.sum()
        np.testing.assert_array_equal(block.lengths, np.diff(rows.indptr))
        assert np.all(np.diff(block.lengths) >= 0)  # shortest first


def test_active_columns_equal_column_indexing() -> None:
    rng = np.random.default_rng(3)
    dense = rng.poisson(0.2, (40, 30)) * (rng.random(30) < 0.6)  # some columns never used
    X = sp.csr_matrix(dense.astype(np.float64))
    X_active, active = active_columns(X)
    np.testing.assert_array_equal(active, np.unique(X.indices))
    np.testing.assert_array_equal(X_active.toarray(), dense[:, active])
    assert X_active.has_sorted_indices


@pytest.mark.parametrize("alpha", [0.1, 1e-3])
def test_float32_e_step_agrees_with_float64(
        batch: tuple[sp.csr_matrix, np.ndarray, np.ndarray], alpha: float) -> None:
    """α = 1e-3 takes the shifted path with float32's floor. A document may stop an iteration
    apart where its mean change is within rounding of the tolerance: γ then differs by less
    than that change."""
    X, word_topic, gamma0 = batch
    results = {}
    for dtype in (torch.float64, torch.float32):
        statistics = torch.zeros(K, V, dtype=torch.float64)
        gamma = fit_gamma(X, torch.as_tensor(word_topic, dtype=dtype), alpha,
                          torch.as_tensor(gamma0), 1e-3, 100, statistics=statistics)
        assert gamma.dtype == dtype and torch.isfinite(gamma).all()
        results[dtype] = gamma.double().numpy(), statistics.numpy()
    (gamma64, statistics64), (gamma32, statistics32) = results.values()
    np.testing.assert_allclose(gamma32, gamma64, rtol=1e-4, atol=K * 1e-3)
    np.testing.assert_allclose(statistics32, statistics64, rtol=1e-3, atol=1e-3)
    assert statistics32.sum() == pytest.approx(X.sum(), rel=1e-6)
