"""Held-out perplexity of the experiments' LDA models, beside their V-measure.

V-measure asks whether the topics match the annotated labels; perplexity asks how well a model
predicts clips it has not seen, with no labels at all, so the two can disagree (a model may fit
the codewords well with topics that cut across the activities). A seeded share of the documents
(20 % by default) is held out: the model is fitted again on the rest, with the same settings
and model seed, and :func:`models.perplexity.held_out_perplexity` scores the held-out documents
by document completion (each one's tokens split in halves, θ folded in from one half, the other
half scored). The V-measure of a run stays that of the model fitted on every document, as the
paper's; the held-out fit is only for the perplexity. Lower is better; uniform topics score the
vocabulary size.

The split and the halves are seeded by the configured seed, not the model seed, so every model
seed is scored on the same documents and the spread over seeds is the models' own.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from models.gibbs import GibbsLDA
from models.perplexity import gibbs_topics, held_out_perplexity

HELD_OUT = 0.2
"""The share of documents held out, by default."""


# eq=False: it holds arrays.
@dataclass(frozen=True, eq=False)
class HeldOutSplit:
    """Row indices of the documents fitted on and of those held out (both sorted)."""

    train: NDArray[np.intp]
    test: NDArray[np.intp]
    seed: int


def held_out_split(n_documents: int, fraction: float, seed: int) -> HeldOutSplit:
    """A seeded split of ``n_documents`` rows: ``fraction`` of them held out (at least one,
    and at least one left to fit on when there are two or more)."""
    n_test = min(max(1, round(fraction * n_documents)), max(n_documents - 1, 1))
    order = np.random.default_rng(seed).permutation(n_documents)
    return HeldOutSplit(np.sort(order[n_test:]).astype(np.intp),
                        np.sort(order[:n_test]).astype(np.intp), seed)


def gibbs_perplexity(model: GibbsLDA, X: sp.csr_matrix, split: HeldOutSplit) -> float:
    """Fit the (unfitted) ``model`` on the split's training rows of ``X`` and return the
    held-out perplexity of its test rows, over ``X``'s columns."""
    model.fit(X[split.train])
    topic_word, alpha = gibbs_topics(model)
    return held_out_perplexity(topic_word, alpha, X[split.test], seed=split.seed)
