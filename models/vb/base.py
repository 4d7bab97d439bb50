"""What an online VB LDA model holds, and its state as a dict and a file (`OnlineLDABase`).

`models.vb.online.OnlineLDA` adds the learning to it; the file format itself is in
`models.vb.state`, which reads a state without torch.
"""

from __future__ import annotations

import dataclasses
import os
from typing import IO, Any, Self

import numpy as np
import torch

from models.errors import NotFittedError
from models.vb.codebook import Codebook
from models.vb.lazy_lambda import LazyLambda
from models.vb.low_pass import PendingCodewords
from models.vb.numerics import DTYPE, E_STEP_DTYPES, resolve_device
from models.vb.params import VBParams
from models.vb.state import (
    ARRAY_KEYS,
    PENDING_KEYS,
    STATE_FORMAT,
    BadStateError,
    read_state,
    shape_problem,
    write_state,
)

__all__ = ["OnlineLDABase"]


class OnlineLDABase:
    """The fitted state of online VB LDA (see `models.vb.online.OnlineLDA`): attributes and
    persistence.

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
    n_nights_ : int
        Nights learned by `OnlineLDA.nightly_update` (the seed's is night 0).
    pending_ : PendingCodewords
        The codewords the low-pass filter holds back (a copy; empty when
        ``params.min_documents`` is 1).
    """

    def __init__(self, params: VBParams | None = None) -> None:
        self.params = params if params is not None else VBParams()
        self.device = resolve_device(self.params.device)
        self._e_step_dtype = E_STEP_DTYPES[self.params.e_step_dtype]
        self._rng = np.random.Generator(np.random.PCG64(self.params.seed))
        self._lambda: LazyLambda | None = None
        self._codebook = Codebook()
        self._topic_ids = np.zeros(0, dtype=np.int64)
        self._usage = torch.zeros(0, dtype=DTYPE, device=self.device)
        self._next_topic_id = 0
        self._pending = PendingCodewords.empty()
        self.n_updates_ = 0
        self.n_docs_seen_ = 0
        self.n_nights_ = 0

    # -- attributes ---------------------------------------------------------------------------

    @property
    def is_fitted(self) -> bool:
        return self._lambda is not None

    def _check_fitted(self) -> LazyLambda:
        if self._lambda is None:
            raise NotFittedError(type(self).__name__)
        return self._lambda

    @property
    def lambda_(self) -> np.ndarray:
        return self._check_fitted().dense().cpu().numpy()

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
    def pending_(self) -> PendingCodewords:
        return dataclasses.replace(self._pending, **{
            f.name: getattr(self._pending, f.name).copy()
            for f in dataclasses.fields(self._pending)})

    @property
    def n_pending(self) -> int:
        """Codewords the low-pass filter holds back."""
        return len(self._pending)

    @property
    def n_topics(self) -> int:
        return int(self._topic_ids.shape[0])

    @property
    def n_codewords(self) -> int:
        return len(self._codebook)

    # -- state -------------------------------------------------------------------------------

    def state_dict(self) -> dict[str, Any]:
        """Everything the next update depends on, as plain values (format: `models.vb.state`)."""
        scaled, scaled_row_sums, scale, offset = self._check_fitted().to_numpy()
        return {
            "format": STATE_FORMAT,
            "params": dataclasses.asdict(self.params),
            "lambda": scaled,
            "lambda_row_sums": scaled_row_sums,
            "lambda_scale": scale,
            "lambda_offset": offset,
            "vocabulary": self._codebook.ids.copy(),
            "topic_ids": self._topic_ids.copy(),
            "usage": self._usage.cpu().numpy().copy(),
            "n_updates": self.n_updates_,
            "n_docs_seen": self.n_docs_seen_,
            "n_nights": self.n_nights_,
            "next_topic_id": self._next_topic_id,
            "rng_state": self._rng.bit_generator.state,
            "pending_ids": self._pending.ids.copy(),
            "pending_doc_freq": self._pending.doc_freq.copy(),
            "pending_tokens": self._pending.tokens.copy(),
            "pending_statistics": self._pending.statistics.copy(),
            "pending_last_night": self._pending.last_night.copy(),
        }

    @classmethod
    def from_state_dict(cls, state: dict[str, Any], *, device: str | None = None) -> Self:
        """Rebuild a model from `state_dict` output; `device` overrides the saved one."""
        # A state saved before `VBParams.new_topic_mass` added its topics at the prior, and one
        # saved before `VBParams.retire_below` kept every codeword: each goes on as it was built.
        try:
            params = VBParams(**({"new_topic_mass": 0.0, "retire_below": 0.0,
                                  "pending_nights": 0} | dict(state["params"])))
        except TypeError as err:
            raise BadStateError("state dict", f"its params do not fit VBParams ({err})") from err
        if device is not None:
            params = dataclasses.replace(params, device=device)
        model = cls(params)
        missing = [key for key in (*ARRAY_KEYS, *PENDING_KEYS) if key not in state]
        problem = f"missing {missing!r}" if missing else shape_problem(state)
        if problem:
            raise BadStateError("state dict", problem)
        # Formats before 3 saved λ itself: scale 1, offset 0, row sums summed afresh.
        model._lambda = LazyLambda.from_numpy(
            state["lambda"], state.get("lambda_row_sums"), float(state.get("lambda_scale", 1.0)),
            float(state.get("lambda_offset", 0.0)), model.device)
        model._codebook = Codebook(np.asarray(state["vocabulary"], dtype=np.int64).copy())
        model._topic_ids = np.asarray(state["topic_ids"], dtype=np.int64).copy()
        model._usage = torch.as_tensor(np.asarray(state["usage"], dtype=np.float64).copy(),
                                       device=model.device)
        model.n_updates_ = int(state["n_updates"])
        model.n_docs_seen_ = int(state["n_docs_seen"])
        model.n_nights_ = int(state.get("n_nights", 0))
        model._next_topic_id = int(state["next_topic_id"])
        model._rng.bit_generator.state = state["rng_state"]
        model._pending = PendingCodewords(
            ids=np.asarray(state["pending_ids"], dtype=np.int64).copy(),
            doc_freq=np.asarray(state["pending_doc_freq"], dtype=np.int64).copy(),
            tokens=np.asarray(state["pending_tokens"], dtype=np.float64).copy(),
            statistics=np.asarray(state["pending_statistics"], dtype=np.float64).copy(),
            last_night=np.asarray(state.get("pending_last_night",
                                            np.zeros(len(state["pending_ids"]), np.int64)),
                                  dtype=np.int64).copy())
        return model

    def save(self, target: str | os.PathLike[str] | IO[bytes]) -> None:
        """Write the state as one ``.npz`` file (see `models.vb.state`)."""
        write_state(self.state_dict(), target)

    @classmethod
    def load(cls, source: str | os.PathLike[str] | IO[bytes], *,
             device: str | None = None) -> Self:
        """Read a model written by `save`; `device` overrides the saved one."""
        return cls.from_state_dict(read_state(source), device=device)
