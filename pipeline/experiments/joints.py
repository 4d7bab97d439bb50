"""Experiment 1 with the tracker's joints and with the refined ones, side by side.

``awh experiment refined``: the same clip documents (refinement moves joints; it does not change
who is tracked, nor when) are encoded twice, once from the depth tracker's joints and once from
``refined_joints`` (``awh refine``), and Table 1's methods are fitted on each corpus. The corpus
the warehouse was transformed with (``refine.use``) is read from ``codeword_counts``; the other
is encoded in memory from each day's placement with the other joints
(:func:`pipeline.day_inputs.place_day`), through the same encoder. Runs are stored as
experiments ``exp1_tracker_joints`` and ``exp1_refined_joints``.

With ``--truth`` (the simulator's ``ground_truth/joints_2d.parquet``) the refined joints' pixels
are also measured against the true joints, beside the tracker's: on every joint, and on the
joints the tracker got wrong (:func:`pose.evaluation.failing_joints`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from pipeline.config import Config
from pipeline.day_inputs import place_day
from pipeline.experiments.core import (
    ExperimentError,
    NoAnnotatedDocumentsError,
    load_documents,
    model_seeds,
    stored_corpus,
)
from pipeline.experiments.encoding import PoseArrays, PosesOf, Variant, encode_clips
from pipeline.experiments.exp1 import Exp1Result, fit_table
from pipeline.workspace import StageRun
from pose.evaluation import ErrorComparison, compare_errors, in_image
from warehouse.lake import Warehouse
from warehouse.tables import JOINT_NAMES

JOINTS = ("tracker", "refined")


@dataclass
class JointsResult:
    """Table 1 on each kind of joints."""

    results: dict[str, Exp1Result]
    encoded_in_memory: str
    """Which of the two was encoded in memory (the other is the warehouse's own)."""
    pixel_errors: dict[str, ErrorComparison] | None = None
    """The tracker's and the refined joints' 2D errors by group of joints, with ``--truth``."""


_KEYS = ["uuid", "stamp_ns", "joint"]


def refined_pixel_errors(warehouse: Warehouse, truth: Path) -> dict[str, ErrorComparison]:
    """2D errors of the tracker's and of the refined joints against the simulator's truth.

    A refined joint's pixel is the model's; a kept one's is the tracker's. Messages are matched
    on (uuid, header stamp, joint) over every date with refined joints.

    Parameters
    ----------
    warehouse : Warehouse
    truth : Path
        ``ground_truth/joints_2d.parquet`` of ``awh simulate --images``
        (:mod:`simulate.writers.joints_2d`).
    """
    from simulate.geometry import CameraModel

    try:
        expected = pq.read_table(truth, columns=[*_KEYS, "u", "v", "reported_u", "reported_v",
                                                 "visible", "snapped", "swapped"])
    except (OSError, pa.ArrowInvalid) as err:
        raise ExperimentError(f"{truth}: not the simulator's joints_2d.parquet ({err})") from err
    parts = [warehouse.read_partition("refined_joints", day).select(
        [*_KEYS, "u", "v", "refined"]) for day in warehouse.partitions("refined_joints")]
    if not parts:
        raise ExperimentError("no refined joints: run `awh refine --date D` first")
    refined = pa.concat_tables(parts).rename_columns([*_KEYS, "model_u", "model_v", "refined"])
    both = expected.join(refined, _KEYS, join_type="inner").sort_by(
        [("uuid", "ascending"), ("stamp_ns", "ascending"), ("joint", "ascending")])
    if both.num_rows == 0 or both.num_rows % len(JOINT_NAMES):
        raise ExperimentError(f"{truth}: its messages are not the warehouse's refined ones "
                              f"({both.num_rows} joints in common)")

    def grid(name: str) -> np.ndarray:
        return both[name].to_numpy(zero_copy_only=False).reshape(-1, len(JOINT_NAMES))

    # Sorted by name within each message: the joints' own names say which is which.
    names = [str(n) for n in grid("joint")[0]]
    true_uv = np.stack([grid("u"), grid("v")], -1).astype(np.float64)
    tracker_uv = np.stack([grid("reported_u"), grid("reported_v")], -1).astype(np.float64)
    model_uv = np.stack([grid("model_u"), grid("model_v")], -1).astype(np.float64)
    refined_uv = np.where(grid("refined")[..., None].astype(bool), model_uv, tracker_uv)
    camera = CameraModel()
    return compare_errors(tracker_uv, refined_uv, true_uv,
                          in_image(true_uv, (camera.height, camera.width)),
                          grid("visible").astype(bool), grid("snapped").astype(bool),
                          grid("swapped")[:, 0].astype(bool), names)


def placed_poses(warehouse: Warehouse, config: Config, refined: bool) -> PosesOf:
    """Poses of the observations placed in the map from the tracker's joints or the refined
    ones, as the transform stage places them."""
    chosen = dataclasses.replace(config, refine=dataclasses.replace(config.refine, use=refined))

    def poses_of(day: Any, wanted: pa.Array) -> PoseArrays:
        day_placement = place_day(warehouse, chosen, day)
        spans, placed, frames = day_placement.spans, day_placement.placed, day_placement.frames
        ids = set(wanted.to_pylist())
        out: PoseArrays = {}
        for k, obs_id in enumerate(spans.obs_id):
            if obs_id in ids and placed.error[k] is None:
                start, stop = int(spans.start[k]), int(spans.stop[k])
                out[obs_id] = (frames.camera[start:stop], placed.xyz[start:stop])
        return out
    return poses_of


def _unrefined_dates(warehouse: Warehouse, documents: pa.Table) -> list[str]:
    refined = set(warehouse.partitions("refined_joints"))
    return sorted({str(d) for d in documents["date"].to_pylist() if d not in refined})


def run_exp1_joints(run: StageRun, config: Config, executor: Any = None, *,
                    seeds: Sequence[int] | None = None, truth: Path | None = None
                    ) -> JointsResult:
    """Table 1 on the clips encoded from the tracker's joints and from the refined joints;
    with ``truth``, their 2D errors too (:func:`refined_pixel_errors`)."""
    warehouse = run.warehouse
    errors = refined_pixel_errors(warehouse, truth) if truth is not None else None
    documents = load_documents(warehouse, "clip")
    if documents.num_rows == 0:
        raise NoAnnotatedDocumentsError("clip")
    missing = _unrefined_dates(warehouse, documents)
    if missing:
        raise ExperimentError(
            f"no refined joints for {', '.join(missing)}: run `awh refine --date D` for each "
            "date with annotated clips first")
    chosen = model_seeds(config, seeds)
    source = config.objects.source
    results, in_memory = {}, ""
    for joints in JOINTS:
        refined = joints == "refined"
        if refined == config.refine.use:
            full = stored_corpus(warehouse, documents)
        else:
            in_memory = joints
            variant = Variant.from_config("joints", joints, config)
            full = encode_clips(warehouse, documents, [variant], executor,
                                placed_poses(warehouse, config, refined))[0]
        extra = {"objects": source, "low_pass": config.models.low_pass_min_docs,
                 "joints": joints}
        results[joints] = fit_table(run, config, documents, full, f"exp1_{joints}_joints",
                                    extra, chosen, source)
    return JointsResult(results, in_memory, errors)
