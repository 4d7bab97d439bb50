"""The online VB LDA estimator: codebook, topic and low-pass bookkeeping around the math.

Notation, numerics and how a night uses it are explained in `models.vb`; the math is in
`models.vb.numerics` and `models.vb.estep`, the filter in `models.vb.low_pass`.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.sparse as sp
import torch

from models.errors import BadCorpusError, ModelError
from models.vb.base import OnlineLDABase
from models.vb.codebook import Codebook
from models.vb.estep import fit_gamma
from models.vb.lazy_lambda import LazyLambda
from models.vb.low_pass import held_back_statistics, screen, split_columns
from models.vb.numerics import (
    DTYPE,
    _coo_tensors,
    active_columns,
    check_corpus,
    document_bound,
    elog_beta_columns,
    learning_rate,
    shifted_exp,
)
from models.vb.params import NightSummary

__all__ = ["OnlineLDA"]

logger = logging.getLogger(__name__)

# Hoffman's initialisation of λ and of γ: Gamma(shape=100, scale=1/100), mean 1, sd 0.1.
_INIT_SHAPE = 100.0
# Noise of a topic added by add_topics(): λ = its level · Gamma(10^4, 10^-4), i.e. ± 1 %. Where the
# level is η, ψ'(η) ≈ 1/η² makes E[log β] move by about one unit; over a spread mass it moves by
# ~1 %, and the random start of γ breaks the ties between topics added together.
_NEW_TOPIC_SHAPE = 1.0e4


class OnlineLDA(OnlineLDABase):
    """Online VB LDA over a growing codebook and a changing set of topics.

    Parameters
    ----------
    params : VBParams, optional
        The hyperparameters (defaults: the paper's).

    Attributes
    ----------
    See `OnlineLDABase`: ``lambda_``, ``vocabulary_``, ``topic_ids_``, ``usage_``,
    ``n_updates_``, ``n_docs_seen_``, ``pending_``.
    """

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
        self._reset(LazyLambda(lam), vocabulary, n_docs)
        return self

    def seed_night(self, X: Any, vocabulary: Any,
                   fit_counts: Callable[[sp.csr_matrix], Any]) -> OnlineLDA:
        """Seed from a batch run on the first night's documents, through the low-pass filter.

        Counts X's documents into the filter, has `fit_counts` fit the topic-word counts of the
        documents on the codewords that pass (those in at least ``min_documents`` of them, the
        batch filter), seeds λ from them as `seed_from_counts` does, and holds back the tokens of
        the other codewords (`models.vb.low_pass`) with γ fitted on the seeded topics.

        Parameters
        ----------
        X : sparse matrix of shape (n_docs, n_codewords)
            The night's token counts.
        vocabulary : array-like of shape (n_codewords,), int64
        fit_counts : callable
            Takes the counts (n_docs, n_passed) of X on the codewords that pass, in X's column
            order, and returns the topic-word counts (n_topics, n_passed), e.g.
            ``lambda X: GibbsLDA(...).fit(X).topic_word_counts_``. Not called when no codeword
            passes: the model then has ``params.n_topics`` topics over no codeword yet.

        Returns
        -------
        self
        """
        X, vocabulary = check_corpus(X, vocabulary, "seed_night")
        # A seed replaces whatever the model held: every codeword is screened afresh.
        passed = np.flatnonzero(screen(self._pending, Codebook(), X, vocabulary,
                                       self.params.min_documents, self.n_nights_))
        counts = (fit_counts(X[:, passed].tocsr()) if passed.size
                  else np.zeros((self.params.n_topics, 0)))
        self.seed_from_counts(counts, vocabulary[passed], n_docs=X.shape[0])
        known, held = split_columns(X, self._codebook.columns(vocabulary) >= 0)
        if held.nnz:
            gamma = self._fit_gamma(known, vocabulary, "seed_night")[-1]
            self._hold_back(held, vocabulary, gamma, self._check_fitted().row_sums())
        return self

    def _hold_back(self, X: sp.csr_matrix, vocabulary: np.ndarray, gamma: torch.Tensor,
                   row_sums: torch.Tensor) -> None:
        """Add the held-back statistics of X's tokens (all of pending codewords)."""
        X_held, held = active_columns(X)
        statistics = held_back_statistics(X_held, gamma, row_sums, self.params.eta)
        self._pending.add_statistics(vocabulary[held], statistics)

    def _init_random(self, vocabulary: np.ndarray) -> None:
        """λ ~ Gamma(100, 1/100) over `vocabulary`, as Hoffman's and scikit-learn's code."""
        shape = (self.params.n_topics, vocabulary.shape[0])
        draws = self._rng.gamma(_INIT_SHAPE, 1.0 / _INIT_SHAPE, shape)
        self._reset(LazyLambda(torch.as_tensor(draws, dtype=DTYPE, device=self.device)),
                    vocabulary, 0)

    def _reset(self, lam: LazyLambda, vocabulary: np.ndarray, n_docs: int) -> None:
        self._pending.take(vocabulary)  # a codeword with a column is pending no more
        self._pending.reset_topics(lam.shape[0])
        self._lambda = lam
        self._codebook = Codebook(vocabulary)
        self._topic_ids = np.arange(lam.shape[0], dtype=np.int64)
        self._next_topic_id = int(lam.shape[0])
        self._usage = torch.zeros(lam.shape[0], dtype=DTYPE, device=self.device)
        self.n_updates_ = 0
        self.n_docs_seen_ = n_docs
        self.n_nights_ = 0

    # -- learning ----------------------------------------------------------------------------

    def partial_fit(self, X: Any, vocabulary: Any) -> OnlineLDA:
        """Learn documents in order, in mini-batches of ``batch_size`` (the last may be smaller).

        First the low-pass filter counts X's documents (`models.vb.low_pass.screen`): the
        codewords it holds back are left out of every update of the call, their tokens kept as
        held-back statistics. An unseeded model then draws λ over `vocabulary` (as
        scikit-learn's ``partial_fit`` over its features), or with a filter over the codewords
        that pass. Each mini-batch appends its unseen codewords that have tokens and pass as λ
        columns, at η plus what they held back, and makes one update. With ``min_documents``
        above 1 the filter counts a call as a whole, so one call differs from successive calls
        over its pieces; a night is one call.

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
        learnable = screen(self._pending, self._codebook, X, vocabulary,
                           self.params.min_documents, self.n_nights_)
        if self._lambda is None:
            filtered = self.params.min_documents > 1
            self._init_random(vocabulary[learnable] if filtered else vocabulary)
        for start in range(0, X.shape[0], self.params.batch_size):
            self._update(X[start:start + self.params.batch_size], vocabulary, learnable)
        return self

    def _update(self, X: sp.csr_matrix, vocabulary: np.ndarray, learnable: np.ndarray) -> None:
        """One online VB update on one mini-batch, on the columns `learnable` marks."""
        lam = self._check_fitted()
        p = self.params
        held = None
        if not learnable[X.indices].all():
            X, held = split_columns(X, learnable)
        X_active, active = active_columns(X)
        columns, n_new = self._codebook.add(vocabulary[active])
        if n_new:  # new codewords' columns start at the prior, plus what they held back
            fresh = torch.full((lam.shape[0], n_new), p.eta, dtype=DTYPE, device=self.device)
            if len(self._pending):
                # Held-back statistics are sums over documents; λ - η estimates them over D.
                scale = (p.total_docs / self.n_docs_seen_
                         if p.total_docs is not None and self.n_docs_seen_ else 1.0)
                taken = self._pending.take(self._codebook.ids[-n_new:])
                fresh += torch.as_tensor(taken * scale, dtype=DTYPE, device=self.device)
            lam.append_columns(fresh)
        row_sums = lam.row_sums()
        elog_beta = elog_beta_columns(lam.columns(columns, p.eta), row_sums)
        gamma0 = torch.as_tensor(
            self._rng.gamma(_INIT_SHAPE, 1.0 / _INIT_SHAPE, (X.shape[0], lam.shape[0])),
            dtype=DTYPE, device=self.device)
        word_topic = shifted_exp(elog_beta, dim=0).to(self._e_step_dtype)
        sstats = torch.zeros(word_topic.shape, dtype=DTYPE, device=self.device)  # summed in float64
        gamma = fit_gamma(X_active, word_topic, p.alpha, gamma0, p.gamma_tolerance,
                          p.max_e_steps, statistics=sstats)
        if held is not None and held.nnz:
            self._hold_back(held, vocabulary, gamma, row_sums)  # λ of the E-step

        self.n_updates_ += 1
        self.n_docs_seen_ += X.shape[0]
        rho = learning_rate(self.n_updates_, p.tau0, p.kappa)
        corpus_size = p.total_docs if p.total_docs is not None else self.n_docs_seen_
        lam.decay(rho, p.eta)
        lam.add(torch.as_tensor(columns, device=self.device), sstats,
                rho * corpus_size / max(X.shape[0], 1))
        self._usage = self._usage + sstats.sum(1)

    def nightly_update(self, X: Any, vocabulary: Any) -> NightSummary:
        """One night (DESIGN §11): add ``topics_added_per_night`` topics, learn X, prune, retire.

        Adding first gives the new topics the night's documents to take; pruning last measures
        every topic's share of use over the same night; retiring (`retire`) keeps λ's width to
        the codewords that still carry mass, and the low-pass filter forgets the codewords it
        has held back for ``pending_nights`` nights without seeing them again.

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
        self.n_nights_ += 1
        added = self.add_topics(self.params.topics_added_per_night)
        self.partial_fit(X, vocabulary)
        removed = self.prune()
        n_new = self.n_codewords - n_codewords
        retired = self.retire()
        forgotten = (self._pending.forget(self.n_nights_ - self.params.pending_nights + 1)
                     if self.params.pending_nights else np.zeros(0, np.int64))
        return NightSummary(added=added, removed=removed, n_docs=int(X.shape[0]),
                            n_new_codewords=n_new, n_pending=self.n_pending,
                            n_retired=int(retired.size), n_forgotten=int(forgotten.size))

    # -- topics ------------------------------------------------------------------------------

    def add_topics(self, n: int) -> np.ndarray:
        """Append `n` topics, each λ row at η plus a share of a typical topic's mass, spread evenly.

        A new topic's row is λ_kw = (η + s · m / V) · (1 ± 1 % seeded noise), with V the
        codewords the model holds, m the mean over the current topics of Σ_w (λ_kw - η) (the
        tokens a topic holds, as λ estimates them) and s ``params.new_topic_mass``; s = 0 is a
        topic at the prior.

        Why not at the prior alone: it needs no documents and, since it explains no codeword
        well, cannot take the codewords the current topics use; but E[log β_kw] = ψ(λ_kw) -
        ψ(Σ_w λ_kw), so where a column is at η in every topic (a codeword seen for the first
        time) it favours the topic with the smallest Σ_w λ_kw, ~Σ_w λ_kw / (V η) times for a
        topic at the prior against a trained one. On the night it is added, it then takes the
        first tokens of *every* new codeword, also those an existing activity brings (in
        `tests/models/test_vb_planted.py`, 42 % of its mass). The spread mass takes that
        advantage down to at most 1 / s (ψ(x) ≈ log x), under what the documents' own topics
        win by, so a new codeword's first tokens follow the topics of its documents; the new
        topic still explains every codeword alike, so it takes the documents that no current
        topic explains, which is what a new activity brings (`tests/models/
        test_vb_new_topics.py`). The spread mass is forgotten as (1 - ρ_t) per update, like the
        rest of λ; a topic that takes nothing is pruned when its share of use stays under
        ``prune_threshold``. Measured (the planted test, VB's held-out perplexity over batch
        Gibbs's): s = 0 1.15x, 0.03 1.05x, 0.1 1.015x, 0.3 1.015x with an extra topic kept for
        a night (the paper's priors: 1.23x at s = 0, 1.06x at 0.1). On the simulated weeks of
        ``benchmarks/vb_study.py`` it changes little either way: few activities start late.

        Returns
        -------
        ndarray of shape (n,), int64
            The new topics' ids.
        """
        lam = self._check_fitted()
        if isinstance(n, bool) or not isinstance(n, int) or n < 0:
            raise ModelError(f"add_topics: n={n!r} should be an integer >= 0")
        eta, n_codewords = self.params.eta, lam.shape[1]
        level = eta
        if self.params.new_topic_mass > 0 and lam.shape[0] and n_codewords:
            mass = max(float((lam.row_sums() - eta * n_codewords).mean()), 0.0)
            level += self.params.new_topic_mass * mass / n_codewords
        noise = self._rng.gamma(_NEW_TOPIC_SHAPE, 1.0 / _NEW_TOPIC_SHAPE, (n, n_codewords))
        rows = torch.as_tensor(noise, dtype=DTYPE, device=self.device) * level
        ids = np.arange(self._next_topic_id, self._next_topic_id + n, dtype=np.int64)
        lam.append_rows(rows)
        self._usage = torch.cat([self._usage, torch.zeros(n, dtype=DTYPE, device=self.device)])
        self._topic_ids = np.concatenate([self._topic_ids, ids])
        self._pending.add_topics(n)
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
        lam.keep_rows(keep_t)
        self._topic_ids = self._topic_ids[keep]
        self._pending.keep_topics(keep)
        self._usage = torch.zeros(int(keep.sum()), dtype=DTYPE, device=self.device)
        if removed.size:
            logger.info("pruned topic(s) %s (share of use under %g)", removed.tolist(),
                        self.params.prune_threshold)
        return removed

    def retire(self) -> np.ndarray:
        """Drop the λ columns whose mass Σ_k (λ_kw - η) is under ``params.retire_below``.

        Every update decays λ towards η, so a codeword no document brings again fades back to
        the prior, where it is as a codeword the model has never seen (`transform` leaves
        those out, `perplexity` scores them at η); keeping its column would only widen λ
        night after night. A retired codeword that comes back is a new one: it passes the
        low-pass filter again and starts at η. Reads λ whole, once a night.

        Returns
        -------
        ndarray, int64
            The retired codeword ids.
        """
        lam = self._check_fitted()
        if self.params.retire_below <= 0 or not lam.shape[1]:
            return np.zeros(0, dtype=np.int64)
        keep = (lam.column_excess(self.params.eta) >= self.params.retire_below).cpu().numpy()
        retired = self._codebook.ids[~keep]
        if retired.size:
            lam.keep_columns(torch.as_tensor(keep, device=self.device))
            self._codebook = Codebook(self._codebook.ids[keep])
            logger.info("retired %d codeword(s) whose mass fell under %g", retired.size,
                        self.params.retire_below)
        return retired

    # -- inference ---------------------------------------------------------------------------

    def _batch_beta(self, X: sp.csr_matrix, vocabulary: np.ndarray, known_only: bool
                    ) -> tuple[sp.csr_matrix, torch.Tensor]:
        """X on its active codewords, and their E[log β] (n_topics, n_words), model unchanged.

        A codeword the model does not hold is left out with `known_only`, else scored as a λ
        column at η (not added).
        """
        if known_only:
            X = split_columns(X, self._codebook.columns(vocabulary) >= 0)[0]
        X_active, active = active_columns(X)
        columns = self._codebook.columns(vocabulary[active])
        lam = self._check_fitted()
        return X_active, elog_beta_columns(lam.columns(columns, self.params.eta),
                                           lam.row_sums())

    def _fit_gamma(self, X: Any, vocabulary: Any, whom: str, known_only: bool = True
                   ) -> tuple[sp.csr_matrix, torch.Tensor, torch.Tensor]:
        """(X on its active codewords, their E[log β], γ fitted from ones in float64): no random
        start. See `_batch_beta` for `known_only`."""
        X, vocabulary = check_corpus(X, vocabulary, whom)
        X_active, elog_beta = self._batch_beta(X, vocabulary, known_only)
        word_topic = shifted_exp(elog_beta, dim=0).to(self._e_step_dtype)
        gamma0 = torch.ones(X.shape[0], self.n_topics, dtype=DTYPE, device=self.device)
        gamma = fit_gamma(X_active, word_topic, self.params.alpha, gamma0,
                          self.params.gamma_tolerance, self.params.max_e_steps)
        return X_active, elog_beta, gamma.to(DTYPE)

    def transform(self, X: Any, vocabulary: Any) -> np.ndarray:
        """Topic proportions of documents (normalised γ), the model unchanged.

        They are fitted on the codewords the model holds: one it does not (held back by the
        low-pass filter, or never seen) says nothing about the topics, and scored at the prior
        it would only pull γ towards the topics with the fewest tokens. A document with no
        codeword the model holds gets the prior mean, 1/n_topics for every topic.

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
        left out: it does not belong to the held-out documents. Every token counts: a codeword the
        model does not hold is scored as a λ column at η. See `models.perplexity` for document
        completion, which compares models of any kind.
        """
        X_active, elog_beta, gamma = self._fit_gamma(X, vocabulary, "perplexity",
                                                     known_only=False)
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
        return (lam.dense() / lam.row_sums()[:, None]).cpu().numpy()
