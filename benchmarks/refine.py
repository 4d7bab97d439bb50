"""Pose refinement speed: person crops per second, and where the time goes.

Simulates one day with camera images (or takes ``--logs DIR`` from ``awh simulate --images``,
and ``--date``), ingests it, and uses ``--model FILE`` or trains the default network briefly
(its speed does not depend on how well it is trained). Then, on the CPU (and on CUDA where
torch or onnxruntime has it):

- the whole stage, ``awh refine``'s :func:`pipeline.refine.run_refine`: crops per second from
  the first image read to the partition written, and against the rate the robot logs them
  (skeleton messages per second of the day's recording): how many times faster than real time;
- its parts on the same crops, side by side: JPEG decoding, cropping (boxes from the projected
  skeletons, OpenCV's warp, normalisation), the model (onnxruntime), the heatmap decoding and
  the mapping back to camera coordinates; each as a share of their sum.

Prints medians over ``--repeats``; asserts nothing.

    python -m benchmarks.refine [--logs DIR --date YYYY-MM-DD] [--model FILE] [--repeats 3]
"""

from __future__ import annotations

import argparse
import datetime as dt
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from benchmarks.models import timed
from benchmarks.warehouses import ingested_warehouse
from ingest.images import read_images
from pipeline.config import Config
from pipeline.refine import run_refine
from pipeline.workspace import stage_run
from pose.backproject import backproject, project
from pose.crops import crop_people, person_boxes
from pose.decode import crop_to_image, decode_heatmaps
from pose.joint_sets import map_to_awh
from pose.model_file import PoseModel, load_model
from simulate.api import SimulationParams, simulate

DAY = dt.date(2026, 12, 7)
PARTS = ("JPEG decode", "crop", "model", "heatmap decode", "back-projection")


def _median(step: Callable[[], Any], repeats: int) -> tuple[float, Any]:
    """The median seconds of ``repeats`` calls, and the last call's result."""
    seconds, results = timed(step, repeats)
    return seconds, results[-1]


def _model(path: Path | None, logs: Path, tmp: Path) -> Path:
    if path is not None:
        return path
    from pose.train import train_pose_model

    out = tmp / "pose.onnx"
    train_pose_model([logs], out, epochs=1, max_samples=256, seed=0)
    return out


def _stage(warehouse_root: Path, config: Config, date: dt.date, model: Path, repeats: int
           ) -> tuple[float, Any]:
    from warehouse.lake import Warehouse

    warehouse = Warehouse(warehouse_root).require()

    def once() -> Any:
        with stage_run(warehouse, "refine", refresh_catalog=False) as run:
            return run_refine(run, config, date, model)
    return _median(once, repeats)


def _parts(logs: Path, date: dt.date, model: PoseModel, n: int, repeats: int
           ) -> tuple[dict[str, float], int]:
    """Seconds per part for up to ``n`` crops of the day's first images (one person per
    image), and how many crops that was."""
    import pyarrow.parquet as pq

    (path,) = sorted(logs.glob(f"robot_1/{date}/*.mcap"))[:1]
    images, cameras = read_images(path, "mcap")
    truth = pq.read_table(logs / "ground_truth" / "joints_2d.parquet")
    stamps = truth["stamp_ns"].to_numpy().reshape(-1, 15)[:, 0]
    reported = np.stack([truth[c].to_numpy().reshape(-1, 15) for c in
                         ("reported_u", "reported_v")], -1)
    depth = truth["depth_m"].to_numpy().reshape(-1, 15)
    by_stamp = {im.stamp_ns: i for i, im in enumerate(images)}
    rows = np.array([r for r, s in enumerate(stamps.tolist()) if s in by_stamp][:n])
    chosen = [images[by_stamp[int(stamps[r])]] for r in rows]
    k = next(iter(cameras.values())).k
    uv, z = reported[rows], np.nan_to_num(depth[rows], nan=2.0)
    height, width = model.input_size

    seconds: dict[str, float] = {}
    seconds["JPEG decode"], rgb = _median(lambda: [im.rgb() for im in chosen], repeats)

    def crop() -> tuple[np.ndarray, np.ndarray]:
        boxes = person_boxes(uv, np.isfinite(uv).all(-1), width / height)
        crops, to_image = crop_people(rgb, np.arange(len(rgb)), boxes, model.input_size)
        return model.normalize(crops), to_image
    seconds["crop"], (batch, to_image) = _median(crop, repeats)
    seconds["model"], outputs = _median(lambda: model.infer(batch), repeats)
    seconds["heatmap decode"], (xy, score) = _median(
        lambda: decode_heatmaps(outputs[0], model.input_size), repeats)

    def back() -> np.ndarray:
        ours, _ = map_to_awh(crop_to_image(xy, to_image), score, model.joint_set)
        return project(backproject(ours, z, k), k)
    seconds["back-projection"], _ = _median(back, repeats)
    return seconds, len(rows)


