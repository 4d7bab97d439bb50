"""The same simulated days written with each body tracker give the same warehouse (DESIGN §6).

Two days are simulated three times with one seed: people as the STRANDS skeleton message, as
openni_tracker's tf frames, and as the Azure Kinect driver's markers. Each is ingested and
transformed in a warehouse of its own, and one more warehouse mixes them (day one from
openni_tracker's logs, day two from the Azure Kinect's). The expected values are the skeleton
warehouse's: the map-frame poses within 1e-6 m and the codeword counts of every document,
matched by when each observation starts (the uuids differ by construction).
"""

from __future__ import annotations

import datetime as dt
import shutil
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest

from simulate.api import SimulationParams, simulate
from warehouse.catalog import query
from warehouse.lake import Warehouse

from ..conftest import invoke_awh

START = dt.date(2026, 12, 7)
DAYS = 2
NIGHTS = [START + dt.timedelta(days=k) for k in range(DAYS)]
CONFIG = "[models]\ngibbs_iterations = 20\n[ingest]\nquiet_period_s = 0\nworkers = 1\n"
TRACKERS = ("skeleton", "openni", "azure")


def _warehouse(root: Path, logs: Path, inputs: list[Path]) -> Warehouse:
    config = root.parent / f"{root.name}.toml"
    config.write_text(CONFIG)
    invoke_awh("init", "--config", str(config), warehouse=root, check=True)
    invoke_awh("objects", "import", str(logs / "ground_truth" / "key_objects.yaml"), "--date",
               START.isoformat(), warehouse=root, check=True)
    for path in inputs:
        invoke_awh("ingest", str(path), warehouse=root, check=True)
    for night in NIGHTS:
        invoke_awh("transform", "--date", night.isoformat(), warehouse=root, check=True)
    return Warehouse(root)


@pytest.fixture(scope="module")
def warehouses(tmp_path_factory) -> dict[str, Warehouse]:
    root = tmp_path_factory.mktemp("trackers")
    logs = {}
    for tracker in TRACKERS:
        logs[tracker] = root / f"logs_{tracker}"
        simulate(SimulationParams(out=logs[tracker], days=DAYS, start_date=START, seed=11,
                                  people_per_day=14, sweeps=False, state_period_s=5.0,
                                  tracker=tracker))
    out = {t: _warehouse(root / f"wh_{t}", logs[t], [logs[t] / "robot_1"]) for t in TRACKERS}
    mixed = root / "mixed_logs"
    for tracker, night in (("openni", NIGHTS[0]), ("azure", NIGHTS[1])):
        shutil.copytree(logs[tracker] / "robot_1" / night.isoformat(),
                        mixed / "robot_1" / night.isoformat())
    out["mixed"] = _warehouse(root / "wh_mixed", logs["skeleton"], [mixed])
    return out


def _all(wh: Warehouse, table: str) -> pa.Table:
    return pa.concat_tables([wh.read_partition(table, d) for d in wh.partitions(table)])


def _poses(wh: Warehouse) -> dict[tuple[int, int, str], tuple[float, float, float]]:
    """(observation start ns, log time ns, joint) -> map xyz (NaN where missing)."""
    start = dict(zip(*_all(wh, "observations").select(["obs_id", "start_ns"]).to_pydict()
                     .values(), strict=True))
    poses = _all(wh, "poses").select(["obs_id", "log_time_ns", "joint", "x", "y", "z"])
    out = {}
    for obs, t, joint, x, y, z in zip(*poses.to_pydict().values(), strict=True):
        out[(start[obs], t, joint)] = tuple(np.nan if v is None else v for v in (x, y, z))
    assert len(out) == poses.num_rows  # the key names every row once
    return out


def _codewords(wh: Warehouse) -> dict[tuple[int, str, int], list[tuple[int, int]]]:
    """(document start ns, segmentation, frames) -> sorted (codeword id, count) pairs."""
    documents = _all(wh, "documents").select(["doc_id", "segmentation", "n_frames", "start_ns"])
    key = {d: (s, seg, n) for d, seg, n, s in zip(*documents.to_pydict().values(), strict=True)}
    assert len(set(key.values())) == len(key)
    out: dict[tuple[int, str, int], list[tuple[int, int]]] = {k: [] for k in key.values()}
    counts = _all(wh, "codeword_counts")
    for doc, word, count in zip(*counts.select(["doc_id", "codeword_id", "count"]).to_pydict()
                                .values(), strict=True):
        out[key[doc]].append((word, count))
    return {k: sorted(v) for k, v in out.items()}


@pytest.mark.parametrize("tracker", ["openni", "azure", "mixed"])
def test_each_tracker_gives_the_skeleton_topics_poses(warehouses, tracker: str) -> None:
    want, got = _poses(warehouses["skeleton"]), _poses(warehouses[tracker])
    assert len(want) > 10_000
    assert got.keys() == want.keys()
    keys = list(want)
    a = np.array([want[k] for k in keys])
    b = np.array([got[k] for k in keys])
    assert np.array_equal(np.isnan(a), np.isnan(b))
    assert np.nanmax(np.abs(a - b)) < 1e-6


