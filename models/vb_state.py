"""The on-disk format of an online VB LDA model (`models.vb.OnlineLDA`).

A state is a plain dict (see `OnlineLDA.state_dict`)::

    {
        "format": "awh.models.vb/1",
        "params": {...},              # VBParams as a dict of plain values
        "lambda": ndarray (n_topics, n_codewords) float64,   # λ, topic-word variational Dirichlet
        "vocabulary": ndarray (n_codewords,) int64,          # codeword id of each λ column
        "topic_ids": ndarray (n_topics,) int64,              # stable id of each λ row
        "usage": ndarray (n_topics,) float64,                # expected tokens since the last prune
        "n_updates": int,             # t, the mini-batch updates done so far
        "n_docs_seen": int,           # documents the model has learned from (seed included)
        "next_topic_id": int,         # the id the next added topic gets (ids are never reused)
        "rng_state": {...},           # numpy PCG64 bit-generator state (plain ints)
    }

On disk it is one uncompressed ``.npz`` file holding the four arrays under their names and
everything else as a JSON string under ``meta``. It loads with ``numpy.load(allow_pickle=False)``
and needs neither torch nor this package to read.
"""

from __future__ import annotations

import json
import os
import zipfile
from typing import IO, Any

import numpy as np

from models.errors import ModelError

STATE_FORMAT = "awh.models.vb/1"
ARRAY_KEYS = ("lambda", "vocabulary", "topic_ids", "usage")
_ARRAY_DTYPES = {"lambda": np.float64, "vocabulary": np.int64, "topic_ids": np.int64,
                 "usage": np.float64}


class BadStateError(ModelError):
    """A saved VB state that cannot be read (wrong format, missing or inconsistent parts)."""

    def __init__(self, where: object, problem: str) -> None:
        self.where = where
        self.problem = problem
        super().__init__(f"cannot load the VB model state {where!r}: {problem}; "
                         "save it again with OnlineLDA.save()")


def write_state(state: dict[str, Any], target: str | os.PathLike[str] | IO[bytes]) -> None:
    """Write a state dict as one ``.npz`` file (arrays + a JSON ``meta`` string).

    Parameters
    ----------
    state : dict
        As returned by `OnlineLDA.state_dict`.
    target : path or binary file object
        Where to write. A path is written as given (numpy adds no suffix to a path that already
        ends in ``.npz``).
    """
    meta = {key: value for key, value in state.items() if key not in ARRAY_KEYS}
    arrays = {key: np.ascontiguousarray(state[key], dtype=_ARRAY_DTYPES[key])
              for key in ARRAY_KEYS}
    np.savez(target, meta=np.array(json.dumps(meta)), **arrays)


def read_state(source: str | os.PathLike[str] | IO[bytes]) -> dict[str, Any]:
    """Read a state dict written by `write_state`.

    Raises
    ------
    BadStateError
        If the file is not a VB state of this format, or is cut short or damaged.
    """
    if (isinstance(source, str | os.PathLike) and os.path.isfile(source)
            and not zipfile.is_zipfile(source)):
        # numpy would take it for a pickle, and say to load it unsafely.
        raise BadStateError(source, "not a readable .npz file: no zip archive (cut short, or "
                                    "overwritten)")
    try:
        with np.load(source, allow_pickle=False) as archive:
            missing = [key for key in (*ARRAY_KEYS, "meta") if key not in archive.files]
            if missing:
                raise BadStateError(source, f"missing {missing!r}")
            meta = json.loads(str(archive["meta"]))
            arrays = {key: archive[key] for key in ARRAY_KEYS}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as err:
        # BadZipFile: a member cut short or changed (its CRC-32 no longer matches).
        raise BadStateError(source, f"not a readable .npz file ({err})") from err
    if meta.get("format") != STATE_FORMAT:
        raise BadStateError(source, f"format {meta.get('format')!r}, expected {STATE_FORMAT!r}")
    state = dict(meta)
    for key, value in arrays.items():
        if value.dtype != _ARRAY_DTYPES[key]:
            raise BadStateError(source, f"{key!r} has dtype {value.dtype}, expected "
                                        f"{np.dtype(_ARRAY_DTYPES[key])}")
        state[key] = value
    n_topics, n_codewords = state["lambda"].shape if state["lambda"].ndim == 2 else (-1, -1)
    if (state["vocabulary"].shape != (n_codewords,) or state["topic_ids"].shape != (n_topics,)
            or state["usage"].shape != (n_topics,)):
        raise BadStateError(source, "lambda, vocabulary, topic_ids and usage disagree in shape")
    return state
