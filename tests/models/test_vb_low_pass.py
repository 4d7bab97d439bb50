"""Tests of the online low-pass filter of online VB LDA (`models.vb.low_pass`): codewords enter
once seen in f documents over all nights, are held back until then without losing their counts
or tokens, and the held-back state survives a snapshot."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest
import scipy.sparse as sp

from models.vb import OnlineLDA, VBParams
from models.vb.low_pass import PendingCodewords, split_columns
from models.vb.state import read_state

pytestmark = pytest.mark.usefixtures("one_torch_thread")

K, V = 3, 60
IDS = np.arange(V, dtype=np.int64) * 7 + 1000
RARE = np.int64(-42)  # a codeword id outside IDS


def topics(rng: np.random.Generator) -> np.ndarray:
    """K topics, each on its own block of IDS."""
    beta = np.full((K, V), 1e-3)
    for k in range(K):
        beta[k, k * (V // K):(k + 1) * (V // K)] = 1.0
    return beta / beta.sum(1, keepdims=True)


def night(rng: np.random.Generator, n_docs: int, rare_in: int, rare_topic: int = 1
          ) -> tuple[sp.csr_matrix, np.ndarray, np.ndarray]:
    """Documents of one dominant topic each, over IDS and RARE; RARE occurs (twice) in the
    first `rare_in` documents, which are of `rare_topic`. Returns counts, codeword ids and each
    document's topic."""
    beta = topics(rng)
    main = np.where(np.arange(n_docs) < rare_in, rare_topic, np.arange(n_docs) % K)
    counts = np.stack([rng.multinomial(200, beta[k]) for k in main])
    rare = np.zeros((n_docs, 1))
    rare[:rare_in] = 2
    return sp.csr_matrix(np.hstack([counts, rare])), np.append(IDS, RARE), main


def perfect_sampler(main: np.ndarray):
    """The topic-word counts a perfect sampler would give: each document's tokens to its topic."""
    def fit(passed: sp.csr_matrix) -> np.ndarray:
        return np.eye(K)[main].T @ passed.toarray()
    return fit


def seeded(rng: np.random.Generator, rare_in: int, min_documents: int = 5) -> OnlineLDA:
    X, vocab, main = night(rng, 30, rare_in)
    model = OnlineLDA(VBParams(device="cpu", n_topics=K, min_documents=min_documents, seed=3))
    return model.seed_night(X, vocab, perfect_sampler(main))


def test_codeword_in_fewer_than_f_documents_gets_no_column() -> None:
    rng = np.random.default_rng(0)
    model = seeded(rng, rare_in=4)
    assert RARE not in model.vocabulary_ and model.n_codewords == V
    pending = model.pending_
    assert pending.ids.tolist() == [RARE]
    assert pending.doc_freq.tolist() == [4] and pending.tokens.tolist() == [8.0]
    # Its tokens are held back, spread over the topics of the documents they were in.
    assert pending.statistics.shape == (K, 1)
    np.testing.assert_allclose(pending.statistics.sum(), 8.0)
    assert int(np.argmax(pending.statistics[:, 0])) == 1

    X, vocab, _ = night(rng, 30, rare_in=0)  # seen in no document tonight: still pending
    summary = model.nightly_update(X, vocab)
    assert RARE not in model.vocabulary_ and summary.n_pending == 1
    assert model.pending_.doc_freq.tolist() == [4]


def test_two_documents_then_three_enter_on_the_second_night() -> None:
    rng = np.random.default_rng(1)
    model = seeded(rng, rare_in=2)
    assert RARE not in model.vocabulary_
    X, vocab, _ = night(rng, 30, rare_in=3)
    summary = model.nightly_update(X, vocab)
    assert RARE in model.vocabulary_ and model.n_pending == 0
    assert summary.n_new_codewords == 1 and summary.n_pending == 0
    # The column started from the held-back tokens of night 1 too: it belongs to topic 1.
    column = int(np.flatnonzero(model.vocabulary_ == RARE)[0])
    rows = {int(t): r for r, t in enumerate(model.topic_ids_)}
    lam = model.lambda_[:, column]
    assert int(np.argmax(lam)) == rows[1] and lam[rows[1]] > 0.9 * lam.sum()


def test_a_codeword_in_f_documents_of_the_first_night_is_in_the_seed() -> None:
    rng = np.random.default_rng(2)
    seen = []
    X, vocab, main = night(rng, 30, rare_in=5)
    model = OnlineLDA(VBParams(device="cpu", n_topics=K, min_documents=5, seed=3))
    model.seed_night(X, vocab, lambda passed: seen.append(passed.shape)
                     or perfect_sampler(main)(passed))
    assert seen == [(30, V + 1)] and RARE in model.vocabulary_ and model.n_pending == 0


def test_without_a_filter_nothing_is_held_back() -> None:
    rng = np.random.default_rng(3)
    model = seeded(rng, rare_in=1, min_documents=1)
    assert RARE in model.vocabulary_ and model.n_pending == 0


