"""Codewords in plain words: a canonical graph-path text read as an English sentence.

A codeword's canonical text is its node labels joined by their arcs' Allen relations,
``n0 -m-> n1 -o-> n2`` (DESIGN §8), and a node label is ``graph:subject_type:object:value``.
Map nodes say how a body part relates to a key object (``map:hand:sink:touch|0,0``: QDC distance,
then QTC motion); camera nodes say where a hand or shoulder is around the body (TPCC,
``camera:hand:head-torso:dlf``).
"""

from __future__ import annotations

_DISTANCE = {"touch": "is touching", "near": "is near", "medium": "is around",
             "ignore": "is far from"}
_MOTION = {"-": "moving closer", "+": "moving away", "0": "still"}
_TPCC_DISTANCE = {"c": "close to the body", "d": "away from the body"}
_TPCC_SIDE = {"l": "left", "r": "right", "f": "front", "b": "back", "s": ""}
_ALLEN = {"m": "then", "o": "overlapping", "s": "starting with", "d": "during",
          "f": "finishing with", "=": "at the same time as", "<": "before"}


def _object(name: str) -> str:
    return name.replace("_", " ")


def node_words(label: str) -> str:
    """One node label in words.

    >>> node_words("map:hand:sink:touch|0,0")
    'the hand is touching the sink and still'
    >>> node_words("map:torso:fridge:medium|-,0")
    'the torso is around the fridge and moving closer'
    >>> node_words("camera:hand:head-torso:dlf")
    'the hand is away from the body, left front'
    """
    parts = label.split(":", 3)
    if len(parts) != 4:
        return label
    graph, subject, obj, value = parts
    if graph == "map":
        distance, _, motion = value.partition("|")
        verb = _DISTANCE.get(distance, distance)
        words = f"the {subject} {verb} the {_object(obj)}"
        move = _MOTION.get(motion.split(",")[0]) if motion else None
        return f"{words} and {move}" if move else words
    if graph == "camera":
        if value == "sam":
            return f"the {subject} is at the torso"
        where = _TPCC_DISTANCE.get(value[:1], value[:1])
        sides = " ".join(_TPCC_SIDE.get(c, c) for c in value[1:] if _TPCC_SIDE.get(c, c))
        return f"the {subject} is {where}" + (f", {sides}" if sides else "")
    return label


def split_text(text: str) -> tuple[list[str], list[str]]:
    """(node labels, arc relations) of a canonical text ``n0 -m-> n1 -o-> n2``."""
    pieces = text.split(" ")
    nodes = pieces[0::2]
    relations = [p[1:-2] if p.startswith("-") and p.endswith("->") else p for p in pieces[1::2]]
    return nodes, relations


def codeword_sentence(text: str) -> str:
    """A codeword as one sentence.

    >>> codeword_sentence("map:hand:sink:near|-,0 -m-> map:hand:sink:touch|0,0")
    'The hand is near the sink and moving closer, then the hand is touching the sink and still.'
    """
    if not text:
        return ""
    nodes, relations = split_text(text)
    words = node_words(nodes[0])
    for relation, node in zip(relations, nodes[1:], strict=False):
        words += f", {_ALLEN.get(relation, relation)} {node_words(node)}"
    return words[:1].upper() + words[1:] + "."
