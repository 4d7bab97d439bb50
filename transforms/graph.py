"""Interval graphs and their graph paths (DESIGN §8; the paper's §4.2).

An interval graph has a node per interval and a directed arc between every two intervals that
are temporally connected (any Allen relation but before/after), labelled with the normalised
relation (``m o s d f =``). No arc joins two intervals that both start at the graph's earliest
start, or both end at its latest end (the paper's starting and ending sets I- and I+).

A graph path is a sequence of 1 to η nodes joined by arcs, whose nodes involve at most ρ distinct
rows. Two facts make the enumeration cheap:

* Arcs only join intervals that overlap or meet, so the arcs are found by one sweep over the
  intervals sorted by start, never by testing all pairs.
* The graph is acyclic: along every normalised arc the key (end, -start, node index) strictly
  increases (``m o s d`` end later, ``f`` ends together but starts later, ``=`` goes to the larger
  index). Every directed walk is therefore a simple path, and paths can be grown one arc at a
  time without checking for repeated nodes. The row limit ρ only tightens as a path grows, so a
  prefix over the limit is dropped with all its extensions.

Paths are grown level by level as whole arrays: each level holds one row per path (its node
indices), and the next level repeats each row once per out-arc of its last node.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from transforms.allen import allen_codes, normalise
from transforms.errors import InvalidParameterError, LengthMismatchError

__all__ = ["Arcs", "PathLevel", "graph_paths", "interval_arcs"]


@dataclass(frozen=True)
class Arcs:
    """The arcs of an interval graph, as columns.

    Attributes
    ----------
    src, dst : ndarray of int64, shape (E,)
        Node indices (the positions of the intervals in the input).
    relation : ndarray of int8, shape (E,)
        Normalised Allen relation of ``src`` to ``dst``, a code into
        :data:`transforms.allen.ALLEN_RELATIONS`.
    """

    src: NDArray[np.int64]
    dst: NDArray[np.int64]
    relation: NDArray[np.int8]

    def __len__(self) -> int:
        return len(self.src)


@dataclass(frozen=True)
class PathLevel:
    """All graph paths of one length.

    Attributes
    ----------
    nodes : ndarray of int64, shape (M, k)
        Node indices of each path, in order.
    arcs : ndarray of int64, shape (M, k - 1)
        Index into the :class:`Arcs` of each step of each path.
    """

    nodes: NDArray[np.int64]
    arcs: NDArray[np.int64]

    def __len__(self) -> int:
        return len(self.nodes)


def _ranges(lo: NDArray[np.int64], hi: NDArray[np.int64]) -> tuple[NDArray, NDArray]:
    """For each i, the integers ``lo[i] .. hi[i]-1``: (owner i, value) pairs, concatenated."""
    sizes = np.maximum(hi - lo, 0)
    owner = np.repeat(np.arange(len(lo)), sizes)
    first = np.repeat(np.cumsum(sizes) - sizes, sizes)  # where each owner's block begins
    return owner, lo[owner] + (np.arange(owner.size) - first)


def interval_arcs(start: ArrayLike, end: ArrayLike) -> Arcs:
    """The arcs of the interval graph over intervals ``[start[i], end[i]]`` (inclusive frames).

    Parameters
    ----------
    start, end : array_like of int, shape (N,)
        First and last frame of each interval of one graph. The order of the intervals is the
        row order that directs ``=`` arcs (from the smaller index to the larger).

    Returns
    -------
    Arcs
        One arc per temporally connected pair, outside I- x I- and I+ x I+, ordered by source.
    """
    start = np.asarray(start, dtype=np.int64)
    end = np.asarray(end, dtype=np.int64)
    if start.shape != end.shape or start.ndim != 1:
        raise LengthMismatchError("interval columns", {"start": start.size, "end": end.size})
    if start.size == 0:
        empty = np.zeros(0, dtype=np.int64)
        return Arcs(empty, empty, np.zeros(0, dtype=np.int8))

    # Sorted by start, interval p is connected to the later intervals q whose start is at most
    # end[p] + 1 (they overlap it or it meets them): a contiguous block after p in that order.
    order = np.lexsort((np.arange(start.size), start))
    sorted_start = start[order]
    block_end = np.searchsorted(sorted_start, end[order] + 1, side="right")
    p, q = _ranges(np.arange(1, start.size + 1), block_end)  # positions in sorted order
    a, b = order[p], order[q]

    earliest, latest = start.min(), end.max()
    both_first = (start[a] == earliest) & (start[b] == earliest)
    both_last = (end[a] == latest) & (end[b] == latest)
    a, b = a[~(both_first | both_last)], b[~(both_first | both_last)]

    src, dst, relation = normalise(a, b, allen_codes(start[a], end[a], start[b], end[b]))
    by_src = np.lexsort((dst, src))
    return Arcs(src[by_src], dst[by_src], relation[by_src])


def graph_paths(
    n_nodes: int,
    arcs: Arcs,
    node_row: ArrayLike,
    max_length: int = 4,
    max_rows: int = 2,
) -> list[PathLevel]:
    """Every path of 1 to ``max_length`` nodes involving at most ``max_rows`` distinct rows.

    Parameters
    ----------
    n_nodes : int
        Number of nodes N (intervals) of the graph.
    arcs : Arcs
        The graph's arcs, as :func:`interval_arcs` returns them (acyclic).
    node_row : array_like of int, shape (N,)
        The row each node's interval belongs to.
    max_length : int, default 4
        η, the most nodes in a path (at least 1).
    max_rows : int, default 2
        ρ, the most distinct rows a path may involve (at least 1).

    Returns
    -------
    list of PathLevel
        Level ``k - 1`` holds the paths of ``k`` nodes; levels past the longest path are empty.
    """
    for name, value in (("max_length", max_length), ("max_rows", max_rows)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
            raise InvalidParameterError(name, value, "an integer >= 1")
    rows = np.asarray(node_row, dtype=np.int64)
    if rows.shape != (n_nodes,):
        raise LengthMismatchError("nodes", {"n_nodes": n_nodes, "node_row": rows.size})

    # Out-arcs of each node in compressed form: arcs first_arc[u] .. first_arc[u+1]-1.
    by_src = np.argsort(arcs.src, kind="stable")
    first_arc = np.zeros(n_nodes + 1, dtype=np.int64)
    np.cumsum(np.bincount(arcs.src, minlength=n_nodes), out=first_arc[1:])
    arc_dst = arcs.dst[by_src]

    nodes = np.arange(n_nodes, dtype=np.int64)[:, np.newaxis]
    steps = np.zeros((n_nodes, 0), dtype=np.int64)
    levels = [PathLevel(nodes, steps)]
    for _ in range(1, max_length):
        last = nodes[:, -1]
        parent, position = _ranges(first_arc[last], first_arc[last + 1])
        nodes = np.hstack([nodes[parent], arc_dst[position][:, np.newaxis]])
        steps = np.hstack([steps[parent], by_src[position][:, np.newaxis]])
        if max_rows < nodes.shape[1]:
            ordered = np.sort(rows[nodes], axis=1)
            distinct = 1 + np.count_nonzero(ordered[:, 1:] != ordered[:, :-1], axis=1)
            keep = distinct <= max_rows
            nodes, steps = nodes[keep], steps[keep]
        levels.append(PathLevel(nodes, steps))
    return levels