@pytest.mark.parametrize("tracker", ["openni", "azure", "mixed"])
def test_each_tracker_gives_the_skeleton_topics_codewords(warehouses, tracker: str) -> None:
    want, got = _codewords(warehouses["skeleton"]), _codewords(warehouses[tracker])
    assert sum(len(v) for v in want.values()) > 100
    assert got == want


def test_the_tracker_of_each_topic_is_in_raw_files(warehouses) -> None:
    roles = {}
    for tracker in TRACKERS:
        raw = _all(warehouses[tracker], "raw_files")
        roles[tracker] = {(c["topic"], c["role"]) for row in raw["topic_counts"].to_pylist()
                          for c in row}
    assert ("/skeleton_data/incremental", "skeleton") in roles["skeleton"]
    assert ("/tf", "tf+skeleton:openni") in roles["openni"]
    assert ("/body_tracking_data", "skeleton:azure") in roles["azure"]
    # openni_tracker's joint frames are people, not transforms of the robot: what is left is
    # the robot's tf and, per source, the static transform to the joints' optical frame.
    tf = _all(warehouses["openni"], "tf")
    sources = _all(warehouses["openni"], "raw_files").num_rows
    assert tf.num_rows == _all(warehouses["skeleton"], "tf").num_rows + sources


def test_the_joint_mapping_of_each_source_is_queryable(warehouses) -> None:
    # One row per source, topic and joint of ours, in SQL beside raw_files.
    wh = warehouses["mixed"]
    rows = query(wh, "SELECT tracker, count(DISTINCT file_id) AS files, count(*) AS n, "
                     "any_value(source_joint) FILTER (WHERE joint = 'torso') AS torso "
                     "FROM tracker_joints GROUP BY tracker ORDER BY tracker").to_pylist()
    files = query(wh, "SELECT count(*) AS n FROM raw_files").to_pylist()[0]["n"]
    assert [(r["tracker"], r["torso"]) for r in rows] == [("azure", "SPINE_NAVEL"),
                                                          ("openni", "torso_<user>")]
    assert all(r["n"] == 15 * r["files"] for r in rows)
    assert sum(r["files"] for r in rows) == files


def test_tracker_settings_are_checked_when_awh_toml_is_read() -> None:
    import tomllib

    from pipeline.config import config_from_dict, to_toml
    from pipeline.errors import ConfigError

    mapping = {"topic": "/p", "msgtype": "people_msgs_x/Bodies", "joints": "joints",
               "joint": "name", "position": "position", "head": "HEAD"}
    config = config_from_dict({"ingest": {"azure_joints": {"torso": "SPINE_CHEST"},
                                          "trackers": {"bodies": mapping}}})
    assert config_from_dict(tomllib.loads(to_toml(config))) == config  # written back as TOML
    with pytest.raises(ConfigError, match=r"ingest: 'SPINE' is not an Azure Kinect"):
        config_from_dict({"ingest": {"azure_joints": {"torso": "SPINE"}}})
    with pytest.raises(ConfigError, match=r"\[ingest.trackers.bodies\]: needs position"):
        config_from_dict({"ingest": {"trackers": {"bodies": {
            k: v for k, v in mapping.items() if k != "position"}}}})
    with pytest.raises(ConfigError, match="must be a table of tables of strings"):
        config_from_dict({"ingest": {"trackers": {"bodies": "x"}}})


@pytest.fixture(scope="module")
def split_warehouses(tmp_path_factory) -> dict[str, Warehouse]:
    # Recordings split every 5 minutes, as a deployed recorder writes them: people tracked
    # across a split are one observation, whichever tracker numbered them.
    root = tmp_path_factory.mktemp("trackers_split")
    out = {}
    for tracker in ("skeleton", "openni"):
        logs = root / f"logs_{tracker}"
        simulate(SimulationParams(out=logs, days=DAYS, start_date=START, seed=12,
                                  people_per_day=10, sweeps=False, state_period_s=5.0,
                                  layout="deployment", split_minutes=5.0, tracker=tracker))
        out[tracker] = _warehouse(root / f"wh_{tracker}", logs, [logs / "robot_1"])
    return out


def test_a_person_tracked_across_a_file_split_is_one_observation(split_warehouses) -> None:
    skeleton, openni = split_warehouses["skeleton"], split_warehouses["openni"]
    assert _all(skeleton, "raw_files").num_rows > 20  # many splits in a day
    observations = [sorted(zip(*_all(wh, "observations").select(["start_ns", "n_frames"])
                               .to_pydict().values(), strict=True))
                    for wh in (skeleton, openni)]
    assert observations[0] == observations[1]
    assert _codewords(openni) == _codewords(skeleton)
