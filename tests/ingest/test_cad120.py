"""The CAD-120 reader on a tiny dataset whose numbers are known (:mod:`.cad120_fixture`).

Every expected value is worked out here from the fixture's numbers and the dataset's
documented conventions, not with the reader's helpers.
"""

from __future__ import annotations

import datetime as dt
import shutil
from pathlib import Path

import numpy as np
import pyarrow.compute as pc
import pytest

from ingest.api import read_source
from ingest.results import IngestOptions, SourceResult
from ingest.sources import SourceFormat, discover
from transforms.tf_buffer import TransformBuffer

from . import cad120_fixture as fx

# The dataset's joint order (its readme), by name: index of each joint on a skeleton line.
DATASET_INDEX = {"head": 0, "neck": 1, "torso": 2, "left_shoulder": 3, "left_elbow": 4,
                 "right_shoulder": 5, "right_elbow": 6, "left_hip": 7, "left_knee": 8,
                 "right_hip": 9, "right_knee": 10, "left_hand": 11, "right_hand": 12,
                 "left_foot": 13, "right_foot": 14}
# 2011-05-10 17:54:11 UTC, the id 0510175411 read as MMDDhhmmss of 2011.
T0_A = 1305050051 * 10**9


@pytest.fixture
def root(tmp_path: Path) -> Path:
    return fx.write_dataset(tmp_path / "cad120")


def _folder(root: Path) -> Path:
    return root / "Subject1_annotations" / fx.ACTIVITY


def _read(root: Path, video: str) -> SourceResult:
    [source] = [s for s in discover([root]) if s.path.stem == video]
    return read_source(source, IngestOptions())


def _frame_ns(t0: int, frame: int) -> int:
    """Frame ``frame`` (from 1) at 30 frames per second."""
    return t0 + (frame - 1) * 10**9 // 30


def test_each_video_is_a_source_and_images_are_none(root: Path, tmp_path: Path) -> None:
    sources = discover([root])
    assert [(s.format, s.path.name) for s in sources] == [
        (SourceFormat.CAD120, f"{fx.VIDEO_A}.txt"), (SourceFormat.CAD120, f"{fx.VIDEO_B}.txt")]
    names = {p.name for p in sources[0].files()}
    assert {f"{fx.VIDEO_A}_obj1.txt", f"{fx.VIDEO_A}_globalTransform.txt", "labeling.txt",
            "activityLabel.txt", "Depth_1.png", "Depth_4.png"} <= names
    assert not any(n.startswith("RGB_") or fx.VIDEO_B in n for n in names)
    # The hash names files from the dataset's root: a moved copy keeps its file_id.
    hashes = [s.sha256() for s in sources]
    shutil.copytree(root, tmp_path / "moved")
    assert [s.sha256() for s in discover([tmp_path / "moved"])] == hashes
    image = root / "Subject1_rgbd_images" / fx.ACTIVITY / fx.VIDEO_A / "Depth_2.png"
    image.write_bytes(image.read_bytes() + b"\0")
    changed = [s.sha256() for s in discover([root])]
    assert changed[0] != hashes[0] and changed[1] == hashes[1]  # only the video it belongs to


def test_one_video_named_alone_is_its_source(root: Path) -> None:
    path = _folder(root) / f"{fx.VIDEO_B}.txt"
    [source] = discover([path])
    assert (source.format, source.path) == (SourceFormat.CAD120, path)


def test_a_temporary_name_holds_the_videos_back(root: Path) -> None:
    (_folder(root) / "labeling.txt.part").write_text("")
    assert discover([root]) == []


