"""Online variational Bayes LDA (Hoffman, Blei & Bach 2010) with a growing codebook and topic set.

This is the incremental learner of the paper's Experiment 3 (Duckworth et al., §5.3.1, §7.2): it is
seeded from a collapsed Gibbs run on the first night, then updated one mini-batch of documents at a
time. What no library has:

- the vocabulary grows: a batch brings its own codeword ids (int64 stable hashes) and every unseen
  codeword with at least one token gets a new λ column at the prior η (callers never pre-align);
- the topic set changes: `OnlineLDA.add_topics` appends rows (one per night by default) and
  `OnlineLDA.prune` removes the topics whose share of use fell under ``prune_threshold``; each
  topic keeps a stable integer id, never reused, so nightly tables can say what was added or
  removed.

Notation follows Hoffman et al. (2010):

- λ (``lambda_``), shape (n_topics, n_codewords): the variational Dirichlet over each topic's
  codeword distribution β_k; E[log β_kw] = ψ(λ_kw) - ψ(Σ_w λ_kw);
- γ, shape (n_docs, n_topics): the variational Dirichlet over a document's topic proportions θ_d;
- φ_dwk ∝ exp(E[log θ_dk] + E[log β_kw]): the token assignments; never stored, only summed into
  the sufficient statistics Σ_d n_dw φ_dwk (shape (n_topics, n_batch_codewords)).

One update on a mini-batch of S documents (t counts updates from 1, as scikit-learn's
``n_batch_iter_``):

1. E-step: per document, iterate γ_d = α + Σ_w n_dw φ_dw until the mean absolute change of γ_d
   falls under ``gamma_tolerance`` (or ``max_e_steps``); γ starts from Gamma(100, 1/100) draws;
2. M-step: ρ_t = (τ0 + t)^-κ and λ ← (1 - ρ_t) λ + ρ_t (η + D/S · Σ_d n_dw φ_dw), with D the
   corpus size: ``total_docs`` when set, else the documents seen so far (gensim's choice for a
   stream of unknown length; the Gibbs seed counts as its ``n_docs`` documents).

Numerics: everything runs on one torch device (CPU by default, CUDA when asked for or, with
``device='auto'``, when present). λ, E[log β] and the M-step are float64; the E-step is float64 by
default, float32 with ``e_step_dtype='float32'`` (about twice the documents per operation).
exp(E[log β]) of a fresh column is about e^-100 (ψ(0.01) ≈ -100) and exp(E[log θ]) about e^-200
for α = 0.005: both underflow float32, and scikit-learn's ``+ 1e-16`` guard erases them. Here β is
shifted per codeword by its maximum over topics before exponentiating, and, where α is small for
the dtype, θ per document by ψ of its mean γ, its logarithm floored far under the dtype's
precision (`models.vb_estep`); the shifts cancel exactly in φ's normalisation, so the update is
unchanged and nothing underflows. The E-step is vectorised over documents: each document is a
padded row of its distinct codewords, and a working set of documents sized to stay in the CPU's
cache iterates as two batched matrix-vector products per step, documents leaving as they converge
and queued ones taking their rows (`models.vb_layout`); D x K x V is never formed.

A nightly run (DESIGN §11) is `OnlineLDA.nightly_update`: add topics, learn the night's documents
in mini-batches, prune. The state is a plain dict (`OnlineLDA.state_dict`) saved as one ``.npz``
file (format in `models.vb_state`); reloading gives bit-for-bit the same next update on CPU::

    model = OnlineLDA(VBParams(seed=seed_of_night_1))
    model.seed_from_counts(gibbs_topic_word_counts, codeword_ids, n_docs=n_night_1_docs)
    model.save(snapshot_1)
    ...
    model = OnlineLDA.load(snapshot_of_previous_night)
    summary = model.nightly_update(X, codeword_ids_of_X)   # summary.added, summary.removed
    proportions = model.transform(X, codeword_ids_of_X)    # columns follow model.topic_ids_
"""

from __future__ import annotations

import dataclasses
import logging
import os
from typing import IO, Any

import numpy as np
import scipy.sparse as sp
import torch

from models.errors import BadCorpusError, ModelError, NotFittedError
from models.vb_codebook import Codebook
from models.vb_estep import e_step, fit_gamma, perplexity_of
from models.vb_layout import TokenBlock, token_blocks
from models.vb_math import (
    DTYPE,
    E_STEP_DTYPES,
    _coo_tensors,
    active_columns,
    check_corpus,
    columns_elog_beta,
    dirichlet_expectation,
    document_bound,
    learning_rate,
    resolve_device,
    shifted_exp,
)
from models.vb_params import NightSummary, VBParams, VBParamsError
from models.vb_state import STATE_FORMAT, BadStateError, read_state, write_state

