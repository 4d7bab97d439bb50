"""Graph paths as codewords: labels, canonical text, ids and the bag of one document (DESIGN §8).

A node's label is ``graph:subject_type:object:value``, e.g. ``map:hand:sink:near|-,0`` or
``camera:shoulder:head-torso:clf``: the subject joint is replaced by its type (left and right
hands are both ``hand``), so that a codeword means the same whichever hand did it. A path's
canonical text joins its node labels with its arc labels, ``n0 -m-> n1 -o-> n2``; its id is the
8-byte BLAKE2b digest of that text read as a signed little-endian int64, so that ids are stable
across runs, machines and nights. The count of a codeword in a document is the number of
distinct paths with that text.

Paths are grouped by text without building a string per path: each path gets an integer key,
built column by column from the label codes of its nodes and the relation codes of its arcs,
and only one representative path per distinct key is spelt out and hashed.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from transforms.allen import ALLEN_RELATIONS
from transforms.errors import InvalidParameterError, LengthMismatchError, UnknownSubjectError
from transforms.graph import Arcs, PathLevel, graph_paths, interval_arcs

__all__ = [
    "SUBJECT_TYPES",
    "DocumentCodewords",
    "GraphPathParams",
    "canonical_text",
    "codeword_id",
    "codeword_ids",
    "document_codewords",
    "node_labels",
]

SUBJECT_TYPES = {
    "left_hand": "hand",
    "right_hand": "hand",
    "left_shoulder": "shoulder",
    "right_shoulder": "shoulder",
    "torso": "torso",
}
"""The subject type of each subject joint, as node labels show it (the paper's types)."""


@dataclass(frozen=True)
class GraphPathParams:
    """Which graph paths become codewords.

    Parameters
    ----------
    max_length : int, default 4
        η: the most nodes in a path.
    max_rows : int, default 2
        ρ: the most distinct rows (subject-object pairs) a path may involve.
    subject_types : mapping of str to str, default :data:`SUBJECT_TYPES`
        The type of each subject joint; stored as a tuple of (joint, type) pairs.
    """

    max_length: int = 4
    max_rows: int = 2
    subject_types: tuple[tuple[str, str], ...] = tuple(SUBJECT_TYPES.items())

    def __post_init__(self) -> None:
        for name in ("max_length", "max_rows"):
            value = getattr(self, name)
            # The codebook stores a codeword's length as int8, hence the upper bound.
            if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= 127:
                raise InvalidParameterError(name, value, "an integer from 1 to 127")
        pairs = self.subject_types
        if isinstance(pairs, Mapping):
            pairs = tuple(pairs.items())
        pairs = tuple(tuple(pair) for pair in pairs)
        if not all(
            len(pair) == 2 and all(isinstance(x, str) and x and ":" not in x for x in pair)
            for pair in pairs
        ):
            raise InvalidParameterError(
                "subject_types", self.subject_types, "a table of joint = type words without ':'"
            )
        object.__setattr__(self, "subject_types", pairs)


@dataclass(frozen=True)
class DocumentCodewords:
    """The bag of codewords of one document, and the arcs of its interval graphs.

    Attributes
    ----------
    codeword_id : ndarray of int64, shape (W,)
        Id of each distinct codeword (see :func:`codeword_id`).
    text : ndarray of str, shape (W,)
        Its canonical text; rows are sorted by it.
    length : ndarray of int8, shape (W,)
        Its number of nodes.
    count : ndarray of int64, shape (W,)
        The number of distinct paths of the document with that text.
    edge_src, edge_dst : ndarray of int64, shape (E,)
        The arcs of the document's interval graphs, as positions of the input intervals.
    edge_allen : ndarray of str, shape (E,)
        The normalised Allen relation of each arc (``m o s d f =``).
    """

    codeword_id: NDArray[np.int64]
    text: NDArray[np.str_]
    length: NDArray[np.int8]
    count: NDArray[np.int64]
    edge_src: NDArray[np.int64]
    edge_dst: NDArray[np.int64]
    edge_allen: NDArray[np.str_]


def codeword_id(text: str) -> int:
    """Stable id of a canonical text: its 8-byte BLAKE2b digest, read as a little-endian int64."""
    digest = hashlib.blake2b(text.encode("utf-8"), digest_size=8).digest()
    return int.from_bytes(digest, "little", signed=True)


def codeword_ids(texts: Iterable[str]) -> NDArray[np.int64]:
    """:func:`codeword_id` of each text, as an int64 array."""
    return np.fromiter((codeword_id(t) for t in texts), dtype=np.int64)


def canonical_text(labels: Sequence[str], relations: Sequence[str]) -> str:
    """A path's text: ``labels[0] -relations[0]-> labels[1] ...``.

    Parameters
    ----------
    labels : sequence of str, length k
        Node labels of the path, in order.
    relations : sequence of str, length k - 1
        The Allen relation of each arc.
    """
    if len(relations) != len(labels) - 1:
        raise LengthMismatchError(
            "path labels and arcs (one arc fewer)",
            {"labels": len(labels), "relations": len(relations)},
        )
    parts = [labels[0]]
    for relation, label in zip(relations, labels[1:], strict=True):
        parts.append(f" -{relation}-> {label}")
    return "".join(parts)


def node_labels(
    graph: ArrayLike,
    subject: ArrayLike,
    obj: ArrayLike,
    value: ArrayLike,
    subject_types: Mapping[str, str] | None = None,
) -> NDArray[np.str_]:
    """The label ``graph:subject_type:object:value`` of each interval.

    Parameters
    ----------
    graph, subject, obj, value : array_like of str, shape (N,)
        The columns of the ``qsr_intervals`` table.
    subject_types : mapping of str to str, optional
        Joint to subject type; :data:`SUBJECT_TYPES` by default.

    Returns
    -------
    ndarray of str, shape (N,)
    """
    types = SUBJECT_TYPES if subject_types is None else subject_types
    subjects = np.asarray(subject, dtype=str)
    known, inverse = np.unique(subjects, return_inverse=True)
    for name in known:
        if name not in types:
            raise UnknownSubjectError(str(name), tuple(types))
    subject_type = np.array([types[name] for name in known], dtype=str)[inverse]
    columns = [np.asarray(graph, dtype=str), subject_type, np.asarray(obj, dtype=str)]
    labels = np.asarray(value, dtype=str)
    for column in reversed(columns):
        labels = np.char.add(np.char.add(column, ":"), labels)
    return labels


def _level_keys(
    level: PathLevel, label_code: NDArray[np.int64], relation_code: NDArray[np.int8], n_labels: int
) -> NDArray[np.int64]:
    """One integer per path of ``level``, equal for two paths exactly when their texts are.

    Column by column, the key so far is combined with the next arc's relation and node's label
    and renumbered densely with ``np.unique``, so that the numbers stay small (no overflow
    however long the paths) and equal prefixes share a number.
    """
    key = label_code[level.nodes[:, 0]].astype(np.int64)
    for column in range(1, level.nodes.shape[1]):
        relation = relation_code[level.arcs[:, column - 1]].astype(np.int64)
        label = label_code[level.nodes[:, column]]
        combined = (key * len(ALLEN_RELATIONS) + relation) * n_labels + label
        _, key = np.unique(combined, return_inverse=True)
    return key


def _add_graph_paths(
    bag: dict[str, tuple[int, int]],
    levels: list[PathLevel],
    arcs: Arcs,
    label_code: NDArray[np.int64],
    label_strings: list[str],
) -> None:
    """Count the paths of one graph into ``bag`` (text -> (count, length)), by text.

    Only one representative path per distinct key is spelt out and hashed later.
    """
    arrows = [f" -{name}-> " for name in ALLEN_RELATIONS]
    for level in levels:
        if len(level) == 0:
            continue
        keys = _level_keys(level, label_code, arcs.relation, len(label_strings))
        _, representative, key_counts = np.unique(keys, return_index=True, return_counts=True)
        nodes = label_code[level.nodes[representative]].tolist()
        steps = arcs.relation[level.arcs[representative]].tolist()
        for node_codes, step_codes, count in zip(nodes, steps, key_counts.tolist(), strict=True):
            parts = [label_strings[node_codes[0]]]
            for relation, node in zip(step_codes, node_codes[1:], strict=True):
                parts += (arrows[relation], label_strings[node])
            text = "".join(parts)  # canonical_text, without its checks, in the hot loop
            previous, _ = bag.get(text, (0, 0))
            bag[text] = (previous + count, len(node_codes))


def document_codewords(
    graph: ArrayLike,
    subject: ArrayLike,
    obj: ArrayLike,
    value: ArrayLike,
    start: ArrayLike,
    end: ArrayLike,
    params: GraphPathParams | None = None,
) -> DocumentCodewords:
    """Interval graphs, graph paths and the bag of codewords of one document.

    One interval graph is built per distinct ``graph`` value (camera, map); their paths are
    pooled into one bag.

    Parameters
    ----------
    graph, subject, obj, value : array_like of str, shape (N,)
        The intervals of the document (the ``qsr_intervals`` columns). A row is one
        (graph, subject, object) triple; intervals should be ordered by row (as
        :func:`transforms.intervals.episodes` orders them), since ``=`` arcs follow that order.
    start, end : array_like of int, shape (N,)
        First and last frame of each interval, inclusive.
    params : GraphPathParams, optional
        η, ρ and the subject types; the paper's defaults if omitted.

    Returns
    -------
    DocumentCodewords
    """
    params = GraphPathParams() if params is None else params
    columns = {
        "graph": np.asarray(graph, dtype=str),
        "subject": np.asarray(subject, dtype=str),
        "obj": np.asarray(obj, dtype=str),
        "value": np.asarray(value, dtype=str),
        "start": np.asarray(start, dtype=np.int64),
        "end": np.asarray(end, dtype=np.int64),
    }
    sizes = {name: column.size for name, column in columns.items()}
    if len(set(sizes.values())) > 1 or any(c.ndim != 1 for c in columns.values()):
        raise LengthMismatchError("interval columns", sizes)
    if columns["start"].size == 0:
        no_ints = np.zeros(0, dtype=np.int64)
        no_text = np.zeros(0, dtype=str)
        return DocumentCodewords(
            no_ints, no_text, no_ints.astype(np.int8), no_ints, no_ints, no_ints, no_text
        )

    labels = node_labels(
        columns["graph"], columns["subject"], columns["obj"], columns["value"],
        dict(params.subject_types),
    )  # fmt: skip
    label_strings, label_code = np.unique(labels, return_inverse=True)
    label_strings = label_strings.tolist()
    # A row is a (graph, subject, object) triple; only equality of rows matters for ρ.
    triples = np.stack([columns["graph"], columns["subject"], columns["obj"]], axis=1)
    _, row_code = np.unique(triples, axis=0, return_inverse=True)
    row_code = row_code.reshape(-1)

    bag: dict[str, tuple[int, int]] = {}
    edges: list[tuple[NDArray, NDArray, NDArray]] = []
    graphs, first_seen = np.unique(columns["graph"], return_index=True)
    for name in graphs[np.argsort(first_seen)]:
        members = np.flatnonzero(columns["graph"] == name)
        arcs = interval_arcs(columns["start"][members], columns["end"][members])
        edges.append((members[arcs.src], members[arcs.dst], arcs.relation))
        levels = graph_paths(
            len(members), arcs, row_code[members], params.max_length, params.max_rows
        )
        _add_graph_paths(bag, levels, arcs, label_code[members], label_strings)

    texts = sorted(bag)
    src, dst, relation = (np.concatenate(parts) for parts in zip(*edges, strict=True))
    return DocumentCodewords(
        codeword_id=codeword_ids(texts),
        text=np.array(texts, dtype=str),
        length=np.array([bag[t][1] for t in texts], dtype=np.int8),
        count=np.array([bag[t][0] for t in texts], dtype=np.int64),
        edge_src=src.astype(np.int64),
        edge_dst=dst.astype(np.int64),
        edge_allen=np.array(ALLEN_RELATIONS, dtype=str)[relation.astype(np.intp)],
    )