def test_units_joint_order_and_times(root: Path) -> None:
    result = _read(root, fx.VIDEO_A)
    assert result.status == "ok", result.error
    joints = result.tables["skeleton_joints"]
    assert joints.num_rows == fx.FRAMES_A * 15
    assert set(joints["uuid"].to_pylist()) == {fx.VIDEO_A}  # the leading 0 kept
    for row in joints.to_pylist():
        frame = round((row["stamp_ns"] - T0_A) * 30 / 10**9) + 1
        assert row["stamp_ns"] == _frame_ns(T0_A, frame)
        j = DATASET_INDEX[row["joint"]]
        if (frame, j) == fx.UNTRACKED:
            assert row["x"] is None and row["confidence"] == 0
            continue
        # OpenNI (x, y up, z depth) mm -> optical (x, y down, z depth) m.
        x_mm, y_mm, z_mm = 100.0 * (j + 1) + frame, 1000.0 + 10 * j, 2000.0 + j
        assert (row["x"], row["y"], row["z"]) == pytest.approx(
            (x_mm / 1000, -y_mm / 1000, z_mm / 1000), abs=1e-12)
    assert dt.datetime.fromtimestamp(result.first_time_ns / 1e9, dt.UTC) == dt.datetime(
        2011, 5, 10, 17, 54, 11, tzinfo=dt.UTC)


def test_global_transform_is_a_static_tf_that_places_the_skeleton(root: Path) -> None:
    result = _read(root, fx.VIDEO_A)
    [tf] = result.tables["tf"].to_pylist()
    joints = result.tables["skeleton_joints"].filter(pc.is_valid(
        result.tables["skeleton_joints"]["x"]))
    [frame_id] = set(joints["frame_id"].to_pylist())
    assert (tf["parent"], tf["child"], tf["is_static"]) == ("map", frame_id, True)
    assert result.tables["raw_files"]["static_transforms"].to_pylist() == [1]
    buffer = TransformBuffer([tf["parent"]], [tf["child"]], [tf["stamp_ns"]],
                             [[tf["tx"], tf["ty"], tf["tz"]]],
                             [[tf["qx"], tf["qy"], tf["qz"], tf["qw"]]], [True])
    camera = np.stack([joints[c].to_numpy() for c in "xyz"], axis=1)
    stamps = joints["stamp_ns"].to_numpy()
    placed = buffer.lookup("map", frame_id, stamps).apply(camera[:, None, :])[:, 0]
    for row, got in zip(joints.to_pylist(), placed, strict=True):
        frame = round((row["stamp_ns"] - T0_A) * 30 / 10**9) + 1
        j = DATASET_INDEX[row["joint"]]
        x, y, z = 100.0 * (j + 1) + frame, 1000.0 + 10 * j, 2000.0 + j
        # M [x z y 1]^T with M = Rz(90 deg) and (100, 200, 300) mm: (-y', x, z') + t.
        expected = np.array([-z + 100.0, x + 200.0, y + 300.0]) / 1000
        np.testing.assert_allclose(got, expected, atol=1e-9)


def test_a_transform_that_is_not_rigid_gives_no_map_frame(root: Path) -> None:
    result = _read(root, fx.VIDEO_B)
    assert result.status == "partial"
    assert f"{fx.VIDEO_B}_globalTransform.txt: the matrix is not rigid" in result.error
    assert "tf" not in result.tables
    assert result.tables["skeleton_joints"].num_rows == fx.FRAMES_B * 15


def _bowl_centroid() -> tuple[float, float, float]:
    """The bowl's rows 200-206 at level 19 of 255 = 20 m, columns 100-109."""
    d = 19 * 20000 / 255
    u, v = 104.5, 203.0  # mean column and row of the cluster's pixels
    x = (u - 320) * d * 1.1147 / 640
    up = (240 - v) * d * 0.8336 / 480
    return x / 1000, -up / 1000, d / 1000


