"""The paper's CAD-120 settings as the named configuration ``cad120``, and Experiment 1 on a
small CAD-120 dataset whose objects move (:mod:`.cad120_clips`)."""

from __future__ import annotations

import datetime as dt
from pathlib import Path

import numpy as np
import pyarrow.compute as pc
import pytest

from pipeline.cli import main
from pipeline.config import graph_path_params, load_config, qsr_params, to_toml
from pipeline.named_configs import NAMED_CONFIGS, named_config, resolve_config
from warehouse.lake import Warehouse

from . import cad120_clips as clips

DATE = dt.date(2011, 5, 10)


def _awh(capsys, *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_the_cad120_configuration_holds_the_papers_settings():
    config = named_config("cad120")
    qsr, paths = qsr_params(config), graph_path_params(config)
    assert qsr.qdc_boundaries == (0.15, 0.4, 0.8, 1.0)
    assert qsr.qdc_labels == ("touch", "near", "medium", "far", "ignore")
    assert (paths.max_length, paths.max_rows) == (3, 1)
    assert config.objects.source == "tracked"
    # QTC fine enough for 30 frames a second; everything else is the default.
    assert qsr.qtc_quantisation == 0.01 and qsr.filter_window == 10
    assert config.models.low_pass_min_docs == 5


def test_config_takes_a_file_or_a_name(tmp_path: Path):
    path = tmp_path / "cad120"  # a file of that name is read as the file it is
    path.write_text(to_toml(named_config("cad120")).replace("max_rows = 1", "max_rows = 2"))
    config, name = resolve_config(path)
    assert (name, config.codewords.max_rows) == (None, 2)
    assert resolve_config("cad120")[1] == "cad120"
    assert load_config(path) == config


def test_an_unknown_name_is_one_line_listing_the_names(capsys, tmp_path: Path):
    code, out, err = _awh(capsys, "--warehouse", str(tmp_path / "wh"), "init",
                          "--config", "cad12")
    assert code != 0 and out == ""
    [line] = err.strip().splitlines()
    assert "cad12" in line and ", ".join(sorted(NAMED_CONFIGS)) in line
    code, _, err = _awh(capsys, "--warehouse", str(tmp_path / "wh"), "init",
                        "--config", str(tmp_path / "missing.toml"))
    assert code != 0 and "no such configuration file" in err


@pytest.fixture(scope="module")
def warehouse(tmp_path_factory) -> Path:
    base = tmp_path_factory.mktemp("cad120")
    data = clips.write_clips(base / "data")
    wh = base / "wh"
    for args in (["init"], ["ingest", str(data), "--quiet-period", "0", "-j", "1"]):
        assert main(["--warehouse", str(wh), *args]) == 0, args
    # The default configuration wants static key objects: give it one far from everything.
    objects = base / "objects.yaml"
    objects.write_text("- {name: door, x: 50.0, y: 50.0, z: 1.0}\n")
    for args in (["objects", "import", str(objects), "--date", DATE.isoformat()],
                 ["transform", "--date", DATE.isoformat(), "-j", "1"]):
        assert main(["--warehouse", str(wh), *args]) == 0, args
    return wh


def test_each_clip_is_encoded_with_its_moving_cup(warehouse: Path):
    wh = Warehouse(warehouse)
    placed = wh.read_partition("object_poses", DATE)
    n_videos = len(clips.ACTIVITIES) * clips.VIDEOS_PER_ACTIVITY
    assert placed.num_rows == n_videos * clips.FRAMES
    assert set(placed["object_id"].to_pylist()) == {"cup"}
    intervals = wh.read_partition("qsr_intervals", DATE)
    mapped = intervals.filter(pc.equal(intervals["graph"], "map"))
    assert set(mapped["object"].to_pylist()) == {"cup"}  # the door is always beyond 1 m
    values = {v.split("|")[0] for v in mapped["value"].to_pylist()}
    assert {"touch", "near", "medium"} <= values  # the hand reaches the cup
    # The carried cup moves in the map, frame by frame (at 15 mm a frame, under the warehouse's
    # 0.1 m QTC quantisation: its QTC symbols stay 0 here; tests/transforms test the symbols).
    moving = [np.all(np.abs(np.diff(placed.filter(pc.equal(placed["obs_id"], obs))["x"]
                                    .to_numpy())) > 0.01)
              for obs in set(placed["obs_id"].to_pylist())]
    assert sum(moving) == clips.VIDEOS_PER_ACTIVITY  # the carried cups
    assert {v.split("|")[1] for v in mapped["value"].to_pylist()} == {"0,0"}


def test_exp1_under_cad120_prints_the_papers_cad120_row(capsys, warehouse: Path):
    code, out, err = _awh(capsys, "--warehouse", str(warehouse), "experiment", "exp1",
                          "--config", "cad120")
    assert code == 0, err
    assert "configuration cad120, tracked key objects" in out
    assert "the paper's CAD-120 figures in brackets" in out
    [v_measure] = [line for line in out.splitlines() if line.strip().startswith("v_measure")]
    for paper in ("(0.18)", "(0.63)", "(0.76)", "(0.74)", "(0.84)"):
        assert paper in v_measure
    [accuracy] = [line for line in out.splitlines() if line.strip().startswith("accuracy")]
    assert "(0.10)" in accuracy and "(0.81)" in accuracy
    wh = Warehouse(warehouse)
    runs = wh.read_partition("model_runs", DATE)
    assert set(runs["experiment"].to_pylist()) == {"exp1_cad120"}
    # The clips were encoded again under Δ, η, ρ of CAD-120: a codebook of its own.
    code, plain, _ = _awh(capsys, "--warehouse", str(warehouse), "experiment", "exp1")
    assert code == 0
    sizes = [int(line.split("codebook ")[1].split(" ")[0].replace(",", ""))
             for line in (out.splitlines()[0], plain.splitlines()[0])]
    assert sizes[0] != sizes[1] and np.all(np.array(sizes) > 0)


def test_the_experiments_report_shows_the_cad120_runs(capsys, warehouse: Path):
    assert _awh(capsys, "--warehouse", str(warehouse), "experiment", "exp1",
                "--config", "cad120")[0] == 0
    code, out, err = _awh(capsys, "--warehouse", str(warehouse), "report", "experiments")
    assert code == 0, err
    path = Path(out.split("wrote the experiments report: ")[1].splitlines()[0])
    page = path.read_text()
    assert "CAD-120 settings (configuration cad120; the paper&#x27;s CAD-120 row)" in page or \
        "CAD-120 settings (configuration cad120; the paper's CAD-120 row)" in page
    assert "0.84" in page  # the paper's SVM V-measure on CAD-120