__all__ = [
    "NightSummary", "OnlineLDA", "TokenBlock", "VBParams", "VBParamsError",
    "dirichlet_expectation", "document_bound", "e_step", "fit_gamma", "learning_rate",
    "perplexity_of", "shifted_exp", "token_blocks",
]  # fmt: skip
"""The estimator and, re-exported from `models.vb_params`, `models.vb_math`, `models.vb_estep` and
`models.vb_layout`, its parameters and the functions it is built of."""

logger = logging.getLogger(__name__)

# Hoffman's initialisation of λ and of γ: Gamma(shape=100, scale=1/100), mean 1, sd 0.1.
_INIT_SHAPE = 100.0
# Noise of a topic added by add_topics(): λ = η · Gamma(10^4, 10^-4), i.e. η ± 1 %. ψ'(η) ≈ 1/η²
# makes E[log β] move by about one unit: enough to break ties between topics added together.
_NEW_TOPIC_SHAPE = 1.0e4


# --------------------------------------------------------------------------------------------
# The estimator: vocabulary and topic bookkeeping around the math.
# --------------------------------------------------------------------------------------------

class OnlineLDA:
    """Online VB LDA over a growing codebook and a changing set of topics.

    Parameters
    ----------
    params : VBParams, optional
        The hyperparameters (defaults: the paper's).

    Attributes
    ----------
    lambda_ : ndarray of shape (n_topics, n_codewords), float64
        λ (a copy).
    vocabulary_ : ndarray of shape (n_codewords,), int64
        The codeword id of each λ column.
    topic_ids_ : ndarray of shape (n_topics,), int64
        The stable id of each λ row; ids are never reused.
    usage_ : ndarray of shape (n_topics,), float64
        Expected token assignments per topic since the last prune.
    n_updates_ : int
        t, the mini-batch updates done.
    n_docs_seen_ : int
        Documents learned from (the Gibbs seed's included).
    """

    def __init__(self, params: VBParams | None = None) -> None:
        self.params = params if params is not None else VBParams()
        self.device = resolve_device(self.params.device)
        self._e_step_dtype = E_STEP_DTYPES[self.params.e_step_dtype]
        self._rng = np.random.Generator(np.random.PCG64(self.params.seed))
        self._lambda: torch.Tensor | None = None
        self._codebook = Codebook()
        self._topic_ids = np.zeros(0, dtype=np.int64)
        self._usage = torch.zeros(0, dtype=DTYPE, device=self.device)
        self._next_topic_id = 0
        self.n_updates_ = 0
        self.n_docs_seen_ = 0

    # -- attributes ---------------------------------------------------------------------------

    @property
    def is_fitted(self) -> bool:
        return self._lambda is not None

    def _check_fitted(self) -> torch.Tensor:
        if self._lambda is None:
            raise NotFittedError(type(self).__name__)
        return self._lambda

    @property
    def lambda_(self) -> np.ndarray:
        return self._check_fitted().cpu().numpy().copy()

    @property
    def vocabulary_(self) -> np.ndarray:
        return self._codebook.ids.copy()

    @property
    def topic_ids_(self) -> np.ndarray:
        return self._topic_ids.copy()

    @property
    def usage_(self) -> np.ndarray:
        self._check_fitted()
        return self._usage.cpu().numpy().copy()

    @property
    def n_topics(self) -> int:
        return int(self._topic_ids.shape[0])

    @property
    def n_codewords(self) -> int:
        return len(self._codebook)

    # -- initialisation -----------------------------------------------------------------------

    def seed_from_counts(self, topic_word_counts: Any, vocabulary: Any, *,
                         n_docs: int) -> OnlineLDA:
        """Start from a collapsed Gibbs run: λ = topic-word counts + η.

        Parameters
        ----------
        topic_word_counts : array-like or sparse matrix of shape (n_topics, n_codewords)
            Tokens assigned to each topic and codeword by the sampler.
        vocabulary : array-like of shape (n_codewords,), int64
            The codeword id of each column.
        n_docs : int
            Documents the Gibbs run was fitted on (they count towards D).

        Returns
        -------
        self
        """
        counts, vocabulary = check_corpus(topic_word_counts, vocabulary, "seed_from_counts")
        if counts.shape[0] < 1:
            raise BadCorpusError("seed_from_counts: topic_word_counts has no topic rows")
        if isinstance(n_docs, bool) or not isinstance(n_docs, int) or n_docs < 0:
            raise BadCorpusError(f"seed_from_counts: n_docs={n_docs!r} should be an integer >= 0")
        lam = torch.as_tensor(counts.toarray(), dtype=DTYPE, device=self.device) + self.params.eta
        self._reset(lam, vocabulary, n_docs)
        return self

    def _init_random(self, vocabulary: np.ndarray) -> None:
        """λ ~ Gamma(100, 1/100) over `vocabulary`, as Hoffman's and scikit-learn's code."""
        shape = (self.params.n_topics, vocabulary.shape[0])
        draws = self._rng.gamma(_INIT_SHAPE, 1.0 / _INIT_SHAPE, shape)
        self._reset(torch.as_tensor(draws, dtype=DTYPE, device=self.device), vocabulary, 0)

    def _reset(self, lam: torch.Tensor, vocabulary: np.ndarray, n_docs: int) -> None:
        self._lambda = lam
        self._codebook = Codebook(vocabulary)
        self._topic_ids = np.arange(lam.shape[0], dtype=np.int64)
        self._next_topic_id = int(lam.shape[0])
        self._usage = torch.zeros(lam.shape[0], dtype=DTYPE, device=self.device)
        self.n_updates_ = 0
        self.n_docs_seen_ = n_docs

    # -- learning ----------------------------------------------------------------------------

    def partial_fit(self, X: Any, vocabulary: Any) -> OnlineLDA:
        """Learn documents in order, in mini-batches of ``batch_size`` (the last may be smaller).

        An unseeded model first draws λ over `vocabulary`. Each mini-batch then appends its
        unseen codewords that have tokens as λ columns at η, and makes one update.

        Parameters
        ----------
        X : sparse matrix of shape (n_docs, n_codewords)
            Token counts.
        vocabulary : array-like of shape (n_codewords,), int64
            The codeword id of each column of X, in any order.

        Returns
        -------
        self
        """
        X, vocabulary = check_corpus(X, vocabulary, "partial_fit")
        if self._lambda is None:
            self._init_random(vocabulary)
        for start in range(0, X.shape[0], self.params.batch_size):
            self._update(X[start:start + self.params.batch_size], vocabulary)
        return self

    def _update(self, X: sp.csr_matrix, vocabulary: np.ndarray) -> None:
        """One online VB update on one mini-batch."""
        lam = self._check_fitted()
        p = self.params
        X_active, active = active_columns(X)
        columns, n_new = self._codebook.add(vocabulary[active])
        if n_new:  # new codewords' columns start at the prior
            fresh = torch.full((lam.shape[0], n_new), p.eta, dtype=DTYPE, device=self.device)
            lam = torch.cat([lam, fresh], dim=1)
        elog_beta = columns_elog_beta(lam, columns, p.eta)
        gamma0 = torch.as_tensor(
            self._rng.gamma(_INIT_SHAPE, 1.0 / _INIT_SHAPE, (X.shape[0], lam.shape[0])),
            dtype=DTYPE, device=self.device)
        word_topic = shifted_exp(elog_beta, dim=0).to(self._e_step_dtype)
        sstats = torch.zeros(word_topic.shape, dtype=DTYPE, device=self.device)  # summed in float64
        fit_gamma(X_active, word_topic, p.alpha, gamma0, p.gamma_tolerance, p.max_e_steps,
                  statistics=sstats)

        self.n_updates_ += 1
        self.n_docs_seen_ += X.shape[0]
        rho = learning_rate(self.n_updates_, p.tau0, p.kappa)
        corpus_size = p.total_docs if p.total_docs is not None else self.n_docs_seen_
        lam = lam.mul_(1.0 - rho).add_(rho * p.eta)  # λ is ours alone: update it in place
        lam.index_add_(1, torch.as_tensor(columns, device=self.device), sstats,
                       alpha=rho * corpus_size / max(X.shape[0], 1))
        self._lambda = lam
        self._usage = self._usage + sstats.sum(1)

    def nightly_update(self, X: Any, vocabulary: Any) -> NightSummary:
        """One night (DESIGN §11): add ``topics_added_per_night`` topics, learn X, prune.

        Adding first gives the new topics the night's documents to take; pruning last measures
        every topic's share of use over the same night.

        Parameters
        ----------
        X : sparse matrix of shape (n_docs, n_codewords)
        vocabulary : array-like of shape (n_codewords,), int64

        Returns
        -------
        NightSummary
        """
        self._check_fitted()
        n_codewords = self.n_codewords
        added = self.add_topics(self.params.topics_added_per_night)
        self.partial_fit(X, vocabulary)
        removed = self.prune()
        return NightSummary(added=added, removed=removed, n_docs=int(X.shape[0]),
                            n_new_codewords=self.n_codewords - n_codewords)

    # -- topics ------------------------------------------------------------------------------

    def add_topics(self, n: int) -> np.ndarray:
        """Append `n` topics initialised at the prior: λ = η · (1 ± 1 % seeded noise).

        Chosen over seeding from the worst-explained documents because it needs no documents
        and biases nothing: a topic at the prior cannot compete for codewords the current topics
        use, but it can take those no topic has used yet (their λ columns are at η in every
        topic, where the topic with the smallest total Σ_w λ_kw has the largest E[log β]), which
        is what a new activity brings. A topic that takes nothing is pruned when its share of use
        stays under ``prune_threshold``.

        Returns
        -------
        ndarray of shape (n,), int64
            The new topics' ids.
        """
        lam = self._check_fitted()
        if isinstance(n, bool) or not isinstance(n, int) or n < 0:
            raise ModelError(f"add_topics: n={n!r} should be an integer >= 0")
        noise = self._rng.gamma(_NEW_TOPIC_SHAPE, 1.0 / _NEW_TOPIC_SHAPE, (n, lam.shape[1]))
        rows = torch.as_tensor(noise, dtype=DTYPE, device=self.device) * self.params.eta
        ids = np.arange(self._next_topic_id, self._next_topic_id + n, dtype=np.int64)
        self._lambda = torch.cat([lam, rows], dim=0)
        self._usage = torch.cat([self._usage, torch.zeros(n, dtype=DTYPE, device=self.device)])
        self._topic_ids = np.concatenate([self._topic_ids, ids])
        self._next_topic_id += n
        if n:
            logger.info("added topic(s) %s", ids.tolist())
        return ids

    def prune(self) -> np.ndarray:
        """Remove the topics whose share of use since the last prune is under the threshold.

        A topic's share is its expected token assignments (Σ_dw n_dw φ_dwk) over all topics',
        summed over the updates since the last prune; the counters then restart. The most used
        topic always stays. Nothing is removed when no tokens were seen since the last prune.

        Returns
        -------
        ndarray, int64
            The removed topics' ids.
        """
        lam = self._check_fitted()
        total = float(self._usage.sum())
        if total <= 0:
            return np.zeros(0, dtype=np.int64)
        share = (self._usage / total).cpu().numpy()
        keep = share >= self.params.prune_threshold
        keep[int(np.argmax(share))] = True
        removed = self._topic_ids[~keep]
        keep_t = torch.as_tensor(keep, device=self.device)
        self._lambda = lam[keep_t]
        self._topic_ids = self._topic_ids[keep]
        self._usage = torch.zeros(int(keep.sum()), dtype=DTYPE, device=self.device)
        if removed.size:
            logger.info("pruned topic(s) %s (share of use under %g)", removed.tolist(),
                        self.params.prune_threshold)
        return removed

    # -- inference ---------------------------------------------------------------------------

    def _batch_beta(self, X: sp.csr_matrix, vocabulary: np.ndarray
                    ) -> tuple[sp.csr_matrix, torch.Tensor]:
        """X on its active codewords, and their E[log β] (n_topics, n_words), model unchanged.

        A codeword the model has not seen is scored as a λ column at η (not added).
        """
        X_active, active = active_columns(X)
        columns = self._codebook.columns(vocabulary[active])
        return X_active, columns_elog_beta(self._check_fitted(), columns, self.params.eta)

    def _fit_gamma(self, X: Any, vocabulary: Any, whom: str
                   ) -> tuple[sp.csr_matrix, torch.Tensor, torch.Tensor]:
        """(X on its active codewords, their E[log β], γ fitted from ones in float64): no random
        start."""
        X, vocabulary = check_corpus(X, vocabulary, whom)
        X_active, elog_beta = self._batch_beta(X, vocabulary)
        word_topic = shifted_exp(elog_beta, dim=0).to(self._e_step_dtype)
        gamma0 = torch.ones(X.shape[0], self.n_topics, dtype=DTYPE, device=self.device)
        gamma = fit_gamma(X_active, word_topic, self.params.alpha, gamma0,
                          self.params.gamma_tolerance, self.params.max_e_steps)
        return X_active, elog_beta, gamma.to(DTYPE)

    def transform(self, X: Any, vocabulary: Any) -> np.ndarray:
        """Topic proportions of documents (normalised γ), the model unchanged.

        Parameters
        ----------
        X : sparse matrix of shape (n_docs, n_codewords)
        vocabulary : array-like of shape (n_codewords,), int64

        Returns
        -------
        ndarray of shape (n_docs, n_topics), float64
            Rows sum to 1; columns follow `topic_ids_`.
        """
        gamma = self._fit_gamma(X, vocabulary, "transform")[-1]
        return (gamma / gamma.sum(1, keepdim=True)).cpu().numpy()

    def perplexity(self, X: Any, vocabulary: Any) -> float:
        """Held-out perplexity: exp(-Σ_d bound_d / tokens), bound as in `document_bound`.

        Unlike scikit-learn's ``perplexity``, the corpus-level term E[log p(β|η) - log q(β|λ)] is
        left out: it does not belong to the held-out documents.
        """
        X_active, elog_beta, gamma = self._fit_gamma(X, vocabulary, "perplexity")
        rows, cols, counts = _coo_tensors(X_active, self.device)
        if float(counts.sum()) <= 0:
            raise BadCorpusError("perplexity: X has no tokens")
        bound = document_bound(rows, cols, counts, elog_beta, gamma, self.params.alpha)
        return float(torch.exp(-bound.sum() / counts.sum()))

    def topic_word(self) -> np.ndarray:
        """E[β] = λ normalised per topic: shape (n_topics, n_codewords), float64, rows sum to 1.

        Columns follow `vocabulary_`, rows `topic_ids_`.
        """
        lam = self._check_fitted()
        return (lam / lam.sum(1, keepdim=True)).cpu().numpy()

    # -- state -------------------------------------------------------------------------------

    def state_dict(self) -> dict[str, Any]:
        """Everything the next update depends on, as plain values (format: `models.vb_state`)."""
        lam = self._check_fitted()
        return {
            "format": STATE_FORMAT,
            "params": dataclasses.asdict(self.params),
            "lambda": lam.cpu().numpy().copy(),
            "vocabulary": self._codebook.ids.copy(),
            "topic_ids": self._topic_ids.copy(),
            "usage": self._usage.cpu().numpy().copy(),
            "n_updates": self.n_updates_,
            "n_docs_seen": self.n_docs_seen_,
            "next_topic_id": self._next_topic_id,
            "rng_state": self._rng.bit_generator.state,
        }

    @classmethod
    def from_state_dict(cls, state: dict[str, Any], *, device: str | None = None) -> OnlineLDA:
        """Rebuild a model from `state_dict` output; `device` overrides the saved one."""
        try:
            params = VBParams(**state["params"])
        except TypeError as err:
            raise BadStateError("state dict", f"its params do not fit VBParams ({err})") from err
        if device is not None:
            params = dataclasses.replace(params, device=device)
        model = cls(params)
        lam = np.asarray(state["lambda"], dtype=np.float64)
        n_topics, n_codewords = lam.shape
        if (np.shape(state["vocabulary"]) != (n_codewords,)
                or np.shape(state["topic_ids"]) != (n_topics,)
                or np.shape(state["usage"]) != (n_topics,)):
            raise BadStateError("state dict", "lambda, vocabulary, topic_ids and usage disagree "
                                              "in shape")
        model._lambda = torch.as_tensor(lam.copy(), dtype=DTYPE, device=model.device)
        model._codebook = Codebook(np.asarray(state["vocabulary"], dtype=np.int64).copy())
        model._topic_ids = np.asarray(state["topic_ids"], dtype=np.int64).copy()
        model._usage = torch.as_tensor(np.asarray(state["usage"], dtype=np.float64).copy(),
                                       device=model.device)
        model.n_updates_ = int(state["n_updates"])
        model.n_docs_seen_ = int(state["n_docs_seen"])
        model._next_topic_id = int(state["next_topic_id"])
        model._rng.bit_generator.state = state["rng_state"]
        return model

    def save(self, target: str | os.PathLike[str] | IO[bytes]) -> None:
        """Write the state as one ``.npz`` file (see `models.vb_state`)."""
        write_state(self.state_dict(), target)

    @classmethod
    def load(cls, source: str | os.PathLike[str] | IO[bytes], *,
             device: str | None = None) -> OnlineLDA:
        """Read a model written by `save`; `device` overrides the saved one."""
        return cls.from_state_dict(read_state(source), device=device)