def test_object_tracks_reuse_the_last_valid_box(root: Path) -> None:
    result = _read(root, fx.VIDEO_A)
    tracks = result.tables["object_tracks"]
    assert tracks.num_rows == 2 * fx.FRAMES_A
    bowl = tracks.filter(pc.equal(tracks["object_id"], "bowl")).sort_by("frame").to_pylist()
    assert [r["frame"] for r in bowl] == [0, 1, 2, 3]
    assert [r["box_reused"] for r in bowl] == [False, True, True, False]
    for row in bowl:
        assert (row["u1"], row["v1"], row["u2"], row["v2"]) == fx.BOWL_BOX
        assert (row["x"], row["y"], row["z"]) == pytest.approx(_bowl_centroid(), abs=1e-9)
        assert row["n_points"] == 70  # 7 rows of 10: the farther 2.2 m rows and 3.1 m row out
        assert row["object_type"] == "bowl" and row["object_number"] == 1
        assert row["uuid"] == fx.VIDEO_A
    cup = tracks.filter(pc.equal(tracks["object_id"], "cup")).sort_by("frame").to_pylist()
    assert cup[0]["u1"] is None and cup[0]["x"] is None  # no box seen yet
    d = 13 * 20000 / 255
    expected = ((301.5 - 320) * d * 1.1147 / 640 / 1000,
                -(240 - 101.5) * d * 0.8336 / 480 / 1000, d / 1000)
    for row in cup[1:]:
        assert (row["x"], row["y"], row["z"]) == pytest.approx(expected, abs=1e-9)
        assert row["n_points"] == 16
    assert tracks["stamp_ns"].to_pylist()[:2] == [T0_A, T0_A]


def test_objects_of_one_type_and_no_depth_images(root: Path) -> None:
    result = _read(root, fx.VIDEO_B)
    tracks = result.tables["object_tracks"]
    assert sorted(set(tracks["object_id"].to_pylist())) == ["plate_1", "plate_2"]
    assert tracks["x"].null_count == tracks.num_rows
    assert "no depth images in Subject1_rgbd_images/arranging_objects/1130151154" in \
        result.error


def test_annotations_activity_and_sub_activities(root: Path) -> None:
    result = _read(root, fx.VIDEO_A)
    [whole] = result.tables["annotations"].to_pylist()
    assert (whole["uuid"], whole["label"], whole["start_frame"], whole["end_frame"]) == (
        fx.VIDEO_A, "arranging_objects", 0, fx.FRAMES_A - 1)  # the folder's name, not the file's
    assert (whole["start_ns"], whole["end_ns"]) == (T0_A, _frame_ns(T0_A, fx.FRAMES_A))
    assert whole["date"] == dt.date(2011, 5, 10)
    segments = result.tables["subactivities"].to_pylist()
    assert [(s["label"], s["start_frame"], s["end_frame"], s["affordances"], s["activity"])
            for s in segments] == [
        ("reaching", 0, 1, ["reachable", "stationary"], "arranging_objects"),
        ("moving", 2, 3, ["movable", "stationary"], "arranging_objects")]
    assert segments[1]["start_ns"] == _frame_ns(T0_A, 3)


def test_a_missing_end_keeps_the_rows_and_marks_partial(root: Path) -> None:
    path = _folder(root) / f"{fx.VIDEO_A}.txt"
    path.write_text(path.read_text().replace("END\n", ""))
    result = _read(root, fx.VIDEO_A)
    assert result.status == "partial"
    assert f"{fx.VIDEO_A}.txt: no END line" in result.error
    assert result.tables["skeleton_joints"].num_rows == fx.FRAMES_A * 15
    assert result.tables["raw_files"]["status"].to_pylist() == ["partial"]


