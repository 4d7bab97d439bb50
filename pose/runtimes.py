"""The runtimes a pose model file runs in: onnxruntime for ONNX, torch for TorchScript.

Each opener checks what it can of the file's format and input, and returns a runner (a float32
(n, 3, H, W) batch to the model's outputs as arrays), the device it runs on, a fixed batch size
or None, the input (H, W) where the file declares it, and the file's raw metadata; what that
metadata means is :mod:`pose.model_file`'s.
"""

from __future__ import annotations

import json
import logging
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from pose.errors import ModelFileError

logger = logging.getLogger(__name__)

METADATA_FILE = "awh.json"
"""The TorchScript archive's extra file that holds the metadata."""

METADATA_KEYS = ("joint_set", "input_size", "mean", "std", "output")
NOT_A_MODEL = (
    "neither an ONNX model nor a TorchScript archive; train one with `awh pose train` "
    "or export yours to ONNX"
)

Runner = Callable[[NDArray[np.float32]], tuple[NDArray[np.float32], ...]]
"""A chunk of the batch, float32 (n, 3, H, W), to the model's outputs as arrays."""


def is_zip(path: Path) -> bool:
    """Whether the file is a zip archive: it starts with a local file header (as every archive
    torch writes does) and has a central directory. The first test keeps an ONNX file whose
    weights happen to hold the directory's signature near the end from passing for a zip."""
    with path.open("rb") as file:
        return file.read(4) == b"PK\x03\x04" and zipfile.is_zipfile(path)


def first_line(err: BaseException) -> str:
    text = str(err).strip()
    return text.splitlines()[0] if text else type(err).__name__


def _use_cuda(device: str, available: bool) -> bool:
    if device == "cuda" and not available:
        logger.warning("CUDA was asked for but the runtime has none; running on the CPU")
    return device != "cpu" and available


def open_onnx(
    path: Path, device: str
) -> tuple[Runner, str, int | None, tuple[int, int], dict[str, object]]:
    """The runner, its device, the fixed N (or None), the declared (H, W) and the raw metadata."""
    import onnx
    import onnxruntime as ort

    try:
        proto = onnx.load(str(path), load_external_data=False)
    except Exception as err:  # protobuf's and onnx's errors alike say "not ONNX"
        raise ModelFileError(path, NOT_A_MODEL) from err
    if not proto.HasField("graph") or not proto.graph.node:
        raise ModelFileError(path, NOT_A_MODEL)
    raw: dict[str, object] = {}
    for prop in proto.metadata_props:
        key = prop.key.removeprefix("awh.")
        if prop.key.startswith("awh.") and key in METADATA_KEYS:
            try:
                raw[key] = json.loads(prop.value)
            except json.JSONDecodeError:
                raw[key] = prop.value  # a bare name; _parse_metadata checks the type
    del proto  # onnxruntime parses the file again; the weights need not be held twice

    cuda = _use_cuda(device, "CUDAExecutionProvider" in ort.get_available_providers())
    providers = ["CUDAExecutionProvider", "CPUExecutionProvider"] if cuda else None
    try:
        session = ort.InferenceSession(str(path), providers=providers or ["CPUExecutionProvider"])
    except Exception as err:
        raise ModelFileError(path, f"onnxruntime cannot load it: {first_line(err)}") from err
    used = "cuda" if session.get_providers()[0] == "CUDAExecutionProvider" else "cpu"

    inputs = session.get_inputs()
    if len(inputs) != 1:
        names = ", ".join(repr(i.name) for i in inputs)
        raise ModelFileError(
            path, f"it has {len(inputs)} inputs ({names}); a pose model has one, (N, 3, H, W)"
        )
    image = inputs[0]
    shape = list(image.shape)
    if len(shape) != 4 or shape[1] != 3:
        raise ModelFileError(
            path, f"its input {image.name!r} has shape {shape}; expected (N, 3, H, W), RGB"
        )
    if not all(isinstance(d, int) and d > 0 for d in shape[2:]):
        raise ModelFileError(
            path, f"its input {image.name!r} has shape {shape}; export it with a fixed H and W"
        )
    if image.type != "tensor(float)":
        raise ModelFileError(path, f"its input {image.name!r} is {image.type}; expected float32")
    fixed = shape[0] if isinstance(shape[0], int) and shape[0] > 0 else None

    def run(batch: NDArray[np.float32]) -> tuple[NDArray[np.float32], ...]:
        return tuple(np.asarray(out) for out in session.run(None, {image.name: batch}))

    return run, used, fixed, (shape[2], shape[3]), raw


def open_torchscript(
    path: Path, device: str
) -> tuple[Runner, str, int | None, None, dict[str, object]]:
    """The runner, its device, no fixed N, no declared size and the raw metadata."""
    with zipfile.ZipFile(path) as archive:
        parts = {name.split("/")[1] for name in archive.namelist() if name.count("/") >= 1}
    if "constants.pkl" not in parts or "code" not in parts:
        raise ModelFileError(
            path,
            "a zip archive but not TorchScript (no constants.pkl and code/: torch.save's "
            "weights?); save it with torch.jit.save or export it to ONNX",
        )
    import torch

    used = "cuda" if _use_cuda(device, torch.cuda.is_available()) else "cpu"
    extra = {METADATA_FILE: ""}
    try:
        module = torch.jit.load(str(path), map_location=used, _extra_files=extra)
    except Exception as err:
        raise ModelFileError(path, f"torch cannot load it: {first_line(err)}") from err
    module.eval()
    raw: dict[str, object] = {}
    text = extra[METADATA_FILE]
    if text:
        try:
            loaded = json.loads(text)
        except (json.JSONDecodeError, UnicodeDecodeError) as err:
            raise ModelFileError(path, f"its {METADATA_FILE} is not JSON: {err}") from err
        if not isinstance(loaded, dict):
            raise ModelFileError(path, f"its {METADATA_FILE} should hold a JSON object")
        raw = {k: v for k, v in loaded.items() if k in METADATA_KEYS}

    def run(batch: NDArray[np.float32]) -> tuple[NDArray[np.float32], ...]:
        with torch.inference_mode():
            out = module(torch.from_numpy(batch).to(used))
        tensors = (out,) if isinstance(out, torch.Tensor) else out
        if not isinstance(tensors, tuple | list) or not all(
            isinstance(t, torch.Tensor) for t in tensors
        ):
            raise ModelFileError(
                path, f"it returns {type(out).__name__}; expected a tensor or a tuple of two"
            )
        return tuple(t.detach().float().cpu().numpy() for t in tensors)

    return run, used, None, None, raw
