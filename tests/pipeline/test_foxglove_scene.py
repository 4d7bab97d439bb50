"""The Foxglove scene built from arrays (pipeline.foxglove_scene), decoded with Foxglove's own
protobuf classes, and the key objects an export draws. The whole export, read back from a
night's warehouse, is tested in tests/reports/test_foxglove_export.py."""

from __future__ import annotations

import datetime as dt

import numpy as np
import pyarrow as pa
import pytest
from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

from pipeline.export_foxglove import key_object_marks
from pipeline.foxglove_scene import (
    ACTIVITIES_TOPIC,
    BONES,
    DEFAULT_CUBE_M,
    KEY_OBJECTS_TOPIC,
    LAST_FRAME_LIFETIME_NS,
    PEOPLE_TOPIC,
    SOURCE_COLORS,
    TRANSFORM_TOPIC,
    ActivitySpan,
    KeyObjectMark,
    Track,
    bone_segments,
    frame_lifetimes,
    key_object_entity,
    scene_messages,
    text_anchor,
)
from warehouse.tables import JOINT_NAMES, TABLES


def _skeleton(offset: float = 0.0) -> np.ndarray:
    """15 distinct joints, shape (15, 3): joint k at (k, 2k, 3k) + offset."""
    k = np.arange(15, dtype=np.float64)[:, None]
    return np.hstack([k, 2 * k, 3 * k]) + offset


def _decode(message) -> SceneUpdate:
    return SceneUpdate.FromString(message.encode())


def test_the_skeleton_has_14_bones_over_its_15_joints() -> None:
    assert len(BONES) == 14
    assert {j for bone in BONES for j in bone} == set(JOINT_NAMES)
    segments = bone_segments(_skeleton())
    assert segments.shape == (14, 2, 3)
    a, b = BONES[3]
    np.testing.assert_array_equal(segments[3], _skeleton()[[JOINT_NAMES.index(a),
                                                             JOINT_NAMES.index(b)]])


def test_a_missing_joint_drops_its_bones() -> None:
    xyz = _skeleton()
    xyz[JOINT_NAMES.index("left_elbow")] = np.nan
    segments = bone_segments(xyz)
    assert segments.shape == (12, 2, 3)
    assert np.isfinite(segments).all()


def test_the_text_hangs_from_the_head_else_the_highest_joint() -> None:
    xyz = _skeleton()
    np.testing.assert_array_equal(text_anchor(xyz), xyz[JOINT_NAMES.index("head")])
    xyz[JOINT_NAMES.index("head")] = np.nan
    np.testing.assert_array_equal(text_anchor(xyz), xyz[14])
    assert text_anchor(np.full((15, 3), np.nan)) is None


def test_a_frame_lives_until_the_next() -> None:
    times = np.array([10, 40, 100], np.int64)
    np.testing.assert_array_equal(frame_lifetimes(times), [30, 60, LAST_FRAME_LIFETIME_NS])


def test_frames_logged_out_of_stamp_order_play_in_log_time_order() -> None:
    times = np.array([100, 300, 200, 300], np.int64)
    # Each frame until the next in log time; never 0, which Foxglove reads as "forever".
    np.testing.assert_array_equal(frame_lifetimes(times),
                                  [100, 1, 100, LAST_FRAME_LIFETIME_NS])
    tracks = [Track("a", "ua", times, np.stack([_skeleton()] * 4)),
              Track("b", "ub", np.array([150, 250], np.int64), np.stack([_skeleton()] * 2))]
    messages = list(scene_messages(tracks, [], [], start_ns=100))
    assert [t for t, _, _ in messages] == [100, 100, 150, 200, 250, 300, 300]
    assert messages[0][1] == TRANSFORM_TOPIC