def test_wrong_token_counts_name_file_and_line_and_keep_the_rest(root: Path) -> None:
    path = _folder(root) / f"{fx.VIDEO_A}.txt"
    lines = path.read_text().splitlines()
    lines[1] = lines[1].rsplit(",", 2)[0] + ","  # frame 2 loses one value
    lines[2] = lines[2].replace(",1,0,0,", ",1,zero,0,", 1)  # frame 3 has a word
    path.write_text("\n".join(lines) + "\n")
    objects = _folder(root) / f"{fx.VIDEO_A}_obj2.txt"
    object_lines = objects.read_text().splitlines()
    object_lines[2] += "7,"
    objects.write_text("\n".join(object_lines) + "\n")
    result = _read(root, fx.VIDEO_A)
    assert result.status == "partial"
    assert f"{fx.VIDEO_A}.txt line 2: 170 values, expected 171" in result.error
    assert f"{fx.VIDEO_A}.txt line 3: a value is not a number" in result.error
    assert f"{fx.VIDEO_A}_obj2.txt line 3: 13 values, expected 12" in result.error
    letters = result.tables["dead_letters"].sort_by("error").to_pylist()
    assert [(d["topic"], d["error"]) for d in letters] == [
        ("cad120/skeleton", f"{fx.VIDEO_A}.txt line 2: 170 values, expected 171"),
        ("cad120/skeleton", f"{fx.VIDEO_A}.txt line 3: a value is not a number"),
        ("cad120/objects", f"{fx.VIDEO_A}_obj2.txt line 3: 13 values, expected 12")]
    joints = result.tables["skeleton_joints"]
    assert sorted(set(joints["stamp_ns"].to_pylist())) == [_frame_ns(T0_A, f) for f in (1, 4)]
    counts = {c["topic"]: c for c in result.tables["raw_files"]["topic_counts"][0].as_py()}
    assert (counts["cad120/skeleton"]["messages"], counts["cad120/skeleton"]["dead_letters"]) \
        == (2, 2)
    tracks = result.tables["object_tracks"]
    cup = tracks.filter(pc.equal(tracks["object_id"], "cup"))
    assert sorted(cup["frame"].to_pylist()) == [0, 1, 3]
    # Annotations still span the frames that were read.
    assert result.tables["annotations"]["end_frame"].to_pylist() == [fx.FRAMES_A - 1]


def test_a_skeleton_file_with_no_frame_fails(root: Path) -> None:
    (_folder(root) / f"{fx.VIDEO_A}.txt").write_text("1,2,3,\n")
    result = _read(root, fx.VIDEO_A)
    assert result.status == "failed"
    assert f"{fx.VIDEO_A}.txt line 1: 3 values, expected 171" in result.error
    assert set(result.tables) == {"raw_files", "dead_letters"}


