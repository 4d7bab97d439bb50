"""The online low-pass filter of online VB LDA: codewords held back until seen in f documents.

The paper's filter (DESIGN §9) keeps the codewords present in at least f documents of a corpus.
A nightly model never holds the whole corpus, so the filter counts as it goes: a codeword enters
the model's vocabulary (gets a λ column) once it has been seen in at least f documents over every
call so far (``VBParams.min_documents``), and until then it is *pending*. A pending codeword is
left out of every E-step (it moves no document's γ), but nothing of it is lost:

- its document frequency and token count add up call after call (a codeword in 2 documents on
  night 1 and 3 on night 2 enters on night 2, with f = 5);
- its *held-back statistics* add up too: Σ_d n_dw φ_dwk over the documents it was pending in,
  with φ the token assignments a λ column at the prior η would have had, given each document's
  γ as fitted on the codewords the model held (`held_back_statistics`). When the codeword enters,
  its column starts from them instead of from η alone, so its early tokens still count, as they
  would in a batch model fitted on the whole (filtered) corpus.

The counting of a call (`screen`) happens before any of its documents is learned, so a night is
filtered as a batch would filter it: a codeword in f of tonight's documents learns from all of
them. The state is plain arrays (`PendingCodewords`), saved with the model (`models.vb.state`).

Most codewords a robot sees are seen once and never again, so the pending set would grow with
every night of the model's life; a pending codeword no document has brought for
``VBParams.pending_nights`` nights is forgotten (`PendingCodewords.forget`), its few tokens
with it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import torch

from models.vb.codebook import Codebook
from models.vb.numerics import DTYPE, dirichlet_expectation


@dataclass
class PendingCodewords:
    """The codewords the filter holds back, sorted by id, with what they have gathered.

    Attributes
    ----------
    ids : ndarray of shape (n_pending,), int64
        Codeword ids, increasing (a lookup is a binary search, and the state is deterministic).
    doc_freq : ndarray of shape (n_pending,), int64
        Documents each codeword has been seen in (count > 0) so far.
    tokens : ndarray of shape (n_pending,), float64
        Its tokens so far (what the filter holds back, for reports).
    statistics : ndarray of shape (n_topics, n_pending), float64
        The held-back statistics Σ_d n_dw φ_dwk, rows following the model's topics.
    last_night : ndarray of shape (n_pending,), int64
        The model's night (`OnlineLDA.n_nights_`) each codeword was last seen on.
    """

    ids: np.ndarray
    doc_freq: np.ndarray
    tokens: np.ndarray
    statistics: np.ndarray
    last_night: np.ndarray

    @classmethod
    def empty(cls, n_topics: int = 0) -> PendingCodewords:
        return cls(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0, np.float64),
                   np.zeros((n_topics, 0), np.float64), np.zeros(0, np.int64))

    def __len__(self) -> int:
        return int(self.ids.shape[0])

    def positions(self, ids: np.ndarray) -> np.ndarray:
        """The position of each of `ids` (int64) among the pending, -1 where not pending."""
        if not len(self):
            return np.full(ids.shape[0], -1, dtype=np.int64)
        position = np.searchsorted(self.ids, ids).clip(max=len(self) - 1)
        return np.where(self.ids[position] == ids, position, -1)

    def count(self, ids: np.ndarray, doc_freq: np.ndarray, tokens: np.ndarray,
              night: int = 0) -> None:
        """Add documents and tokens to unique `ids`, seen on `night`, inserting the ones not yet
        pending."""
        position = self.positions(ids)
        old = position >= 0
        self.doc_freq[position[old]] += doc_freq[old]
        self.tokens[position[old]] += tokens[old]
        self.last_night[position[old]] = night
        if old.all():
            return
        ids = np.concatenate([self.ids, ids[~old]])
        order = np.argsort(ids, kind="stable")
        n_new = int((~old).sum())
        new_statistics = np.zeros((self.statistics.shape[0], n_new))
        self.ids = ids[order]
        self.doc_freq = np.concatenate([self.doc_freq, doc_freq[~old]])[order]
        self.tokens = np.concatenate([self.tokens, tokens[~old]])[order]
        self.statistics = np.concatenate([self.statistics, new_statistics], axis=1)[:, order]
        self.last_night = np.concatenate([self.last_night,
                                          np.full(n_new, night, np.int64)])[order]

    def add_statistics(self, ids: np.ndarray, statistics: np.ndarray) -> None:
        """Add held-back statistics (n_topics, len(ids)) to pending `ids` (all pending)."""
        self.statistics[:, self.positions(ids)] += statistics

    def take(self, ids: np.ndarray) -> np.ndarray:
        """Remove `ids` from the pending (those that are), returning their held-back statistics:
        shape (n_topics, len(ids)), zero for an id that was not pending."""
        position = self.positions(ids)
        taken = np.zeros((self.statistics.shape[0], ids.shape[0]))
        found = position >= 0
        if found.any():
            taken[:, found] = self.statistics[:, position[found]]
            keep = np.ones(len(self), dtype=bool)
            keep[position[found]] = False
            self._keep(keep)
        return taken

    def forget(self, before_night: int) -> np.ndarray:
        """Remove the codewords last seen before `before_night`; returns their ids."""
        stale = self.last_night < before_night
        forgotten = self.ids[stale]
        if forgotten.size:
            self._keep(~stale)
        return forgotten

    def _keep(self, keep: np.ndarray) -> None:
        self.ids, self.doc_freq = self.ids[keep], self.doc_freq[keep]
        self.tokens, self.statistics = self.tokens[keep], self.statistics[:, keep]
        self.last_night = self.last_night[keep]

    # -- topic rows, as λ's ----------------------------------------------------------------------

    def add_topics(self, n: int) -> None:
        """n new topics: they have held nothing back yet."""
        self.statistics = np.concatenate([self.statistics, np.zeros((n, len(self)))])

    def keep_topics(self, keep: np.ndarray) -> None:
        """Keep the rows of the topics that `keep` (bool, one per topic) marks."""
        self.statistics = self.statistics[keep]

    def reset_topics(self, n_topics: int) -> None:
        """New topics altogether (a model seeded again): the counts stay, the statistics
        restart."""
        self.statistics = np.zeros((n_topics, len(self)))


def screen(pending: PendingCodewords, codebook: Codebook, X: sp.csr_matrix,
           vocabulary: np.ndarray, min_documents: int, night: int = 0) -> np.ndarray:
    """Count a call's documents into the filter; which of its codewords the model may learn.

    A codeword may be learned when the model holds it, or when its documents so far (pending
    ones plus X's) reach `min_documents`: it is *admitted*, and keeps its pending entry (with
    its held-back statistics) until its λ column is made (`PendingCodewords.take`). Every other
    codeword with a token in X is pending, its counts added.

    Parameters
    ----------
    pending : PendingCodewords
        Updated in place.
    codebook : Codebook
        The model's λ columns.
    X : sparse matrix of shape (n_docs, n_codewords)
        Counts (CSR, canonical, no stored zeros: as `check_corpus` leaves them).
    vocabulary : ndarray of shape (n_codewords,), int64
    min_documents : int
        f.
    night : int
        The model's night, recorded as the pending codewords' last sighting.

    Returns
    -------
    ndarray of shape (n_codewords,), bool
        True for the columns of X the model holds or admits now.
    """
    doc_freq = np.bincount(X.indices, minlength=X.shape[1]).astype(np.int64)
    known = codebook.columns(vocabulary) >= 0
    if min_documents <= 1 and not len(pending):  # no filter: every codeword with a token enters
        return known | (doc_freq > 0)
    seen = np.flatnonzero((doc_freq > 0) & ~known)
    ids = vocabulary[seen]
    position = pending.positions(ids)
    total = doc_freq[seen].copy()
    total[position >= 0] += pending.doc_freq[position[position >= 0]]
    admitted = total >= min_documents
    tokens = np.bincount(X.indices, weights=X.data, minlength=X.shape[1])
    held = seen[~admitted]
    pending.count(vocabulary[held], doc_freq[held], tokens[held], night)
    eligible = known.copy()
    eligible[seen[admitted]] = True
    return eligible


def split_columns(X: sp.csr_matrix, keep: np.ndarray) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """X with only the columns `keep` marks (bool, one per column) holding counts, and X with
    only the others: both of X's shape, so that column indices stay those of X."""
    mask = keep[X.indices]
    rows = np.repeat(np.arange(X.shape[0]), np.diff(X.indptr))
    parts = []
    for part in (mask, ~mask):
        indptr = np.concatenate([[0], np.cumsum(np.bincount(rows[part], minlength=X.shape[0]))])
        parts.append(sp.csr_matrix((X.data[part], X.indices[part], indptr), shape=X.shape))
    return parts[0], parts[1]