def _recorded_rate(warehouse_root: Path, date: dt.date) -> tuple[int, float]:
    """Skeleton messages of the day, and their rate while someone was tracked: messages over
    the seconds covered by at least one track (the rate the robot logs crops to refine)."""
    import pyarrow.compute as pc

    from warehouse.lake import Warehouse

    joints = Warehouse(warehouse_root).require().read_partition("skeleton_joints", date)
    messages = joints.num_rows // 15  # one row per joint of each person's message
    spans = joints.group_by("uuid").aggregate([("log_time_ns", "min"), ("log_time_ns", "max")])
    starts = np.sort(spans["log_time_ns_min"].to_numpy())
    order = np.argsort(spans["log_time_ns_min"].to_numpy())
    stops = pc.take(spans["log_time_ns_max"], pa.array(order)).to_numpy()
    covered, reach = 0, None
    for start, stop in zip(starts.tolist(), np.maximum.accumulate(stops).tolist(), strict=True):
        lo = start if reach is None else max(start, reach)
        covered += max(0, stop - lo)
        reach = stop if reach is None else max(reach, stop)
    return messages, messages / max(covered / 1e9, 1e-9)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--logs", type=Path, help="output of `awh simulate --images` "
                        "(default: simulate a day of 12 visitors)")
    parser.add_argument("--date", type=dt.date.fromisoformat, default=DAY)
    parser.add_argument("--model", type=Path, help="a pose model file (default: train one "
                        "briefly; its speed does not depend on its training)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--crops", type=int, default=1000, help="crops timed part by part")
    args = parser.parse_args()
    config = Config()
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        logs = args.logs
        if logs is None:
            logs = tmp / "logs"
            simulate(SimulationParams(out=logs, days=1, start_date=args.date, seed=0,
                                      people_per_day=12, images=True))
        ingested_warehouse(tmp / "wh", logs, config)
        model_path = _model(args.model, logs, tmp)
        messages, rate = _recorded_rate(tmp / "wh", args.date)
        devices = ["cpu"] + (["cuda"] if _has_cuda() else [])
        print(f"pose refinement, {args.date}: {messages:,} skeleton messages, logged at "
              f"{rate:.1f} per second while someone is tracked; model {model_path.name}")
        for device in devices:
            config_on = _on_device(config, device)
            stage_s, summary = _stage(tmp / "wh", config_on, args.date, model_path,
                                      args.repeats)
            crops_per_s = summary.crops / stage_s
            print(f"[{device}] awh refine: {summary.crops:,} crops in {stage_s:.2f} s (median "
                  f"of {args.repeats}): {crops_per_s:,.0f} crops/s, {crops_per_s / rate:.1f}x "
                  f"real time; refined {summary.refined:,} of {summary.joints:,} joints")
            model = load_model(model_path, device=device)
            parts, n = _parts(logs, args.date, model, args.crops, args.repeats)
            total = sum(parts.values())
            print(f"[{device}] its parts on {n:,} crops, side by side: "
                  f"{n / total:,.0f} crops/s in all")
            for part in PARTS:
                print(f"    {part:<16} {parts[part]:7.3f} s  {parts[part] / total:6.1%}  "
                      f"{n / parts[part]:10,.0f} crops/s")


def _has_cuda() -> bool:
    import onnxruntime

    return "CUDAExecutionProvider" in onnxruntime.get_available_providers()


def _on_device(config: Config, device: str) -> Config:
    import dataclasses

    return dataclasses.replace(config, refine=dataclasses.replace(config.refine, device=device))


if __name__ == "__main__":
    main()
