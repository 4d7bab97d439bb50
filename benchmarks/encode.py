"""Encoding speed on the simulated week: frames per second from poses to codeword counts.

Simulates the default week (or takes ``--logs DIR`` from `awh simulate`), ingests it, imports
the 12 manual key objects and runs the transform stage night by night. Then, on the stored
poses, it times the encoder alone (QSRs, filter, intervals, interval graphs, graph paths,
codewords) on every whole observation, with η = 4 and ρ = 2, on one core.

Prints: frames per second per core (goal: at least 20,000), the transform stage's time per
night, the distribution of graph paths per document, and the codebook size before and after the
low-pass filter (the paper, for comparison: 22,829 codewords, 3,594 in at least 5 documents).
Asserts nothing.

    python -m benchmarks.encode [--logs DIR] [--repeats 3]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow.compute as pc

from benchmarks.warehouses import import_simulated_objects, ingested_warehouse
from pipeline.config import Config, graph_path_params, qsr_params
from pipeline.executor import ExecutorSpec
from pipeline.objects import key_objects_for
from pipeline.transform import run_transform
from pipeline.workspace import stage_run
from simulate.api import SimulationParams, simulate
from transforms.encoding import encode_document
from warehouse.tables import JOINT_NAMES

PAPER_CODEBOOK, PAPER_FILTERED = 22_829, 3_594


def whole_documents(warehouse, date) -> list[tuple[np.ndarray, np.ndarray]]:
    """(camera, map) arrays of shape (T, 15, 3) of every whole observation of ``date``."""
    poses = warehouse.read_partition("poses", date)
    docs = []
    for obs_id in pc.unique(poses["obs_id"]).to_pylist():
        rows = poses.filter(pc.equal(poses["obs_id"], obs_id)).sort_by(
            [("frame", "ascending")])
        n = rows.num_rows // len(JOINT_NAMES)
        # Rows come joint by joint within a frame, in JOINT_NAMES order.
        camera = np.stack([pc.fill_null(rows[c], np.nan).to_numpy() for c in ("cx", "cy", "cz")],
                          axis=1).reshape(n, len(JOINT_NAMES), 3)
        mapped = np.stack([pc.fill_null(rows[c], np.nan).to_numpy() for c in "xyz"],
                          axis=1).reshape(n, len(JOINT_NAMES), 3)
        docs.append((camera, mapped))
    return docs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--logs", type=Path, help="output of `awh simulate` (default: simulate)")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    config = Config()
    with tempfile.TemporaryDirectory() as tmp:
        logs = args.logs
        if logs is None:
            logs = Path(tmp) / "logs"
            start = time.perf_counter()
            simulate(SimulationParams(out=logs))
            print(f"simulated the default week in {time.perf_counter() - start:.0f} s")
        warehouse, _, _ = ingested_warehouse(Path(tmp) / "wh", logs, config,
                                             ExecutorSpec(workers=1))
        import_simulated_objects(warehouse, logs)
        nights = []
        for date in warehouse.partitions("skeleton_joints"):
            with stage_run(warehouse, "transform", date) as run:
                start = time.perf_counter()
                summary = run_transform(run, config, date)
                nights.append((date, time.perf_counter() - start, summary.frames))

        qsr, paths = qsr_params(config), graph_path_params(config)
        objects = {o.name: np.array([o.x, o.y, o.z])
                   for o in key_objects_for(warehouse, "manual", nights[0][0])}
        documents = [d for date, _, _ in nights for d in whole_documents(warehouse, date)]
        frames = sum(len(camera) for camera, _ in documents)
        times, path_counts = [], []
        for _ in range(args.repeats):
            start = time.perf_counter()
            path_counts = [int(encode_document(c, m, objects, qsr, paths)[1].count.sum())
                           for c, m in documents]
            times.append(time.perf_counter() - start)
        seconds = statistics.median(times)

        per_codeword: dict[int, int] = {}
        for date, _, _ in nights:
            table = warehouse.read_partition("codeword_counts", date)
            whole = table.filter(pc.ends_with(table["doc_id"], "/whole"))
            for cid in whole["codeword_id"].to_pylist():
                per_codeword[cid] = per_codeword.get(cid, 0) + 1
        filtered = sum(1 for n in per_codeword.values()
                       if n >= config.models.low_pass_min_docs)

        print(f"{len(documents)} whole observations, {frames:,} frames, 12 key objects, "
              f"eta={paths.max_length}, rho={paths.max_rows}; median of {args.repeats}")
        print(f"encoder alone: {seconds:.2f} s, {frames / seconds:,.0f} frames/s per core "
              "(goal: >= 20,000)")
        for date, night_seconds, night_frames in nights:
            print(f"  transform stage {date}: {night_seconds:5.1f} s for {night_frames:,} frames "
                  f"({night_frames / night_seconds:,.0f} frames/s, observations and poses "
                  "included)")
        q = np.percentile(path_counts, [0, 50, 90, 100])
        print(f"graph paths per document: min {q[0]:.0f}, median {q[1]:.0f}, p90 {q[2]:.0f}, "
              f"max {q[3]:.0f}")
        print(f"codebook (whole documents): {len(per_codeword):,} codewords, {filtered:,} in at "
              f"least {config.models.low_pass_min_docs} documents (paper: {PAPER_CODEBOOK:,} "
              f"and {PAPER_FILTERED:,})")


if __name__ == "__main__":
    main()
