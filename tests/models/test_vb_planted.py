"""Does the nightly online VB model learn? A planted corpus streamed night by night as
`awh nightly` streams it, scored against the planted topics and against batch Gibbs LDA.

The corpus: K = 6 planted topics, each mostly on its own block of 30 codewords (Zipf-like
weights) plus a shared background of 20. The world grows as a deployment's does: four
activities on night 0 (the model is seeded with four topics, as with four key objects), a fifth
from night 1 and a sixth from night 2, each bringing its codewords; and from night 2 every
activity also emits the rarer third of its block, codewords the model has never seen. Each
document is one person's activity: 80 % its own topic, 20 % spread over the others present.

The stream is the nightly path itself: `pipeline.model.seed_model` on night 0 (collapsed Gibbs
with the seed priors, the low-pass filter, the default configuration), then every night a
snapshot written and read back and `OnlineLDA.nightly_update` (a topic added, the night learned
in mini-batches of 5, unused topics pruned). Batch Gibbs LDA (the paper's standard LDA: α = 0.5,
β = 0.03, K = 6) learns all the nights' documents at once. Both are scored by held-out
perplexity with document completion (`models.perplexity`) on documents of the last night's
world, each with its own α.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import io

import numpy as np
import pytest
import scipy.sparse as sp

from models.corpus import Corpus, low_pass
from models.gibbs import GibbsLDA
from models.perplexity import gibbs_topics, held_out_perplexity, vb_topics
from models.topics import match_topics
from models.vb import OnlineLDA
from pipeline.config import Config
from pipeline.model import seed_model

pytestmark = pytest.mark.usefixtures("one_torch_thread")

K, BLOCK, BACKGROUND, NIGHTS, DOCS = 6, 30, 20, 5, 40
V = K * BLOCK + BACKGROUND
IDS = (np.arange(V, dtype=np.int64) + 1) * 104_729  # stable int64 codeword ids
FIRST_NIGHT = dt.date(2027, 1, 4)


def planted_topics() -> np.ndarray:
    """(K, V): 95 % on the topic's block, Zipf-like, 5 % on the shared background."""
    beta = np.zeros((K, V))
    zipf = 1.0 / np.arange(1, BLOCK + 1) ** 0.8
    for k in range(K):
        beta[k, k * BLOCK:(k + 1) * BLOCK] = 0.95 * zipf / zipf.sum()
        beta[k, K * BLOCK:] = 0.05 / BACKGROUND
    return beta


def emitted(night: int) -> np.ndarray:
    """The codewords the world emits on a night: the rarer third of each block from night 2."""
    mask = np.ones(V, dtype=bool)
    if night < 2:
        for k in range(K):
            mask[k * BLOCK + 20:(k + 1) * BLOCK] = False
    return mask


def activities(night: int) -> list[int]:
    return list(range(4 + min(night, 2)))


def documents(beta: np.ndarray, night: int, n_docs: int, rng: np.random.Generator
              ) -> sp.csr_matrix:
    """n_docs documents of `night`'s world, as whole counts over the V codewords."""
    present = activities(night)
    emit = beta * emitted(night)
    emit /= emit.sum(1, keepdims=True)
    counts = np.zeros((n_docs, V), dtype=np.int64)
    for d in range(n_docs):
        theta = np.zeros(K)
        main = present[d % len(present)]
        others = [k for k in present if k != main]
        theta[main] = 0.8
        theta[others] = 0.2 * rng.dirichlet(np.ones(len(others)))
        per_topic = rng.multinomial(rng.integers(60, 100), theta)
        for k in np.flatnonzero(per_topic):
            counts[d] += rng.multinomial(per_topic[k], emit[k])
    return sp.csr_matrix(counts)


def night_corpus(X: sp.csr_matrix, night: int) -> Corpus:
    """A night's documents as the nightly stage reads them: only the codewords that occur."""
    used = np.flatnonzero(np.asarray(X.sum(0)).ravel() > 0)
    doc_ids = np.array([f"n{night}d{d:03d}" for d in range(X.shape[0])])
    return Corpus(matrix=X[:, used].tocsr(), doc_ids=doc_ids, codeword_ids=IDS[used])


@dataclasses.dataclass(frozen=True)
class Outcome:
    beta: np.ndarray
    vb: OnlineLDA
    gibbs: GibbsLDA
    held_out: sp.csr_matrix
    topics_per_night: list[int]


@pytest.fixture(scope="module")
def outcome(one_torch_thread: None) -> Outcome:
    rng = np.random.default_rng(7)
    beta = planted_topics()
    nights = [documents(beta, n, DOCS, rng) for n in range(NIGHTS)]
    held_out = documents(beta, NIGHTS, 200, rng)
    config = Config()  # the paper's defaults, as `awh init` writes them

    model = seed_model(config, night_corpus(nights[0], 0), len(activities(0)), FIRST_NIGHT)
    topics_per_night = [model.n_topics]
    for n in range(1, NIGHTS):
        snapshot = io.BytesIO()  # what `_save` writes and the next night's `_load` reads
        model.save(snapshot)
        snapshot.seek(0)
        model = OnlineLDA.load(snapshot, device=config.vb.device)
        corpus = night_corpus(nights[n], n)
        model.nightly_update(corpus.matrix, corpus.codeword_ids)
        topics_per_night.append(model.n_topics)

    train = sp.vstack(nights).tocsr()
    # The batch filter keeps every codeword here, so both models see the same vocabulary.
    assert low_pass(Corpus(train, np.arange(train.shape[0]).astype(str), IDS),
                    min_documents=config.models.low_pass_min_docs)[1].size == V
    gibbs = GibbsLDA(n_topics=K, alpha=config.models.alpha, beta=config.models.beta,
                     iterations=config.models.gibbs_iterations, seed=1).fit(train)
    return Outcome(beta, model, gibbs, held_out, topics_per_night)


def test_vb_recovers_the_planted_topics(outcome: Outcome) -> None:
    topic_word, _ = vb_topics(outcome.vb, IDS)
    match = match_topics(outcome.beta, topic_word)
    assert outcome.topics_per_night[0] == 4 and outcome.vb.n_topics >= K
    assert match.mean_similarity >= 0.9, match.similarities
    assert outcome.vb.n_pending == 0  # every planted codeword has passed the filter


def test_vb_perplexity_within_5_percent_of_batch_gibbs(outcome: Outcome) -> None:
    """1.015x with the defaults (56.8 against 55.9). With the paper's α = 0.005, η = 0.01 and
    new topics at the prior it was 1.23x: the rarer codewords the existing activities bring on
    night 2 went to that night's new topic (42 % of its mass); starting new topics with a share
    of the mean topic mass (``vb.new_topic_mass`` = 0.1, `OnlineLDA.add_topics`) takes it to
    1.06x, and batch LDA's α = 0.5 to 1.015x (η: 1.016x at 0.01)."""
    vb = held_out_perplexity(*vb_topics(outcome.vb, IDS), outcome.held_out)
    gibbs = held_out_perplexity(*gibbs_topics(outcome.gibbs), outcome.held_out)
    assert vb <= 1.05 * gibbs, (vb, gibbs)