def held_back_statistics(X: sp.csr_matrix, gamma: torch.Tensor, row_sums: torch.Tensor,
                         eta: float) -> np.ndarray:
    """Σ_d n_dw φ_dwk of codewords the model does not hold, each as a λ column at η.

    Such a column, added to λ, has E[log β_kw] = ψ(η) - ψ(Σ_w' λ_kw' + η) in every topic k,
    the same for every such codeword, so φ_dwk ∝ exp(E[log θ_dk] - ψ(Σ_w' λ_kw' + η)) depends
    on the document only (ψ(η) cancels): the assignment a fresh column's token gets in the
    M-step.

    Parameters
    ----------
    X : sparse matrix of shape (n_docs, n_words)
        Counts of the held-back codewords.
    gamma : tensor of shape (n_docs, n_topics)
        γ of the documents, fitted on the codewords the model holds.
    row_sums : tensor of shape (n_topics,), float64
        Σ_w λ_kw of the λ the E-step used.
    eta : float
        η.

    Returns
    -------
    ndarray of shape (n_topics, n_words), float64
        Sums to X's token count.
    """
    logits = dirichlet_expectation(gamma.to(DTYPE)) - torch.digamma(row_sums + eta)
    phi = torch.softmax(logits, dim=1).cpu().numpy()
    return np.asarray(sp.csr_matrix(X).T @ phi).T
