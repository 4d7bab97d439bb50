"""`awh objects`: learning a simulated day's key objects, evaluating them, encoding with them."""

from __future__ import annotations

import datetime as dt
import json
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pytest

from pipeline.config import Config, config_from_dict, load_config, segmentation_params
from pipeline.errors import ConfigError
from pipeline.objects import key_objects_for
from pipeline.objects_learn import registered_clouds
from simulate.api import SimulationParams, simulate
from warehouse.lake import Warehouse
from warehouse.ledger import RunLedger
from warehouse.lock import WarehouseLock
from warehouse.tables import TABLES

from ..conftest import PROJECT_ROOT, run_awh

DAY = dt.date(2026, 12, 7)


@pytest.fixture(scope="module")
def logs(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("sim") / "day"
    simulate(SimulationParams(out=out, days=1, start_date=DAY, seed=7, people_per_day=60))
    return out


@pytest.fixture(scope="module")
def learned(logs: Path, tmp_path_factory) -> tuple[Warehouse, str]:
    """A warehouse whose encoder uses the learned set, learned (and evaluated) before the
    night's transform, as a first night must be."""
    root = tmp_path_factory.mktemp("wh") / "learned"
    config = root.parent / "awh.toml"
    config.write_text('[objects]\nsource = "learned"\nmin_support = 5\n', encoding="utf-8")
    run_awh("init", "--config", str(config), warehouse=root, check=True)
    run_awh("ingest", str(logs), "--quiet-period", "0", warehouse=root, check=True)
    result = run_awh("objects", "--date", DAY.isoformat(), "--evaluate",
                     str(logs / "ground_truth" / "key_objects.yaml"), warehouse=root, check=True)
    return Warehouse(root), result.stdout


def _learned_rows(wh: Warehouse, source: str = "learned") -> list[dict]:
    table = wh.read_partition("key_objects", DAY)
    return table.filter(pc.equal(table["source"], source)).sort_by("object_id").to_pylist()


def test_learned_set_matches_most_manual_objects(learned) -> None:
    wh, stdout = learned
    assert "learned key objects of 2026-12-07: 16 clouds" in stdout
    assert "hand samples from skeletons" in stdout  # no poses yet: computed from bronze
    rows = wh.read_partition("evaluations", DAY).to_pylist()
    metrics = {r["metric"]: r["value"] for r in rows if r["run_id"] == f"objects:{DAY}"}
    assert set(metrics) == {"precision", "recall", "position_error"}
    detail = json.loads(rows[0]["detail"])
    assert detail["reference"] == 12
    assert detail["matched"] >= 8, detail
    assert metrics["recall"] == pytest.approx(detail["matched"] / 12)
    assert metrics["precision"] >= 0.6
    assert metrics["position_error"] < 0.15
    assert f"{detail['matched']} of 12 matched within 0.3 m" in stdout


def test_learned_rows_are_named_and_supported(learned) -> None:
    wh, _ = learned
    rows = _learned_rows(wh)
    candidates = _learned_rows(wh, "candidate")
    assert len(candidates) > len(rows) >= 8
    min_support = load_config(wh.config_path).objects.min_support
    for r in rows:
        n = int(r["object_id"].removeprefix("learned:"))
        assert r["name"] == f"object_{n}"
        assert r["support"] >= min_support
        assert min(r["extent_x"], r["extent_y"], r["extent_z"]) >= 0
    assert {r["object_id"] for r in rows} <= {r["object_id"] for r in candidates}


def test_encoder_runs_on_the_learned_set(learned) -> None:
    wh, _ = learned
    run_awh("transform", "--date", DAY.isoformat(), warehouse=wh.root, check=True)
    names = {o.name for o in key_objects_for(wh, "learned", DAY)}
    intervals = wh.read_partition("qsr_intervals", DAY)
    objects = set(pc.unique(intervals["object"]).to_pylist())
    assert objects & names
    assert all(o.startswith("object_") for o in objects - {"head-torso"})


def test_rerun_gives_the_same_map(learned) -> None:
    wh, _ = learned
    before = _learned_rows(wh, "candidate")
    run_awh("objects", "--date", DAY.isoformat(), warehouse=wh.root, check=True)
    after = _learned_rows(wh, "candidate")
    assert [r["object_id"] for r in after] == [r["object_id"] for r in before]
    np.testing.assert_allclose([[r["x"], r["y"], r["z"]] for r in after],
                               [[r["x"], r["y"], r["z"]] for r in before])
    # Now the poses exist: the evidence comes from them, with the same counts.
    assert [r["support"] for r in after] == [r["support"] for r in before]


def test_a_day_without_sweeps_keeps_the_previous_map(learned) -> None:
    wh, _ = learned
    result = run_awh("objects", "--date", "2026-12-08", warehouse=wh.root)
    assert result.returncode == 0, result.stderr
    assert "no usable sweeps on 2026-12-08: kept the learned map of 2026-12-07" in result.stdout
    assert wh.partitions("key_objects") == [DAY]
    before = run_awh("objects", "--date", "2026-12-01", warehouse=wh.root)
    assert before.returncode == 1
    assert "no usable point-cloud sweeps on 2026-12-01" in before.stderr
    assert "Traceback" not in before.stderr


def test_an_empty_or_degenerate_cloud_is_skipped_alone(learned) -> None:
    wh, _ = learned
    good, _, skipped = registered_clouds(wh, Config(), DAY)
    assert len(good) == 16 and not skipped
    header = wh.read_partition("point_clouds", DAY).slice(0, 1).to_pylist()[0]
    bad_file = "0" * 16
    headers = [dict(header, file_id=bad_file, cloud_id=name) for name in ("empty", "line")]
    wh.write_source("point_clouds", DAY, bad_file,
                    pa.Table.from_pylist(headers, schema=TABLES["point_clouds"].schema))
    line = np.linspace(0, 1, 50, dtype=np.float32)
    wh.write_source("cloud_points", DAY, bad_file, pa.table({
        "file_id": [bad_file] * 50, "cloud_id": ["line"] * 50, "x": line,
        "y": np.zeros(50, np.float32), "z": np.zeros(50, np.float32),
        "rgb": np.zeros(50, np.uint32)}))
    clouds, _, skipped = registered_clouds(wh, Config(), DAY)
    assert len(clouds) == 16 and len(skipped) == 2
    assert any("empty" in s and "fewer than" in s for s in skipped)
    assert any("line" in s and "degenerate" in s for s in skipped)


@pytest.mark.parametrize("values, problem", [
    ({"voxel_size_m": 0.0}, "objects.voxel_size_m = 0.0 is not valid: expected a positive"),
    ({"min_support": 0}, "objects.min_support = 0"),
    ({"plane_normal_min_cos": 2.0}, "objects.plane_normal_min_cos"),
    ({"evaluation_radius_m": -0.3}, "objects.evaluation_radius_m"),
    ({"reach": 0.2}, "did you mean 'objects.reach_m'"),
])
def test_object_parameters_are_validated(values: dict, problem: str) -> None:
    with pytest.raises(ConfigError, match=problem):
        config_from_dict({"objects": values})


def test_object_parameters_reach_the_learner() -> None:
    config = config_from_dict({"objects": {"voxel_size_m": 0.03, "cluster_eps_m": 0.08}})
    params = segmentation_params(config, seed=7)
    assert (params.voxel_size_m, params.cluster_eps_m, params.seed) == (0.03, 0.08, 7)
    assert segmentation_params(Config()).voxel_size_m == Config().objects.voxel_size_m


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGKILL], ids=lambda s: s.name)
def test_a_stop_in_the_objects_stage_then_a_rerun_learns_the_clean_map(
        logs: Path, learned: tuple[Warehouse, str], tmp_path: Path,
        signum: signal.Signals) -> None:
    """The night's objects stage (it runs only when the configuration learns key objects, so
    test_signals, whose days have no sweeps, leaves it to this file) stopped right after it
    writes the map: SIGTERM ends it cleanly, SIGKILL leaves its row running; either way the
    lock is free and the stage run again writes what a clean run writes (``learned``'s map:
    the same logs and objects settings)."""
    from .test_signals import _STOP_AT

    clean, _ = learned
    config = tmp_path / "awh.toml"
    config.write_text('[objects]\nsource = "learned"\nmin_support = 5\n[ingest]\n'
                      "quiet_period_s = 0\n", encoding="utf-8")
    run_awh("init", "--config", str(config), warehouse=tmp_path / "stopped", check=True)
    wh = Warehouse(tmp_path / "stopped")
    fired = tmp_path / "fired"
    stopped = subprocess.run(
        [sys.executable, "-c", _STOP_AT, "objects", signum.name,
         "warehouse.lake:Warehouse.write_partition", str(fired), "--warehouse", str(wh.root),
         "nightly", "--date", DAY.isoformat(), "--inbox", str(logs)],
        cwd=PROJECT_ROOT, capture_output=True, text=True, timeout=300)
    assert fired.exists(), stopped.stderr
    [row] = [r for r in RunLedger(wh.runs_dir).read().to_pylist() if r["stage"] == "objects"]
    if signum == signal.SIGTERM:
        assert stopped.returncode == 143
        assert stopped.stderr.strip().splitlines()[-1] == (
            f"awh: stopped by SIGTERM in stage objects of night {DAY}; run "
            f"`awh nightly --date {DAY}` again")
        assert (row["status"], row["error"]) == ("interrupted", "stopped by SIGTERM")
    else:
        assert stopped.returncode == -signal.SIGKILL
        assert row["status"] == "running"
    assert "Traceback" not in stopped.stderr
    with WarehouseLock(wh.lock_path):  # free: the kernel dropped the stopped run's lock
        pass
    run_awh("objects", "--date", DAY.isoformat(), warehouse=wh.root, check=True)
    assert (wh.partition_files("key_objects", DAY)[0].read_bytes()
            == clean.partition_files("key_objects", DAY)[0].read_bytes())
