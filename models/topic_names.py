"""Readable names of topics, from the codewords that dominate them.

A codeword's nodes are labelled ``graph:subject_type:object:value`` (DESIGN §8). The map nodes
say which body part relates how to which key object (``map:hand:sink:touch|0,0``); a topic's
name is the relation that carries most of the topic's weight, in words: "hand touches sink".
Camera (TPCC) nodes only say how the body is posed and never name a topic on their own.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

_DISTANCE_WORDS = {"touch": "touches", "near": "near", "medium": "around"}
_MOTION_WORDS = {"-": "approaches", "+": "moves away from", "0": "still at"}


def node_phrase(label: str) -> tuple[str, str, str] | None:
    """(subject, verb, object) of a map node label, or None for a camera node.

    >>> node_phrase("map:hand:sink:touch|0,0")
    ('hand', 'touches', 'sink')
    >>> node_phrase("map:torso:fridge:medium|-,0")
    ('torso', 'approaches', 'fridge')
    """
    parts = label.split(":", 3)
    if len(parts) != 4 or parts[0] != "map":
        return None
    _, subject, obj, value = parts
    distance, _, motion = value.partition("|")
    verb = _DISTANCE_WORDS.get(distance, distance)
    # Far from the object, how the body moves says more than "around".
    if distance not in ("touch", "near") and motion:
        verb = _MOTION_WORDS.get(motion.split(",")[0], verb)
    return subject, verb, obj


def codeword_nodes(text: str) -> list[str]:
    """The node labels of a canonical text ``n0 -m-> n1 -o-> n2``."""
    pieces = text.split(" ")
    return [p for i, p in enumerate(pieces) if i % 2 == 0]


def topic_name(texts: Sequence[str], weights: ArrayLike, top: int = 30) -> str:
    """A topic's name from its codewords' canonical texts and weights.

    Parameters
    ----------
    texts : sequence of str, length V
        Canonical texts of the vocabulary.
    weights : array_like of float, shape (V,)
        The topic's weight of each codeword.
    top : int
        How many of the heaviest codewords to read.

    Returns
    -------
    str
        ``"<subject> <verb> <object>"`` of the heaviest relation, with the runner-up object
        when it carries at least half as much (``"hand touches sink, kettle"``); ``"posture"``
        when no map node is among the top codewords.
    """
    weights = np.asarray(weights, dtype=np.float64)
    if len(texts) != len(weights):
        raise ValueError(f"{len(texts)} texts for {len(weights)} weights")
    order = np.argsort(-weights, kind="stable")[:top]
    score: dict[tuple[str, str, str], float] = defaultdict(float)
    for i in order:
        for label in codeword_nodes(texts[i]):
            phrase = node_phrase(label)
            if phrase is not None:
                score[phrase] += float(weights[i])
    if not score:
        return "posture"
    ranked = sorted(score.items(), key=lambda kv: (-kv[1], kv[0]))
    (subject, verb, obj), best = ranked[0]
    others = [p for p, s in ranked[1:] if p[0] == subject and p[1] == verb and p[2] != obj
              and s >= best / 2]
    return f"{subject} {verb} {obj}" + (f", {others[0][2]}" if others else "")