def test_manual_and_learned_objects_differ_in_colour() -> None:
    manual = KeyObjectMark("manual:sink", "sink", "manual", (1.0, 2.0, 0.9), (0.5, 0.4, 0.0))
    learned = KeyObjectMark("learned:1", "object_1", "learned", (3.0, 1.0, 1.0), (0.3, 0.3, 0.3))
    cubes = {}
    for mark in (manual, learned):
        entity = SceneEntity.FromString(key_object_entity(mark, 5).encode())
        (cube,) = entity.cubes
        cubes[mark.source] = cube
        assert entity.id == f"{mark.source}:{mark.name}"
        assert entity.texts[0].text == f"{mark.name} ({mark.source})"
        assert (cube.color.r, cube.color.g, cube.color.b) == pytest.approx(
            SOURCE_COLORS[mark.source][:3])
    assert cubes["manual"].color != cubes["learned"].color
    assert (cubes["manual"].size.x, cubes["manual"].size.z) == pytest.approx((0.5, DEFAULT_CUBE_M))


def test_scene_messages_in_time_order_with_texts_over_the_span_only() -> None:
    xyz = np.stack([_skeleton(f) for f in range(4)])
    track = Track("obs-a", "uuid-a", np.array([100, 200, 300, 400], np.int64), xyz)
    span = ActivitySpan("obs-a/clip/1", "obs-a", "clip", np.array([1, 2]), 3, "at sink", 0.25)
    mark = KeyObjectMark("manual:sink", "sink", "manual", (0.0, 0.0, 0.0), (0.1, 0.1, 0.1))
    messages = list(scene_messages([track], [span], [mark], start_ns=50))
    times = [t for t, _, _ in messages]
    assert times == sorted(times)
    topics = [topic for _, topic, _ in messages]
    assert topics[:2] == [TRANSFORM_TOPIC, KEY_OBJECTS_TOPIC] and times[:2] == [50, 50]
    assert topics.count(PEOPLE_TOPIC) == 4
    texts = [(t, _decode(m)) for t, topic, m in messages if topic == ACTIVITIES_TOPIC]
    assert [t for t, _ in texts] == [200, 300]
    for t, scene in texts:
        (entity,) = scene.entities
        assert entity.texts[0].text == "at sink (25%)"
        head = xyz[[200, 300].index(t) + 1][JOINT_NAMES.index("head")]
        position = entity.texts[0].pose.position
        assert (position.x, position.y) == pytest.approx(tuple(head[:2]))
        assert position.z > head[2]
    people = [_decode(m) for _, topic, m in messages if topic == PEOPLE_TOPIC]
    (line,) = people[0].entities[0].lines
    assert line.type == LinePrimitive.LINE_LIST and len(line.points) == 28
    assert people[-1].entities[0].lifetime.nanos == LAST_FRAME_LIFETIME_NS


def test_the_export_draws_the_manual_and_the_learned_set_of_the_date(warehouse) -> None:
    def objects(day: str, rows: list[tuple[str, str, float]]) -> None:
        table = pa.Table.from_pylist(
            [{"object_id": f"{source}:{name}", "name": name, "x": x, "y": 0.0, "z": 1.0,
              "extent_x": 0.2, "extent_y": 0.2, "extent_z": 0.2, "source": source,
              "support": 0} for source, name, x in rows], schema=TABLES["key_objects"].schema)
        warehouse.write_partition("key_objects", day, table)

    objects("2026-12-01", [("manual", "sink", 1.0), ("learned", "object_1", 2.0)])
    objects("2026-12-03", [("learned", "object_1", 2.5), ("candidate", "object_2", 3.0)])
    objects("2026-12-09", [("learned", "object_1", 9.0)])
    marks = key_object_marks(warehouse, dt.date(2026, 12, 5))
    assert [(m.source, m.name, m.xyz[0]) for m in marks] == [("manual", "sink", 1.0),
                                                             ("learned", "object_1", 2.5)]
    assert key_object_marks(warehouse, dt.date(2026, 11, 1))[0].source == "manual"
