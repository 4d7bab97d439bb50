"""The transform stage on simulated logs: tables, identical reruns, tf against the robot formula."""

from __future__ import annotations

import datetime as dt
import json
from pathlib import Path

import numpy as np
import pyarrow.compute as pc
import pytest

from simulate.api import SimulationParams, simulate
from warehouse.lake import Warehouse

from ..conftest import run_awh

DAY = dt.date(2026, 12, 7)
SILVER = ("observations", "poses", "documents", "qsr_intervals", "interval_edges",
          "codeword_counts", "codebook")


def _simulated(root: Path, fmt: str) -> Path:
    out = root / fmt
    simulate(SimulationParams(out=out, days=1, start_date=DAY, seed=3, format=fmt,
                              people_per_day=12, sweeps=False))
    return out


def _warehouse(root: Path, logs: Path) -> Warehouse:
    run_awh("init", warehouse=root, check=True)
    run_awh("ingest", str(logs), "--quiet-period", "0", warehouse=root, check=True)
    run_awh("objects", "import", str(logs / "ground_truth" / "key_objects.yaml"), "--date",
            "2026-12-01", warehouse=root, check=True)
    run_awh("transform", "--date", DAY.isoformat(), warehouse=root, check=True)
    return Warehouse(root)


@pytest.fixture(scope="module")
def logs(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("sim")
    return {fmt: _simulated(root, fmt) for fmt in ("mcap", "leeds")}


@pytest.fixture(scope="module")
def mcap_warehouse(logs, tmp_path_factory) -> Warehouse:
    return _warehouse(tmp_path_factory.mktemp("wh") / "mcap", logs["mcap"])


def test_tables_are_written(mcap_warehouse: Warehouse) -> None:
    wh = mcap_warehouse
    for table in SILVER:
        assert wh.partitions(table) == [DAY], table
    observations = wh.read_partition("observations", DAY)
    assert observations.num_rows > 0
    assert set(observations["status"].to_pylist()) == {"ok"}
    documents = wh.read_partition("documents", DAY)
    kinds = set(documents["segmentation"].to_pylist())
    assert kinds == {"whole", "clip", "concat"}
    whole = documents.filter(pc.equal(documents["segmentation"], "whole"))
    assert whole.num_rows == observations.num_rows
    assert sum(whole["n_frames"].to_pylist()) == sum(observations["n_frames"].to_pylist())
    counts = wh.read_partition("codeword_counts", DAY)
    codebook = wh.read_partition("codebook", DAY)
    assert set(counts["codeword_id"].to_pylist()) == set(codebook["codeword_id"].to_pylist())
    clips = documents.filter(pc.equal(documents["segmentation"], "clip"))
    assert all(clips["label"].to_pylist())


def test_labelled_clips_happen_near_key_objects(mcap_warehouse: Warehouse) -> None:
    result = run_awh("sql", """
        WITH clips AS (
            SELECT d.doc_id, d.obs_id, fr.start_frame AS s, fr.end_frame AS e
            FROM documents d, unnest(d.frame_ranges) AS t(fr)
            WHERE segmentation = 'clip' AND label <> 'opening_double_doors'),
        nearest AS (
            SELECT c.doc_id, min(sqrt((p.x - k.x)^2 + (p.y - k.y)^2 + (p.z - k.z)^2)) AS d
            FROM clips c JOIN poses p ON p.obs_id = c.obs_id AND p.frame BETWEEN c.s AND c.e
            CROSS JOIN key_objects k
            WHERE p.joint IN ('left_hand', 'right_hand') AND p.x IS NOT NULL
            GROUP BY c.doc_id)
        SELECT quantile_cont(d, 0.5) AS median, count(*) AS clips FROM nearest""",
        "--format", "json", warehouse=mcap_warehouse.root, check=True)
    [row] = json.loads(result.stdout)
    assert row["clips"] > 0
    assert row["median"] < 0.3


def test_rerun_writes_identical_partitions(mcap_warehouse: Warehouse) -> None:
    wh = mcap_warehouse
    before = {t: wh.partition_files(t, DAY)[0].read_bytes() for t in SILVER}
    run_awh("transform", "--date", DAY.isoformat(), warehouse=wh.root, check=True)
    after = {t: wh.partition_files(t, DAY)[0].read_bytes() for t in SILVER}
    assert before == after


def test_tf_tree_and_robot_formula_agree(logs, mcap_warehouse: Warehouse,
                                         tmp_path: Path) -> None:
    """The same day as MCAP (tf) and as Leeds folders (robot pose + pan-tilt) maps alike."""
    leeds = _warehouse(tmp_path / "leeds", logs["leeds"])

    def mapped(wh: Warehouse) -> dict[tuple[str, int, str], np.ndarray]:
        obs = wh.read_partition("observations", DAY).to_pylist()
        uuid_of = {o["obs_id"]: o["uuid"] for o in obs}
        poses = wh.read_partition("poses", DAY)
        poses = poses.filter(pc.is_valid(poses["x"])).to_pylist()
        return {(uuid_of[p["obs_id"]], p["frame"], p["joint"]): np.array([p["x"], p["y"], p["z"]])
                for p in poses}

    via_tf, via_formula = mapped(mcap_warehouse), mapped(leeds)
    shared = sorted(set(via_tf) & set(via_formula))
    assert len(shared) > 0.9 * len(via_tf)
    difference = np.array([via_tf[k] - via_formula[k] for k in shared])
    # The Leeds text files keep a few micrometres of precision; nothing else may differ.
    assert np.abs(difference).max() < 1e-5


def test_missing_key_objects_is_a_clear_error(logs, tmp_path: Path) -> None:
    root = tmp_path / "wh"
    run_awh("init", warehouse=root, check=True)
    run_awh("ingest", str(logs["mcap"]), "--quiet-period", "0", warehouse=root, check=True)
    result = run_awh("transform", "--date", DAY.isoformat(), warehouse=root)
    assert result.returncode == 1
    assert "no manual key objects" in result.stderr and "awh objects import" in result.stderr
