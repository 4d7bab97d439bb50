"""Interval graphs and graph paths against brute force on small random graphs."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from transforms.allen import ALLEN_RELATIONS, CONVERSE, allen
from transforms.errors import InvalidParameterError
from transforms.graph import Arcs, graph_paths, interval_arcs

intervals = st.lists(
    st.tuples(st.integers(0, 20), st.integers(0, 8), st.integers(0, 3)).map(
        lambda t: (t[0], t[0] + t[1], t[2])  # start, end, row
    ),
    min_size=1,
    max_size=12,
)


def brute_arcs(start, end) -> set[tuple[int, int, str]]:
    """Every pair, tested one by one, as DESIGN §8 states the rules."""
    earliest, latest = min(start), max(end)
    arcs = set()
    for i, j in itertools.combinations(range(len(start)), 2):
        relation = allen(start[i], end[i], start[j], end[j])
        if relation in ("<", ">"):
            continue
        if start[i] == start[j] == earliest or end[i] == end[j] == latest:
            continue
        if relation in (">", "mi", "oi", "si", "di", "fi"):
            arcs.add((j, i, CONVERSE[relation]))
        else:
            arcs.add((i, j, relation))  # "=" goes from the smaller index: i < j
    return arcs


def brute_paths(n_nodes, arcs: Arcs, rows, max_length, max_rows) -> set[tuple[int, ...]]:
    """Depth-first search of every simple path, checking each condition explicitly."""
    out_arcs = {u: [] for u in range(n_nodes)}
    for u, v in zip(arcs.src.tolist(), arcs.dst.tolist(), strict=True):
        out_arcs[u].append(v)
    found = set()

    def walk(path):
        if len(set(rows[u] for u in path)) > max_rows:
            return
        found.add(tuple(path))
        if len(path) == max_length:
            return
        for v in out_arcs[path[-1]]:
            if v not in path:
                walk([*path, v])

    for u in range(n_nodes):
        walk([u])
    return found


@settings(max_examples=300, deadline=None)
@given(spans=intervals)
def test_interval_arcs_equal_brute_force(spans):
    start = [s for s, _, _ in spans]
    end = [e for _, e, _ in spans]
    arcs = interval_arcs(start, end)
    got = set(
        zip(
            arcs.src.tolist(),
            arcs.dst.tolist(),
            [ALLEN_RELATIONS[c] for c in arcs.relation],
            strict=True,
        )
    )
    assert len(got) == len(arcs)  # no arc twice
    assert got == brute_arcs(start, end)
    assert set(ALLEN_RELATIONS[c] for c in arcs.relation) <= {"m", "o", "s", "d", "f", "="}


@settings(max_examples=300, deadline=None)
@given(
    spans=intervals,
    max_length=st.integers(1, 4),
    max_rows=st.integers(1, 3),
)
def test_graph_paths_equal_brute_force(spans, max_length, max_rows):
    start = [s for s, _, _ in spans]
    end = [e for _, e, _ in spans]
    rows = [r for _, _, r in spans]
    arcs = interval_arcs(start, end)
    levels = graph_paths(len(spans), arcs, rows, max_length, max_rows)
    assert len(levels) == max_length
    got = []
    for k, level in enumerate(levels, start=1):
        assert level.nodes.shape == (len(level), k)
        assert level.arcs.shape == (len(level), k - 1)
        # Each step's arc joins the two nodes it sits between.
        for step in range(k - 1):
            assert (arcs.src[level.arcs[:, step]] == level.nodes[:, step]).all()
            assert (arcs.dst[level.arcs[:, step]] == level.nodes[:, step + 1]).all()
        got += [tuple(p) for p in level.nodes.tolist()]
    assert len(got) == len(set(got))
    assert set(got) == brute_paths(len(spans), arcs, rows, max_length, max_rows)


def test_no_arc_inside_the_starting_or_ending_sets():
    # Intervals 0 and 1 both start at the earliest frame; 2 and 3 both end at the latest.
    arcs = interval_arcs([0, 0, 3, 5], [4, 6, 9, 9])
    pairs = set(zip(arcs.src.tolist(), arcs.dst.tolist(), strict=True))
    assert (0, 1) not in pairs and (1, 0) not in pairs
    assert (2, 3) not in pairs and (3, 2) not in pairs
    assert (0, 2) in pairs  # [0,4] overlaps [3,9]


def test_a_long_chain_is_fast_and_linear():
    # 20,000 back-to-back intervals on two alternating rows: every path is a run of the chain.
    n = 20_000
    start = np.arange(n) * 5
    arcs = interval_arcs(start, start + 4)
    assert len(arcs) == n - 1
    levels = graph_paths(n, arcs, np.arange(n) % 2, max_length=4, max_rows=2)
    assert [len(level) for level in levels] == [n, n - 1, n - 2, n - 3]


@pytest.mark.parametrize("bad", [{"max_length": 0}, {"max_rows": 0}, {"max_length": 2.0}])
def test_graph_paths_refuse_bad_limits(bad):
    arcs = interval_arcs([0], [1])
    with pytest.raises(InvalidParameterError):
        graph_paths(1, arcs, [0], **bad)
