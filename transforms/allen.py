"""Allen's interval algebra over discrete frames, as QSRlib's ``get_allen_relation`` (DESIGN §8).

Intervals are inclusive frame ranges ``[start, end]``. Two intervals *meet* when one starts on
the frame after the other ends (``s2 - 1 == e1``): in discrete time there is no gap between them.
The relations are tested in QSRlib's order, which decides the few cases where two tests hold:
``m, mi, =, <, >, o, oi, d, di, s, si, f, fi``.

Relations are coded as small integers, indices into :data:`ALLEN_RELATIONS`, so that whole
arrays of pairs can be classified at once.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from transforms.errors import LengthMismatchError

__all__ = [
    "ALLEN_RELATIONS",
    "CONVERSE",
    "NORMAL_RELATIONS",
    "allen",
    "allen_codes",
    "converse_codes",
    "normalise",
]

ALLEN_RELATIONS = ("<", ">", "m", "mi", "o", "oi", "s", "si", "d", "di", "f", "fi", "=")
"""The 13 relations, in QSRlib's order; a relation's code is its index here."""

CONVERSE = {
    "<": ">", ">": "<", "m": "mi", "mi": "m", "o": "oi", "oi": "o",
    "s": "si", "si": "s", "d": "di", "di": "d", "f": "fi", "fi": "f", "=": "=",
}  # fmt: skip
"""The converse of each relation: ``allen(b, a) == CONVERSE[allen(a, b)]``."""

NORMAL_RELATIONS = ("<", "m", "o", "s", "d", "f", "=")
"""The relations an arc of the interval graph can carry once normalised (``<`` never does)."""

_CODE = {name: code for code, name in enumerate(ALLEN_RELATIONS)}
_CONVERSE_CODES = np.array([_CODE[CONVERSE[name]] for name in ALLEN_RELATIONS], dtype=np.int8)
# The relations whose arc is turned around: "a > b" is stored as "b < a", and so on.
_INVERSE = np.isin(
    np.arange(len(ALLEN_RELATIONS)), [_CODE[r] for r in (">", "mi", "oi", "si", "di", "fi")]
)


def allen(s1: int, e1: int, s2: int, e2: int) -> str:
    """The Allen relation of interval ``[s1, e1]`` to interval ``[s2, e2]`` (inclusive frames).

    Parameters
    ----------
    s1, e1 : int
        First and last frame of the first interval, ``s1 <= e1``.
    s2, e2 : int
        First and last frame of the second interval, ``s2 <= e2``.

    Returns
    -------
    str
        One of :data:`ALLEN_RELATIONS`, e.g. ``"m"`` for ``allen(0, 4, 5, 9)``.
    """
    if s2 - 1 == e1:
        return "m"
    if s1 - 1 == e2:
        return "mi"
    if s1 == s2 and e1 == e2:
        return "="
    if s2 > e1:
        return "<"
    if s1 > e2:
        return ">"
    if s1 < s2 <= e1 < e2:
        return "o"
    if s2 < s1 <= e2 < e1:
        return "oi"
    if s1 > s2 and e1 < e2:
        return "d"
    if s1 < s2 and e1 > e2:
        return "di"
    if s1 == s2:
        return "s" if e1 < e2 else "si"
    # Only the "finishes" pair is left: e1 == e2 and s1 != s2.
    return "f" if s1 > s2 else "fi"


def allen_codes(s1: ArrayLike, e1: ArrayLike, s2: ArrayLike, e2: ArrayLike) -> NDArray[np.int8]:
    """:func:`allen` over arrays of interval pairs, as codes into :data:`ALLEN_RELATIONS`.

    Parameters
    ----------
    s1, e1, s2, e2 : array_like of int, shape (P,)
        Inclusive first and last frames of the first and second interval of each pair.

    Returns
    -------
    ndarray of int8, shape (P,)
        The relation code of each pair.
    """
    s1, e1, s2, e2 = (np.asarray(a, dtype=np.int64) for a in (s1, e1, s2, e2))
    lengths = {"s1": s1.size, "e1": e1.size, "s2": s2.size, "e2": e2.size}
    if len(set(lengths.values())) > 1:
        raise LengthMismatchError("interval bounds", lengths)
    # np.select takes the first condition that holds, which is QSRlib's order of tests.
    conditions = [
        s2 - 1 == e1,
        s1 - 1 == e2,
        (s1 == s2) & (e1 == e2),
        s2 > e1,
        s1 > e2,
        (s1 < s2) & (s2 <= e1) & (e1 < e2),
        (s2 < s1) & (s1 <= e2) & (e2 < e1),
        (s1 > s2) & (e1 < e2),
        (s1 < s2) & (e1 > e2),
        (s1 == s2) & (e1 < e2),
        (s1 == s2) & (e1 > e2),
        (e1 == e2) & (s1 > s2),
    ]
    choices = [_CODE[r] for r in ("m", "mi", "=", "<", ">", "o", "oi", "d", "di", "s", "si", "f")]
    return np.select(conditions, choices, default=_CODE["fi"]).astype(np.int8)


def converse_codes(codes: ArrayLike) -> NDArray[np.int8]:
    """The converse of each relation code (``<`` for ``>``, ``mi`` for ``m``, ...)."""
    return _CONVERSE_CODES[np.asarray(codes, dtype=np.intp)]


def normalise(
    src: ArrayLike, dst: ArrayLike, codes: ArrayLike
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int8]]:
    """Direct each arc so that it carries one of :data:`NORMAL_RELATIONS`.

    An arc ``a -r-> b`` with ``r`` in ``> mi oi si di fi`` becomes ``b -r'-> a`` with ``r'`` the
    converse (``< m o s d f``); an arc labelled ``=`` goes from the smaller node index to the
    larger (nodes are numbered in row order, so this is "directed by row order").

    Parameters
    ----------
    src, dst : array_like of int, shape (P,)
        Node indices of each pair, the relation being that of ``src`` to ``dst``.
    codes : array_like of int, shape (P,)
        Relation codes, as :func:`allen_codes` returns them.

    Returns
    -------
    src, dst : ndarray of int64, shape (P,)
    codes : ndarray of int8, shape (P,)
    """
    src = np.asarray(src, dtype=np.int64)
    dst = np.asarray(dst, dtype=np.int64)
    codes = np.asarray(codes, dtype=np.int8)
    swap = _INVERSE[codes] | ((codes == _CODE["="]) & (src > dst))
    new_src = np.where(swap, dst, src)
    new_dst = np.where(swap, src, dst)
    return new_src, new_dst, np.where(swap, _CONVERSE_CODES[codes], codes).astype(np.int8)
