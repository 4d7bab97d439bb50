"""Allen's relations over discrete inclusive intervals, and the normalisation of arcs."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from transforms.allen import (
    ALLEN_RELATIONS,
    CONVERSE,
    allen,
    allen_codes,
    converse_codes,
    normalise,
)

interval = st.tuples(st.integers(0, 30), st.integers(0, 12)).map(lambda p: (p[0], p[0] + p[1]))


@pytest.mark.parametrize(
    ("a", "b", "expected"),
    [
        ((0, 4), (5, 9), "m"),  # b starts on the frame after a ends
        ((5, 9), (0, 4), "mi"),
        ((2, 6), (2, 6), "="),
        ((0, 3), (5, 9), "<"),
        ((5, 9), (0, 3), ">"),
        ((0, 5), (5, 9), "o"),  # sharing one frame is an overlap in discrete time
        ((0, 5), (3, 9), "o"),
        ((3, 9), (0, 5), "oi"),
        ((3, 5), (2, 9), "d"),
        ((2, 9), (3, 5), "di"),
        ((2, 5), (2, 9), "s"),
        ((2, 9), (2, 5), "si"),
        ((4, 9), (2, 9), "f"),
        ((2, 9), (4, 9), "fi"),
        ((3, 3), (4, 4), "m"),  # single frames
        ((3, 3), (3, 3), "="),
    ],
)
def test_allen_cases(a, b, expected):
    assert allen(*a, *b) == expected
    assert ALLEN_RELATIONS[allen_codes([a[0]], [a[1]], [b[0]], [b[1]])[0]] == expected


@settings(max_examples=500, deadline=None)
@given(a=interval, b=interval)
def test_allen_of_swapped_intervals_is_the_converse(a, b):
    forward, backward = allen(*a, *b), allen(*b, *a)
    assert backward == CONVERSE[forward]


def test_vectorised_allen_agrees_with_the_scalar_one_on_all_small_pairs():
    spans = [(s, e) for s in range(6) for e in range(s, 6)]
    pairs = [(a, b) for a in spans for b in spans]
    s1, e1 = np.array([a for a, _ in pairs]).T
    s2, e2 = np.array([b for _, b in pairs]).T
    codes = allen_codes(s1, e1, s2, e2)
    assert [ALLEN_RELATIONS[c] for c in codes] == [allen(*a, *b) for a, b in pairs]
    assert (converse_codes(codes) == allen_codes(s2, e2, s1, e1)).all()
    assert set(ALLEN_RELATIONS[c] for c in codes) == set(ALLEN_RELATIONS)


def test_normalise_turns_inverse_relations_around_and_orders_equal_ones():
    code = {name: i for i, name in enumerate(ALLEN_RELATIONS)}
    names = [">", "mi", "oi", "si", "di", "fi", "m", "=", "="]
    src = np.array([0, 0, 0, 0, 0, 0, 0, 5, 1])
    dst = np.array([1, 2, 3, 4, 5, 6, 7, 2, 3])
    new_src, new_dst, new_codes = normalise(src, dst, [code[n] for n in names])
    assert [ALLEN_RELATIONS[c] for c in new_codes] == ["<", "m", "o", "s", "d", "f", "m", "=", "="]
    assert new_src.tolist() == [1, 2, 3, 4, 5, 6, 0, 2, 1]
    assert new_dst.tolist() == [0, 0, 0, 0, 0, 0, 7, 5, 3]
