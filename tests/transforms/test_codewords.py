"""Node labels, canonical texts, codeword ids and the bag of codewords of a document."""

from __future__ import annotations

import itertools
from collections import Counter

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from transforms.allen import ALLEN_RELATIONS
from transforms.codewords import (
    GraphPathParams,
    canonical_text,
    codeword_id,
    codeword_ids,
    document_codewords,
    node_labels,
)
from transforms.errors import InvalidParameterError, UnknownSubjectError
from transforms.graph import graph_paths, interval_arcs


def test_codeword_ids_are_stable():
    # Literal values computed once: a change here changes every codebook ever written.
    assert codeword_id("camera:hand:head-torso:dlf") == 4848612232985079719
    assert codeword_id("map:hand:sink:near|-,0 -m-> map:hand:sink:touch|0,0") == 1255988427339738229
    assert (
        codeword_id(
            "camera:shoulder:head-torso:clf -o-> camera:hand:head-torso:drf"
            " -d-> camera:hand:head-torso:dsb"
        )
        == -1269384463156004974
    )
    assert codeword_id("map:torso:fridge:medium|+,0 -=-> map:hand:fridge:near|-,0") == (
        -6053718279852446059
    )
    ids = codeword_ids(["camera:hand:head-torso:dlf", "x"])
    assert ids.dtype == np.int64 and ids[0] == 4848612232985079719


def test_canonical_text_and_labels():
    assert canonical_text(["a", "b", "c"], ["m", "o"]) == "a -m-> b -o-> c"
    assert canonical_text(["a"], []) == "a"
    labels = node_labels(
        ["camera", "map", "map"],
        ["left_shoulder", "right_hand", "torso"],
        ["head-torso", "sink", "fridge"],
        ["clf", "near|-,0", "medium|0,0"],
    )
    assert labels.tolist() == [
        "camera:shoulder:head-torso:clf",
        "map:hand:sink:near|-,0",
        "map:torso:fridge:medium|0,0",
    ]


def test_unknown_subject_is_refused_with_its_name():
    with pytest.raises(UnknownSubjectError, match="'left_knee'"):
        node_labels(["map"], ["left_knee"], ["sink"], ["near"])


def _document(spans):
    """Columns of a small document: rows (graph, subject, object) from a row number."""
    rows = [
        ("camera", "left_hand", "head-torso"),
        ("camera", "right_hand", "head-torso"),
        ("map", "left_hand", "sink"),
        ("map", "right_hand", "sink"),
    ]
    values = ["a", "b"]
    spans = sorted(spans, key=lambda s: (s[2], s[0]))
    return {
        "graph": [rows[r][0] for _, _, r, _ in spans],
        "subject": [rows[r][1] for _, _, r, _ in spans],
        "obj": [rows[r][2] for _, _, r, _ in spans],
        "value": [values[v] for _, _, _, v in spans],
        "start": [s for s, _, _, _ in spans],
        "end": [e for _, e, _, _ in spans],
    }


def brute_bag(doc, max_length, max_rows) -> Counter:
    """Every path of every graph spelt out, then counted by text."""
    labels = node_labels(doc["graph"], doc["subject"], doc["obj"], doc["value"]).tolist()
    rows = list(zip(doc["graph"], doc["subject"], doc["obj"], strict=True))
    bag = Counter()
    for graph in dict.fromkeys(doc["graph"]):
        members = [i for i, g in enumerate(doc["graph"]) if g == graph]
        arcs = interval_arcs([doc["start"][i] for i in members], [doc["end"][i] for i in members])
        arc_of = {
            (u, v): ALLEN_RELATIONS[r]
            for u, v, r in zip(arcs.src.tolist(), arcs.dst.tolist(), arcs.relation, strict=True)
        }
        for k in range(1, max_length + 1):
            for path in itertools.permutations(range(len(members)), k):
                steps = list(itertools.pairwise(path))
                if not all(step in arc_of for step in steps):
                    continue
                if len({rows[members[u]] for u in path}) > max_rows:
                    continue
                text = canonical_text(
                    [labels[members[u]] for u in path], [arc_of[step] for step in steps]
                )
                bag[text] += 1
    return bag


span = st.tuples(st.integers(0, 15), st.integers(0, 6), st.integers(0, 3), st.integers(0, 1)).map(
    lambda t: (t[0], t[0] + t[1], t[2], t[3])
)


