"""Loading and running real tiny pose models: ONNX (dynamo export) and TorchScript."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import onnx
import pytest
import torch
from onnx import TensorProto, helper

from pose.errors import ModelFileError, PoseError
from pose.model_file import MEAN, STD, load_model

# torch 2.13 deprecates torch.jit, which TorchScript files need; its export warns of its own
# internals. Neither is this module's to fix.
pytestmark = [
    pytest.mark.filterwarnings("ignore:`torch.jit:DeprecationWarning"),
    pytest.mark.filterwarnings("ignore::FutureWarning"),
]

H, W = 32, 24  # the tiny models' input, pixels
K = 15


class HeatmapNet(torch.nn.Module):
    """(N, 3, H, W) -> (N, K, H/4, W/4): a stride-4 convolution."""

    def __init__(self, k: int = K) -> None:
        super().__init__()
        self.conv = torch.nn.Conv2d(3, k, kernel_size=4, stride=4)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.conv(x)


class SimccNet(torch.nn.Module):
    """(N, 3, H, W) -> (N, K, 2W) and (N, K, ratio_y * H), as RTMPose's head."""

    def __init__(self, k: int = 17, ratio_y: int = 2) -> None:
        super().__init__()
        self.k = k
        self.conv = torch.nn.Conv2d(3, 4, kernel_size=4, stride=4)
        features = 4 * (H // 4) * (W // 4)
        self.x = torch.nn.Linear(features, k * 2 * W)
        self.y = torch.nn.Linear(features, k * ratio_y * H)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        f = self.conv(x).flatten(1)
        return self.x(f).unflatten(1, (self.k, -1)), self.y(f).unflatten(1, (self.k, -1))


def _export_onnx(module: torch.nn.Module, path: Path, batch: int | None, **meta: object) -> Path:
    example = (torch.zeros(batch or 2, 3, H, W),)
    dynamic = {"x": {0: torch.export.Dim("batch", min=1, max=256)}} if batch is None else None
    program = torch.onnx.export(module, example, dynamo=True, dynamic_shapes=dynamic)
    program.save(str(path))
    if meta:
        model = onnx.load(str(path))
        for key, value in meta.items():
            prop = model.metadata_props.add()
            prop.key, prop.value = (
                f"awh.{key}",
                value if isinstance(value, str) else json.dumps(value),
            )
        onnx.save(model, str(path))
    return path


def _save_torchscript(module: torch.nn.Module, path: Path, meta: dict | None) -> Path:
    scripted = torch.jit.trace(module, torch.zeros(2, 3, H, W))
    extra = {"awh.json": json.dumps(meta)} if meta is not None else {}
    torch.jit.save(scripted, str(path), _extra_files=extra)
    return path


def _tiny_onnx(path: Path, inputs: list, outputs: list, nodes: list) -> Path:
    """A hand-built ONNX graph for the shapes a real export would not produce."""
    graph = helper.make_graph(nodes, "tiny", inputs, outputs)
    onnx.save(helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)]), str(path))
    return path


