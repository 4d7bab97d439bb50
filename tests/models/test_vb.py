"""Tests of online VB LDA (`models.vb`): correctness against known topics and scikit-learn, the
growing codebook, topics added and pruned, exact save/load, parameter validation."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.sparse as sp
import torch
from scipy.optimize import linear_sum_assignment
from scipy.special import psi
from sklearn.decomposition import LatentDirichletAllocation

from models import vb
from models.errors import BadCorpusError, ModelError, NotFittedError
from models.vb import OnlineLDA, VBParams, VBParamsError, perplexity_of
from models.vb import layout as vb_layout
from models.vb.state import STATE_FORMAT, BadStateError

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def matched_cosine(true: np.ndarray, estimated: np.ndarray) -> tuple[float, np.ndarray]:
    """Mean cosine similarity of rows after Hungarian matching, and the matched estimated row of
    each true row."""
    a = true / np.linalg.norm(true, axis=1, keepdims=True)
    b = estimated / np.linalg.norm(estimated, axis=1, keepdims=True)
    similarity = a @ b.T
    rows, cols = linear_sum_assignment(-similarity)
    match = np.empty(true.shape[0], dtype=np.int64)
    match[rows] = cols
    return float(similarity[rows, cols].mean()), match


def known_topics(n_topics: int, n_words: int, rng: np.random.Generator) -> np.ndarray:
    """Topics, each with most mass on its own block of codewords and a little everywhere."""
    beta = np.full((n_topics, n_words), 0.02 / n_words)
    block = n_words // n_topics
    for k in range(n_topics):
        beta[k, k * block:(k + 1) * block] += rng.dirichlet(np.ones(block)) * 0.98
    return beta / beta.sum(1, keepdims=True)


def sample_corpus(beta: np.ndarray, n_docs: int, doc_length: int, alpha: float,
                  rng: np.random.Generator) -> tuple[sp.csr_matrix, np.ndarray]:
    """Documents from LDA's generative process; returns counts and each document's main topic."""
    theta = rng.dirichlet(np.full(beta.shape[0], alpha), n_docs)
    counts = np.stack([rng.multinomial(doc_length, theta[d] @ beta) for d in range(n_docs)])
    return sp.csr_matrix(counts.astype(np.float64)), theta.argmax(1)


K, V = 6, 180
VOCAB = np.arange(1000, 1000 + V, dtype=np.int64) * 7919  # arbitrary int64 codeword ids


@pytest.fixture(scope="module")
def corpus() -> tuple[np.ndarray, sp.csr_matrix, sp.csr_matrix]:
    rng = np.random.default_rng(42)
    beta = known_topics(K, V, rng)
    train, _ = sample_corpus(beta, 1200, 80, 0.3, rng)
    test, _ = sample_corpus(beta, 300, 80, 0.3, rng)
    return beta, train, test


def cpu_params(**changes: object) -> VBParams:
    return dataclasses.replace(VBParams(device="cpu"), **changes)


# -- correctness ----------------------------------------------------------------------------

@pytest.mark.parametrize("e_step_dtype", ["float64", "float32"])
def test_recovers_known_topics(corpus: tuple[np.ndarray, sp.csr_matrix, sp.csr_matrix],
                               e_step_dtype: str) -> None:
    beta, train, _ = corpus
    model = OnlineLDA(cpu_params(alpha=0.3, eta=0.01, n_topics=K, batch_size=64,
                                 total_docs=train.shape[0], seed=3, e_step_dtype=e_step_dtype))
    for _ in range(3):
        model.partial_fit(train, VOCAB)
    similarity, _ = matched_cosine(beta, model.topic_word())
    assert similarity >= 0.9


@pytest.mark.parametrize("e_step_dtype", ["float64", "float32"])
def test_perplexity_within_5_percent_of_sklearn(
        corpus: tuple[np.ndarray, sp.csr_matrix, sp.csr_matrix], e_step_dtype: str) -> None:
    """Held-out perplexity matches scikit-learn's online LDA on the same stream.

    Fair comparison: the same training documents in the same order, the same mini-batches
    (batch_size), priors (α = doc_topic_prior, η = topic_word_prior), learning-rate schedule
    (κ = learning_decay, τ0 = learning_offset, t counted from 1 in both) and D (our total_docs =
    their total_samples = the training set size), the same E-step tolerance and iteration cap,
    K topics, three passes each, and the *same* initial λ (one Gamma(100, 1/100) draw, given to
    scikit-learn through its ``components_``): online LDA's local optimum depends mostly on that
    draw, and with different draws either library can land in a worse one. Only the E-step's
    random γ starts differ. Both models are scored by the same estimator, `perplexity_of` (γ
    fitted from ones, per-token evidence bound of the held-out documents).
    """
    _, train, test = corpus
    alpha, eta, batch = 0.3, 0.01, 64
    initial = np.random.default_rng(11).gamma(100.0, 0.01, (K, V))
    ours = OnlineLDA(cpu_params(alpha=alpha, eta=eta, n_topics=K, batch_size=batch,
                                total_docs=train.shape[0], seed=11, e_step_dtype=e_step_dtype))
    ours.seed_from_counts(initial - eta, VOCAB, n_docs=0)  # λ = counts + η = initial
    theirs = LatentDirichletAllocation(
        n_components=K, doc_topic_prior=alpha, topic_word_prior=eta, learning_method="online",
        learning_decay=0.7, learning_offset=10.0, batch_size=batch,
        total_samples=train.shape[0], mean_change_tol=1e-3, max_doc_update_iter=100,
        random_state=11)
    theirs._init_latent_vars(V)  # what its first partial_fit does, then our initial λ
    theirs.n_features_in_ = V
    theirs.components_ = initial.copy()
    theirs.exp_dirichlet_component_ = np.exp(psi(initial) - psi(initial.sum(1, keepdims=True)))
    np.testing.assert_array_equal(ours.lambda_, initial)
    for _ in range(3):
        ours.partial_fit(train, VOCAB)
        theirs.partial_fit(train)
    ours_perplexity = perplexity_of(ours.lambda_, test, alpha)
    theirs_perplexity = perplexity_of(theirs.components_, test, alpha)
    # Our own estimator runs our E-step's dtype; perplexity_of runs float64.
    rel = 1e-9 if e_step_dtype == "float64" else 1e-4
    assert ours.perplexity(test, VOCAB) == pytest.approx(ours_perplexity, rel=rel)
    assert abs(ours_perplexity - theirs_perplexity) <= 0.05 * theirs_perplexity


def test_e_step_matches_sklearn_given_the_same_lambda(
        corpus: tuple[np.ndarray, sp.csr_matrix, sp.csr_matrix]) -> None:
    _, train, test = corpus
    model = OnlineLDA(cpu_params(alpha=0.3, n_topics=K, batch_size=100, seed=0))
    model.partial_fit(train[:300], VOCAB)
    theirs = LatentDirichletAllocation(n_components=K, doc_topic_prior=0.3,
                                       topic_word_prior=0.01, learning_method="online",
                                       random_state=0).partial_fit(train[:10])
    theirs.components_ = model.lambda_
    lam = model.lambda_
    elog = psi(lam) - psi(lam.sum(1, keepdims=True))
    theirs.exp_dirichlet_component_ = np.exp(elog)
    np.testing.assert_allclose(model.transform(test, VOCAB), theirs.transform(test),
                               rtol=1e-6, atol=1e-9)


def test_blocking_of_documents_does_not_change_the_result(
        monkeypatch: pytest.MonkeyPatch,
        corpus: tuple[np.ndarray, sp.csr_matrix, sp.csr_matrix]) -> None:
    _, train, test = corpus
    model = OnlineLDA(cpu_params(alpha=0.3, n_topics=K, batch_size=100, seed=0))
    model.partial_fit(train[:200], VOCAB)
    blocked = model.transform(test[:60], VOCAB)
    monkeypatch.setitem(vb_layout.BLOCK_ELEMENTS, "cpu", 1)  # one document per block
    assert len(vb.token_blocks(test[:60], K, torch.device("cpu"))) == 60
    np.testing.assert_allclose(model.transform(test[:60], VOCAB), blocked, rtol=1e-12)


@pytest.mark.parametrize("e_step_dtype", ["float64", "float32"])
def test_codeword_first_seen_on_day_3_goes_to_its_topic(e_step_dtype: str) -> None:
    """A codeword absent on days 1-2 and drawn only from topic 2 on day 3 ends up in topic 2.

    Its column starts at η = 0.01 in every topic, where exp(E[log β]) ≈ e^-100: unshifted,
    float32 and a 1e-16 guard would lose it."""
    rng = np.random.default_rng(5)
    beta = known_topics(4, 80, rng)
    vocab = np.arange(80, dtype=np.int64) + 10**12
    new_id, source = np.int64(-7), 2
    model = OnlineLDA(cpu_params(batch_size=5, seed=1, e_step_dtype=e_step_dtype))
    model.seed_from_counts(beta * 2000, vocab, n_docs=100)  # a Gibbs seed that knows the topics
    for _ in range(2):  # days 1-2: the old codebook only
        day, _ = sample_corpus(beta, 40, 60, 0.1, rng)
        model.partial_fit(day, vocab)
    # Day 3: topic 2 also emits the new codeword (10 % of its tokens).
    day3_beta = np.hstack([beta, np.zeros((4, 1))])
    day3_beta[source] = np.append(beta[source] * 0.9, 0.1)
    day, _ = sample_corpus(day3_beta, 40, 60, 0.1, rng)
    assert day[:, -1].sum() > 0
    model.partial_fit(day, np.append(vocab, new_id))
    column = int(np.flatnonzero(model.vocabulary_ == new_id)[0])
    assert column == 80  # appended
    lam = model.lambda_[:, column]
    assert int(np.argmax(lam)) == source
    assert lam[source] > 0.9 * lam.sum()
    assert model.topic_word()[source, column] > 0.02


# -- the growing codebook -------------------------------------------------------------------

def test_columns_in_any_order_and_unseen_ids_appended_at_eta(
        corpus: tuple[np.ndarray, sp.csr_matrix, sp.csr_matrix]) -> None:
    _, train, _ = corpus
    params = cpu_params(alpha=0.3, batch_size=50, seed=2)
    start = np.random.default_rng(1).gamma(100.0, 0.01, (K, V))
    order = np.random.default_rng(0).permutation(V)
    first = OnlineLDA(params).seed_from_counts(start, VOCAB, n_docs=10)
    first.partial_fit(train[:200], VOCAB)
    second = OnlineLDA(params).seed_from_counts(start[:, order], VOCAB[order], n_docs=10)
    second.partial_fit(train[:200][:, order], VOCAB[order])
    lookup = np.argsort(second.vocabulary_)
    reorder = lookup[np.searchsorted(second.vocabulary_[lookup], first.vocabulary_)]
    np.testing.assert_allclose(second.lambda_[:, reorder], first.lambda_, rtol=1e-9)

    # A batch with one unseen id with tokens and one without: only the first is appended.
    X = sp.csr_matrix(np.array([[3.0, 0.0, 2.0]]))
    before = first.lambda_
    first.partial_fit(X, np.array([VOCAB[0], 123, 456]))
    assert first.n_codewords == V + 1 and first.vocabulary_[-1] == 456
    assert 456 in first.vocabulary_ and 123 not in first.vocabulary_
    assert first.lambda_.shape == (K, V + 1) and before.shape == (K, V)


def test_transform_and_perplexity_do_not_change_the_model() -> None:
    model = OnlineLDA(cpu_params(n_topics=3, seed=0))
    X = sp.csr_matrix(np.array([[1.0, 2.0], [0.0, 4.0]]))
    model.partial_fit(X, np.array([1, 2]))
    state, lam = model.state_dict(), model.lambda_
    unseen = sp.csr_matrix(np.array([[1.0, 5.0]]))
    proportions = model.transform(unseen, np.array([2, 99]))
    assert proportions.shape == (1, 3)
    np.testing.assert_allclose(proportions.sum(1), 1.0)
    assert np.isfinite(model.perplexity(unseen, np.array([2, 99])))
    assert model.n_codewords == 2
    np.testing.assert_array_equal(model.lambda_, lam)
    for key in ("lambda", "lambda_row_sums", "lambda_scale", "lambda_offset"):
        np.testing.assert_array_equal(model.state_dict()[key], state[key])


def test_one_call_equals_successive_mini_batches(
        corpus: tuple[np.ndarray, sp.csr_matrix, sp.csr_matrix]) -> None:
    _, train, _ = corpus
    params = cpu_params(alpha=0.3, n_topics=K, batch_size=5, seed=4)
    whole = OnlineLDA(params).partial_fit(train[:40], VOCAB)
    pieces = OnlineLDA(params)
    for start in range(0, 40, 5):
        pieces.partial_fit(train[start:start + 5], VOCAB)
    np.testing.assert_array_equal(whole.lambda_, pieces.lambda_)
    assert whole.n_updates_ == pieces.n_updates_ == 8
    again = OnlineLDA(params).partial_fit(train[:40], VOCAB)
    np.testing.assert_array_equal(whole.lambda_, again.lambda_)  # deterministic for a seed


# -- topics added and pruned ----------------------------------------------------------------

def test_add_and_prune_keep_stable_topic_ids(
        corpus: tuple[np.ndarray, sp.csr_matrix, sp.csr_matrix]) -> None:
    beta, train, _ = corpus
    model = OnlineLDA(cpu_params(alpha=0.1, batch_size=20, prune_threshold=0.05, seed=0))
    model.seed_from_counts(beta * 500, VOCAB, n_docs=200)
    np.testing.assert_array_equal(model.topic_ids_, np.arange(K))
    added = model.add_topics(2)
    np.testing.assert_array_equal(added, [K, K + 1])
    # η plus new_topic_mass of a seeded topic's 500 tokens, spread over the V codewords.
    level = model.params.eta + model.params.new_topic_mass * 500 / V
    np.testing.assert_allclose(model.lambda_[K:], level, rtol=0.05)
    model.partial_fit(train[:200], VOCAB)
    share = model.usage_ / model.usage_.sum()
    assert share[K:].max() < 0.05 < share[:K].min()  # the prior topics got (nearly) nothing
    removed = model.prune()
    np.testing.assert_array_equal(removed, [K, K + 1])
    np.testing.assert_array_equal(model.topic_ids_, np.arange(K))
    assert model.lambda_.shape[0] == K and model.usage_.sum() == 0
    assert model.prune().size == 0  # nothing seen since the last prune
    assert model.add_topics(1).tolist() == [K + 2]  # ids are never reused


def test_nightly_update_and_prune_never_below_one_topic(
        corpus: tuple[np.ndarray, sp.csr_matrix, sp.csr_matrix]) -> None:
    beta, train, _ = corpus
    model = OnlineLDA(cpu_params(alpha=0.1, batch_size=20, prune_threshold=0.05, seed=0))
    model.seed_from_counts(beta * 500, VOCAB, n_docs=200)
    summary = model.nightly_update(train[:100], VOCAB)
    assert summary.added.tolist() == [K] and summary.removed.tolist() == [K]
    assert summary.n_docs == 100 and summary.n_new_codewords == 0
    assert model.n_topics == K

    greedy = OnlineLDA(cpu_params(alpha=0.1, batch_size=20, prune_threshold=0.99, seed=0))
    greedy.seed_from_counts(beta * 500, VOCAB, n_docs=200)
    greedy.partial_fit(train[:100], VOCAB)
    assert greedy.prune().size == K - 1 and greedy.n_topics == 1


# -- state ----------------------------------------------------------------------------------

@pytest.mark.parametrize("e_step_dtype", ["float64", "float32"])
def test_save_and_load_give_the_same_next_update(
        tmp_path, corpus: tuple[np.ndarray, sp.csr_matrix, sp.csr_matrix],
        e_step_dtype: str) -> None:
    _, train, _ = corpus
    model = OnlineLDA(cpu_params(alpha=0.3, n_topics=K, batch_size=7, seed=9,
                                 e_step_dtype=e_step_dtype))
    model.partial_fit(train[:50], VOCAB)
    model.add_topics(1)
    path = tmp_path / "vb.npz"
    model.save(path)
    reloaded = OnlineLDA.load(path)
    assert reloaded.params == model.params
    np.testing.assert_array_equal(reloaded.topic_ids_, model.topic_ids_)
    new_vocab = np.append(VOCAB, 77)
    batch = sp.hstack([train[50:64], sp.csr_matrix(np.ones((14, 1)))]).tocsr()
    model.partial_fit(batch, new_vocab)
    reloaded.partial_fit(batch, new_vocab)
    assert torch.equal(torch.as_tensor(model.lambda_), torch.as_tensor(reloaded.lambda_))
    np.testing.assert_array_equal(model.usage_, reloaded.usage_)
    assert model.n_updates_ == reloaded.n_updates_ and model.n_docs_seen_ == reloaded.n_docs_seen_

    with np.load(path, allow_pickle=False) as archive:  # plain: numpy alone reads it
        assert set(archive.files) == {"meta", "lambda", "lambda_row_sums", "vocabulary",
                                      "topic_ids", "usage", "pending_ids", "pending_doc_freq",
                                      "pending_tokens", "pending_statistics",
                                      "pending_last_night"}
        assert archive["vocabulary"].dtype == np.int64
        assert STATE_FORMAT in str(archive["meta"])


def test_load_rejects_a_file_that_is_not_a_state(tmp_path) -> None:
    path = tmp_path / "other.npz"
    np.savez(path, x=np.zeros(3))
    with pytest.raises(BadStateError, match="missing"):
        OnlineLDA.load(path)
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(BadStateError, match="not a readable"):
        OnlineLDA.load(tmp_path / "junk.npz")


# -- validation -----------------------------------------------------------------------------

@pytest.mark.parametrize(("field", "value", "bound"), [
    ("alpha", 0.0, "> 0"), ("eta", -1.0, "> 0"), ("kappa", 0.5, "(0.5, 1]"),
    ("kappa", 1.2, "(0.5, 1]"), ("tau0", -1.0, ">= 0"), ("batch_size", 0, ">= 1"),
    ("gamma_tolerance", 0.0, "> 0"), ("max_e_steps", 0, ">= 1"),
    ("e_step_dtype", "float16", "one of"),
    ("prune_threshold", 1.0, "[0, 1)"), ("topics_added_per_night", -1, ">= 0"),
    ("n_topics", 0, ">= 1"), ("total_docs", 0, ">= 1"), ("seed", 1.5, ">= 0"),
    ("device", "tpu", "one of"),
])
def test_params_validation_names_value_and_bound(field: str, value: object, bound: str) -> None:
    with pytest.raises(VBParamsError) as info:
        VBParams(**{field: value})
    assert f"{field}={value!r}" in str(info.value) and bound in str(info.value)
    assert isinstance(info.value, ModelError)


def test_bad_corpus_and_not_fitted_errors() -> None:
    model = OnlineLDA(cpu_params())
    X = sp.csr_matrix(np.array([[1.0, 2.0]]))
    with pytest.raises(NotFittedError):
        model.transform(X, np.array([1, 2]))
    with pytest.raises(NotFittedError):
        model.add_topics(1)
    with pytest.raises(BadCorpusError, match="2 columns but vocabulary has 3"):
        model.partial_fit(X, np.array([1, 2, 3]))
    with pytest.raises(BadCorpusError, match="repeated"):
        model.partial_fit(X, np.array([4, 4]))
    with pytest.raises(BadCorpusError, match="int64"):
        model.partial_fit(X, np.array(["a", "b"]))
    with pytest.raises(BadCorpusError, match="negative"):
        model.partial_fit(sp.csr_matrix(np.array([[1.0, -2.0]])), np.array([1, 2]))
    assert not model.is_fitted


# -- devices --------------------------------------------------------------------------------

@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device")
def test_cuda_matches_cpu(corpus: tuple[np.ndarray, sp.csr_matrix, sp.csr_matrix]) -> None:
    _, train, test = corpus
    params = cpu_params(alpha=0.3, n_topics=K, batch_size=64, seed=1)
    on_cpu = OnlineLDA(params).partial_fit(train[:512], VOCAB)
    on_cuda = OnlineLDA(dataclasses.replace(params, device="cuda")).partial_fit(train[:512], VOCAB)
    assert on_cuda.device.type == "cuda"
    np.testing.assert_allclose(on_cuda.lambda_, on_cpu.lambda_, rtol=1e-6)
    np.testing.assert_allclose(on_cuda.transform(test, VOCAB), on_cpu.transform(test, VOCAB),
                               rtol=1e-6, atol=1e-9)
