"""LDA by collapsed Gibbs sampling, through a well-kept sampler (DESIGN §9).

Two back-ends sit behind one interface (n_topics, alpha, beta, iterations, seed):

- ``"tomotopy"``: ``tomotopy.LDAModel`` (C++, SIMD). Its hyperparameter optimisation is turned
  off (``optim_interval = 0``) so that α stays the prior we set, and it samples with one worker:
  tomotopy warns that results may differ under a fixed seed when ``workers != 1``.
- ``"lda"``: ``lda.LDA`` (Cython), the reference implementation of Griffiths & Steyvers.

Both return the counts of the final sample; the estimates are then computed here, the same way
for both: the posterior means of Griffiths & Steyvers (2004) (β is called η by both libraries):

    φ_kw = (n_kw + β) / (n_k + V β),    θ_dk = (n_dk + α) / (n_d + K α)

The default back-end is tomotopy. In the side-by-side benchmark (``benchmarks/models.py``: 500
documents, 3,000 codewords, about 550k tokens, 11 topics, 100 sweeps, timed end to end with the
set-up, on a shared 2-core machine) tomotopy on one worker sampled 23M tokens/s against 5.9M for
``lda`` (3.9x; 2.6x to 3.9x over several runs, 3.5x at 400 sweeps), and each gave identical
counts when run again with the same seed; both reached a V-measure near 1 on that corpus. The
two do not give the same sample as each other (different random streams), only equally good
ones. Does tomotopy need one worker to repeat? With several, its COPY_MERGE scheme gave a
different sample on every run under the same seed; PARTITION (what its DEFAULT picked here)
repeated, but tomotopy promises nothing (it warns), so it is given one worker.

``lda`` also configures the root logger on first use (``logging.basicConfig``), which a library
should not do: see ``_LDA_LOGGER`` below.

Documents without a single codeword (after the low-pass filter, say) are not sampled: their
proportions are the prior mean, 1/K for every topic, and their counts are zero. Codewords that
occur nowhere are left out of the sampler too and get the prior β in φ.
"""

from __future__ import annotations

import logging
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from models.corpus import InvalidParameterError, check_matrix

__all__ = ["BACKENDS", "GibbsLDA", "GibbsParams", "GibbsSample", "estimates", "sample_lda",
           "sample_tomotopy"]

# `lda.LDA.__init__` calls `logging.basicConfig(level=INFO)` when its logger has exactly one
# NullHandler, which would make every later INFO record of the application print. A second
# NullHandler on its logger turns that off; WARNING keeps its per-iteration log lines quiet.
_LDA_LOGGER = logging.getLogger("lda")
_LDA_LOGGER.addHandler(logging.NullHandler())
_LDA_LOGGER.setLevel(logging.WARNING)


@dataclass(frozen=True)
class GibbsParams:
    """The hyperparameters of collapsed Gibbs LDA.

    Parameters
    ----------
    n_topics : int
        K.
    alpha : float, default 0.5
        The symmetric Dirichlet prior of the document-topic proportions (per topic).
    beta : float, default 0.03
        The symmetric Dirichlet prior of the topic-codeword distributions (η in the libraries).
    iterations : int, default 1000
        Gibbs sweeps over every token.
    seed : int, default 0
        In [0, 2**32).
    """

    n_topics: int
    alpha: float = 0.5
    beta: float = 0.03
    iterations: int = 1000
    seed: int = 0

    def __post_init__(self) -> None:
        if self.n_topics < 1:
            raise InvalidParameterError("n_topics", self.n_topics, "an integer >= 1")
        for name in ("alpha", "beta"):
            value = getattr(self, name)
            if not value > 0:
                raise InvalidParameterError(name, value, "a number > 0")
        if self.iterations < 1:
            raise InvalidParameterError("iterations", self.iterations, "an integer >= 1")
        # Both libraries seed a 32-bit generator.
        if not 0 <= self.seed < 2**32:
            raise InvalidParameterError("seed", self.seed, "an integer in [0, 2**32)")


