"""The simulated CAD-120 set: the dataset's exact layout, read back by the project's reader.

Expected values come from the simulator's ground truth (``ground_truth/``) and the dataset's
documented conventions worked out here by hand, never from the reader's helpers.
"""

from __future__ import annotations

import csv
import itertools
import re
from pathlib import Path

import numpy as np
import pyarrow.compute as pc
import pyarrow.parquet as pq
import pytest
from scipy.spatial.transform import Rotation

from ingest.api import read_source
from ingest.results import IngestOptions
from ingest.sources import SourceFormat, discover
from simulate.api import SimulationParams
from simulate.cad120_script import ACTIVITIES, SUBACTIVITIES
from simulate.errors import SimulationParamsError
from simulate.writers.cad120 import Cad120Options, write_cad120

SUBJECTS = ("Subject1", "Subject5")
OPTIONS = Cad120Options(videos_per_activity=1, subjects=SUBJECTS, time_scale=0.35)
SEED = 7
STEP_M = 20.0 / 255  # one step of an 8-bit depth image, metres


@pytest.fixture(scope="module")
def root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("cad120sim")
    write_cad120(out, SEED, OPTIONS)
    return out


def _rows(path: Path) -> list[dict]:
    with path.open(encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


def _videos(root: Path) -> list[dict]:
    return _rows(root / "ground_truth" / "videos.csv")


def _folder(root: Path, video: dict) -> Path:
    return root / f"{video['subject']}_annotations" / video["activity"]


def test_the_dataset_layout(root: Path) -> None:
    assert sorted(p.name for p in root.iterdir()) == [
        "Subject1_annotations", "Subject1_rgbd_images", "Subject5_annotations",
        "Subject5_rgbd_images", "ground_truth"]
    videos = _videos(root)
    assert len(videos) == len(SUBJECTS) * len(ACTIVITIES)
    assert any(v["video"].startswith("0") for v in videos)  # ids that begin with 0
    for subject in SUBJECTS:
        assert sorted(p.name for p in (root / f"{subject}_annotations").iterdir()) == \
            sorted(ACTIVITIES)
    for v in videos:
        vid, n, k = v["video"], int(v["frames"]), len(v["objects"].split(";"))
        assert re.fullmatch(r"\d{10}", vid)
        folder = _folder(root, v)
        own = {"activityLabel.txt", "labeling.txt", f"{vid}.txt", f"{vid}_globalTransform.txt",
               *(f"{vid}_obj{i}.txt" for i in range(1, k + 1))}
        assert {p.name for p in folder.iterdir()} == own
        lines = (folder / f"{vid}.txt").read_text().split("\n")
        assert lines[-2:] == ["END", ""]
        for f, line in enumerate(lines[:-2], start=1):
            assert line.endswith(",")
            values = line[:-1].split(",")
            assert len(values) == 171 and values[0] == str(f)
        assert len(lines) - 2 == n
        for i in range(1, k + 1):
            boxes = (folder / f"{vid}_obj{i}.txt").read_text().splitlines()
            assert len(boxes) == n
            assert all(b.endswith(",") and len(b[:-1].split(",")) == 12 for b in boxes)
            assert [b.split(",")[:2] for b in boxes] == [[str(f), str(i)] for f in
                                                          range(1, n + 1)]
        m = np.loadtxt(folder / f"{vid}_globalTransform.txt", delimiter=",")
        assert m.shape == (4, 4) and np.allclose(m[3], [0, 0, 0, 1])
        assert np.allclose(m[:3, :3] @ m[:3, :3].T, np.eye(3), atol=1e-5)
        images = root / f"{v['subject']}_rgbd_images" / v["activity"] / vid
        assert {p.name for p in images.iterdir()} == {
            f"{kind}_{f}.png" for kind in ("RGB", "Depth") for f in range(1, n + 1)}
        [label] = [ln for ln in (folder / "activityLabel.txt").read_text().splitlines()
                   if ln.startswith(vid)]
        types = ",".join(f"{i}:{t}" for i, t in enumerate(v["objects"].split(";"), start=1))
        assert label == f"{vid},{v['activity']},{v['subject']},{types},"
        segments = [ln.split(",") for ln in (folder / "labeling.txt").read_text().splitlines()
                    if ln.startswith(vid)]
        # Segments cover the video, in order, each with one affordance per object.
        assert int(segments[0][1]) == 1 and int(segments[-1][2]) == n
        assert all(int(b[1]) == int(a[2]) + 1 for a, b in itertools.pairwise(segments))
        assert all(s[3] in SUBACTIVITIES and len(s) == 4 + k for s in segments)


def test_skeleton_orientations_and_confidences(root: Path) -> None:
    v = _videos(root)[0]
    lines = (_folder(root, v) / f"{v['video']}.txt").read_text().splitlines()[:-1]
    table = np.array([ln[:-1].split(",") for ln in lines], dtype=float)
    oriented = table[:, 1:1 + 11 * 14].reshape(len(table), 11, 14)
    rot = oriented[..., :9].reshape(len(table), 11, 3, 3)
    assert np.allclose(rot @ np.swapaxes(rot, -1, -2), np.eye(3), atol=1e-3)
    assert np.allclose(np.linalg.det(rot), 1.0, atol=1e-3)
    confidence = np.concatenate([oriented[..., 13], table[:, 155:].reshape(-1, 4, 4)[..., 3]],
                                axis=1)
    assert set(np.unique(confidence)) <= {0.0, 1.0}
    assert 0.9 < confidence.mean() < 1.0  # a few dropouts


def _read(root: Path) -> dict:
    sources = discover([root])
    assert {s.format for s in sources} == {SourceFormat.CAD120}
    results = {s.path.stem: read_source(s, IngestOptions()) for s in sources}
    assert sorted(results) == sorted(v["video"] for v in _videos(root))
    return results


@pytest.fixture(scope="module")
def read_back(root: Path) -> dict:
    return _read(root)


def _column(table, name: str) -> np.ndarray:
    return table[name].to_numpy(zero_copy_only=False)


def test_the_reader_gives_back_the_joints_and_the_room(root: Path, read_back: dict) -> None:
    truth = pq.read_table(root / "ground_truth" / "joints.parquet")
    for vid, result in read_back.items():
        assert result.status == "ok", result.error
        got = result.tables["skeleton_joints"].sort_by([("stamp_ns", "ascending")])
        want = truth.filter(pc.equal(truth["video"], vid))
        # Both in frame order, joints in JOINT_NAMES order within a frame.
        assert _column(got, "joint").tolist() == _column(want, "joint").tolist()
        tracked = _column(want, "confidence") > 0
        assert np.array_equal(got["x"].is_valid().to_numpy(zero_copy_only=False), tracked)
        # The optical frame (x right, y down, z depth) is the camera's (x, -z, y); mm with two
        # decimals in the file.
        optical = np.stack([_column(want, "cam_x"), -_column(want, "cam_z"),
                            _column(want, "cam_y")], axis=1)
        xyz = np.stack([_column(got, c).astype(float) for c in "xyz"], axis=1)
        np.testing.assert_allclose(xyz[tracked], optical[tracked], atol=1e-5)
        # The global transform's tf row places them in the room.
        [tf] = result.tables["tf"].to_pylist()
        rotation = Rotation.from_quat([tf["qx"], tf["qy"], tf["qz"], tf["qw"]]).as_matrix()
        room = xyz[tracked] @ rotation.T + [tf["tx"], tf["ty"], tf["tz"]]
        expected = np.stack([_column(want, c) for c in "xyz"], axis=1)[tracked]
        np.testing.assert_allclose(room, expected, atol=1e-4)


def test_the_skeletons_carry_the_trackers_noise(root: Path) -> None:
    # NITE's joints drift around the body by a centimetre or two, smoothly from frame to frame
    # at 30 Hz, and now and then one jumps.
    truth = pq.read_table(root / "ground_truth" / "joints.parquet")
    truth = truth.filter(pc.greater(truth["confidence"], 0.99))
    error = np.stack([_column(truth, c) - _column(truth, f"true_{c}") for c in "xyz"], axis=1)
    distance = np.linalg.norm(error, axis=1)
    assert 0.01 < np.median(distance) < 0.05
    assert 0.0005 < np.mean(distance > 0.3) < 0.01  # the rare outliers
    # Lag-1 correlation along one joint of one video (rows are in frame order per joint).
    first = truth.filter(pc.and_(pc.equal(truth["video"], truth["video"][0]),
                                 pc.equal(truth["joint"], "torso")))
    drift = _column(first, "x") - _column(first, "true_x")
    assert np.corrcoef(drift[:-1], drift[1:])[0, 1] > 0.8


def test_the_reader_gives_back_object_positions(root: Path, read_back: dict) -> None:
    truth = pq.read_table(root / "ground_truth" / "objects.parquet")
    checked = total = 0
    for vid, result in read_back.items():
        order = [("object_number", "ascending"), ("frame", "ascending")]
        got = result.tables["object_tracks"].sort_by(order)
        want = truth.filter(pc.equal(truth["video"], vid)).sort_by(order)
        assert np.array_equal(_column(got, "frame") + 1, _column(want, "frame"))
        assert _column(got, "object_type").tolist() == _column(want, "object_type").tolist()
        optical = np.stack([_column(want, "cam_x"), -_column(want, "cam_z"),
                            _column(want, "cam_y")], axis=1)
        xyz = np.stack([_column(got, c).astype(float) for c in "xyz"], axis=1)
        depth = optical[:, 2]
        # Seen: the box written is the true one, the object shows in nearly all of it, and
        # it lies in the reader's 0.5-2.5 m.
        seen = _column(want, "box_ok") & (_column(want, "visible") >= 0.95) & \
            (depth > 0.55) & (depth < 2.45)
        assert np.isfinite(xyz[seen]).all()
        error = xyz[seen] - optical[seen]
        # Depth is off by at most half a step (and a little from the few hidden pixels);
        # across, by the same share of the distance.
        assert np.abs(error[:, 2]).max() <= STEP_M / 2 + 0.005
        assert np.abs(error[:, :2]).max() <= 0.02
        # A box not written (empty or out of the image) reuses the last valid one.
        reused = _column(got, "box_reused")
        assert np.array_equal(reused, ~_column(want, "box_ok"))
        checked += int(seen.sum())
        total += len(seen)
    assert checked > 0.5 * total


def test_the_reader_gives_back_activities_and_sub_activities(root: Path,
                                                            read_back: dict) -> None:
    segments = _rows(root / "ground_truth" / "subactivities.csv")
    for v in _videos(root):
        result = read_back[v["video"]]
        [whole] = result.tables["annotations"].to_pylist()
        assert (whole["label"], whole["start_frame"], whole["end_frame"]) == (
            v["activity"], 0, int(v["frames"]) - 1)
        got = [(s["label"], s["start_frame"], s["end_frame"])
               for s in result.tables["subactivities"].to_pylist()]
        assert got == [(s["label"], int(s["start_frame"]) - 1, int(s["end_frame"]) - 1)
                       for s in segments if s["video"] == v["video"]]


def _files(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file()}


def test_same_seed_same_bytes(tmp_path: Path) -> None:
    options = Cad120Options(videos_per_activity=1, subjects=("Subject3",),
                            activities=("making_cereal", "stacking_objects"), time_scale=0.3)
    for name, seed in (("a", 3), ("b", 3), ("c", 4)):
        (tmp_path / name).mkdir()
        write_cad120(tmp_path / name, seed, options)
    a, b, c = (_files(tmp_path / n) for n in "abc")
    assert a == b
    assert a.keys() != c.keys() or a != c


def test_cad120_params_are_checked(tmp_path: Path) -> None:
    with pytest.raises(SimulationParamsError, match="videos-per-activity"):
        SimulationParams(out=tmp_path, format="cad120", videos_per_activity=0)
    with pytest.raises(SimulationParamsError, match="format"):
        SimulationParams(out=tmp_path, format="cad120", layout="deployment")


def test_awh_simulate_takes_the_format(tmp_path: Path) -> None:
    from tests.conftest import invoke_awh

    # The command line hands --format cad120 and --videos-per-activity over to the checks.
    with pytest.raises(SimulationParamsError, match="a CAD-120 set is no robot recording"):
        invoke_awh("simulate", "--out", str(tmp_path / "cad"), "--format", "cad120",
                   "--videos-per-activity", "1", "--layout", "deployment",
                   warehouse=tmp_path / "wh")
    assert not (tmp_path / "cad").exists()
