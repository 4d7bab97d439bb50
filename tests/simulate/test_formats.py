"""rosbag2, rosbag1 and Leeds outputs carry the same content and open in their reference readers."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from ingest.msgs.definitions import JOINT_NAMES, ros1_typestore, ros2_typestore
from simulate.api import SimulationSummary, simulate
from tests.simulate.conftest import small_params

PEOPLE = 12


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Path, SimulationSummary]]:
    base = tmp_path_factory.mktemp("formats")
    out = {}
    for fmt in ("mcap", "rosbag2", "rosbag1", "leeds"):
        path = base / fmt
        out[fmt] = (path, simulate(small_params(path, format=fmt, people_per_day=PEOPLE,
                                                sweeps=fmt != "leeds")))
    return out


def _counts_and_uuids(path: Path, store: object) -> tuple[dict[str, int], set[str]]:
    counts: dict[str, int] = {}
    uuids = set()
    with AnyReader([path], default_typestore=store) as reader:  # type: ignore[arg-type]
        for conn, _, raw in reader.messages():
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.topic == "/skeleton_data/incremental" and counts[conn.topic] % 50 == 1:
                msg = reader.deserialize(raw, conn.msgtype)
                assert [j.name for j in msg.joints] == list(JOINT_NAMES)
                uuids.add(msg.uuid)
    return counts, uuids


def test_same_summary_for_every_format(runs: dict) -> None:
    ref = runs["mcap"][1]
    for fmt in ("rosbag2", "rosbag1"):
        assert runs[fmt][1].to_dict() == ref.to_dict()
    leeds = runs["leeds"][1]
    assert leeds.skeleton_messages == ref.skeleton_messages and leeds.cloud_points == 0


def test_rosbags_anyreader_opens_rosbag2_and_rosbag1(runs: dict) -> None:
    (bag2,) = sorted(runs["rosbag2"][0].glob("robot_1/*/robot_1_*"))
    (bag1,) = sorted(runs["rosbag1"][0].glob("robot_1/*/*.bag"))
    assert (bag2 / "metadata.yaml").exists()
    c2, u2 = _counts_and_uuids(bag2, ros2_typestore())
    c1, u1 = _counts_and_uuids(bag1, ros1_typestore())
    assert c1 == c2
    assert c2["/skeleton_data/incremental"] == runs["rosbag2"][1].skeleton_messages
    assert u1 == u2 and u1


def test_leeds_folders_parse_by_their_layout(runs: dict) -> None:
    out, summary = runs["leeds"]
    folders = sorted(p for p in out.glob("robot_1/*/*") if p.is_dir())
    assert folders
    frames = 0
    labelled = 0
    for folder in folders:
        skl = sorted((folder / "skeleton").glob("skl_*.txt"))
        robot = sorted((folder / "robot").glob("robot_*.txt"))
        cpm = sorted((folder / "cpm_skeleton").glob("cpm_skl_*.txt"))
        assert len(skl) == len(robot) == len(cpm) > 0
        assert skl[0].name == "skl_00001.txt"
        frames += len(skl)
        lines = skl[0].read_text().splitlines()
        assert lines[0].startswith("time:")
        secs, nsecs = lines[0][5:].split(".")
        assert len(nsecs) == 9 and int(secs) > 0
        rows = [ln.split(",") for ln in lines[1:]]
        assert [r[0] for r in rows] == list(JOINT_NAMES)
        values = np.array([[float(v) for v in r[1:]] for r in rows])
        assert values.shape == (15, 6) and set(values[:, 5]) <= {0.0, 0.5, 1.0}
        keys = [ln.split(":")[0] for ln in robot[0].read_text().splitlines()]
        assert keys == ["position", "x", "y", "z", "orientation", "x", "y", "z", "w",
                        "ptu_state", "ptu_pan", "ptu_tilt"]
        uuid = folder.name.split("_")[-1]
        assert len(uuid) == 32 and (folder / "meta.txt").exists()
        if (folder / "labels.txt").exists():
            for ln in (folder / "labels.txt").read_text().splitlines():
                n, label, span = ln.split(":")
                start, end = (int(v) for v in span.split(","))
                assert int(n) >= 1 and 1 <= start <= end <= len(skl) and label
                labelled += 1
    assert frames == summary.skeleton_messages
    with (out / "ground_truth" / "annotations.csv").open() as f:
        assert labelled == len(list(csv.DictReader(f)))


def test_a_fleet_watches_the_same_people(tmp_path: Path) -> None:
    out = tmp_path / "fleet"
    summary = simulate(small_params(out, robots=2, people_per_day=15, sweeps=False))
    assert sorted(p.name for p in out.iterdir()) == ["ground_truth", "robot_1", "robot_2"]
    with (out / "ground_truth" / "observations.csv").open() as f:
        rows = list(csv.DictReader(f))
    by_robot: dict[str, set] = {}
    for r in rows:
        by_robot.setdefault(r["robot"], set()).add(r["uuid"])
    assert set(by_robot) == {"robot_1", "robot_2"}
    assert not by_robot["robot_1"] & by_robot["robot_2"]  # each tracker has its own uuids
    assert summary.robots == 2 and summary.observations == len(rows)
