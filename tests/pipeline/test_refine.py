"""``awh refine`` end to end on a small simulated day with camera images: one refined row per
skeleton row, kept joints exactly the tracker's, refined ones at the model's pixel and the
tracker's depth; messages without an image and weak peaks keep everything; the transform's
switch; the errors; and the nightly stage.

The pose models are hand-built ONNX graphs that meet the model-file contract
(:mod:`.pose_models`): one puts each joint at a fixed place in the crop, with a fixed peak (ten
joints sure, 0.9; five weak, 0.2); another is an RTMPose-like SimCC model of COCO's 17 joints.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import hashlib
import json
import shutil
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
import pytest
from scipy.spatial.transform import Rotation

from models.corpus import Corpus
from pipeline.cli import main
from pipeline.config import load_config, to_toml
from pipeline.errors import PipelineError
from pipeline.refine import model_id, run_refine
from pipeline.transform import run_transform
from pipeline.workspace import stage_run
from pose.backproject import project
from simulate.api import SimulationParams, simulate
from simulate.geometry import CameraModel
from simulate.streams import OPTICAL
from warehouse.lake import Warehouse
from warehouse.ledger import RunLedger
from warehouse.tables import JOINT_NAMES

from ..conftest import invoke_awh
from .pose_models import N_SURE, SURE, WEAK, fixed_heatmap_model, simcc_coco_model

DATE = dt.date(2026, 12, 7)
PEOPLE = 6  # about 1,500 frames
MIN_SCORE = 0.3
SILVER = ("observations", "poses", "documents", "qsr_intervals", "interval_edges",
          "codeword_counts", "codebook")


@dataclasses.dataclass(frozen=True)
class Built:
    wh: Warehouse
    logs: Path
    model: Path
    plain: dict[str, bytes]
    plain_fingerprint: str
    output: str


def _silver_bytes(wh: Warehouse) -> dict[str, bytes]:
    return {f"{t}/{p.name}": p.read_bytes() for t in SILVER for p in wh.partition_files(t, DATE)}


def _fingerprints(wh: Warehouse, stage: str) -> list[str]:
    runs = RunLedger(wh.runs_dir).read().to_pylist()
    return [r["input_fingerprint"] for r in runs if r["stage"] == stage and r["status"] == "ok"]


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> Built:
    """The day ingested, transformed with the tracker's joints, then refined."""
    base = tmp_path_factory.mktemp("refine")
    model = fixed_heatmap_model(base / "fixed.onnx")
    logs = base / "logs"
    simulate(SimulationParams(out=logs, days=1, start_date=DATE, seed=0, people_per_day=PEOPLE,
                              images=True, sweeps=False))
    config = base / "awh.toml"
    config.write_text(f"[ingest]\nquiet_period_s = 0\n[models]\ngibbs_iterations = 50\n"
                      f"[refine]\nmodel = {json.dumps(str(model))}\n")
    root = base / "wh"
    invoke_awh("init", "--config", str(config), warehouse=root)
    invoke_awh("ingest", str(logs), warehouse=root)
    invoke_awh("objects", "import", str(logs / "ground_truth" / "key_objects.yaml"), "--date",
               DATE.isoformat(), warehouse=root)
    invoke_awh("transform", "--date", DATE.isoformat(), warehouse=root)
    wh = Warehouse(root)
    plain, (fingerprint,) = _silver_bytes(wh), _fingerprints(wh, "transform")
    output = invoke_awh("refine", "--date", DATE.isoformat(), warehouse=root).output
    return Built(wh, logs, model, plain, fingerprint, output)


def _copy(built: Built, tmp_path: Path, **refine: object) -> Warehouse:
    """A copy of the refined warehouse, its configuration's [refine] changed by ``refine``."""
    root = tmp_path / "copy"
    shutil.copytree(built.wh.root, root)
    config = load_config(root / "awh.toml")
    changed = dataclasses.replace(config, refine=dataclasses.replace(config.refine, **refine))
    (root / "awh.toml").write_text(to_toml(changed))
    return Warehouse(root)


