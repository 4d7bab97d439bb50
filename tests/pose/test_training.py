"""``awh pose train``: crops and targets from a simulated day, a tiny network trained in seconds,
its ONNX and TorchScript files read back as the inference core reads them."""

from __future__ import annotations

import datetime as dt
import json
from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort
import pytest
import torch
from click.testing import CliRunner

from ingest.msgs.definitions import JOINT_NAMES
from pose.crops import IMAGENET_MEAN
from pose.decode import crop_to_image, decode_heatmaps
from pose.errors import PoseError, TrainingDataError
from pose.export import export_model
from pose.model_file import load_model
from pose.net import STRIDE, HeatmapNet
from pose.train import FLIP_ORDER, epoch_order, fit_heatmap_net, make_batch, resolve_device
from pose.training_data import PoseSamples, load_samples, margin_of
from simulate.api import SimulationParams, simulate

from ..conftest import run_awh

SIZE = (128, 96)
TINY = 4  # network width: a few thousand parameters, trains in seconds
LEFT_HAND, RIGHT_HAND = JOINT_NAMES.index("left_hand"), JOINT_NAMES.index("right_hand")


@pytest.fixture(scope="module")
def day(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A small simulated day with images (6 visitors, 1,500 frames; snaps and swaps in view)."""
    out = tmp_path_factory.mktemp("pose_day")
    simulate(SimulationParams(out=out, days=1, start_date=dt.date(2026, 12, 7), seed=0,
                              people_per_day=6, images=True))
    return out


@pytest.fixture(scope="module")
def samples(day: Path):
    torch.set_num_threads(1)  # tiny batches: threads would only wait on each other
    return load_samples([day], SIZE, max_samples=160, seed=0)


def test_crops_frame_the_reported_skeleton_with_a_margin(samples) -> None:
    (mh, mw) = samples.margin
    assert samples.crops.shape == (len(samples), SIZE[0] + 2 * mh, SIZE[1] + 2 * mw, 3)
    assert samples.crops.dtype == np.uint8 and len(samples) == 160
    assert samples.true_uv.shape == (160, len(JOINT_NAMES), 2)
    assert samples.inside.mean() > 0.8  # most true joints are in the image
    # Crops are not black: the person and the room are in them.
    assert samples.crops[:, mh:-mh, mw:-mw].mean() > 20


def test_targets_peak_at_the_true_joint(samples) -> None:
    """Heatmap pixel * stride = crop pixel, as the inference core decodes it (to a quarter of
    a heatmap cell)."""
    _, targets, weights = make_batch(samples, np.arange(len(samples)), None)
    assert targets.max() == pytest.approx(1.0, abs=0.01)
    uv = crop_to_image(decode_heatmaps(targets, SIZE)[0], samples.to_image)
    # In crop pixels: an image pixel is 1 / scale of them.
    scale = samples.to_image[:, None, 0, 0]
    error = (np.linalg.norm(uv - samples.true_uv, axis=-1) / scale)[weights > 0]
    assert np.median(error) < 0.8 and np.percentile(error, 99) < STRIDE / 2
    assert np.all(targets[weights == 0] == 0)


def test_a_mirrored_crop_exchanges_left_and_right() -> None:
    names = np.array(JOINT_NAMES)
    assert list(names[FLIP_ORDER][:6]) == ["head", "neck", "torso", "right_shoulder",
                                           "right_elbow", "right_hand"]
    assert np.array_equal(FLIP_ORDER[FLIP_ORDER], np.arange(len(JOINT_NAMES)))


def test_augmented_targets_follow_the_pixels() -> None:
    """Jittered and mirrored, a joint's target still peaks where its pixel is drawn, in the
    channel of the other side when mirrored."""
    (mh, mw), n = margin_of(SIZE), 64
    crops = np.zeros((n, SIZE[0] + 2 * mh, SIZE[1] + 2 * mw, 3), np.uint8)
    crops[:, 50 + mh - 1:50 + mh + 2, 30 + mw - 1:30 + mw + 2] = 255  # the left hand at (30, 50)
    true_uv = np.full((n, 15, 2), np.nan)
    true_uv[:, LEFT_HAND] = (30.0, 50.0)
    joints = np.zeros((n, 15), bool)
    joints[:, LEFT_HAND] = True
    dot = PoseSamples(crops, np.tile(np.eye(2, 3), (n, 1, 1)), true_uv, true_uv, joints, joints,
                      joints & False, np.zeros(n, bool), np.zeros(n, np.int64), SIZE, (mh, mw))
    inputs, targets, weights = make_batch(dot, np.arange(n), np.random.default_rng(3))
    mirrored = weights[:, RIGHT_HAND] > 0
    assert 10 < mirrored.sum() < n - 10 and np.all(weights.sum(axis=1) == 1)
    channel = np.where(mirrored, RIGHT_HAND, LEFT_HAND)
    peak = decode_heatmaps(targets, SIZE)[0][np.arange(n), channel]
    brightest = np.array([np.unravel_index(x.sum(axis=0).argmax(), SIZE)[::-1] for x in inputs])
    assert np.abs(peak - brightest).max() <= STRIDE / 2  # the decoder's quarter cells


def test_same_seed_same_weights(samples) -> None:
    few = samples.subset(np.arange(48))
    a, loss_a = fit_heatmap_net(few, epochs=1, seed=5, batch_size=16, width=TINY, device="cpu")
    b, loss_b = fit_heatmap_net(few, epochs=1, seed=5, batch_size=16, width=TINY, device="cpu")
    assert loss_a == loss_b and np.isfinite(loss_a)
    for (name, x), (_, y) in zip(a.state_dict().items(), b.state_dict().items(), strict=True):
        assert torch.equal(x, y), name


@pytest.mark.filterwarnings("ignore:`torch.jit.load` is deprecated:DeprecationWarning")
def test_exported_files_match_torch_and_declare_themselves(tmp_path: Path) -> None:
    torch.manual_seed(0)
    model = HeatmapNet(TINY).eval()
    onnx_path, script_path = export_model(model, tmp_path / "pose.onnx", SIZE)
    assert script_path == tmp_path / "pose.pt"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pose.onnx", "pose.pt"]
    reference = tmp_path / "plain"
    reference.touch()  # the model is as readable as any file the user writes, not private
    assert onnx_path.stat().st_mode == script_path.stat().st_mode == reference.stat().st_mode
    x = torch.randn(3, 3, *SIZE)  # a batch size other than the export's example
    with torch.no_grad():
        expected = model(x).numpy()
    session = ort.InferenceSession(str(onnx_path), providers=["CPUExecutionProvider"])
    assert [i.name for i in session.get_inputs()] == ["input"]
    assert [o.name for o in session.get_outputs()] == ["heatmaps"]
    (got,) = session.run(None, {"input": x.numpy()})
    assert got.shape == (3, 15, 32, 24)
    np.testing.assert_allclose(got, expected, atol=1e-4)
    meta = {p.key: p.value for p in onnx.load(str(onnx_path)).metadata_props}
    assert meta["awh.joint_set"] == "awh15" and meta["awh.output"] == "heatmap"
    assert json.loads(meta["awh.input_size"]) == list(SIZE)
    assert json.loads(meta["awh.mean"]) == pytest.approx(IMAGENET_MEAN.tolist())
    extra = {"awh.json": ""}
    scripted = torch.jit.load(str(script_path), _extra_files=extra)
    assert json.loads(extra["awh.json"])["input_size"] == list(SIZE)
    with torch.no_grad():
        np.testing.assert_allclose(scripted(x).numpy(), expected, atol=1e-5)
    # The inference core opens both and finds what they declare.
    for path, fmt in ((onnx_path, "onnx"), (script_path, "torchscript")):
        loaded = load_model(path, device="cpu")
        assert (loaded.format, loaded.input_size, loaded.kind) == (fmt, SIZE, "heatmap")
        assert loaded.joint_set.name == "awh15"
        np.testing.assert_allclose(loaded.infer(x.numpy())[0], expected, atol=1e-4)


def test_cli_trains_exports_and_reports(day: Path, tmp_path: Path) -> None:
    from pipeline.cli import cli

    out = tmp_path / "models" / "pose.onnx"
    result = CliRunner().invoke(cli, ["pose", "train", "--from", str(day), "--out", str(out),
                                      "--epochs", "1", "--max-samples", "120", "--width",
                                      str(TINY), "--device", "cpu"], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    assert "trained the pose network on" in result.output
    for group in ("all", "failing", "snapped", "swapped"):
        assert f"\n    {group} " in result.output
    assert f"wrote {out}" in result.output and out.is_file() and out.with_suffix(".pt").is_file()
    assert sorted(p.name for p in out.parent.iterdir()) == ["pose.onnx", "pose.pt"]
    # The file measured through the inference core, on the crops inference cuts.
    measured = CliRunner().invoke(cli, ["pose", "evaluate", "--model", str(out), "--from",
                                        str(day), "--max-samples", "40", "--device", "cpu"],
                                  catch_exceptions=False)
    assert measured.exit_code == 0, measured.output
    assert "on 40 person crops" in measured.output and "\n    failing " in measured.output


def test_cli_without_2d_ground_truth_fails_in_one_line(tmp_path: Path) -> None:
    (tmp_path / "logs").mkdir()
    out = tmp_path / "pose.onnx"
    result = run_awh("pose", "train", "--from", str(tmp_path / "logs"), "--out", str(out))
    assert result.returncode == 1
    assert result.stderr.strip().count("\n") == 0
    assert "joints_2d.parquet" in result.stderr and "--images" in result.stderr
    assert not out.exists()


def test_a_folder_without_logs_is_named(day: Path, tmp_path: Path) -> None:
    (tmp_path / "ground_truth").mkdir()
    (tmp_path / "ground_truth" / "joints_2d.parquet").write_bytes(
        (day / "ground_truth" / "joints_2d.parquet").read_bytes())
    with pytest.raises(TrainingDataError, match="no robot logs"):
        load_samples([tmp_path], SIZE, max_samples=50)


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has CUDA")
def test_cuda_without_a_gpu_is_a_clear_error() -> None:
    with pytest.raises(PoseError, match="sees no CUDA GPU"):
        resolve_device("cuda")


def test_balanced_epochs_draw_both_facings_alike() -> None:
    facing = np.r_[np.ones(90), np.zeros(10)]
    order = epoch_order(np.random.default_rng(0), facing, balance=True)
    assert len(order) == 100 and 0.35 < facing[order].mean() < 0.65
    plain = epoch_order(np.random.default_rng(0), facing, balance=False)
    assert sorted(plain.tolist()) == list(range(100))