# eq=False: it holds arrays, which == compares element-wise.
@dataclass(frozen=True, eq=False)
class GibbsSample:
    """The counts of the final Gibbs sample.

    Parameters
    ----------
    topic_word : ndarray of shape (n_topics, n_codewords), int64
        n_kw: tokens of codeword w assigned topic k (what online VB is seeded with).
    doc_topic : ndarray of shape (n_documents, n_topics), int64
        n_dk: tokens of document d assigned topic k.
    """

    topic_word: NDArray[np.int64]
    doc_topic: NDArray[np.int64]


Sampler = Callable[[sp.csr_matrix, GibbsParams], GibbsSample]
"""A back-end: integer counts (no empty row or column) and parameters in, final counts out."""


def sample_tomotopy(counts: sp.csr_matrix, params: GibbsParams, *, workers: int = 1
                    ) -> GibbsSample:
    """Collapsed Gibbs sampling with ``tomotopy.LDAModel``.

    Parameters
    ----------
    counts : scipy.sparse.csr_matrix of shape (n_documents, n_codewords), integer
        Every row and every column has at least one token.
    params : GibbsParams
    workers : int, default 1
        Sampling threads (0: all cores). tomotopy only promises the same result under a fixed
        seed with one worker, so :class:`GibbsLDA` always uses 1; the benchmark measures more.

    Returns
    -------
    GibbsSample
    """
    with warnings.catch_warnings():
        # Its C extension's types trip a DeprecationWarning on import; nothing we can act on.
        warnings.simplefilter("ignore", DeprecationWarning)
        import tomotopy

    model = tomotopy.LDAModel(k=params.n_topics, alpha=params.alpha, eta=params.beta,
                              seed=params.seed)
    model.optim_interval = 0  # keep α fixed: tomotopy re-estimates it every 10 sweeps by default
    # tomotopy takes words as strings; the column index spelt out is the word.
    for d in range(counts.shape[0]):
        row = slice(counts.indptr[d], counts.indptr[d + 1])
        tokens = np.repeat(counts.indices[row], counts.data[row].astype(np.int64))
        model.add_doc(tokens.astype(str).tolist())
    model.train(params.iterations, workers=workers)

    # tomotopy renumbers the vocabulary (by frequency); map its word ids back to our columns.
    column_of_word = np.array([int(word) for word in model.used_vocabs], dtype=np.intp)
    topic_word = np.zeros((params.n_topics, counts.shape[1]), dtype=np.int64)
    doc_topic = np.zeros((counts.shape[0], params.n_topics), dtype=np.int64)
    for d, document in enumerate(model.docs):
        words = column_of_word[np.asarray(document.words, dtype=np.intp)]
        topics = np.asarray(document.topics, dtype=np.intp)
        np.add.at(topic_word, (topics, words), 1)
        doc_topic[d] = np.bincount(topics, minlength=params.n_topics)
    return GibbsSample(topic_word=topic_word, doc_topic=doc_topic)


def sample_lda(counts: sp.csr_matrix, params: GibbsParams) -> GibbsSample:
    """Collapsed Gibbs sampling with the ``lda`` package.

    Parameters
    ----------
    counts : scipy.sparse.csr_matrix of shape (n_documents, n_codewords), integer
        Every row and every column has at least one token.
    params : GibbsParams

    Returns
    -------
    GibbsSample
    """
    import lda

    # refresh only sets how often the log likelihood is computed and logged; once is enough.
    model = lda.LDA(n_topics=params.n_topics, n_iter=params.iterations, alpha=params.alpha,
                    eta=params.beta, random_state=params.seed, refresh=params.iterations)
    model.fit(counts.astype(np.int64))
    return GibbsSample(topic_word=np.asarray(model.nzw_, dtype=np.int64),
                       doc_topic=np.asarray(model.ndz_, dtype=np.int64))


