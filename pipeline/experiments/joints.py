"""Experiment 1 with the tracker's joints and with the refined ones, side by side.

``awh experiment refined``: the same clip documents (refinement moves joints; it does not change
who is tracked, nor when) are encoded twice, once from the depth tracker's joints and once from
``refined_joints`` (``awh refine``), and Table 1's methods are fitted on each corpus. The corpus
the warehouse was transformed with (``refine.use``) is read from ``codeword_counts``; the other
is encoded in memory from each day's placement with the other joints
(:func:`pipeline.day_inputs.place_day`), through the same encoder. Runs are stored as
experiments ``exp1_tracker_joints`` and ``exp1_refined_joints``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import pyarrow as pa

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
from warehouse.lake import Warehouse

JOINTS = ("tracker", "refined")


@dataclass
class JointsResult:
    """Table 1 on each kind of joints."""

    results: dict[str, Exp1Result]
    encoded_in_memory: str
    """Which of the two was encoded in memory (the other is the warehouse's own)."""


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
                    seeds: Sequence[int] | None = None) -> JointsResult:
    """Table 1 on the clips encoded from the tracker's joints and from the refined joints."""
    warehouse = run.warehouse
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
    return JointsResult(results, in_memory)
