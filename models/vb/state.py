"""The on-disk format of an online VB LDA model (`models.vb.OnlineLDA`).

A state is a plain dict (see `OnlineLDA.state_dict`)::

    {
        "format": "awh.models.vb/3",
        "params": {...},              # VBParams as a dict of plain values
        # λ, the topic-word variational Dirichlet, as lambda_scale · lambda + lambda_offset
        # (`models.vb.lazy_lambda`):
        "lambda": ndarray (n_topics, n_codewords) float64,
        "lambda_row_sums": ndarray (n_topics,) float64,     # Σ_w lambda_kw, as kept
        "lambda_scale": float,
        "lambda_offset": float,
        "vocabulary": ndarray (n_codewords,) int64,          # codeword id of each λ column
        "topic_ids": ndarray (n_topics,) int64,              # stable id of each λ row
        "usage": ndarray (n_topics,) float64,                # expected tokens since the last prune
        # The codewords the low-pass filter holds back (`models.vb.low_pass`), sorted by id:
        "pending_ids": ndarray (n_pending,) int64,
        "pending_doc_freq": ndarray (n_pending,) int64,      # documents seen in so far
        "pending_tokens": ndarray (n_pending,) float64,      # tokens so far
        "pending_statistics": ndarray (n_topics, n_pending) float64,  # held-back Σ_d n_dw φ_dwk
        "pending_last_night": ndarray (n_pending,) int64,    # the night each was last seen on
        "n_updates": int,             # t, the mini-batch updates done so far
        "n_docs_seen": int,           # documents the model has learned from (seed included)
        "n_nights": int,              # nights learned (the seed's is night 0)
        "next_topic_id": int,         # the id the next added topic gets (ids are never reused)
        "rng_state": {...},           # numpy PCG64 bit-generator state (plain ints)
    }

On disk it is one compressed ``.npz`` file holding the arrays under their names and
everything else as a JSON string under ``meta``. It loads with ``numpy.load(allow_pickle=False)``
and needs neither torch nor this package to read: λ is ``lambda_scale * lambda +
lambda_offset``. States of formats 1 and 2 saved λ itself (read with scale 1, offset 0, the
row sums summed afresh) and no night counts (read as night 0). A state of the first format,
``awh.models.vb/1`` (written before the low-pass filter), has no pending arrays and reads as one
that holds nothing back; its params lack ``min_documents``, which then takes its default, 1 (no
filter), so that an older warehouse goes on as it was built. Likewise, params that lack
``new_topic_mass`` (saved before it) read as 0, topics added at the prior, and params that
lack ``retire_below`` as 0, every codeword kept.
"""

from __future__ import annotations

import json
import os
import zipfile
from typing import IO, Any

import numpy as np

from models.errors import ModelError

STATE_FORMAT = "awh.models.vb/3"
_FORMAT_2 = "awh.models.vb/2"
_FORMAT_1 = "awh.models.vb/1"
ARRAY_KEYS = ("lambda", "vocabulary", "topic_ids", "usage")
"""The arrays of every format (what ``awh check --quick`` looks for)."""
PENDING_KEYS = ("pending_ids", "pending_doc_freq", "pending_tokens", "pending_statistics")
"""The arrays format 2 adds."""
_ARRAY_DTYPES = {"lambda": np.float64, "vocabulary": np.int64, "topic_ids": np.int64,
                 "usage": np.float64, "pending_ids": np.int64, "pending_doc_freq": np.int64,
                 "pending_tokens": np.float64, "pending_statistics": np.float64,
                 "lambda_row_sums": np.float64, "pending_last_night": np.int64}
_DEFLATE_LEVEL = 1
_FORMAT_2_KEYS = tuple(k for k in _ARRAY_DTYPES
                       if k not in ("lambda_row_sums", "pending_last_night"))


class BadStateError(ModelError):
    """A saved VB state that cannot be read (wrong format, missing or inconsistent parts)."""

    def __init__(self, where: object, problem: str) -> None:
        self.where = where
        self.problem = problem
        super().__init__(f"cannot load the VB model state {where!r}: {problem}; "
                         "save it again with OnlineLDA.save()")