BACKENDS: dict[str, Sampler] = {"tomotopy": sample_tomotopy, "lda": sample_lda}
"""The samplers by name; ``GibbsLDA(backend=...)`` picks one."""


def estimates(sample: GibbsSample, *, alpha: float, beta: float
              ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The posterior-mean estimates of φ and θ from the counts of one sample.

    Parameters
    ----------
    sample : GibbsSample
    alpha, beta : float

    Returns
    -------
    topic_word : ndarray of shape (n_topics, n_codewords), float64
        φ, rows sum to 1.
    doc_topic : ndarray of shape (n_documents, n_topics), float64
        θ, rows sum to 1 (an empty document gets 1/K everywhere).
    """
    phi = sample.topic_word + beta
    phi /= phi.sum(axis=1, keepdims=True)
    theta = sample.doc_topic + alpha
    theta /= theta.sum(axis=1, keepdims=True)
    return phi, theta


class GibbsLDA:
    """LDA fitted by collapsed Gibbs sampling.

    Parameters
    ----------
    n_topics : int
    alpha : float, default 0.5
    beta : float, default 0.03
    iterations : int, default 1000
    seed : int, default 0
    backend : {"tomotopy", "lda"}, default "tomotopy"
        See the module docstring for the choice.

    Attributes
    ----------
    topic_word_ : ndarray of shape (n_topics, n_codewords), float64
        φ, the topics as distributions over codewords.
    doc_topic_ : ndarray of shape (n_documents, n_topics), float64
        θ, the topic proportions of the fitted documents.
    topic_word_counts_ : ndarray of shape (n_topics, n_codewords), int64
        n_kw of the final sample, for seeding online VB.
    doc_topic_counts_ : ndarray of shape (n_documents, n_topics), int64
        n_dk of the final sample.
    """

    def __init__(self, *, n_topics: int, alpha: float = 0.5, beta: float = 0.03,
                 iterations: int = 1000, seed: int = 0, backend: str = "tomotopy") -> None:
        self.n_topics = n_topics
        self.alpha = alpha
        self.beta = beta
        self.iterations = iterations
        self.seed = seed
        self.backend = backend

    @property
    def params(self) -> GibbsParams:
        """The hyperparameters as a :class:`GibbsParams` (validated on creation)."""
        return GibbsParams(n_topics=self.n_topics, alpha=self.alpha, beta=self.beta,
                           iterations=self.iterations, seed=self.seed)

    def fit(self, X: sp.spmatrix | NDArray) -> GibbsLDA:
        """Sample the topics of a corpus.

        Parameters
        ----------
        X : sparse matrix or ndarray of shape (n_documents, n_codewords)
            Term frequencies: non-negative whole counts.

        Returns
        -------
        self
        """
        params = self.params
        if self.backend not in BACKENDS:
            raise InvalidParameterError("backend", self.backend, f"one of {sorted(BACKENDS)}")
        counts = check_matrix(X, n_topics=params.n_topics)
        if not np.all(np.mod(counts.data, 1) == 0):
            raise InvalidParameterError("X", "fractional entries", "whole counts of codewords")
        counts = counts.astype(np.int64)

        # Sample only the documents and codewords that have tokens (see the module docstring).
        rows = np.flatnonzero(np.diff(counts.indptr))
        cols = np.flatnonzero(np.bincount(counts.indices, minlength=counts.shape[1]))
        sample = BACKENDS[self.backend](counts[rows][:, cols].tocsr(), params)

        topic_word = np.zeros((params.n_topics, counts.shape[1]), dtype=np.int64)
        topic_word[:, cols] = sample.topic_word
        doc_topic = np.zeros((counts.shape[0], params.n_topics), dtype=np.int64)
        doc_topic[rows] = sample.doc_topic
        full = GibbsSample(topic_word=topic_word, doc_topic=doc_topic)
        self.topic_word_counts_ = full.topic_word
        self.doc_topic_counts_ = full.doc_topic
        self.topic_word_, self.doc_topic_ = estimates(full, alpha=params.alpha, beta=params.beta)
        return self
