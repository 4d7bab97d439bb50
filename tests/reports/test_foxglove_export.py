"""``awh export foxglove``, read back with the mcap reader and Foxglove's protobuf schemas.

It runs on the report tests' warehouse of two nights (built once for this folder): an export is
a view of a night, as a report is, and writes nothing into the warehouse.
"""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from mcap.reader import make_reader

from pipeline.config import load_config
from pipeline.export_foxglove import (
    ExportWriteError,
    FoxgloveRequest,
    export_foxglove,
    layout_path,
)
from pipeline.foxglove_scene import (
    ACTIVITIES_TOPIC,
    BONE_JOINTS,
    KEY_OBJECTS_TOPIC,
    PEOPLE_TOPIC,
    SOURCE_COLORS,
    TRANSFORM_TOPIC,
)
from warehouse.catalog import query
from warehouse.tables import JOINT_NAMES

from ..conftest import invoke_awh
from .conftest import NIGHTS, awh

NIGHT = NIGHTS[0]
DECODERS = {"foxglove.SceneUpdate": SceneUpdate, "foxglove.FrameTransform": FrameTransform}
"""Foxglove's own protobuf classes, by the schema name the MCAP file gives each channel."""


def read_export(path: Path) -> dict[str, list[tuple[int, object]]]:
    """Every message of an export by topic: (log time ns, decoded message), in file order."""
    out: dict[str, list[tuple[int, object]]] = defaultdict(list)
    with open(path, "rb") as stream:
        for schema, channel, message in make_reader(stream).iter_messages(log_time_order=False):
            assert schema.encoding == "protobuf" and channel.message_encoding == "protobuf"
            out[channel.topic].append((message.log_time,
                                       DECODERS[schema.name].FromString(message.data)))
    return dict(out)


def sql(wh, text: str) -> list[dict]:
    return query(wh, text).to_pylist()


@pytest.fixture(scope="module")
def exported(two_nights, tmp_path_factory) -> tuple[Path, dict[str, list[tuple[int, object]]]]:
    out = tmp_path_factory.mktemp("foxglove") / "night.mcap"
    result = invoke_awh("export", "foxglove", "--date", NIGHT.isoformat(), "--out", str(out),
                        warehouse=two_nights.root)
    assert str(out) in result.output
    return out, read_export(out)


@pytest.fixture(scope="module")
def poses(two_nights) -> dict[tuple[str, int], np.ndarray]:
    """The night's map-frame joints by (obs_id, frame): shape (15, 3), NaN where missing."""
    found: dict[tuple[str, int], np.ndarray] = {}
    for r in sql(two_nights, f"SELECT obs_id, frame, joint, x, y, z FROM poses "
                             f"WHERE date = DATE '{NIGHT}'"):
        xyz = found.setdefault((r["obs_id"], r["frame"]), np.full((15, 3), np.nan))
        if r["x"] is not None:
            xyz[JOINT_NAMES.index(r["joint"])] = (r["x"], r["y"], r["z"])
    return found


def test_every_key_object_is_in_each_scene_message_once(two_nights, exported) -> None:
    _, topics = exported
    expected = {f"manual:{r['name']}": r for r in sql(two_nights, """
        SELECT name, x, y, z FROM key_objects WHERE source = 'manual'""")}
    assert len(expected) == 12
    scenes = topics[KEY_OBJECTS_TOPIC]
    assert scenes
    for _, scene in scenes:
        ids = [e.id for e in scene.entities]
        assert sorted(ids) == sorted(expected)
        for entity in scene.entities:
            row = expected[entity.id]
            (cube,) = entity.cubes
            assert entity.frame_id == "map"
            assert (cube.pose.position.x, cube.pose.position.y, cube.pose.position.z) == \
                pytest.approx((row["x"], row["y"], row["z"]))
            assert cube.color.b == pytest.approx(SOURCE_COLORS["manual"][2])
            assert entity.texts[0].text.startswith(row["name"])