def _tables(wh: Warehouse) -> tuple[pa.Table, pa.Table]:
    return (wh.read_partition("skeleton_joints", DATE),
            wh.read_partition("refined_joints", DATE))


def _camera() -> np.ndarray:
    model = CameraModel()  # ROS's K of the simulated camera, derived from its fields of view
    fx = (model.width / 2) / np.tan(model.h_fov / 2)
    fy = (model.height / 2) / np.tan(model.v_fov / 2)
    return np.array([[fx, 0, model.width / 2 - 0.5], [0, fy, model.height / 2 - 0.5],
                     [0, 0, 1]])


def _xyz(table: pa.Table) -> np.ndarray:
    return np.stack([table[c].to_numpy(zero_copy_only=False) for c in "xyz"], axis=1)


def _tracked(skeleton: pa.Table) -> np.ndarray:
    xyz = _xyz(skeleton)
    with np.errstate(invalid="ignore"):
        return (np.nan_to_num(skeleton["confidence"].to_numpy(zero_copy_only=False)) > 0) \
            & np.isfinite(xyz).all(axis=1) & (xyz[:, 2] > 0)


def _assert_kept(skeleton: pa.Table, refined: pa.Table, rows: np.ndarray) -> None:
    """The rows ``rows`` keep the tracker's x, y, z exactly, nulls included."""
    for c in "xyz":
        assert refined[c].filter(pa.array(rows)).equals(skeleton[c].filter(pa.array(rows)))


def test_one_refined_row_per_skeleton_row(built: Built) -> None:
    skeleton, refined = _tables(built.wh)
    assert refined.num_rows == skeleton.num_rows > 15_000
    for c in ("file_id", "topic", "log_time_ns", "stamp_ns", "uuid", "joint"):
        assert refined[c].equals(skeleton[c])
    assert set(refined["model"].to_pylist()) == {model_id(built.model)}
    assert model_id(built.model) == hashlib.sha256(built.model.read_bytes()).hexdigest()[:16]
    assert "with an image" in built.output and "crops/s" in built.output


def test_which_joints_are_refined(built: Built) -> None:
    skeleton, refined = _tables(built.wh)
    slot = np.array([JOINT_NAMES.index(j) for j in skeleton["joint"].to_pylist()])
    expected = _tracked(skeleton) & (slot < N_SURE)  # every message has its image
    assert np.array_equal(refined["refined"].to_numpy(zero_copy_only=False), expected)
    assert refined["image_log_time_ns"].null_count == 0
    score = refined["score"].to_numpy(zero_copy_only=False)
    ran = np.isfinite(score)
    np.testing.assert_allclose(score[ran], np.where(slot < N_SURE, SURE, WEAK)[ran], rtol=1e-6)


def test_kept_joints_are_the_trackers(built: Built) -> None:
    skeleton, refined = _tables(built.wh)
    kept = ~refined["refined"].to_numpy(zero_copy_only=False)
    _assert_kept(skeleton, refined, kept)
    assert refined["u"].filter(pa.array(kept)).null_count == int(kept.sum())
    _assert_same_joint_depths(skeleton, refined, refined["z"].to_numpy(zero_copy_only=False),
                              skeleton["z"].to_numpy(zero_copy_only=False))


