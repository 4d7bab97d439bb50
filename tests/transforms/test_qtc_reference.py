"""QTC against a plain transcription of QSRlib's double cross, on random tracks.

QSRlib's own vectors (data1) have integer points and no quantisation; this test covers float
tracks, static objects and a positive quantisation factor. The reference is QSRlib's
``_create_qtc_representation`` and ``_test_constraint``, transcribed for one step.
"""

from __future__ import annotations

import numpy as np
import pytest

from transforms.qtc import qtc_b, qtc_bc, qtc_c


def _side(pos, line, quantisation, side=False):
    """QSRlib ``_test_constraint``, as written there (with ``numpy.linalg.det``)."""
    x0, y0 = pos
    (x1, y1), (x2, y2) = line
    test = (x0 - x1) * (y2 - y1) - (x2 - x1) * (y0 - y1)
    vector = np.array(line[1]) - np.array(line[0])
    with np.errstate(invalid="ignore", divide="ignore"):
        d = abs(np.linalg.det(np.array([vector, np.array(pos) - np.array(line[0])]))) / (
            np.linalg.norm(vector)
        )
    res = 0
    if test > 0 and abs(d) > quantisation:
        res = -1
    elif test < 0 and abs(d) > quantisation:
        res = 1
    return -res if side else res


def qsrlib_qtc(k0, k1, l0, l1, quantisation):
    """QSRlib ``_create_qtc_representation`` for one step: [q1, q2, q4, q5]."""
    k0, k1, l0, l1 = (np.asarray(p, dtype=float) for p in (k0, k1, l0, l1))
    rl_ext = [k0 + (k0 - l0) / 2, l0 + (l0 - k0) / 2]
    d = l0 - k0
    rot = [k0, np.array([k0[0] + -1 * d[1], k0[1] + d[0]])]
    trans_k = [rot[0] + (rot[0] - rot[1]) / 2, rot[1] + (rot[0] - rot[1]) / 2]
    trans_l = [trans_k[0] + d, trans_k[1] + d]
    q1 = _side(k1, trans_k, quantisation)
    q4 = _side(k1, rl_ext, quantisation, side=True)
    q2 = _side(l1, [trans_l[1], trans_l[0]], quantisation)
    q5 = _side(l1, [rl_ext[1], rl_ext[0]], quantisation, side=True)
    return [q1, q2, q4, q5]


def _text(components):
    return ",".join({-1: "-", 0: "0", 1: "+"}[c] for c in components)


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("quantisation", [0.0, 0.01, 0.1])
def test_qtc_matches_qsrlib_double_cross(seed, quantisation):
    rng = np.random.default_rng(seed)
    n = 60
    k = np.cumsum(rng.normal(0, 0.05, size=(n, 2)), axis=0)
    moving = np.cumsum(rng.normal(0, 0.05, size=(n, 2)), axis=0) + 1.0
    static = np.tile(rng.normal(0, 1, 2), (n, 1))
    for l in (moving, static):  # noqa: E741
        want = [qsrlib_qtc(k[t - 1], k[t], l[t - 1], l[t], quantisation) for t in range(1, n)]
        if l is static:
            # A static object is always 0 (DESIGN §8). QSRlib, with a quantisation of 0, reads
            # the rounding noise of its double cross (1e-17) as motion here; that is not kept.
            want = [[q1, 0, q4, 0] for q1, _, q4, _ in want]
        distance = np.linalg.norm(k[1:] - l[1:], axis=1)
        assert qtc_c(k, l, quantisation).tolist() == [_text(w) for w in want]
        assert qtc_b(k, l, quantisation).tolist() == [_text(w[:2]) for w in want]
        assert qtc_bc(k, l, quantisation, 1.22).tolist() == [
            _text(w[:2]) if dist > 1.22 else _text(w)
            for w, dist in zip(want, distance, strict=True)
        ]
