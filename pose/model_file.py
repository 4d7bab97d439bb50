"""Pose model files: what users bring (ONNX or TorchScript), checked at load and run in batches.

The contract a model file meets (``awh pose train`` exports to it; most mmpose and RTMPose
ONNX exports meet it as they are):

- **Input**: one float32 tensor (N, 3, H, W), RGB, normalised ``(pixel - mean) / std`` per
  channel with mmpose's ``mean`` :data:`MEAN` and ``std`` :data:`STD` unless the metadata says
  otherwise. H and W are fixed: an ONNX input declares them; a TorchScript module does not, so
  its ``input_size`` comes from its metadata or the caller. N may be dynamic or fixed; a fixed N
  is run in batches of exactly N, the last padded with zeros.
- **Outputs**: one tensor (N, K, h, w), heatmaps decoded as
  :func:`pose.decode.decode_heatmaps` says; or two, SimCC x (N, K, Wx) and y (N, K, Hy),
  ``Wx / W == Hy / H`` the split ratio (:func:`pose.decode.decode_simcc`). K is the joint set's
  size.
- **Metadata**, all optional, JSON values: ``joint_set`` (a name of
  :data:`pose.joint_sets.JOINT_SETS`; else the set is found by K), ``input_size`` ([H, W]),
  ``mean`` and ``std`` (3 numbers, RGB order), ``output`` ("heatmap" or "simcc", checked against
  the outputs). ONNX keeps each in ``metadata_props`` under ``awh.<key>``, its value a JSON
  string (a bare joint-set name is taken as it is). TorchScript keeps one JSON object in the
  archive's extra file ``awh.json``: ``torch.jit.save(m, f, _extra_files={"awh.json": ...})``.

The format is told by the content, not the name: a TorchScript archive is a zip with
``constants.pkl`` and ``code/``; an ONNX model is a protobuf with a graph. Every load runs a
zero batch through the model so that the outputs are checked as they come, not as declared.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pose.crops import IMAGENET_MEAN, IMAGENET_STD
from pose.decode import decode_heatmaps, decode_simcc
from pose.errors import ModelFileError, PoseError
from pose.joint_sets import JOINT_SETS, JointSet, joint_set_for
from pose.runtimes import (
    METADATA_FILE,
    Runner,
    first_line,
    is_zip,
    open_onnx,
    open_torchscript,
)

__all__ = ["DEVICES", "MEAN", "METADATA_FILE", "STD", "PoseModel", "load_model"]

MEAN = tuple(float(m) for m in IMAGENET_MEAN)
"""mmpose's (and RTMPose's) RGB channel means, in 0..255 pixel values."""

STD = tuple(float(s) for s in IMAGENET_STD)
"""mmpose's RGB channel standard deviations, in 0..255 pixel values."""

DEVICES = ("auto", "cpu", "cuda")
"""Where a model runs; "auto" is CUDA when the runtime has it, else the CPU."""



@dataclass(frozen=True)
class _Metadata:
    """A model's metadata, checked (see the module's docstring); None where absent."""

    joint_set: str | None = None
    input_size: tuple[int, int] | None = None
    mean: tuple[float, ...] = MEAN
    std: tuple[float, ...] = STD
    output: str | None = None