def write_state(state: dict[str, Any], target: str | os.PathLike[str] | IO[bytes]) -> None:
    """Write a state dict as one compressed ``.npz`` file (arrays + a JSON ``meta`` string).

    Parameters
    ----------
    state : dict
        As returned by `OnlineLDA.state_dict`.
    target : path or binary file object
        Where to write. A path is written as given (numpy adds no suffix to a path that already
        ends in ``.npz``).
    """
    meta = {key: value for key, value in state.items() if key not in _ARRAY_DTYPES}
    arrays = {key: np.ascontiguousarray(state[key], dtype=dtype)
              for key, dtype in _ARRAY_DTYPES.items()}
    # Deflated at level 1: the held-back arrays, most of a state, shrink to about 40 % (a
    # steady state of 115,000 held-back codewords: 13.6 MB, 5.0 MB in 0.35 s, where numpy's
    # savez_compressed, zlib's level 6, gave 4.8 MB in 0.82 s). As numpy's savez: one .npy
    # member per array, each dated 1980, so the same arrays give the same bytes.
    members = {"meta": np.array(json.dumps(meta))} | arrays
    with zipfile.ZipFile(target, "w", compression=zipfile.ZIP_DEFLATED,
                         compresslevel=_DEFLATE_LEVEL) as archive:
        for name, array in members.items():
            with archive.open(f"{name}.npy", "w", force_zip64=True) as member:
                np.lib.format.write_array(member, array, allow_pickle=False)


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
            keys = {STATE_FORMAT: tuple(_ARRAY_DTYPES), _FORMAT_2: _FORMAT_2_KEYS}.get(
                meta.get("format"), ARRAY_KEYS)
            missing = [key for key in keys if key not in archive.files]
            if missing:
                raise BadStateError(source, f"missing {missing!r}")
            arrays = {key: archive[key] for key in keys}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as err:
        # BadZipFile: a member cut short or changed (its CRC-32 no longer matches).
        raise BadStateError(source, f"not a readable .npz file ({err})") from err
    if meta.get("format") not in (STATE_FORMAT, _FORMAT_2, _FORMAT_1):
        raise BadStateError(source, f"format {meta.get('format')!r}, expected {STATE_FORMAT!r}")
    if meta["format"] == _FORMAT_1:  # nothing held back (see the module docstring)
        n_topics = arrays["lambda"].shape[0] if arrays["lambda"].ndim == 2 else 0
        arrays |= {"pending_ids": np.zeros(0, np.int64), "pending_doc_freq": np.zeros(0, np.int64),
                   "pending_tokens": np.zeros(0), "pending_statistics": np.zeros((n_topics, 0))}
    meta["format"] = STATE_FORMAT  # read as λ itself: scale 1, offset 0, row sums summed
    state = dict(meta)
    for key, value in arrays.items():
        if value.dtype != _ARRAY_DTYPES[key]:
            raise BadStateError(source, f"{key!r} has dtype {value.dtype}, expected "
                                        f"{np.dtype(_ARRAY_DTYPES[key])}")
        state[key] = value
    problem = shape_problem(state)
    if problem:
        raise BadStateError(source, problem)
    return state


def shape_problem(state: dict[str, Any]) -> str | None:
    """What is inconsistent in a state's array shapes, None if nothing."""
    lam = np.asarray(state["lambda"])
    n_topics, n_codewords = lam.shape if lam.ndim == 2 else (-1, -1)
    if (np.shape(state["vocabulary"]) != (n_codewords,)
            or np.shape(state["topic_ids"]) != (n_topics,)
            or np.shape(state["usage"]) != (n_topics,)):
        return "lambda, vocabulary, topic_ids and usage disagree in shape"
    n_pending = np.shape(state["pending_ids"])
    if (len(n_pending) != 1 or np.shape(state["pending_doc_freq"]) != n_pending
            or np.shape(state["pending_tokens"]) != n_pending
            or np.shape(state["pending_statistics"]) != (n_topics, *n_pending)):
        return "the pending codewords' arrays disagree in shape with each other or with lambda"
    if "lambda_row_sums" in state and np.shape(state["lambda_row_sums"]) != (n_topics,):
        return "lambda_row_sums disagrees in shape with lambda"
    if "pending_last_night" in state and np.shape(state["pending_last_night"]) != n_pending:
        return "pending_last_night disagrees in shape with pending_ids"
    return None
