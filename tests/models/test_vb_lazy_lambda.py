"""λ kept as c · A + b: the direct update's λ, with only a mini-batch's columns touched."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import torch

from models.vb import OnlineLDA
from models.vb.lazy_lambda import FOLD_BELOW, LazyLambda
from models.vb.params import VBParams

ETA = 0.03


def _direct(lam: np.ndarray, steps: list[tuple[float, np.ndarray, np.ndarray, float]]
            ) -> np.ndarray:
    """The update as the paper writes it, on the whole array."""
    lam = lam.copy()
    for rho, columns, values, weight in steps:
        lam = (1 - rho) * lam + rho * ETA
        lam[:, columns] += weight * values
    return lam


def test_decay_and_additions_give_the_direct_update() -> None:
    rng = np.random.default_rng(0)
    start = rng.gamma(100, 0.01, (4, 50))
    steps = [((10 + t) ** -0.7, rng.choice(50, 7, replace=False), rng.gamma(1, 1, (4, 7)),
              float(rng.uniform(1, 20))) for t in range(1, 200)]
    lazy = LazyLambda(torch.as_tensor(start.copy()))
    for rho, columns, values, weight in steps:
        lazy.decay(rho, ETA)
        lazy.add(torch.as_tensor(columns), torch.as_tensor(values), weight)
    expected = _direct(start, steps)
    np.testing.assert_allclose(lazy.dense().numpy(), expected, rtol=1e-11)
    np.testing.assert_allclose(lazy.row_sums().numpy(), expected.sum(1), rtol=1e-11)
    np.testing.assert_allclose(lazy.columns(np.array([3, -1]), ETA).numpy(),
                               np.stack([expected[:, 3], np.full(4, ETA)], axis=1), rtol=1e-11)


def test_a_vanishing_scale_is_folded_into_the_array() -> None:
    start = np.random.default_rng(1).gamma(100, 0.01, (3, 20))
    lazy = LazyLambda(torch.as_tensor(start.copy()))
    steps = [(0.5, np.array([t % 20]), np.ones((3, 1)), 1.0) for t in range(600)]
    for rho, columns, values, weight in steps:
        lazy.decay(rho, ETA)
        assert lazy.scale >= FOLD_BELOW
        lazy.add(torch.as_tensor(columns), torch.as_tensor(values), weight)
    assert lazy.scale > FOLD_BELOW  # 0.5^600 would underflow far below it
    np.testing.assert_allclose(lazy.dense().numpy(), _direct(start, steps), rtol=1e-11)


def test_growing_columns_and_rows_keep_lambda() -> None:
    lazy = LazyLambda(torch.ones(2, 3, dtype=torch.float64))
    lazy.decay(0.25, ETA)
    lazy.append_columns(torch.full((2, 1), 0.5, dtype=torch.float64))
    lazy.append_rows(torch.full((1, 4), 0.2, dtype=torch.float64))
    lazy.keep_rows(torch.tensor([True, False, True]))
    expected = np.array([[0.7575] * 3 + [0.5], [0.2] * 4])
    np.testing.assert_allclose(lazy.dense().numpy(), expected, rtol=1e-14)
    lazy.keep_columns(torch.tensor([False, True, True, True]))
    np.testing.assert_allclose(lazy.row_sums().numpy(), expected[:, 1:].sum(1), rtol=1e-14)


def test_a_mini_batch_leaves_the_other_columns_bytes_alone() -> None:
    rng = np.random.default_rng(2)
    vocabulary = np.arange(100, dtype=np.int64)
    model = OnlineLDA(VBParams(n_topics=5, batch_size=10, device="cpu", seed=3))
    model.partial_fit(sp.csr_matrix(rng.poisson(0.5, (20, 100)).astype(float)), vocabulary)
    before = model.state_dict()
    X = np.zeros((10, 100))
    X[:, :8] = rng.poisson(2.0, (10, 8))
    model.partial_fit(sp.csr_matrix(X), vocabulary)
    after = model.state_dict()
    touched = np.flatnonzero(X.sum(0))
    untouched = np.setdiff1d(np.arange(100), touched)
    # The decay is the scale's alone: A's other columns keep their bytes...
    np.testing.assert_array_equal(after["lambda"][:, untouched], before["lambda"][:, untouched])
    assert not np.array_equal(after["lambda"][:, touched], before["lambda"][:, touched])
    assert after["lambda_scale"] < before["lambda_scale"]
    # ...while λ itself decayed towards η there, as the update says.
    rho = (model.params.tau0 + model.n_updates_) ** -model.params.kappa
    lam_before = before["lambda_scale"] * before["lambda"] + before["lambda_offset"]
    np.testing.assert_allclose(model.lambda_[:, untouched],
                               (1 - rho) * lam_before[:, untouched] + rho * model.params.eta,
                               rtol=1e-12)


def _nights(retire_below: float) -> tuple[OnlineLDA, list]:
    """40 nights: the first brings codewords 0-99, every later one only 0-49."""
    rng = np.random.default_rng(4)
    # No topics added or pruned: a new topic's mass is spread over the codebook, whose width
    # retiring changes.
    model = OnlineLDA(VBParams(n_topics=3, batch_size=5, device="cpu", seed=5, tau0=1.0,
                               topics_added_per_night=0, prune_threshold=0.0,
                               retire_below=retire_below))
    model.partial_fit(sp.csr_matrix(rng.poisson(1.0, (20, 100)).astype(float)),
                      np.arange(100, dtype=np.int64))
    summaries = []
    for _ in range(40):
        X = rng.poisson(1.0, (20, 50)).astype(float)
        summaries.append(model.nightly_update(sp.csr_matrix(X), np.arange(50, dtype=np.int64)))
    return model, summaries


def test_codewords_that_faded_to_the_prior_are_retired_and_come_back_as_new() -> None:
    kept, _ = _nights(0.0)
    model, summaries = _nights(0.01)
    assert kept.n_codewords == 100
    # Codewords 50-99 faded back to η and left; 0-49, in every night, stayed.
    assert sorted(model.vocabulary_.tolist()) == list(range(50))
    assert sum(s.n_retired for s in summaries) == 50
    mass = (kept.lambda_ - kept.params.eta).sum(0)
    assert mass[50:].max() < 0.01 <= mass[:50].min()
    # Nothing else moved: the same topics, to the rounding of the retired mass.
    column = {int(c): k for k, c in enumerate(kept.vocabulary_)}
    order = [column[int(c)] for c in model.vocabulary_]
    np.testing.assert_allclose(model.lambda_, kept.lambda_[:, order], rtol=1e-3)
    # A retired codeword that comes back is a new one, at the prior plus its night's tokens.
    X = sp.csr_matrix(np.ones((5, 1)))
    back = model.nightly_update(X, np.array([77], dtype=np.int64))
    assert back.n_new_codewords == 1 and 77 in model.vocabulary_.tolist()
