"""Topic names read the relation that carries a topic's weight."""

from __future__ import annotations

import pytest

from models.topic_names import codeword_nodes, node_phrase, topic_name


def test_node_phrases() -> None:
    assert node_phrase("map:hand:sink:touch|0,0") == ("hand", "touches", "sink")
    assert node_phrase("map:hand:kettle:near|+,0") == ("hand", "near", "kettle")
    assert node_phrase("map:torso:fridge:medium|-,0") == ("torso", "approaches", "fridge")
    assert node_phrase("map:torso:fridge:medium|+,0") == ("torso", "moves away from", "fridge")
    assert node_phrase("camera:hand:head-torso:clf") is None


def test_codeword_nodes() -> None:
    text = "map:hand:sink:near|-,0 -m-> map:hand:sink:touch|0,0 -o-> camera:hand:head-torso:clf"
    assert codeword_nodes(text) == ["map:hand:sink:near|-,0", "map:hand:sink:touch|0,0",
                                    "camera:hand:head-torso:clf"]


def test_topic_name_takes_the_heaviest_relation() -> None:
    texts = ["map:hand:sink:touch|0,0", "map:hand:sink:touch|0,0 -m-> map:hand:sink:near|+,0",
             "map:hand:kettle:touch|0,0", "camera:hand:head-torso:clf",
             "map:torso:fridge:medium|-,0"]
    assert topic_name(texts, [0.4, 0.2, 0.35, 0.9, 0.01]) == "hand touches sink, kettle"
    assert topic_name(texts, [0.4, 0.2, 0.05, 0.9, 0.01]) == "hand touches sink"
    assert topic_name(texts[3:4], [1.0]) == "posture"
    with pytest.raises(ValueError):
        topic_name(texts, [1.0])
