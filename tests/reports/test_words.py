"""Codewords in plain words."""

from __future__ import annotations

from reports.words import codeword_sentence, node_words, split_text


def test_map_nodes_read_as_a_body_part_and_an_object() -> None:
    assert node_words("map:hand:sink:touch|0,0") == "the hand is touching the sink and still"
    assert node_words("map:torso:waste_bin_1:medium|+,0") == (
        "the torso is around the waste bin 1 and moving away")


def test_camera_nodes_say_where_the_limb_is() -> None:
    assert node_words("camera:hand:head-torso:csb") == "the hand is close to the body, back"
    assert node_words("camera:shoulder:head-torso:sam") == "the shoulder is at the torso"


def test_allen_relations_join_the_nodes_into_one_sentence() -> None:
    text = ("map:hand:kettle:near|-,0 -m-> map:hand:kettle:touch|0,0 "
            "-d-> map:torso:kettle:near|0,0")
    nodes, relations = split_text(text)
    assert relations == ["m", "d"]
    assert len(nodes) == 3
    assert codeword_sentence(text) == (
        "The hand is near the kettle and moving closer, then the hand is touching the kettle "
        "and still, during the torso is near the kettle and still.")
    for relation, word in (("o", "overlapping"), ("s", "starting with"),
                           ("f", "finishing with"), ("=", "at the same time as")):
        assert f", {word} " in codeword_sentence(
            f"map:hand:sink:near|0,0 -{relation}-> map:hand:sink:touch|0,0")


def test_an_unknown_label_is_shown_as_it_is() -> None:
    assert codeword_sentence("odd") == "Odd."
    assert codeword_sentence("") == ""