def test_awh_ingest_reads_a_cad120_root(root: Path, tmp_path: Path) -> None:
    from ..conftest import invoke_awh

    warehouse = tmp_path / "wh"
    invoke_awh("init", warehouse=warehouse)
    out = invoke_awh("ingest", str(root), "--quiet-period", "0", "-j", "1",
                     warehouse=warehouse).output
    assert "ingested 2 sources (1 ok, 1 partial)" in out
    from warehouse.lake import Warehouse

    wh = Warehouse(warehouse)
    counts = {table: sum(wh.read_partition(table, d).num_rows for d in wh.partitions(table))
              for table in ("skeleton_joints", "object_tracks", "tf", "annotations",
                            "subactivities")}
    assert counts == {"skeleton_joints": (fx.FRAMES_A + fx.FRAMES_B) * 15,
                      "object_tracks": 2 * (fx.FRAMES_A + fx.FRAMES_B), "tf": 1,
                      "annotations": 2, "subactivities": 3}
    assert wh.partitions("skeleton_joints") == [dt.date(2011, 5, 10), dt.date(2011, 11, 30)]
    kinds = wh.read_partition("raw_files", dt.date(2011, 5, 10))["format"]
    assert kinds.to_pylist() == ["cad120"]

    # The transform stage places video A in the map through its tf row, as any logged camera.
    objects = tmp_path / "objects.yaml"
    objects.write_text("- {name: table, x: 0.0, y: 1.0, z: 0.7}\n")
    invoke_awh("objects", "import", str(objects), "--date", "2011-05-10", warehouse=warehouse)
    invoke_awh("transform", "--date", "2011-05-10", warehouse=warehouse)
    [observation] = wh.read_partition("observations", dt.date(2011, 5, 10)).to_pylist()
    assert (observation["uuid"], observation["status"], observation["n_frames"]) == (
        fx.VIDEO_A, "ok", fx.FRAMES_A)
    poses = wh.read_partition("poses", dt.date(2011, 5, 10))
    [head] = poses.filter(pc.and_(pc.equal(poses["frame"], 0),
                                  pc.equal(poses["joint"], "head"))).to_pylist()
    # Head (j = 0) of frame 1 at OpenNI (101, 1000, 2000) mm; M [x z y 1]^T = (-z + 100,
    # x + 200, y + 300) mm.
    assert (head["x"], head["y"], head["z"]) == pytest.approx((-1.9, 0.301, 1.3), abs=1e-9)
    documents = wh.read_partition("documents", dt.date(2011, 5, 10))
    clips = documents.filter(pc.equal(documents["segmentation"], "clip"))
    assert clips["label"].to_pylist() == ["arranging_objects"]

    # Its moving objects are placed in the map through the same tf row, on its frames.
    tracks = wh.read_partition("object_tracks", dt.date(2011, 5, 10)).sort_by(
        [("object_id", "ascending"), ("frame", "ascending")])
    placed = wh.read_partition("object_poses", dt.date(2011, 5, 10))
    assert placed["obs_id"].to_pylist() == [observation["obs_id"]] * tracks.num_rows
    assert placed["object_id"].to_pylist() == tracks["object_id"].to_pylist()
    assert placed["frame"].to_pylist() == tracks["frame"].to_pylist()
    [tf] = wh.read_partition("tf", dt.date(2011, 5, 10)).to_pylist()
    buffer = TransformBuffer([tf["parent"]], [tf["child"]], [tf["stamp_ns"]],
                             [[tf["tx"], tf["ty"], tf["tz"]]],
                             [[tf["qx"], tf["qy"], tf["qz"], tf["qw"]]], [True])
    camera = np.stack([tracks[c].to_numpy(zero_copy_only=False) for c in "xyz"], axis=1)
    expected = buffer.lookup("map", tf["child"], tracks["stamp_ns"].to_numpy()).apply(
        camera[:, None, :].astype(float))[:, 0]
    got = np.stack([placed[c].to_numpy(zero_copy_only=False) for c in "xyz"], axis=1)
    np.testing.assert_allclose(got.astype(float), expected, atol=1e-12)
    assert np.isnan(got.astype(float)).any() and np.isfinite(got.astype(float)).any()
    # The objects are encoded: with no static object near, every map row is a tracked one.
    intervals = wh.read_partition("qsr_intervals", dt.date(2011, 5, 10))
    mapped = intervals.filter(pc.equal(intervals["graph"], "map"))
    assert set(mapped["object"].to_pylist()) <= {"bowl", "cup", "table"}


def test_a_missing_depth_image_leaves_that_frame_unknown(root: Path) -> None:
    (root / "Subject1_rgbd_images" / fx.ACTIVITY / fx.VIDEO_A / "Depth_3.png").unlink()
    result = _read(root, fx.VIDEO_A)
    assert result.status == "partial"
    assert "Depth_<f>.png missing for 1 frame(s) with a box (first f = 3)" in result.error
    tracks = result.tables["object_tracks"]
    unknown = tracks.filter(pc.is_null(tracks["x"]))
    # Frame 3 (index 2) of both objects, and the cup's frame 1, which has no box yet.
    pairs = zip(unknown["frame"].to_pylist(), unknown["object_id"].to_pylist(), strict=True)
    assert sorted(pairs) == [(0, "cup"), (2, "bowl"), (2, "cup")]


def test_largest_cluster_rule() -> None:
    from ingest.cad120_depth import largest_cluster

    # 0.1 m bins: 1000 and 1090 mm share bin 10, 1180 is in bin 11 next to it: one cluster of 3
    # against 2 pixels at 2000 mm.
    d = np.array([2000.0, 1000.0, 1090.0, 2000.0, 1180.0])
    assert largest_cluster(d).tolist() == [False, True, True, False, True]
    # A tie goes to the nearer cluster.
    d = np.array([2000.0, 1500.0, 2000.0, 1500.0])
    assert largest_cluster(d).tolist() == [False, True, False, True]