@pytest.fixture(scope="module")
def models(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    torch.manual_seed(0)
    folder = tmp_path_factory.mktemp("models")
    heat, simcc = HeatmapNet().eval(), SimccNet().eval()
    paths = {
        "onnx": _export_onnx(heat, folder / "heat.onnx", None),
        "onnx_fixed": _export_onnx(heat, folder / "heat_fixed.onnx", 3, joint_set="awh15"),
        "simcc_onnx": _export_onnx(simcc, folder / "simcc.onnx", None, joint_set="coco17"),
        "ts": _save_torchscript(heat, folder / "heat.pt", {"input_size": [H, W]}),
        "ts_no_size": _save_torchscript(heat, folder / "bare.pt", None),
        "ts_simcc_bad": _save_torchscript(
            SimccNet(ratio_y=3).eval(), folder / "bad_simcc.pt", {"input_size": [H, W]}
        ),
    }
    torch.save(heat.state_dict(), folder / "weights.pt")
    paths["state_dict"] = folder / "weights.pt"
    image = helper.make_tensor_value_info("image", TensorProto.FLOAT, ["N", 3, H, W])
    gray = helper.make_tensor_value_info("gray", TensorProto.FLOAT, ["N", 1, H, W])
    other = helper.make_tensor_value_info("other", TensorProto.FLOAT, ["N", 3, H, W])
    out = helper.make_tensor_value_info("out", TensorProto.FLOAT, None)
    paths["two_inputs"] = _tiny_onnx(
        folder / "two.onnx",
        [image, other],
        [out],
        [helper.make_node("Add", ["image", "other"], ["out"])],
    )
    paths["gray"] = _tiny_onnx(
        folder / "gray.onnx", [gray], [out], [helper.make_node("Identity", ["gray"], ["out"])]
    )
    dynamic_size = helper.make_tensor_value_info("image", TensorProto.FLOAT, ["N", 3, "h", "w"])
    paths["dynamic_size"] = _tiny_onnx(
        folder / "dyn.onnx",
        [dynamic_size],
        [out],
        [helper.make_node("Identity", ["image"], ["out"])],
    )
    reduced = helper.make_node("ReduceMean", ["image"], ["out"], keepdims=0, axes=[3])
    paths["rank3"] = _tiny_onnx(folder / "rank3.onnx", [image], [out], [reduced])
    outs = [helper.make_tensor_value_info(f"o{i}", TensorProto.FLOAT, None) for i in range(3)]
    identities = [helper.make_node("Identity", ["image"], [f"o{i}"]) for i in range(3)]
    paths["three_outputs"] = _tiny_onnx(folder / "three.onnx", [image], outs, identities)
    paths["k3"] = _tiny_onnx(
        folder / "k3.onnx", [image], [out], [helper.make_node("Identity", ["image"], ["out"])]
    )
    paths["garbage"] = folder / "garbage.onnx"
    paths["garbage"].write_bytes(np.random.default_rng(0).bytes(4096))
    paths["text"] = folder / "notes.onnx"
    paths["text"].write_text("this is a model, trust me\n" * 20)
    paths["zip"] = folder / "archive.pt"
    with zipfile.ZipFile(paths["zip"], "w") as archive:
        archive.writestr("readme.txt", "hello")
    paths["modules"] = {"heat": heat, "simcc": simcc}  # type: ignore[assignment]
    return paths


def _batch(n: int, seed: int = 1) -> np.ndarray:
    return np.random.default_rng(seed).standard_normal((n, 3, H, W)).astype(np.float32)


def test_onnx_heatmap_model(models: dict) -> None:
    model = load_model(models["onnx"], device="cpu", batch_size=4)
    assert (model.format, model.kind, model.input_size) == ("onnx", "heatmap", (H, W))
    assert model.joint_set.name == "awh15" and model.device == "cpu"
    assert model.fixed_batch is None and model.split_ratio is None
    np.testing.assert_array_equal(model.mean, MEAN)
    np.testing.assert_array_equal(model.std, STD)
    batch = _batch(10)  # three chunks of at most 4
    (maps,) = model.infer(batch)
    with torch.inference_mode():
        expected = models["modules"]["heat"](torch.from_numpy(batch)).numpy()
    np.testing.assert_allclose(maps, expected, atol=1e-4)
    xy, score = model.predict(batch)
    assert xy.shape == (10, K, 2) and score.shape == (10, K)


def test_onnx_and_torchscript_agree(models: dict) -> None:
    onnx_model = load_model(models["onnx"], device="cpu")
    ts_model = load_model(models["ts"], device="auto")
    assert ts_model.format == "torchscript" and ts_model.input_size == (H, W)
    batch = _batch(5, seed=2)
    np.testing.assert_allclose(onnx_model.infer(batch)[0], ts_model.infer(batch)[0], atol=1e-4)
    xy_onnx, score_onnx = onnx_model.predict(batch)
    xy_ts, score_ts = ts_model.predict(batch)
    np.testing.assert_allclose(score_onnx, score_ts, atol=1e-4)
    np.testing.assert_allclose(xy_onnx, xy_ts, atol=1e-3)


def test_fixed_batch_onnx_pads_the_last_batch(models: dict) -> None:
    model = load_model(models["onnx_fixed"], device="cpu", batch_size=100)
    assert model.fixed_batch == 3 and model.joint_set.name == "awh15"
    batch = _batch(7, seed=3)
    (maps,) = model.infer(batch)
    assert maps.shape == (7, K, H // 4, W // 4)
    with torch.inference_mode():
        expected = models["modules"]["heat"](torch.from_numpy(batch)).numpy()
    np.testing.assert_allclose(maps, expected, atol=1e-4)


def test_simcc_onnx_with_metadata(models: dict) -> None:
    model = load_model(models["simcc_onnx"], device="cpu")
    assert model.kind == "simcc" and model.split_ratio == 2.0
    assert model.joint_set.name == "coco17"
    batch = _batch(3, seed=4)
    sx, sy = model.infer(batch)
    assert sx.shape == (3, 17, 2 * W) and sy.shape == (3, 17, 2 * H)
    xy, score = model.predict(batch)
    np.testing.assert_allclose(xy[..., 0], np.argmax(sx, axis=2) / 2.0)
    np.testing.assert_allclose(score, np.minimum(sx.max(axis=2), sy.max(axis=2)), rtol=1e-6)


def test_empty_batch(models: dict) -> None:
    model = load_model(models["simcc_onnx"], device="cpu")
    sx, sy = model.infer(np.zeros((0, 3, H, W), np.float32))
    assert sx.shape == (0, 17, 2 * W) and sy.shape == (0, 17, 2 * H)
    xy, score = model.predict(np.zeros((0, 3, H, W), np.float32))
    assert xy.shape == (0, 17, 2) and score.shape == (0, 17)


def test_normalize_uses_the_model_mean_and_std(models: dict) -> None:
    model = load_model(models["ts"], device="cpu")
    crops = np.zeros((2, H, W, 3), np.uint8)
    crops[..., 0] = 255
    batch = model.normalize(crops)
    assert batch.shape == (2, 3, H, W) and batch.dtype == np.float32
    np.testing.assert_allclose(batch[0, :, 0, 0], (np.array([255, 0, 0]) - MEAN) / STD, rtol=1e-6)
    with pytest.raises(PoseError, match=r"\(n, 32, 24, 3\)"):
        model.normalize(np.zeros((2, 3, H, W)))


def test_wrong_batch_shape_is_refused(models: dict) -> None:
    model = load_model(models["onnx"], device="cpu")
    with pytest.raises(PoseError, match=r"takes \(n, 3, 32, 24\)"):
        model.infer(np.zeros((1, 3, H + 1, W), np.float32))


def test_torchscript_input_size_from_the_caller(models: dict) -> None:
    with pytest.raises(ModelFileError, match="does not declare its input size"):
        load_model(models["ts_no_size"], device="cpu")
    model = load_model(models["ts_no_size"], device="cpu", input_size=(H, W))
    assert model.input_size == (H, W)


@pytest.mark.parametrize(
    ("name", "kwargs", "message"),
    [
        ("garbage", {}, "neither an ONNX model nor a TorchScript archive"),
        ("text", {}, "neither an ONNX model nor a TorchScript archive"),
        ("zip", {}, "a zip archive but not TorchScript"),
        ("state_dict", {}, "a zip archive but not TorchScript"),
        ("two_inputs", {}, r"it has 2 inputs \('image', 'other'\)"),
        ("gray", {}, r"input 'gray' has shape \['N', 1, 32, 24\]; expected \(N, 3, H, W\)"),
        ("dynamic_size", {}, "export it with a fixed H and W"),
        ("onnx", {"joint_set": "coco17"}, "it outputs 15 joints, but joint set 'coco17' has 17"),
        ("onnx", {"input_size": (64, 48)}, r"input_size is \(64, 48\) but its input is \(32, 24\)"),
        ("ts_simcc_bad", {}, r"SimCC split ratios differ: x 48/24 = 2, y 96/32 = 3"),
        ("rank3", {}, r"output has shape \(2, 3, 32\); heatmaps are \(N, K, h, w\)"),
        ("three_outputs", {}, "it has 3 outputs; a pose model has one"),
        ("k3", {}, r"outputs 3 joints and no joint set has that many.*refine\.joint_set"),
    ],
)
def test_bad_model_files(models: dict, name: str, kwargs: dict, message: str) -> None:
    with pytest.raises(ModelFileError, match=message) as caught:
        load_model(models[name], device="cpu", **kwargs)
    assert str(models[name]) in str(caught.value)


def test_missing_file_and_bad_arguments(models: dict, tmp_path: Path) -> None:
    with pytest.raises(ModelFileError, match="no such file"):
        load_model(tmp_path / "absent.onnx")
    with pytest.raises(PoseError, match="device 'tpu'"):
        load_model(models["onnx"], device="tpu")
    with pytest.raises(PoseError, match="batch_size=0"):
        load_model(models["onnx"], batch_size=0)
    with pytest.raises(PoseError, match="unknown joint set 'h36m'"):
        load_model(models["onnx"], device="cpu", joint_set="h36m")


def test_bad_metadata(models: dict, tmp_path: Path) -> None:
    model = onnx.load(str(models["onnx"]))
    prop = model.metadata_props.add()
    prop.key, prop.value = "awh.std", "[1, 0, 1]"
    onnx.save(model, str(tmp_path / "bad_std.onnx"))
    with pytest.raises(ModelFileError, match=r"metadata std=.*above 0"):
        load_model(tmp_path / "bad_std.onnx", device="cpu")
    prop.value = "[1, 1, 1]"
    prop = model.metadata_props.add()
    prop.key, prop.value = "awh.output", '"simcc"'
    onnx.save(model, str(tmp_path / "bad_kind.onnx"))
    with pytest.raises(ModelFileError, match="output='simcc' but its outputs are heatmap"):
        load_model(tmp_path / "bad_kind.onnx", device="cpu")
    prop.value = '"heatmap"'
    prop = model.metadata_props.add()
    prop.key, prop.value = "awh.joint_set", '"h36m"'  # a JSON string this time
    onnx.save(model, str(tmp_path / "bad_set.onnx"))
    with pytest.raises(ModelFileError, match=r"metadata joint_set='h36m' should be one of awh15"):
        load_model(tmp_path / "bad_set.onnx", device="cpu")
    prop.value = '"awh15"'
    onnx.save(model, str(tmp_path / "good.onnx"))
    assert load_model(tmp_path / "good.onnx", device="cpu").joint_set.name == "awh15"


def test_torchscript_metadata_must_be_a_json_object(tmp_path: Path) -> None:
    scripted = torch.jit.trace(HeatmapNet().eval(), torch.zeros(1, 3, H, W))
    torch.jit.save(scripted, str(tmp_path / "list.pt"), _extra_files={"awh.json": "[32, 24]"})
    with pytest.raises(ModelFileError, match=r"awh\.json should hold a JSON object"):
        load_model(tmp_path / "list.pt", device="cpu")
    meta = {"input_size": [H, W], "mean": [0, 0, 0], "std": [255, 255, 255]}
    torch.jit.save(scripted, str(tmp_path / "unit.pt"), _extra_files={"awh.json": json.dumps(meta)})
    model = load_model(tmp_path / "unit.pt", device="cpu")
    np.testing.assert_array_equal(model.mean, 0.0)
    np.testing.assert_array_equal(model.std, 255.0)