def _assert_same_joint_depths(skeleton: pa.Table, refined: pa.Table, z: np.ndarray,
                              tracker_z: np.ndarray) -> None:
    """Refined or not, each joint's depth is the tracker's, of that joint or (the person seen
    mirrored) of its counterpart on the other side; one choice per message's refined joints."""
    from pose.merge import MIRROR

    index = {(r["file_id"], r["log_time_ns"], r["uuid"], r["joint"]): k
             for k, r in enumerate(skeleton.select(["file_id", "log_time_ns", "uuid", "joint"])
                                   .to_pylist())}
    keys = refined.select(["file_id", "log_time_ns", "uuid", "joint"]).to_pylist()
    flags = refined["refined"].to_numpy(zero_copy_only=False)
    choice: dict[tuple, set[bool]] = {}
    for k, key in enumerate(keys):
        other = (*list(key.values())[:3], JOINT_NAMES[MIRROR[JOINT_NAMES.index(key["joint"])]])
        own, counterpart = tracker_z[index[tuple(key.values())]], tracker_z[index[other]]
        if np.isnan(z[k]):
            assert np.isnan(own)
            continue
        assert z[k] in (own, counterpart), key
        if flags[k] and own != counterpart and np.isfinite(counterpart):
            choice.setdefault(other[:3], set()).add(bool(z[k] == own))
    assert all(len(c) == 1 for c in choice.values())


def test_refined_joints_are_the_models_pixels_at_the_trackers_depth(built: Built) -> None:
    skeleton, refined = _tables(built.wh)
    chosen = refined.filter(refined["refined"])
    xyz, before = _xyz(chosen), _xyz(skeleton.filter(refined["refined"]))
    uv = np.stack([chosen["u"].to_numpy(), chosen["v"].to_numpy()], axis=1)
    np.testing.assert_allclose(project(xyz, _camera()), uv, atol=1e-6, rtol=0)
    # The model put the joints elsewhere than the tracker: they moved.
    assert np.median(np.linalg.norm(project(before, _camera()) - uv, axis=1)) > 5.0


def _refine(wh: Warehouse, **refine: object):
    config = load_config(wh.config_path)
    config = dataclasses.replace(config, refine=dataclasses.replace(config.refine, **refine))
    with stage_run(wh, "refine", DATE) as run:
        return run_refine(run, config, DATE)


def test_messages_without_an_image_keep_everything(built: Built, tmp_path: Path) -> None:
    wh = _copy(built, tmp_path)
    (path,) = wh.partition_files("images", DATE)
    images = pq.read_table(path)
    keep = np.arange(images.num_rows) % 2 == 0  # every other frame's image is gone
    pq.write_table(images.filter(pa.array(keep)), path)
    summary = _refine(wh)
    skeleton, refined = _tables(wh)
    stamps = images.filter(pa.array(keep))["stamp_ns"].to_numpy()
    with_image = np.isin(refined["stamp_ns"].to_numpy(), stamps)
    assert 0 < with_image.sum() < len(with_image)
    slot = np.array([JOINT_NAMES.index(j) for j in skeleton["joint"].to_pylist()])
    tracked = _tracked(skeleton)
    assert np.array_equal(refined["refined"].to_numpy(zero_copy_only=False),
                          tracked & (slot < N_SURE) & with_image)
    _assert_kept(skeleton, refined, ~with_image)
    for column in ("image_log_time_ns", "score", "u", "v"):
        assert refined[column].filter(pa.array(~with_image)).null_count == (~with_image).sum()
    assert refined["image_log_time_ns"].filter(pa.array(with_image)).null_count == 0
    assert summary.kept_no_image == int((tracked & ~with_image).sum())
    seen = refined.filter(pa.array(with_image))
    assert summary.with_image == len(set(zip(seen["log_time_ns"].to_pylist(),
                                             seen["uuid"].to_pylist(), strict=True)))


def test_a_min_score_above_every_peak_keeps_everything(built: Built, tmp_path: Path) -> None:
    wh = _copy(built, tmp_path)
    summary = _refine(wh, min_score=SURE + 0.05)
    skeleton, refined = _tables(wh)
    assert summary.refined == 0 and not pc.any(refined["refined"]).as_py()
    _assert_kept(skeleton, refined, np.ones(refined.num_rows, bool))
    assert summary.kept_weak == int(_tracked(skeleton).sum()) > 0
    assert summary.kept_no_image == 0