def test_each_frame_is_a_stick_figure_of_the_known_bones_at_the_poses(exported, poses) -> None:
    _, topics = exported
    seen = set()
    full = 0
    for _, scene in topics[PEOPLE_TOPIC]:
        (entity,) = scene.entities
        meta = {kv.key: kv.value for kv in entity.metadata}
        assert entity.id == meta["obs_id"]
        key = (entity.id, int(meta["frame"]))
        assert key not in seen
        seen.add(key)
        (line,) = entity.lines
        assert line.type == LinePrimitive.LINE_LIST
        ends = poses[key][BONE_JOINTS]
        known = ends[np.isfinite(ends).all(axis=(1, 2))]  # (bones drawn, 2 ends, xyz)
        got = np.array([(p.x, p.y, p.z) for p in line.points]).reshape(-1, 2, 3)
        assert len(line.points) == 2 * len(known)
        np.testing.assert_allclose(got, known, atol=1e-9)
        if np.isfinite(poses[key]).all():
            assert len(line.points) // 2 == 14
            full += 1
    assert seen == set(poses)
    assert full > 0


def test_times_are_the_skeleton_log_times_of_the_source_log(two_nights, exported) -> None:
    _, topics = exported
    frames = {(r["obs_id"], r["frame"]): r for r in sql(two_nights, f"""
        SELECT DISTINCT p.obs_id, p.frame, p.log_time_ns, f.path, f.first_time_ns,
               f.last_time_ns
        FROM poses p JOIN observations o USING (obs_id, date) JOIN raw_files f USING (file_id)
        WHERE p.date = DATE '{NIGHT}'""")}
    # The log times of the skeleton messages in the robot's own MCAP files.
    source_times = set()
    for path in {r["path"] for r in frames.values()}:
        with open(path, "rb") as stream:
            for _, channel, message in make_reader(stream).iter_messages():
                if "skeleton" in channel.topic:
                    source_times.add(message.log_time)
    first = min(r["first_time_ns"] for r in frames.values())
    last = max(r["last_time_ns"] for r in frames.values())
    for topic, messages in topics.items():
        for time_ns, _ in messages:
            assert first <= time_ns <= last, topic
    for time_ns, scene in topics[PEOPLE_TOPIC]:
        meta = {kv.key: kv.value for kv in scene.entities[0].metadata}
        row = frames[(meta["obs_id"], int(meta["frame"]))]
        assert time_ns == row["log_time_ns"]
        assert row["first_time_ns"] <= time_ns <= row["last_time_ns"]
        assert time_ns in source_times
        stamp = scene.entities[0].timestamp
        assert stamp.seconds * 10**9 + stamp.nanos == time_ns


def test_activity_texts_are_the_activities_of_the_night(two_nights, exported, poses) -> None:
    _, topics = exported
    activities = {r["doc_id"]: r for r in sql(two_nights, f"""
        SELECT doc_id, obs_id, topic_id, topic_name, proportion FROM activities
        WHERE date = DATE '{NIGHT}'""")}
    assert activities
    documents = {r["doc_id"]: r for r in sql(two_nights, f"""
        SELECT doc_id, obs_id, frame_ranges FROM documents WHERE date = DATE '{NIGHT}'""")}
    shown: dict[str, list[int]] = defaultdict(list)
    # Each text goes with its person's frame of the same log time.
    time_of = {}
    for time_ns, people in topics[PEOPLE_TOPIC]:
        meta = {kv.key: kv.value for kv in people.entities[0].metadata}
        time_of[(meta["obs_id"], int(meta["frame"]))] = time_ns
    for time_ns, scene in topics[ACTIVITIES_TOPIC]:
        for entity in scene.entities:
            row = activities[entity.id]
            meta = {kv.key: kv.value for kv in entity.metadata}
            (text,) = entity.texts
            assert text.text == f"{row['topic_name']} ({row['proportion']:.0%})"
            assert meta["topic_name"] == row["topic_name"]
            assert float(meta["proportion"]) == row["proportion"]
            assert meta["obs_id"] == row["obs_id"]
            assert time_of[(row["obs_id"], int(meta["frame"]))] == time_ns
            shown[entity.id].append(int(meta["frame"]))
    assert set(shown) == set(activities)
    # Over the document's span: at each of its frames where some joint is known (the text
    # hangs from the head, else the highest joint), and at no other.
    for doc_id, frames in shown.items():
        doc = documents[doc_id]
        span = [f for r in doc["frame_ranges"]
                for f in range(r["start_frame"], r["end_frame"] + 1)
                if np.isfinite(poses[(doc["obs_id"], f)]).any()]
        assert sorted(frames) == span


