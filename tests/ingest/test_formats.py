"""Every format the real writers produce reads back into the same bronze tables."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pytest
from mcap.writer import CompressionType, IndexType

from ingest.api import read_source
from ingest.msgs.definitions import JOINT_NAMES
from ingest.results import IngestOptions
from ingest.sources import SourceFormat, discover

from . import logs

WRITERS = {
    "mcap_ros2": lambda d: logs.write_mcap_ros2(d / "log.mcap"),
    "mcap_ros1": lambda d: logs.write_mcap_ros1(d / "log.mcap"),
    "rosbag1": lambda d: logs.write_rosbag1(d / "log.bag"),
    "rosbag2_sqlite3": lambda d: logs.write_rosbag2(d / "bag", "sqlite3"),
    "rosbag2_mcap": lambda d: logs.write_rosbag2(d / "bag", "mcap"),
    # The MCAP reader's other paths: top-level messages, and chunks without message indexes.
    "mcap_unchunked": lambda d: logs.rewrite_mcap(
        logs.write_mcap_ros2(d.parent / f"{d.name}.mcap"), d / "log.mcap", use_chunking=False),
    "mcap_no_index_lz4": lambda d: logs.rewrite_mcap(
        logs.write_mcap_ros2(d.parent / f"{d.name}.mcap"), d / "log.mcap", chunk_size=3000,
        compression=CompressionType.LZ4, index_types=IndexType.NONE),
}
_ID_COLUMNS = ("file_id", "cloud_id")


def _read(tmp_path: Path, writer: str):
    folder = tmp_path / writer
    folder.mkdir()
    WRITERS[writer](folder)
    [source] = discover([folder])
    return read_source(source, IngestOptions())


def _comparable(table: pa.Table) -> pa.Table:
    table = logs.plain(table)
    keep = [c for c in table.column_names if c not in _ID_COLUMNS]
    sort = [(c, "ascending") for c in ("topic", "log_time_ns", "joint", "name", "child", "x")
            if c in keep]
    return table.select(keep).sort_by(sort)


@pytest.mark.parametrize("writer", list(WRITERS))
def test_values_round_trip(tmp_path: Path, writer: str) -> None:
    result = _read(tmp_path, writer)
    expected = logs.expected()
    assert result.status == "ok", result.error
    joints = logs.plain(result.tables["skeleton_joints"])
    assert joints.num_rows == expected.joint_rows
    assert joints.column("x").null_count == expected.missing_joints
    assert result.tables["tf"].num_rows == expected.tf_rows
    assert result.tables["robot_poses"].num_rows == expected.robot_poses
    assert result.tables["joint_states"].num_rows == expected.joint_state_rows
    assert result.tables["cloud_points"].num_rows == expected.cloud_points
    assert result.tables["images"].num_rows == expected.images
    # One joint, value by value.
    person, frame, j = 1, 7, JOINT_NAMES.index("left_hand")
    row = joints.filter(pc.and_(
        pc.equal(joints["uuid"], logs.PEOPLE[person]),
        pc.equal(joints["joint"], "left_hand"))).sort_by("log_time_ns").slice(frame, 1)
    [values] = row.to_pylist()
    assert (values["x"], values["y"], values["z"]) == pytest.approx(
        logs.joint_position(person, frame, j))
    assert values["confidence"] == pytest.approx(logs.joint_confidence(person, frame, j))
    assert values["stamp_ns"] == logs.T0 + frame * 266_666_667 + person * 1_000
    assert values["user_id"] == person + 1
    assert values["frame_id"] == "head_xtion_depth_optical_frame"
    # Untracked joints are NULL, not zeros.
    untracked = joints.filter(pc.equal(joints["confidence"], 0.0))
    assert untracked.num_rows == expected.missing_joints
    assert untracked.column("x").null_count == untracked.num_rows
    tf = result.tables["tf"]
    static = tf.filter(tf["is_static"]).to_pylist()
    assert [(r["parent"], r["child"], r["tz"], r["qw"]) for r in static] == [
        ("base_link", "head_xtion_depth_optical_frame", 1.66, 0.5)]
    ptu = result.tables["joint_states"].filter(pc.equal(result.tables["joint_states"]["name"],
                                                        "ptu_pan"))
    assert ptu.sort_by("log_time_ns").column("position").to_pylist() == pytest.approx(
        [0.0, 0.1, 0.2, 0.3, 0.4])
    points = result.tables["cloud_points"]
    assert np.allclose(points.column("z").to_numpy(), np.linspace(0.0, 2.0, 100))
    assert set(points.column("rgb").to_pylist()) == {0x00FF8040}
    assert sorted(result.tables["images"].column("size_bytes").to_pylist()) == [20, 40]
    assert set(result.tables["skeleton_joints"].column("date").to_pylist()) == {
        pa.scalar(logs.T0 // 1000, pa.timestamp("us")).as_py().date()}


def test_every_format_gives_equal_tables(tmp_path: Path) -> None:
    results = {writer: _read(tmp_path, writer) for writer in WRITERS}
    reference = results.pop("mcap_ros2")
    for writer, result in results.items():
        for table in ("skeleton_joints", "tf", "robot_poses", "joint_states", "cloud_points",
                      "images", "point_clouds"):
            assert _comparable(result.tables[table]).equals(
                _comparable(reference.tables[table])), f"{writer}: {table} differs"


def test_json_mcap(tmp_path: Path) -> None:
    path = logs.write_mcap_json(tmp_path / "json.mcap")
    [source] = discover([path])
    result = read_source(source, IngestOptions())
    reference = _read(tmp_path, "mcap_ros2")
    assert result.status == "ok"
    for table in ("skeleton_joints", "tf", "robot_poses", "joint_states"):
        assert _comparable(result.tables[table]).equals(_comparable(reference.tables[table]))


def test_leeds_folder(tmp_path: Path) -> None:
    folder = logs.write_leeds(tmp_path / "leeds")
    [source] = discover([tmp_path / "leeds"])
    assert source.format is SourceFormat.LEEDS and source.path == folder
    result = read_source(source, IngestOptions())
    assert result.status == "ok", result.error
    joints = logs.plain(result.tables["skeleton_joints"])
    assert joints.num_rows == logs.FRAMES * len(JOINT_NAMES)
    assert set(joints.column("uuid").to_pylist()) == {logs.PEOPLE[0]}
    reference = logs.plain(_read(tmp_path, "mcap_ros2").tables["skeleton_joints"])
    first = reference.filter(pc.equal(reference["uuid"], logs.PEOPLE[0]))
    for column in ("x", "y", "z", "confidence", "stamp_ns", "joint"):
        assert joints.sort_by([("stamp_ns", "ascending"), ("joint", "ascending")]).column(
            column).equals(first.sort_by([("stamp_ns", "ascending"),
                                          ("joint", "ascending")]).column(column))
    pan = result.tables["joint_states"].filter(pc.equal(result.tables["joint_states"]["name"],
                                                        "ptu_pan"))
    assert pan.num_rows == logs.FRAMES
    labels = result.tables["annotations"].to_pylist()
    assert [(a["label"], a["start_frame"], a["end_frame"]) for a in labels] == [
        ("wash cup", 4, 19), ("take paper towel", 24, 32)]
    assert labels[0]["start_ns"] == logs.T0 + 4 * 266_666_667


def test_unknown_custom_type_is_counted_not_fatal(tmp_path: Path) -> None:
    path = logs.write_rosbag1(tmp_path / "custom.bag", custom=True)
    [source] = discover([path])
    result = read_source(source, IngestOptions())
    assert result.status == "ok"
    [blob] = [t for t in result.topics.values() if t.topic == "/custom/blob"]
    assert (blob.msgtype, blob.role, blob.messages) == (logs.CUSTOM, None, 1)
    counts = result.tables["raw_files"].column("topic_counts")[0].as_py()
    assert {"topic": "/custom/blob", "msgtype": logs.CUSTOM, "role": None, "messages": 1,
            "dead_letters": 0} in counts
