"""Online variational Bayes LDA (Hoffman, Blei & Bach 2010) with a growing codebook and topic set.

This is the incremental learner of the paper's Experiment 3 (Duckworth et al., §5.3.1, §7.2) and
of the nightly model (DESIGN §9, §11): it is seeded from a collapsed Gibbs run on the first night,
then updated one mini-batch of documents at a time. What no library has:

- the vocabulary grows: a batch brings its own codeword ids (int64 stable hashes) and every unseen
  codeword with at least one token gets a new λ column at the prior η (callers never pre-align);
  with ``VBParams.min_documents = f > 1`` a codeword enters only once it has been seen in f
  documents over all calls so far, and is held back until then (`models.vb.low_pass`);
- the topic set changes: `OnlineLDA.add_topics` appends rows (one per night by default), each
  at η plus ``VBParams.new_topic_mass`` of the mean topic's mass spread evenly (not at η alone:
  then it would take the first tokens of every new codeword), and `OnlineLDA.prune` removes the
  topics whose share of use fell under ``prune_threshold``; each topic keeps a stable integer
  id, never reused, so nightly tables can say what was added or removed.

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
precision (`models.vb.estep`); the shifts cancel exactly in φ's normalisation, so the update is
unchanged and nothing underflows. The E-step is vectorised over documents: each document is a
padded row of its distinct codewords, and a working set of documents sized to stay in the CPU's
cache iterates as two batched matrix-vector products per step, documents leaving as they converge
and queued ones taking their rows (`models.vb.layout`); D x K x V is never formed.

A nightly run (DESIGN §11) is `OnlineLDA.nightly_update`: add topics, learn the night's documents
in mini-batches, prune. The state is a plain dict (`OnlineLDA.state_dict`) saved as one ``.npz``
file (format in `models.vb.state`); reloading gives bit-for-bit the same next update on CPU::

    model = OnlineLDA(VBParams(seed=seed_of_night_1, min_documents=5))
    model.seed_night(X_1, codeword_ids_of_X_1,                    # low-pass, then seed
                     lambda X: GibbsLDA(...).fit(X).topic_word_counts_)
    model.save(snapshot_1)
    ...
    model = OnlineLDA.load(snapshot_of_previous_night)
    summary = model.nightly_update(X, codeword_ids_of_X)   # summary.added, summary.removed
    proportions = model.transform(X, codeword_ids_of_X)    # columns follow model.topic_ids_

The modules: `models.vb.online` (the estimator), `models.vb.params`, `models.vb.low_pass`,
`models.vb.codebook`, `models.vb.numerics` (pure functions on tensors), `models.vb.estep` and
`models.vb.layout` (the E-step), `models.vb.state` (the saved format).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from models.vb.estep import e_step, fit_gamma, perplexity_of
    from models.vb.layout import TokenBlock, token_blocks
    from models.vb.low_pass import PendingCodewords
    from models.vb.numerics import (
        dirichlet_expectation,
        document_bound,
        learning_rate,
        shifted_exp,
    )
    from models.vb.online import OnlineLDA
    from models.vb.params import NightSummary, VBParams, VBParamsError
    from models.vb.state import BadStateError

# The public names and their modules, imported on first use: `models.vb.state` reads a saved
# state without torch (``awh check`` loads every snapshot), and importing it imports this
# package first, which must not then import torch through the estimator.
_EXPORTS = {
    "BadStateError": "state", "NightSummary": "params", "OnlineLDA": "online",
    "PendingCodewords": "low_pass", "TokenBlock": "layout", "VBParams": "params",
    "VBParamsError": "params", "dirichlet_expectation": "numerics", "document_bound": "numerics",
    "e_step": "estep", "fit_gamma": "estep", "learning_rate": "numerics",
    "perplexity_of": "estep", "shifted_exp": "numerics", "token_blocks": "layout",
}  # fmt: skip
__all__ = [
    "BadStateError", "NightSummary", "OnlineLDA", "PendingCodewords", "TokenBlock", "VBParams",
    "VBParamsError", "dirichlet_expectation", "document_bound", "e_step", "fit_gamma",
    "learning_rate", "perplexity_of", "shifted_exp", "token_blocks",
]  # fmt: skip


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