def test_pending_counts_survive_a_snapshot_and_give_the_same_next_night(tmp_path) -> None:
    rng = np.random.default_rng(4)
    model = seeded(rng, rare_in=2)
    X, vocab, _ = night(rng, 30, rare_in=1)
    model.nightly_update(X, vocab)
    path = tmp_path / "state.npz"
    model.save(path)
    state = read_state(path)
    assert state["pending_ids"].tolist() == [RARE] and state["pending_doc_freq"].tolist() == [3]
    reloaded = OnlineLDA.load(path)
    assert reloaded.params.min_documents == 5
    for name in ("ids", "doc_freq", "tokens", "statistics"):
        np.testing.assert_array_equal(getattr(reloaded.pending_, name),
                                      getattr(model.pending_, name))
    X, vocab, _ = night(rng, 30, rare_in=2)  # 3 + 2: enters
    first, second = model.nightly_update(X, vocab), reloaded.nightly_update(X, vocab)
    assert first.n_new_codewords == second.n_new_codewords == 1
    np.testing.assert_array_equal(model.lambda_, reloaded.lambda_)
    np.testing.assert_array_equal(model.vocabulary_, reloaded.vocabulary_)
    again = io.BytesIO()
    reloaded.save(again)
    fresh = io.BytesIO()
    model.save(fresh)
    assert again.getvalue() == fresh.getvalue()  # deterministic to the byte


def test_proportions_use_only_the_codewords_the_model_holds() -> None:
    rng = np.random.default_rng(5)
    model = seeded(rng, rare_in=4)
    X, vocab, _ = night(rng, 10, rare_in=4)
    with_rare = model.transform(X, vocab)
    without = model.transform(X[:, :V], vocab[:V])
    np.testing.assert_array_equal(with_rare, without)
    assert model.n_pending == 1  # transform counts nothing into the filter


def test_a_state_of_the_first_format_loads_with_nothing_held_back(tmp_path) -> None:
    rng = np.random.default_rng(6)
    model = seeded(rng, rare_in=0, min_documents=1)
    state = model.state_dict() | {"lambda": model.lambda_}  # the first format saved λ itself
    meta = {key: value for key, value in state.items()
            if key not in ("vocabulary", "topic_ids", "usage")
            and not key.startswith(("pending_", "lambda"))}
    meta["format"] = "awh.models.vb/1"
    del meta["params"]["min_documents"]
    path = tmp_path / "old.npz"
    np.savez(path, meta=np.array(json.dumps(meta)), **{
        key: state[key] for key in ("lambda", "vocabulary", "topic_ids", "usage")})
    old = OnlineLDA.load(path)
    assert old.params.min_documents == 1 and old.n_pending == 0
    np.testing.assert_array_equal(old.lambda_, model.lambda_)


def test_pending_codewords_stay_sorted_and_take_removes() -> None:
    pending = PendingCodewords.empty(2)
    pending.count(np.array([30, 10]), np.array([1, 2]), np.array([3.0, 4.0]))
    pending.count(np.array([20, 10]), np.array([1, 1]), np.array([1.0, 1.0]))
    assert pending.ids.tolist() == [10, 20, 30] and pending.doc_freq.tolist() == [3, 1, 1]
    pending.add_statistics(np.array([30]), np.array([[1.0], [2.0]]))
    taken = pending.take(np.array([30, 99]))
    np.testing.assert_array_equal(taken, [[1.0, 0.0], [2.0, 0.0]])
    assert pending.ids.tolist() == [10, 20] and pending.statistics.shape == (2, 2)


def test_split_columns_partitions_the_counts() -> None:
    X = sp.csr_matrix(np.array([[1.0, 0.0, 2.0], [0.0, 0.0, 0.0], [3.0, 4.0, 0.0]]))
    keep, rest = split_columns(X, np.array([True, False, False]))
    np.testing.assert_array_equal((keep + rest).toarray(), X.toarray())
    np.testing.assert_array_equal(keep.toarray()[:, 1:], 0)
    np.testing.assert_array_equal(rest.toarray()[:, 0], 0)


def test_codewords_held_back_too_long_are_forgotten_and_the_rest_kept() -> None:
    model = OnlineLDA(VBParams(n_topics=2, batch_size=5, device="cpu", seed=1, min_documents=3,
                               pending_nights=4))
    common = np.arange(10, dtype=np.int64)
    rng = np.random.default_rng(7)
    model.partial_fit(sp.csr_matrix(rng.poisson(2.0, (6, 10)).astype(float) + 1), common)

    def night(extra: list[int]) -> object:
        X = np.hstack([rng.poisson(2.0, (6, 10)) + 1.0, np.zeros((6, len(extra)))])
        X[0, 10:] = 1.0  # each extra codeword in one document: held back
        return model.nightly_update(sp.csr_matrix(X),
                                    np.concatenate([common, np.array(extra, np.int64)]))

    night([100, 101])                       # night 1: both held back (one document, f = 3)
    for extra in ([], [], [101]):           # nights 2-4: 101 seen again on night 4, 100 not
        assert night(extra).n_forgotten == 0
    assert model.pending_.ids.tolist() == [100, 101]
    summary = night([])                     # night 5: 100 unseen for 4 nights
    assert summary.n_forgotten == 1 and model.n_nights_ == 5
    pending = model.pending_
    assert pending.ids.tolist() == [101] and pending.last_night.tolist() == [4]
    assert pending.doc_freq.tolist() == [2] and pending.tokens.tolist() == [2.0]
