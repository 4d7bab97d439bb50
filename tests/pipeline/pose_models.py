"""Pose model files built by hand with onnx.helper, for the refine stage's tests: each puts
every joint at a fixed place of the crop with a fixed score, whatever the pixels."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import onnx
from onnx import TensorProto, helper

H, W, STRIDE = 64, 48, 4
SURE, WEAK = 0.9, 0.2
N_SURE = 10  # joints 0..9 peak at SURE, 10..14 at WEAK


def fixed_heatmap_model(path: Path) -> Path:
    """Heatmaps (N, 15, H/4, W/4): fixed Gaussians, plus zero times the input (so the graph
    reads it)."""
    h, w = H // STRIDE, W // STRIDE
    rows, cols = np.mgrid[0:h, 0:w]
    base = np.zeros((1, 15, h, w), np.float32)
    for j in range(15):
        # Peaks on cells, inside the border: the decoder's quarter-cell shift is 0 there.
        cy, cx = 2 + (j * 5) % (h - 4), 2 + (j * 3) % (w - 4)
        base[0, j] = (SURE if j < N_SURE else WEAK) * np.exp(-((rows - cy) ** 2
                                                               + (cols - cx) ** 2) / 2.0)
    nodes = [
        helper.make_node("AveragePool", ["input"], ["pooled"], kernel_shape=[STRIDE, STRIDE],
                         strides=[STRIDE, STRIDE]),
        helper.make_node("ReduceMean", ["pooled"], ["grey"], axes=[1], keepdims=1),
        helper.make_node("Mul", ["grey", "zero"], ["nothing"]),
        helper.make_node("Add", ["nothing", "base"], ["heatmaps"]),
    ]
    graph = helper.make_graph(
        nodes, "fixed_joints",
        [helper.make_tensor_value_info("input", TensorProto.FLOAT, ["N", 3, H, W])],
        [helper.make_tensor_value_info("heatmaps", TensorProto.FLOAT, ["N", 15, h, w])],
        [onnx.numpy_helper.from_array(np.zeros((1,), np.float32), "zero"),
         onnx.numpy_helper.from_array(base, "base")])
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    meta = {"joint_set": "awh15", "input_size": json.dumps([H, W]),
            "mean": json.dumps([123.675, 116.28, 103.53]),
            "std": json.dumps([58.395, 57.12, 57.375]), "output": "heatmap"}
    for key, value in meta.items():
        prop = model.metadata_props.add()
        prop.key, prop.value = f"awh.{key}", value
    onnx.save(model, str(path))
    return path


def simcc_coco_model(path: Path) -> Path:
    """An RTMPose-like SimCC model of COCO-17 joints (split ratio 2), each joint at a fixed
    place of the crop, every peak 1.0; its outputs ignore the pixels (zero times the input)."""
    ratio = 2
    x = np.full((1, 17, W * ratio), -4.0, np.float32)
    y = np.full((1, 17, H * ratio), -4.0, np.float32)
    for k in range(17):
        x[0, k, 10 + 4 * k] = 1.0  # crop x = (10 + 4k) / 2
        y[0, k, 8 + 6 * k] = 1.0
    nodes = [helper.make_node("ReduceMean", ["input"], ["mean"], axes=[1, 2, 3], keepdims=1),
             helper.make_node("Reshape", ["mean", "shape"], ["flat"]),
             helper.make_node("Mul", ["flat", "zero"], ["nothing"]),
             helper.make_node("Add", ["nothing", "x"], ["simcc_x"]),
             helper.make_node("Add", ["nothing", "y"], ["simcc_y"])]
    graph = helper.make_graph(
        nodes, "fixed_coco",
        [helper.make_tensor_value_info("input", TensorProto.FLOAT, ["N", 3, H, W])],
        [helper.make_tensor_value_info("simcc_x", TensorProto.FLOAT, ["N", 17, W * ratio]),
         helper.make_tensor_value_info("simcc_y", TensorProto.FLOAT, ["N", 17, H * ratio])],
        [onnx.numpy_helper.from_array(np.zeros((1,), np.float32), "zero"),
         onnx.numpy_helper.from_array(np.array([-1, 1, 1], np.int64), "shape"),
         onnx.numpy_helper.from_array(x, "x"), onnx.numpy_helper.from_array(y, "y")])
    onnx.save(helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)]), str(path))
    return path
