"""Topics as distributions over codewords: matching two topic sets, and sampling from known ones.

*Matching* answers the paper's Experiment 2 question: are the topics learned from clips the same
as those learned from concatenated clips (or online VB's the same as Gibbs's)? Each topic is a row
of codeword weights; two sets are compared by the cosine similarity of every pair, and the
Hungarian algorithm (``scipy.optimize.linear_sum_assignment``) pairs them one-to-one so that the
total similarity is largest. Both matrices must be over the same vocabulary: align them first
with :func:`models.corpus.align_columns` (e.g. over the union of the two vocabularies).

*Sampling* runs LDA's generative process forwards from topics we choose, so tests and benchmarks
know the right answer: each document has one dominant topic, which is its label.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

from models.corpus import InvalidParameterError, LengthMismatchError

__all__ = ["SyntheticCorpus", "TopicMatch", "cosine_similarities", "match_topics",
           "sample_corpus"]


# eq=False: it holds arrays, which == compares element-wise.
@dataclass(frozen=True, eq=False)
class TopicMatch:
    """A one-to-one pairing of two topic sets.

    Parameters
    ----------
    pairs : ndarray of shape (n_pairs, 2), intp
        ``(i, j)``: topic i of the first set is matched with topic j of the second;
        n_pairs = min(K1, K2), sorted by i.
    similarities : ndarray of shape (n_pairs,), float64
        The cosine similarity of each pair.
    mean_similarity : float
        The mean of ``similarities`` (the paper's 0.90 for LDA clip vs concat topics).
    matrix : ndarray of shape (K1, K2), float64
        Every pair's cosine similarity (the paper's Fig. 13 similarity matrix).
    """

    pairs: NDArray[np.intp]
    similarities: NDArray[np.float64]
    mean_similarity: float
    matrix: NDArray[np.float64]


def cosine_similarities(first: NDArray, second: NDArray) -> NDArray[np.float64]:
    """The cosine similarity of every row of ``first`` with every row of ``second``.

    Parameters
    ----------
    first : ndarray of shape (K1, n_codewords)
    second : ndarray of shape (K2, n_codewords)

    Returns
    -------
    ndarray of shape (K1, K2), float64
        In [-1, 1]; a row of zeros has similarity 0 with everything.
    """
    a = np.asarray(first, dtype=np.float64)
    b = np.asarray(second, dtype=np.float64)
    if a.ndim != 2 or b.ndim != 2:
        raise InvalidParameterError("topics", (a.shape, b.shape), "two 2-D topic-codeword arrays")
    if a.shape[1] != b.shape[1]:
        raise LengthMismatchError("the second topics' codewords", b.shape[1],
                                  "the first topics' codewords", a.shape[1])

    def unit_rows(m: NDArray[np.float64]) -> NDArray[np.float64]:
        norms = np.linalg.norm(m, axis=1, keepdims=True)
        return np.divide(m, norms, out=np.zeros_like(m), where=norms > 0)

    return unit_rows(a) @ unit_rows(b).T


def match_topics(first: NDArray, second: NDArray) -> TopicMatch:
    """Pair two topic sets one-to-one, maximising the total cosine similarity (Hungarian).

    Parameters
    ----------
    first : ndarray of shape (K1, n_codewords)
        Topic-codeword weights (distributions, or LSA's signed weights).
    second : ndarray of shape (K2, n_codewords)
        Over the same codewords, in the same order.

    Returns
    -------
    TopicMatch
    """
    matrix = cosine_similarities(first, second)
    rows, cols = linear_sum_assignment(matrix, maximize=True)
    similarities = matrix[rows, cols]
    return TopicMatch(
        pairs=np.column_stack([rows, cols]).astype(np.intp),
        similarities=similarities,
        mean_similarity=float(similarities.mean()) if similarities.size else float("nan"),
        matrix=matrix,
    )


# eq=False: it holds arrays, which == compares element-wise.
@dataclass(frozen=True, eq=False)
class SyntheticCorpus:
    """A corpus sampled from known topics.

    Parameters
    ----------
    matrix : scipy.sparse.csr_matrix of shape (n_documents, n_codewords), int64
    labels : ndarray of shape (n_documents,), int64
        The dominant topic of each document.
    topic_word : ndarray of shape (n_topics, n_codewords), float64
        The true topics; rows sum to 1.
    doc_topic : ndarray of shape (n_documents, n_topics), float64
        The true topic proportions; rows sum to 1.
    """

    matrix: sp.csr_matrix
    labels: NDArray[np.int64]
    topic_word: NDArray[np.float64]
    doc_topic: NDArray[np.float64]


def sample_corpus(
    *,
    n_topics: int,
    n_codewords: int,
    n_documents: int,
    tokens: tuple[int, int] = (50, 200),
    word_concentration: float = 0.05,
    dominance: float = 0.8,
    topics: NDArray | None = None,
    seed: int = 0,
) -> SyntheticCorpus:
    """Sample a corpus by LDA's generative process, each document with one dominant topic.

    Topics are drawn from a symmetric Dirichlet(``word_concentration``) over the codewords (small
    values give sparse, well-separated topics). Labels are assigned round-robin and shuffled, so
    every topic has ``n_documents // n_topics`` or one more documents. A document's proportions
    put ``dominance`` on its label and spread the rest by a Dirichlet(1) over the other topics;
    its length is uniform in ``tokens``; each token draws a topic from the proportions and then a
    codeword from that topic.

    Parameters
    ----------
    n_topics, n_codewords, n_documents : int
    tokens : (int, int), default (50, 200)
        Inclusive bounds of a document's length, in codeword occurrences.
    word_concentration : float, default 0.05
    dominance : float, default 0.8
        The dominant topic's share of a document, in (0, 1]; lower makes a harder corpus.
    topics : ndarray of shape (n_topics, n_codewords), optional
        Known topics to sample from (rows sum to 1), e.g. those of another sampled corpus;
        by default drawn as above.
    seed : int, default 0

    Returns
    -------
    SyntheticCorpus
    """
    if n_topics < 1 or n_codewords < 1 or n_documents < 1:
        raise InvalidParameterError("sizes", (n_topics, n_codewords, n_documents),
                                    "n_topics, n_codewords and n_documents >= 1")
    if not 0 < dominance <= 1:
        raise InvalidParameterError("dominance", dominance, "a share in (0, 1]")
    low, high = tokens
    if not 1 <= low <= high:
        raise InvalidParameterError("tokens", tokens, "(low, high) with 1 <= low <= high")
    rng = np.random.default_rng(seed)
    if topics is None:
        topic_word = rng.dirichlet(np.full(n_codewords, word_concentration), size=n_topics)
    else:
        topic_word = np.asarray(topics, dtype=np.float64)
        if topic_word.shape != (n_topics, n_codewords):
            expected = f"shape (n_topics, n_codewords) = {(n_topics, n_codewords)}"
            raise InvalidParameterError("topics", topic_word.shape, expected)
    labels = rng.permutation(np.arange(n_documents) % n_topics).astype(np.int64)

    doc_topic = np.zeros((n_documents, n_topics))
    doc_topic[np.arange(n_documents), labels] = dominance
    if n_topics > 1:
        rest = rng.dirichlet(np.ones(n_topics - 1), size=n_documents) * (1 - dominance)
        others = np.ones((n_documents, n_topics), dtype=bool)
        others[np.arange(n_documents), labels] = False
        doc_topic[others] = rest.ravel()
    else:
        doc_topic[:, 0] = 1.0

    # The counts of a document are a mixture of multinomials: split its length among the topics
    # (multinomial on the proportions), then each topic's share among its codewords.
    lengths = rng.integers(low, high + 1, size=n_documents)
    counts = np.zeros((n_documents, n_codewords), dtype=np.int64)
    for d in range(n_documents):
        per_topic = rng.multinomial(lengths[d], doc_topic[d])
        for k in np.flatnonzero(per_topic):
            counts[d] += rng.multinomial(per_topic[k], topic_word[k])
    return SyntheticCorpus(
        matrix=sp.csr_matrix(counts), labels=labels, topic_word=topic_word, doc_topic=doc_topic
    )