def test_the_map_root_transform_and_the_layout(exported) -> None:
    out, topics = exported
    ((_, transform),) = topics[TRANSFORM_TOPIC]
    assert (transform.parent_frame_id, transform.child_frame_id) == ("world", "map")
    assert transform.rotation.w == 1.0
    layout = json.loads(layout_path(out).read_text())
    (panel_id,) = layout["configById"]
    assert layout["layout"] == panel_id and panel_id.startswith("3D!")
    panel = layout["configById"][panel_id]
    assert panel["followTf"] == "map"
    with open(out, "rb") as stream:
        summary = make_reader(stream).get_summary()
    scene_topics = {c.topic for c in summary.channels.values()
                    if summary.schemas[c.schema_id].name == "foxglove.SceneUpdate"}
    assert scene_topics == {KEY_OBJECTS_TOPIC, PEOPLE_TOPIC, ACTIVITIES_TOPIC}
    assert set(panel["topics"]) == scene_topics
    assert all(settings["visible"] for settings in panel["topics"].values())


def test_obs_keeps_the_people_asked_for(two_nights, tmp_path) -> None:
    uuids = [r["uuid"] for r in sql(two_nights, f"""
        SELECT DISTINCT uuid FROM observations WHERE date = DATE '{NIGHT}' AND status = 'ok'
        ORDER BY uuid LIMIT 2""")]
    out = tmp_path / "two.mcap"
    invoke_awh("export", "foxglove", "--date", NIGHT.isoformat(), "--out", str(out),
               "--obs", uuids[0], "--obs", uuids[1], warehouse=two_nights.root)
    topics = read_export(out)
    people = {kv.value for _, s in topics[PEOPLE_TOPIC] for kv in s.entities[0].metadata
              if kv.key == "uuid"}
    assert people == set(uuids)
    assert len(topics[KEY_OBJECTS_TOPIC][0][1].entities) == 12


@pytest.mark.parametrize(("args", "says"), [
    (("--date", "2026-01-01"), "no documents for 2026-01-01"),
    (("--date", NIGHT.isoformat(), "--obs", "nobody"), "no observation with poses of uuid "
                                                        "'nobody'"),
])
def test_nothing_to_export_is_one_line_and_no_file(two_nights, tmp_path, args, says) -> None:
    out = tmp_path / "night.mcap"
    result = awh("export", "foxglove", *args, "--out", str(out), warehouse=two_nights.root,
                 check=False)
    assert result.returncode == 1
    assert result.stderr.count("\n") == 1 and "Traceback" not in result.stderr
    assert says in result.stderr
    assert list(tmp_path.iterdir()) == []


def test_a_failed_write_leaves_no_file(two_nights, tmp_path, monkeypatch) -> None:
    import pipeline.export_foxglove as module

    def broken() -> dict:
        raise OSError("disk full")

    monkeypatch.setattr(module, "layout", broken)
    config = load_config(two_nights.config_path)
    with pytest.raises(ExportWriteError, match="disk full; nothing was written"):
        export_foxglove(two_nights, config, FoxgloveRequest(NIGHT, tmp_path / "night.mcap"))
    assert list(tmp_path.iterdir()) == []


def test_an_unwritable_out_is_one_line(two_nights, tmp_path) -> None:
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("")
    result = awh("export", "foxglove", "--date", NIGHT.isoformat(), "--out",
                 str(blocker / "night.mcap"), warehouse=two_nights.root, check=False)
    assert result.returncode == 1
    assert result.stderr.count("\n") == 1 and "Traceback" not in result.stderr
    assert "cannot write the export" in result.stderr and "choose another --out" in result.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["not-a-folder"]