def test_a_model_trained_by_awh_pose_train(built: Built, tmp_path: Path) -> None:
    """The network ``awh pose train`` exports, trained for seconds on the same day: whatever
    it learned, kept joints are the tracker's and refined ones its pixels at their depth."""
    trained = tmp_path / "trained.onnx"
    invoke_awh("pose", "train", "--from", str(built.logs), "--out", str(trained), "--epochs",
               "1", "--max-samples", "120", "--width", "4", "--device", "cpu",
               warehouse=built.wh.root)
    wh = _copy(built, tmp_path)
    output = invoke_awh("refine", "--date", DATE.isoformat(), "--model", str(trained),
                        warehouse=wh.root).output
    skeleton, refined = _tables(wh)
    assert refined.num_rows == skeleton.num_rows and f"model {model_id(trained)}" in output
    flags = refined["refined"].to_numpy(zero_copy_only=False)
    _assert_kept(skeleton, refined, ~flags)
    chosen = refined.filter(pa.array(flags))
    uv = np.stack([chosen["u"].to_numpy(), chosen["v"].to_numpy()], axis=1)
    np.testing.assert_allclose(project(_xyz(chosen), _camera()), uv, atol=1e-6, rtol=0)
    assert (chosen["score"].to_numpy() >= MIN_SCORE).all()
    assert not (flags & ~_tracked(skeleton)).any()


def test_the_transform_reads_refined_joints_only_when_told(built: Built, tmp_path: Path) -> None:
    # refine.use = false (the default): what the transform wrote before refine existed.
    invoke_awh("transform", "--date", DATE.isoformat(), warehouse=built.wh.root)
    assert _silver_bytes(built.wh) == built.plain
    assert _fingerprints(built.wh, "transform")[-1] == built.plain_fingerprint
    wh = _copy(built, tmp_path, use=True)
    invoke_awh("transform", "--date", DATE.isoformat(), warehouse=wh.root)
    assert _fingerprints(wh, "transform")[-1] != built.plain_fingerprint
    poses = wh.read_partition("poses", DATE)
    refined = wh.read_partition("refined_joints", DATE)
    found = {(t, j, x) for t, j, x in zip(refined["log_time_ns"].to_pylist(),
                                            refined["joint"].to_pylist(),
                                            refined["x"].to_pylist(), strict=True)}
    read = list(zip(poses["log_time_ns"].to_pylist(), poses["joint"].to_pylist(),
                    poses["cx"].to_pylist(), strict=True))
    assert all(key in found for key in read)  # every camera-frame joint is a refined row's
    assert poses.num_rows and not poses["cx"].equals(
        built.wh.read_partition("poses", DATE)["cx"])


def test_use_without_refined_joints_is_a_one_line_error(built: Built, tmp_path: Path,
                                                        capsys: pytest.CaptureFixture) -> None:
    wh = _copy(built, tmp_path, use=True)
    other = (DATE + dt.timedelta(days=1)).isoformat()
    assert main(["--warehouse", str(wh.root), "transform", "--date", other]) == 1
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and f"run `awh refine --date {other}`" in err
    config = load_config(wh.config_path)
    with pytest.raises(PipelineError, match="no refined_joints partition"), \
            stage_run(wh, "transform", DATE + dt.timedelta(days=1)) as run:
        run_transform(run, config, DATE + dt.timedelta(days=1))


