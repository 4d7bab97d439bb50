"""The ``[refine]`` configuration's checks, and refined joints taking the tracker's place by key
in the transform's input (no simulated day needed)."""

from __future__ import annotations

import datetime as dt
import re
import tomllib
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pytest

from pipeline.config import config_from_dict
from pipeline.day_inputs import with_refined_joints
from pipeline.errors import ConfigError, PipelineError
from warehouse.lake import Warehouse
from warehouse.tables import JOINT_NAMES, TABLES

DATE = dt.date(2026, 12, 7)


@pytest.mark.parametrize("text, message", [
    ("batch_size = 0", "refine.batch_size = 0 must be >= 1"),
    ('joint_set = "coco18"', "refine.joint_set = 'coco18'; use one of awh15, coco17"),
    ("input_size = [64]", "refine.input_size = [64]; use [H, W]"),
    ('input_size = ["a", "b"]', "refine.input_size must be a list of integers"),
    ('device = "tpu"', "refine.device = 'tpu'; use auto, cpu or cuda"),
    ("image_tolerance_s = -1", "refine.image_tolerance_s = -1.0 must be >= 0"),
    ("use = 1", "refine.use must be true or false"),
])
def test_the_refine_configuration_is_checked(text: str, message: str) -> None:
    with pytest.raises(ConfigError, match=re.escape(message)):
        config_from_dict(tomllib.loads(f"[refine]\n{text}\n"))
    assert config_from_dict(tomllib.loads("[refine]\ninput_size = [256, 192]\n")) \
        .refine.input_size == [256, 192]


def _skeleton_rows(n_messages: int) -> pa.Table:
    rows = [{"file_id": "f", "topic": "/s", "log_time_ns": t, "stamp_ns": t, "uuid": "p",
             "user_id": 1, "frame_id": "cam", "joint": joint, "x": float(t), "y": 0.5,
             "z": 2.0 + k, "confidence": 1.0}
            for t in range(n_messages) for k, joint in enumerate(JOINT_NAMES)]
    return pa.Table.from_pylist(rows, schema=TABLES["skeleton_joints"].schema)


def test_refined_joints_replace_xyz_by_key_in_row_order(warehouse: Warehouse) -> None:
    skeleton = _skeleton_rows(3)
    moved = {name: skeleton[name] for name in ("file_id", "topic", "log_time_ns",
                                                "stamp_ns", "uuid", "joint")}
    refined = pa.table({**moved, "x": pc.add(skeleton["x"], 10.0), "y": skeleton["y"],
                        "z": skeleton["z"]})
    order = pa.array(np.random.default_rng(0).permutation(refined.num_rows))
    full = refined.take(order)  # a partition need not be in skeleton_joints' order
    others = [n for n in TABLES["refined_joints"].schema.names if n not in full.column_names]
    for name in others:
        full = full.append_column(name, pa.nulls(full.num_rows,
                                                 TABLES["refined_joints"].schema.field(name).type))
    warehouse.write_partition("refined_joints", DATE, full.select(
        TABLES["refined_joints"].schema.names).cast(TABLES["refined_joints"].schema))
    reads: list[Path] = []
    got = with_refined_joints(warehouse, DATE, skeleton, reads)
    assert got["x"].to_pylist() == [x + 10.0 for x in skeleton["x"].to_pylist()]
    assert got.drop_columns(["x"]).equals(skeleton.drop_columns(["x"]))
    assert reads == warehouse.partition_files("refined_joints", DATE)
    # Skeletons ingested again since: a row without its refined row.
    with pytest.raises(PipelineError, match="does not match its skeleton_joints"):
        with_refined_joints(warehouse, DATE, _skeleton_rows(4), [])