# eq=False: it holds arrays and a session; two models are the same when they are one object.
@dataclass(eq=False, kw_only=True)
class PoseModel:
    """A loaded pose model: runs normalised crops and decodes joints in crop pixels.

    Made by :func:`load_model`.

    Parameters
    ----------
    path : Path
    format : {"onnx", "torchscript"}
    input_size : (int, int)
        (H, W), pixels.
    kind : {"heatmap", "simcc"}
    joint_set : JointSet
        The K outputs' joints.
    mean, std : ndarray of shape (3,)
        RGB normalisation, 0..255 pixel values.
    device : {"cpu", "cuda"}
        Where it runs.
    batch_size : int
        The largest batch run at once (a fixed-batch model runs its own N).
    fixed_batch : int or None
        The N the model only takes, or None where N is dynamic.
    split_ratio : float or None
        SimCC bins per pixel; None for heatmaps.
    runner : callable
        Runs one chunk (n, 3, H, W) and returns the outputs.
    output_shapes : tuple of tuple of int
        Each output's shape less N, for an empty batch.
    """

    path: Path
    format: str
    input_size: tuple[int, int]
    kind: str
    joint_set: JointSet
    mean: NDArray[np.float64]
    std: NDArray[np.float64]
    device: str
    batch_size: int
    fixed_batch: int | None
    split_ratio: float | None
    runner: Runner = field(repr=False)
    output_shapes: tuple[tuple[int, ...], ...] = field(repr=False)

    def normalize(self, crops: ArrayLike) -> NDArray[np.float32]:
        """Model input from RGB crops of shape (n, H, W, 3), 0..255: float32 (n, 3, H, W)."""
        images = np.asarray(crops, dtype=np.float32)
        if images.ndim != 4 or images.shape[1:] != (*self.input_size, 3):
            raise PoseError(
                f"crops should be (n, {self.input_size[0]}, {self.input_size[1]}, 3) RGB; "
                f"got {images.shape}"
            )
        normalised = (images - self.mean.astype(np.float32)) / self.std.astype(np.float32)
        return np.ascontiguousarray(normalised.transpose(0, 3, 1, 2))

    def infer(self, batch: ArrayLike) -> tuple[NDArray[np.float32], ...]:
        """The model's raw outputs for a normalised batch of shape (n, 3, H, W).

        Returns heatmaps (n, K, h, w), or SimCC x (n, K, Wx) and y (n, K, Hy).
        """
        inputs = np.asarray(batch, dtype=np.float32)
        if inputs.ndim != 4 or inputs.shape[1:] != (3, *self.input_size):
            raise PoseError(
                f"{self.path.name} takes (n, 3, {self.input_size[0]}, {self.input_size[1]}); "
                f"got {inputs.shape}"
            )
        n = len(inputs)
        step = self.fixed_batch or self.batch_size
        parts: list[tuple[NDArray[np.float32], ...]] = []
        for start in range(0, n, step):
            chunk = inputs[start : start + step]
            size = len(chunk)
            if self.fixed_batch is not None and size < step:
                chunk = np.concatenate(
                    [chunk, np.zeros((step - size, *chunk.shape[1:]), chunk.dtype)]
                )
            parts.append(tuple(out[:size] for out in self.runner(np.ascontiguousarray(chunk))))
        if not parts:
            return tuple(np.zeros((0, *shape), np.float32) for shape in self.output_shapes)
        return tuple(np.concatenate(outs) for outs in zip(*parts, strict=True))

    def predict(self, batch: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Joints of a normalised batch (n, 3, H, W): ``xy`` (n, K, 2) crop pixels, ``score``
        (n, K) on the model's scale (see :mod:`pose.decode`)."""
        outputs = self.infer(batch)
        if self.kind == "simcc":
            return decode_simcc(outputs[0], outputs[1], self.split_ratio or 1.0)
        return decode_heatmaps(outputs[0], self.input_size)


def load_model(
    path: str | Path,
    device: str = "auto",
    joint_set: str | None = None,
    input_size: tuple[int, int] | None = None,
    batch_size: int = 32,
) -> PoseModel:
    """Open a pose model file, check it against the contract and run a zero batch through it.

    Parameters
    ----------
    path : str or Path
        An ONNX model or a TorchScript archive, told apart by content.
    device : {"auto", "cpu", "cuda"}
        "cuda" without CUDA in the runtime falls back to the CPU with a warning.
    joint_set : str, optional
        Overrides the metadata's; without either, the set with the model's K joints.
    input_size : (int, int), optional
        (H, W), pixels: TorchScript's when its metadata has none; must agree with an ONNX
        input's.
    batch_size : int
        The largest batch run at once.

    Raises
    ------
    ModelFileError
        A file that is missing, of neither format, or that breaks the contract.
    PoseError
        An unknown joint set or device, or a bad ``batch_size``.
    """
    path = Path(path)
    if device not in DEVICES:
        raise PoseError(f"device {device!r} should be one of {', '.join(DEVICES)}")
    if not isinstance(batch_size, int) or batch_size < 1:
        raise PoseError(f"batch_size={batch_size!r} should be an int >= 1")
    if not path.is_file():
        raise ModelFileError(path, "no such file" if not path.exists() else "not a file")
    fmt = "torchscript" if is_zip(path) else "onnx"
    opened = open_torchscript(path, device) if fmt == "torchscript" else open_onnx(path, device)
    runner, used, fixed, declared, raw = opened
    meta = _parse_metadata(path, raw)

    size = _input_size(path, declared, input_size, meta.input_size)
    probe = np.zeros((fixed or 2, 3, *size), np.float32)
    try:
        outputs = runner(probe)
    except ModelFileError:
        raise
    except Exception as err:  # whatever the runtime raises, the file is what is wrong
        raise ModelFileError(
            path, f"a zero batch of shape {probe.shape} does not run: {first_line(err)}"
        ) from err
    kind, k, split_ratio = _check_outputs(path, outputs, probe.shape, meta.output)
    name = joint_set or meta.joint_set
    try:
        chosen = joint_set_for(name, k)
    except PoseError as err:
        if name is not None:
            raise  # the caller's unknown name, not the file's fault
        raise ModelFileError(path, str(err)) from err
    if len(chosen.joints) != k:
        raise ModelFileError(
            path, f"it outputs {k} joints, but joint set {chosen.name!r} has {len(chosen.joints)}"
        )
    return PoseModel(
        path=path,
        format=fmt,
        input_size=size,
        kind=kind,
        joint_set=chosen,
        mean=np.asarray(meta.mean, dtype=np.float64),
        std=np.asarray(meta.std, dtype=np.float64),
        device=used,
        batch_size=batch_size,
        fixed_batch=fixed,
        split_ratio=split_ratio,
        runner=runner,
        output_shapes=tuple(out.shape[1:] for out in outputs),
    )


def _parse_metadata(path: Path, raw: Mapping[str, object]) -> _Metadata:
    """The metadata, each value checked against the module docstring's contract."""

    def bad(key: str, expected: str) -> ModelFileError:
        return ModelFileError(path, f"its metadata {key}={raw[key]!r} should be {expected}")

    def numbers(key: str, count: int, *, sizes: bool = False) -> tuple[float, ...] | None:
        value = raw.get(key)
        if value is None:
            return None
        # bool is an int to Python, and never a size nor a mean.
        kind = int if sizes else (int, float)
        if (
            not isinstance(value, list | tuple)
            or len(value) != count
            or not all(isinstance(v, kind) and not isinstance(v, bool) for v in value)
        ):
            raise bad(key, f"{count} {'ints' if sizes else 'numbers'}")
        if (sizes or key == "std") and not all(v > 0 for v in value):
            raise bad(key, f"{count} numbers above 0")
        return tuple(float(v) for v in value)

    joint_set = raw.get("joint_set")
    if joint_set is not None and joint_set not in JOINT_SETS:
        raise bad("joint_set", f"one of {', '.join(JOINT_SETS)}")
    output = raw.get("output")
    if output is not None and output not in ("heatmap", "simcc"):
        raise bad("output", '"heatmap" or "simcc"')
    size = numbers("input_size", 2, sizes=True)
    return _Metadata(
        joint_set=None if joint_set is None else str(joint_set),
        input_size=(int(size[0]), int(size[1])) if size else None,
        mean=numbers("mean", 3) or MEAN,
        std=numbers("std", 3) or STD,
        output=None if output is None else str(output),
    )


def _input_size(
    path: Path,
    declared: tuple[int, int] | None,
    given: tuple[int, int] | None,
    stored: tuple[int, int] | None,
) -> tuple[int, int]:
    """(H, W): the ONNX input's, which the caller and metadata must agree with; else the
    caller's, else the metadata's."""
    if declared is not None:
        for source, size in (("input_size", given), ("its metadata input_size", stored)):
            if size is not None and tuple(size) != declared:
                raise ModelFileError(path, f"{source} is {tuple(size)} but its input is {declared}")
        return declared
    size = given if given is not None else stored
    if size is None:
        raise ModelFileError(
            path,
            f"a TorchScript module does not declare its input size: save {METADATA_FILE} with "
            '{"input_size": [H, W]} in the archive (torch.jit.save\'s _extra_files) or pass it',
        )
    return int(size[0]), int(size[1])


def _check_outputs(
    path: Path,
    outputs: tuple[NDArray[np.float32], ...],
    input_shape: tuple[int, ...],
    declared_kind: object,
) -> tuple[str, int, float | None]:
    """The kind, K and SimCC split ratio of a zero batch's outputs, or why they break the
    contract."""
    n, _, height, width = input_shape
    shapes = [tuple(out.shape) for out in outputs]
    if len(outputs) == 1:
        kind = "heatmap"
        if len(shapes[0]) != 4:
            raise ModelFileError(
                path, f"its output has shape {shapes[0]}; heatmaps are (N, K, h, w)"
            )
    elif len(outputs) == 2:
        kind = "simcc"
        if any(len(s) != 3 for s in shapes) or shapes[0][1] != shapes[1][1]:
            raise ModelFileError(
                path, f"its outputs have shapes {shapes}; SimCC is (N, K, Wx) and (N, K, Hy)"
            )
    else:
        raise ModelFileError(
            path,
            f"it has {len(outputs)} outputs; a pose model has one (heatmaps (N, K, h, w)) or "
            "two (SimCC (N, K, Wx) and (N, K, Hy))",
        )
    if any(s[0] != n for s in shapes):
        raise ModelFileError(path, f"a batch of {n} gives outputs of shapes {shapes}")
    if declared_kind is not None and declared_kind != kind:
        raise ModelFileError(
            path, f"its metadata says output={declared_kind!r} but its outputs are {kind}"
        )
    split_ratio = None
    if kind == "simcc":
        ratio_x, ratio_y = shapes[0][2] / width, shapes[1][2] / height
        if not math.isclose(ratio_x, ratio_y):
            raise ModelFileError(
                path,
                f"its SimCC split ratios differ: x {shapes[0][2]}/{width} = {ratio_x:g}, "
                f"y {shapes[1][2]}/{height} = {ratio_y:g}",
            )
        split_ratio = ratio_x
    return kind, shapes[0][1], split_ratio