def test_model_errors_are_one_line(built: Built, tmp_path: Path, warehouse: Warehouse,
                                   capsys: pytest.CaptureFixture) -> None:
    garbage = tmp_path / "garbage.onnx"
    garbage.write_bytes(np.random.default_rng(0).bytes(4096))
    args = ["--warehouse", str(built.wh.root), "refine", "--date", DATE.isoformat()]
    assert main([*args, "--model", str(garbage)]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("awh: error: ") and "\n" not in err and str(garbage) in err
    assert "neither an ONNX model nor a TorchScript archive" in err
    # No model on the command line nor in the configuration.
    assert main(["--warehouse", str(warehouse.root), "refine", "--date", DATE.isoformat()]) == 1
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "pass --model FILE or set refine.model" in err


def test_the_night_refines_before_it_transforms(built: Built) -> None:
    before = len(RunLedger(built.wh.runs_dir).read())
    invoke_awh("nightly", "--date", DATE.isoformat(), "--inbox", str(built.logs), "--workers",
               "1", warehouse=built.wh.root)
    night = RunLedger(built.wh.runs_dir).read().to_pylist()[before:]
    stages = [r["stage"] for r in night]
    assert stages[:3] == ["ingest", "refine", "transform"]
    assert all(r["status"] == "ok" for r in night)
    refine = night[1]
    assert json.loads(refine["output_rows"]) == {"refined_joints": _tables(built.wh)[0].num_rows}
    assert refine["input_fingerprint"] == _fingerprints(built.wh, "refine")[0]


def test_skeletons_in_another_frame_go_through_tf(built: Built, tmp_path: Path) -> None:
    """Skeletons in a depth frame beside the image's: the static transform between the two
    takes them into the camera's frame, where the joint keeps its depth, and back."""
    wh = _copy(built, tmp_path)
    (path,) = wh.partition_files("skeleton_joints", DATE)
    skeleton = pq.read_table(path)
    column = skeleton.schema.get_field_index("frame_id")
    pq.write_table(skeleton.set_column(column, "frame_id", pa.array(
        ["depth_optical"] * skeleton.num_rows)), path)
    rotation = Rotation.from_euler("y", 2.0, degrees=True)
    t = np.array([0.025, -0.01, 0.004])
    (tf_path,) = wh.partition_files("tf", DATE)
    tf = pq.read_table(tf_path)
    row = {**tf.slice(0, 1).to_pylist()[0], "parent": OPTICAL, "child": "depth_optical",
           "tx": t[0], "ty": t[1], "tz": t[2], "is_static": True,
           **dict(zip(("qx", "qy", "qz", "qw"), rotation.as_quat().tolist(), strict=True))}
    pq.write_table(pa.concat_tables([tf, pa.Table.from_pylist([row], schema=tf.schema)]),
                   tf_path)
    summary = _refine(wh)
    assert summary.warnings == [] and summary.refined > 0
    skeleton, refined = _tables(wh)
    flags = refined["refined"].to_numpy(zero_copy_only=False)
    _assert_kept(skeleton, refined, ~flags)
    chosen = refined.filter(pa.array(flags))
    in_camera = rotation.apply(_xyz(chosen)) + t
    uv = np.stack([chosen["u"].to_numpy(), chosen["v"].to_numpy()], axis=1)
    np.testing.assert_allclose(project(in_camera, _camera()), uv, atol=1e-6, rtol=0)
    all_in_camera = rotation.apply(_xyz(refined)) + t
    tracker_in_camera = rotation.apply(_xyz(skeleton)) + t
    _assert_same_joint_depths(skeleton, refined, np.round(all_in_camera[:, 2], 9),
                              np.round(tracker_in_camera[:, 2], 9))


def test_the_refined_experiment_encodes_each_kind_of_joints_as_the_transform_does(
        built: Built, tmp_path: Path) -> None:
    from pipeline.experiments.core import load_documents, stored_corpus
    from pipeline.experiments.encoding import Variant, encode_clips
    from pipeline.experiments.joints import placed_poses

    wh = _copy(built, tmp_path)
    config = load_config(wh.root / "awh.toml")
    documents = load_documents(wh, "clip")
    assert documents.num_rows > 0
    variant = Variant.from_config("joints", "tracker", config)

    def in_memory(refined: bool) -> Corpus:
        return encode_clips(wh, documents, [variant],
                            poses_of=placed_poses(wh, config, refined))[0]

    def same(a: Corpus, b: Corpus) -> bool:
        return (a.doc_ids.tolist() == b.doc_ids.tolist()
                and a.codeword_ids.tolist() == b.codeword_ids.tolist()
                and (a.matrix != b.matrix).nnz == 0)

    # The tracker's joints placed in memory give the stored (tracker) corpus exactly; the refined
    # ones give what a transform with refine.use = true stores.
    assert same(in_memory(False), stored_corpus(wh, documents))
    refined_memory = in_memory(True)
    assert not same(refined_memory, stored_corpus(wh, documents))
    refined_wh = _copy(built, tmp_path / "use", use=True)
    invoke_awh("transform", "--date", DATE.isoformat(), warehouse=refined_wh.root)
    assert same(refined_memory, stored_corpus(refined_wh, load_documents(refined_wh, "clip")))


def test_the_refined_experiments_2d_errors_by_hand(built: Built) -> None:
    # (Table 1 itself needs more clips than this day has: the corpus test above and exp1's own
    # tests cover it.)
    from pipeline.experiments.joints import refined_pixel_errors

    wh, truth = built.wh, built.logs / "ground_truth" / "joints_2d.parquet"
    errors = refined_pixel_errors(wh, truth)
    # The truth's rows matched to refined rows by uuid, stamp and joint, one by one.
    t = pq.read_table(truth).to_pylist()
    refined = {(r["uuid"], r["stamp_ns"], r["joint"]): r
               for r in wh.read_partition("refined_joints", DATE).to_pylist()}
    tracker_err, model_err = [], []
    for row in t:
        mine = refined.get((row["uuid"], row["stamp_ns"], row["joint"]))
        inside = -0.5 < row["u"] < 639.5 and -0.5 < row["v"] < 479.5 \
            if row["u"] == row["u"] else False
        if mine is None or not inside or row["reported_u"] != row["reported_u"]:
            continue
        model_u, model_v = (mine["u"], mine["v"]) if mine["refined"] \
            else (row["reported_u"], row["reported_v"])
        tracker_err.append(np.hypot(row["reported_u"] - row["u"], row["reported_v"] - row["v"]))
        model_err.append(np.hypot(model_u - row["u"], model_v - row["v"]))
    assert errors["all"].joints == len(tracker_err) > 1000
    assert errors["all"].tracker_px == pytest.approx(np.mean(tracker_err), rel=1e-9)
    assert errors["all"].model_px == pytest.approx(np.mean(model_err), rel=1e-9)


def test_an_rtmpose_like_coco_model_refines_every_joint_through_the_joint_table(
        built: Built, tmp_path: Path) -> None:
    """No metadata: the joint set is found from its 17 outputs (COCO), SimCC from its two."""
    model = simcc_coco_model(tmp_path / "coco.onnx")
    wh = _copy(built, tmp_path, min_score=0.5)
    invoke_awh("refine", "--date", DATE.isoformat(), "--model", str(model), warehouse=wh.root)
    skeleton, refined = _tables(wh)
    flags = refined["refined"].to_numpy(zero_copy_only=False)
    assert np.array_equal(flags, _tracked(skeleton))  # COCO gives all 15 of ours
    by_message: dict[tuple, dict[str, np.ndarray]] = {}
    for r in refined.filter(pa.array(flags)).to_pylist():
        key = (r["file_id"], r["log_time_ns"], r["uuid"])
        by_message.setdefault(key, {})[r["joint"]] = np.array([r["u"], r["v"]])
    full = [j for j in by_message.values() if len(j) == 15]
    assert len(full) > 100
    for joints in full:
        # Our neck is COCO's shoulders' mean, our torso its shoulders' and hips' mean.
        shoulders = (joints["left_shoulder"] + joints["right_shoulder"]) / 2
        np.testing.assert_allclose(joints["neck"], shoulders, atol=1e-6)
        hips = (joints["left_hip"] + joints["right_hip"]) / 2
        np.testing.assert_allclose(joints["torso"], (shoulders + hips) / 2, atol=1e-6)
