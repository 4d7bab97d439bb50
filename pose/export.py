"""A trained heatmap network as the model files the inference core loads.

Two files: ONNX (``FILE``) and TorchScript beside it (``FILE`` with suffix ``.pt``). Both take one
float32 input ``input`` of shape (N, 3, H, W) (RGB, :func:`pose.crops.normalise`; N dynamic, H
and W fixed) and give ``heatmaps`` of shape (N, 15, H / 4, W / 4) in the ``awh15`` joint order.
They say so themselves: the ONNX file in its metadata (``awh.joint_set``, ``awh.input_size``,
``awh.mean``, ``awh.std``, ``awh.output``), the TorchScript file in an extra file ``awh.json``
with the same keys, unprefixed.

Each file is written under a temporary name in its folder and renamed when complete, so a
failed export leaves no half-written model behind.
"""

from __future__ import annotations

import contextlib
import io
import json
import logging
import os
import warnings
from pathlib import Path

import onnx
import torch

from pose.crops import IMAGENET_MEAN, IMAGENET_STD
from pose.errors import PoseError

JOINT_SET = "awh15"
OUTPUT_KIND = "heatmap"
INPUT_NAME, OUTPUT_NAME = "input", "heatmaps"
OPSET = 18


def model_metadata(input_size: tuple[int, int]) -> dict[str, object]:
    """What the model files declare: joint set, input (H, W), normalisation, output kind."""
    return {"joint_set": JOINT_SET, "input_size": [int(s) for s in input_size],
            "mean": [float(m) for m in IMAGENET_MEAN], "std": [float(s) for s in IMAGENET_STD],
            "output": OUTPUT_KIND}


def torchscript_path_of(path: Path) -> Path:
    """Where the TorchScript file of ONNX file ``path`` goes (suffix ``.pt``)."""
    return path.with_suffix(".pt")


@contextlib.contextmanager
def _replacing(path: Path):
    """A temporary path in ``path``'s folder, renamed to ``path`` if the block succeeds."""
    path.parent.mkdir(parents=True, exist_ok=True)
    # Not mkstemp: its file is private (0600), and the model is for others to read. The writer
    # creates this name with the usual permissions; the process id keeps two exports apart.
    temp = path.with_name(f".{path.name}.{os.getpid()}.partial")
    try:
        yield temp
        os.replace(temp, path)
    finally:
        temp.unlink(missing_ok=True)


def export_model(model: torch.nn.Module, path: Path, input_size: tuple[int, int]
                 ) -> tuple[Path, Path]:
    """Write ``model`` as ONNX at ``path`` and as TorchScript beside it.

    Parameters
    ----------
    model : torch.nn.Module
        Takes (N, 3, H, W), gives (N, 15, h, w); exported in eval mode, on the CPU.
    path : Path
        The ONNX file (replaced if it exists).
    input_size : (int, int)
        (H, W), pixels.

    Returns
    -------
    (Path, Path)
        The ONNX and the TorchScript file.
    """
    meta = model_metadata(input_size)
    model = model.cpu().eval()
    example = torch.zeros(2, 3, *input_size)
    script_path = torchscript_path_of(path)
    with _replacing(path) as temp:
        _export_onnx(model, example, temp, meta)
    with _replacing(script_path) as temp, warnings.catch_warnings():
        # TorchScript is deprecated upstream but is the format the inference core reads.
        warnings.simplefilter("ignore", DeprecationWarning)
        with torch.no_grad():
            traced = torch.jit.trace(model, example)
        torch.jit.save(traced, str(temp), _extra_files={"awh.json": json.dumps(meta)})
    return path, script_path


def _export_onnx(model: torch.nn.Module, example: torch.Tensor, path: Path,
                 meta: dict[str, object]) -> None:
    batch = torch.export.Dim("batch", min=1)
    # The exporter reports its steps on stdout and through logging: neither is ours to show.
    quiet = logging.getLogger("torch.onnx")
    level = quiet.level
    quiet.setLevel(logging.ERROR)
    try:
        with contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            program = torch.onnx.export(model, (example,), input_names=[INPUT_NAME],
                                        output_names=[OUTPUT_NAME],
                                        dynamic_shapes={"x": {0: batch}}, dynamo=True,
                                        opset_version=OPSET, verbose=False)
    except Exception as err:  # the exporter raises many types; all mean the same to the user
        raise PoseError(f"the network could not be exported to ONNX: {err}") from err
    finally:
        quiet.setLevel(level)
    proto = program.model_proto
    for key, value in meta.items():
        entry = proto.metadata_props.add()
        entry.key = f"awh.{key}"
        entry.value = value if isinstance(value, str) else json.dumps(value)
    onnx.save_model(proto, str(path))
