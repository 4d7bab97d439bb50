"""The hyperparameters of online VB LDA (`models.vb.OnlineLDA`) and what a night's update reports.

Plain, validated values: a field out of bounds raises `VBParamsError` with the field, its value and
the bound.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from models.errors import ModelError
from models.vb.numerics import DEVICES, E_STEP_DTYPES


class VBParamsError(ModelError, ValueError):
    """A `VBParams` field outside its bounds."""

    def __init__(self, name: str, value: object, bound: str) -> None:
        self.name = name
        self.value = value
        self.bound = bound
        super().__init__(f"VBParams: {name}={value!r} should be {bound}")


@dataclass(frozen=True)
class VBParams:
    """Hyperparameters of online VB LDA (the paper's seed priors as α and η by default).

    Parameters
    ----------
    alpha : float
        α, the symmetric Dirichlet prior on each document's topic proportions θ (> 0).
    eta : float
        η, the symmetric Dirichlet prior on each topic's codeword distribution β (> 0); a new
        codeword's λ column starts here.
    kappa : float
        κ in (0.5, 1], the forgetting rate of the learning rate ρ_t = (τ0 + t)^-κ.
    tau0 : float
        τ0 >= 0, which down-weights the early updates.
    batch_size : int
        Documents per mini-batch (the paper: 5).
    gamma_tolerance : float
        The E-step of a document stops when the mean absolute change of γ_d is under this.
    max_e_steps : int
        The most E-step iterations per document (scikit-learn's ``max_doc_update_iter``).
    prune_threshold : float
        In [0, 1): `OnlineLDA.prune` removes topics whose share of the expected token
        assignments since the last prune is under this.
    topics_added_per_night : int
        Topics `OnlineLDA.nightly_update` adds before learning a night (>= 0).
    new_topic_mass : float
        A topic added by `OnlineLDA.add_topics` starts with this share of the current topics'
        mean mass (expected tokens, Σ_w (λ_kw - η)) spread evenly over the codebook, on top of
        η (>= 0; 0: at the prior alone, as the paper). Why: see `OnlineLDA.add_topics`.
    min_documents : int
        f of the online low-pass filter (`models.vb.low_pass`): a codeword enters the vocabulary
        once it has been seen in at least this many documents over every call so far, and is
        held back until then (>= 1; 1, the default: every codeword with a token enters).
    retire_below : float
        `OnlineLDA.retire`, at the end of each night, drops the codewords whose mass in λ,
        Σ_k (λ_kw - η) (expected tokens), has decayed under this (>= 0; 0, the default: every
        codeword stays, as the paper's). A retired codeword that comes back is a new one.
    pending_nights : int
        `OnlineLDA.nightly_update` forgets a codeword the low-pass filter holds back once this
        many nights have passed without a document bringing it (>= 0; 0, the default: held back
        for ever).
    n_topics : int
        Topic count of a model that is not seeded from Gibbs counts (the paper: the number of key
        objects). A seeded model takes its count from the seed.
    total_docs : int or None
        D in the M-step. None: the number of documents seen so far, this batch included.
    seed : int
        Seeds every random draw (γ initialisation, λ initialisation, new topics).
    device : {'auto', 'cpu', 'cuda'}
        'auto' is CUDA when `torch.cuda.is_available()`, else CPU.
    e_step_dtype : {'float64', 'float32'}
        Of the E-step (γ, θ and the shifted exp(E[log β]) it multiplies). float64 repeats
        scikit-learn's per-document loop to ~1e-9; float32 runs about twice the documents per
        operation, agrees to ~1e-5, and may stop a document an iteration apart from it. λ,
        E[log β] and the M-step are float64 either way.
    """

    alpha: float = 0.005
    eta: float = 0.01
    kappa: float = 0.7
    tau0: float = 10.0
    batch_size: int = 5
    gamma_tolerance: float = 1e-3
    max_e_steps: int = 100
    prune_threshold: float = 0.01
    topics_added_per_night: int = 1
    new_topic_mass: float = 0.1
    min_documents: int = 1
    retire_below: float = 0.0
    pending_nights: int = 0
    n_topics: int = 12
    total_docs: int | None = None
    seed: int = 0
    device: str = "auto"
    e_step_dtype: str = "float64"

    def __post_init__(self) -> None:
        for name in ("alpha", "eta", "gamma_tolerance"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise VBParamsError(name, value, "a finite number > 0")
        if not (isinstance(self.kappa, int | float) and 0.5 < self.kappa <= 1.0):
            raise VBParamsError("kappa", self.kappa, "in (0.5, 1] (Hoffman et al.'s condition "
                                                     "for convergence)")
        if not (isinstance(self.tau0, int | float) and math.isfinite(self.tau0)
                and self.tau0 >= 0):
            raise VBParamsError("tau0", self.tau0, "a finite number >= 0")
        if not (isinstance(self.new_topic_mass, int | float) and math.isfinite(self.new_topic_mass)
                and self.new_topic_mass >= 0):
            raise VBParamsError("new_topic_mass", self.new_topic_mass, "a finite number >= 0")
        if not (isinstance(self.retire_below, int | float) and math.isfinite(self.retire_below)
                and self.retire_below >= 0):
            raise VBParamsError("retire_below", self.retire_below, "a finite number >= 0")
        if not (isinstance(self.prune_threshold, int | float) and 0 <= self.prune_threshold < 1):
            raise VBParamsError("prune_threshold", self.prune_threshold, "in [0, 1)")
        for name, low in (("batch_size", 1), ("max_e_steps", 1), ("n_topics", 1),
                          ("topics_added_per_night", 0), ("min_documents", 1), ("seed", 0),
                          ("pending_nights", 0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise VBParamsError(name, value, f"an integer >= {low}")
        if self.total_docs is not None and (isinstance(self.total_docs, bool)
                                            or not isinstance(self.total_docs, int)
                                            or self.total_docs < 1):
            raise VBParamsError("total_docs", self.total_docs, "None or an integer >= 1")
        if self.device not in DEVICES:
            raise VBParamsError("device", self.device, f"one of {DEVICES!r}")
        if self.e_step_dtype not in E_STEP_DTYPES:
            raise VBParamsError("e_step_dtype", self.e_step_dtype,
                                f"one of {tuple(E_STEP_DTYPES)!r}")


@dataclass(frozen=True)
class NightSummary:
    """What `OnlineLDA.nightly_update` did: topic ids added and removed, documents learned,
    codewords that entered the vocabulary and that were retired, codewords the low-pass filter
    holds back after the night and those it forgot."""

    added: np.ndarray
    removed: np.ndarray
    n_docs: int
    n_new_codewords: int
    n_pending: int = 0
    n_retired: int = 0
    n_forgotten: int = 0
