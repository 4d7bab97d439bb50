"""Tests of how online VB LDA starts a topic it adds (`OnlineLDA.add_topics`,
``VBParams.new_topic_mass``): at η plus a share of a typical topic's mass spread evenly, so that
the new codewords an existing activity brings stay with that activity's topic, while a new
activity's documents still go to the new topic."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.sparse as sp

from models.vb import OnlineLDA, VBParams, VBParamsError

pytestmark = pytest.mark.usefixtures("one_torch_thread")

K, BLOCK, FRESH = 3, 20, 10
KNOWN = np.arange(1, K * BLOCK + 1, dtype=np.int64)  # each seeded topic's own block
BROUGHT = np.arange(1001, 1001 + FRESH, dtype=np.int64)  # new codewords of activity 0
NEW_ACTIVITY = np.arange(2001, 2001 + BLOCK, dtype=np.int64)  # a new activity's codewords
IDS = np.concatenate([KNOWN, BROUGHT, NEW_ACTIVITY])


def seeded(**changes: object) -> OnlineLDA:
    """K topics seeded on their own blocks, 200 tokens a codeword."""
    params = dataclasses.replace(VBParams(device="cpu", alpha=0.5, eta=0.03, seed=0), **changes)
    counts = np.zeros((K, K * BLOCK))
    for k in range(K):
        counts[k, k * BLOCK:(k + 1) * BLOCK] = 200.0
    return OnlineLDA(params).seed_from_counts(counts, KNOWN, n_docs=30)


def night(rng: np.random.Generator, n_docs: int) -> sp.csr_matrix:
    """Documents over IDS: every other one of activity 0 (85 tokens on its block, 15 on the
    codewords it brings tonight), the others of a new activity (100 tokens on its block)."""
    counts = np.zeros((n_docs, IDS.size))
    brought, new = slice(K * BLOCK, K * BLOCK + FRESH), slice(K * BLOCK + FRESH, None)
    for d in range(n_docs):
        if d % 2 == 0:
            counts[d, :BLOCK] = rng.multinomial(85, np.full(BLOCK, 1.0 / BLOCK))
            counts[d, brought] = rng.multinomial(15, np.full(FRESH, 1.0 / FRESH))
        else:
            counts[d, new] = rng.multinomial(100, np.full(BLOCK, 1.0 / BLOCK))
    return sp.csr_matrix(counts)


def learned_share(model: OnlineLDA, codewords: np.ndarray, topic_id: int) -> float:
    """The share of the tokens learned on `codewords` (λ - η) that topic `topic_id` holds."""
    column = {c: i for i, c in enumerate(model.vocabulary_.tolist())}
    learned = model.lambda_[:, [column[c] for c in codewords.tolist()]] - model.params.eta
    return float(learned[model.topic_ids_.tolist().index(topic_id)].sum() / learned.sum())


def test_a_new_topic_starts_at_eta_plus_a_share_of_the_mean_mass() -> None:
    model = seeded(new_topic_mass=0.25)
    mass = 200.0 * BLOCK  # Σ_w (λ_kw - η) of every seeded topic
    model.add_topics(2)
    np.testing.assert_allclose(model.lambda_[K:], 0.03 + 0.25 * mass / KNOWN.size, rtol=0.05)
    at_prior = seeded(new_topic_mass=0.0)
    at_prior.add_topics(1)
    np.testing.assert_allclose(at_prior.lambda_[K:], 0.03, rtol=0.05)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_new_codewords_of_an_existing_activity_stay_with_its_topic(seed: int) -> None:
    """At the prior, the new topic has the smallest Σ_w λ_kw and takes the first tokens of every
    new codeword; with a share of the mean mass it takes only the new activity's."""
    shares = {}
    for mass in (0.0, 0.1):
        model = seeded(new_topic_mass=mass, seed=seed)
        [new] = model.add_topics(1).tolist()
        model.partial_fit(night(np.random.default_rng(seed), 40), IDS)
        shares[mass] = (learned_share(model, BROUGHT, 0), learned_share(model, BROUGHT, new),
                        learned_share(model, NEW_ACTIVITY, new))
    brought_own, brought_new, new_activity = shares[0.1]
    assert brought_own > 0.9 and brought_new < 0.1, shares
    assert new_activity > 0.95, shares
    assert shares[0.0][1] > 0.9, shares  # the old rule: the new topic took them


def test_a_state_saved_before_the_rule_goes_on_at_the_prior() -> None:
    model = seeded()
    state = model.state_dict()
    del state["params"]["new_topic_mass"]
    assert OnlineLDA.from_state_dict(state).params.new_topic_mass == 0.0
    assert (OnlineLDA.from_state_dict(model.state_dict()).params.new_topic_mass
            == model.params.new_topic_mass > 0)


@pytest.mark.parametrize("value", [-0.1, float("inf"), float("nan")])
def test_new_topic_mass_is_validated(value: float) -> None:
    with pytest.raises(VBParamsError, match="new_topic_mass"):
        VBParams(new_topic_mass=value)