@settings(max_examples=150, deadline=None)
@given(
    spans=st.lists(span, min_size=1, max_size=7),
    max_length=st.integers(1, 4),
    max_rows=st.integers(1, 2),
)
def test_document_bag_equals_brute_force(spans, max_length, max_rows):
    doc = _document(spans)
    bag = document_codewords(**doc, params=GraphPathParams(max_length, max_rows))
    want = brute_bag(doc, max_length, max_rows)
    assert dict(zip(bag.text.tolist(), bag.count.tolist(), strict=True)) == dict(want)
    assert bag.text.tolist() == sorted(want)
    assert bag.codeword_id.tolist() == [codeword_id(t) for t in bag.text]
    assert bag.length.tolist() == [t.count(" -") + 1 for t in bag.text]


def test_document_example_and_its_edges():
    # One hand touches the sink, then the other; the torso is near it all along.
    doc = {
        "graph": ["map", "map", "map", "map"],
        "subject": ["left_hand", "left_hand", "right_hand", "torso"],
        "obj": ["sink", "sink", "sink", "sink"],
        "value": ["near|-,0", "touch|0,0", "touch|0,0", "medium|0,0"],
        "start": [1, 5, 8, 1],
        "end": [4, 9, 12, 12],
    }
    bag = document_codewords(**doc)
    edges = set(
        zip(bag.edge_src.tolist(), bag.edge_dst.tolist(), bag.edge_allen.tolist(), strict=True)
    )
    # 0 and 3 start together at the earliest frame, 2 and 3 end together at the latest: no arc.
    # 0 is before 2: no arc either.
    assert edges == {(0, 1, "m"), (1, 2, "o"), (1, 3, "d")}
    bag_of = dict(zip(bag.text.tolist(), bag.count.tolist(), strict=True))
    assert bag_of["map:hand:sink:touch|0,0"] == 2  # two intervals, one text: counted twice
    assert bag_of["map:hand:sink:near|-,0 -m-> map:hand:sink:touch|0,0"] == 1
    assert bag_of["map:hand:sink:touch|0,0 -d-> map:torso:sink:medium|0,0"] == 1
    # left_hand, right_hand: two rows, so the 3-node path is kept with ρ = 2...
    assert (
        bag_of["map:hand:sink:near|-,0 -m-> map:hand:sink:touch|0,0 -o-> map:hand:sink:touch|0,0"]
        == 1
    )
    # ...and dropped with ρ = 1.
    narrow = document_codewords(**doc, params=GraphPathParams(max_rows=1))
    assert all(t.count(" -o-> ") == 0 for t in narrow.text)


def test_empty_document():
    bag = document_codewords([], [], [], [], [], [])
    assert len(bag.codeword_id) == 0 and len(bag.edge_src) == 0


@pytest.mark.parametrize(
    "bad",
    [{"max_length": 0}, {"max_rows": -1}, {"max_rows": True}, {"subject_types": {"left_hand": ""}}],
)
def test_graph_path_params_refuse_bad_values(bad):
    with pytest.raises(InvalidParameterError):
        GraphPathParams(**bad)


def test_graph_path_params_accept_a_mapping_of_subject_types():
    params = GraphPathParams(subject_types={"left_hand": "hand", "torso": "body"})
    assert params.subject_types == (("left_hand", "hand"), ("torso", "body"))
    hash(params)


def test_paths_of_a_whole_observation_are_enumerated_quickly():
    # 4 rows x 500 back-to-back intervals each, rows shifted against one another: dense overlaps.
    rng = np.random.default_rng(0)
    spans = []
    for row in range(4):
        cuts = np.sort(rng.choice(np.arange(1, 5000), size=499, replace=False))
        bounds = np.concatenate([[0], cuts, [5000]])
        spans += [(int(a), int(b) - 1, row) for a, b in itertools.pairwise(bounds)]
    start = np.array([s for s, _, _ in spans])
    end = np.array([e for _, e, _ in spans])
    rows = np.array([r for _, _, r in spans])
    arcs = interval_arcs(start, end)
    levels = graph_paths(len(spans), arcs, rows, max_length=4, max_rows=2)
    assert len(levels[0]) == 2000 and len(levels[3]) > 0
