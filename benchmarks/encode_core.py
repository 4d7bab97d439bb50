"""Benchmark of the pure qualitative-encoding core on synthetic documents.

Builds realistic observations (a person walking between the 12 key objects of a kitchen and
reaching for some of them; the camera-frame upper body with swinging, reaching hands; tracking
noise and short tracking losses), runs qsr -> filter -> intervals -> graph -> codewords on them
and prints the frames per second (median of a few repeats) per stage and in all, and the
distribution of intervals, arcs and paths per document. It prints; it asserts nothing.

    python -m benchmarks.encode_core [--frames 2000] [--documents 20] [--repeats 5]
"""

from __future__ import annotations

import argparse
import itertools
import statistics
import time

import numpy as np

from transforms.codewords import GraphPathParams, document_codewords
from transforms.encoding import camera_intervals, map_intervals
from transforms.graph import graph_paths, interval_arcs
from transforms.params import QSRParams

OBJECTS = (
    "shelves", "microwave", "water_cooler", "tea_pot", "sink", "kettle",
    "fridge", "paper_tray", "printer_screen", "towel_dispenser", "bin_a", "bin_b",
)  # fmt: skip


def _smooth_noise(rng: np.random.Generator, n: int, scale: float, width: int) -> np.ndarray:
    """Random motion that varies over about ``width`` frames, amplitude about ``scale``."""
    kernel = np.hanning(2 * width + 1)
    kernel /= kernel.sum()
    raw = rng.normal(0.0, scale * np.sqrt(width), size=n + 2 * width)
    return np.convolve(raw, kernel, mode="valid")[:n]


def _drop_out(rng: np.random.Generator, track: np.ndarray, bursts: int) -> None:
    """Make a few short bursts of frames untracked (NaN), in place."""
    for _ in range(bursts):
        first = int(rng.integers(0, len(track)))
        track[first : first + int(rng.integers(3, 25))] = np.nan


def synthetic_document(
    n_frames: int, seed: int
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Camera tracks, map tracks and key objects of one observation of ``n_frames`` frames."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_frames)
    objects = {
        name: np.array([x, y, z])
        for name, x, y, z in zip(
            OBJECTS,
            rng.uniform(0, 6, len(OBJECTS)),
            rng.uniform(0, 6, len(OBJECTS)),
            rng.uniform(0.7, 1.5, len(OBJECTS)),
            strict=True,
        )
    }

    # The person visits a few objects: walk (about 60 frames), then stand and reach (the rest).
    visits = rng.choice(len(OBJECTS), size=max(2, n_frames // 250), replace=True)
    bounds = np.linspace(0, n_frames, len(visits) + 1).astype(int)
    torso = np.zeros((n_frames, 3))
    reach = np.zeros((n_frames, 2))  # how far each hand is stretched out, 0..1
    reach_target = np.zeros((n_frames, 3))
    previous = objects[OBJECTS[visits[0]]][:2] + 0.6
    for (a, b), index in zip(itertools.pairwise(bounds), visits, strict=True):
        target = objects[OBJECTS[index]]
        stand = target[:2] + rng.normal(0, 0.15, 2) + 0.45 * rng.choice([-1, 1], 2)
        walk = min(60, (b - a) // 3)
        alpha = np.clip((t[a:b] - a) / max(walk, 1), 0, 1)[:, None]
        torso[a:b, :2] = previous + alpha * (stand - previous)
        torso[a:b, 2] = 1.1
        previous = stand
        hand = int(rng.integers(0, 2))
        ramp = np.clip(
            np.sin(np.pi * np.clip((t[a:b] - a - walk) / max(b - a - walk, 1), 0, 1)), 0, 1
        )
        reach[a:b, hand] = ramp * rng.uniform(0.7, 1.0)
        reach_target[a:b] = target
    torso[:, :2] += np.stack([_smooth_noise(rng, n_frames, 0.01, 15) for _ in range(2)], axis=1)

    map_tracks = {"torso": torso}
    for side, name in enumerate(("left_hand", "right_hand")):
        rest = torso + np.array([0.0, 0.25 * (1 - 2 * side), -0.3])
        hand = rest + reach[:, side, None] * (reach_target - rest)
        hand += np.stack([_smooth_noise(rng, n_frames, 0.02, 10) for _ in range(3)], axis=1)
        _drop_out(rng, hand, bursts=3)
        map_tracks[name] = hand

    # Camera frame (x right, y down): the upper body seen from the front, hands swinging.
    camera = {
        "head": np.stack([_smooth_noise(rng, n_frames, 0.01, 20), -0.55 + 0 * t], axis=1),
        "torso": np.zeros((n_frames, 2)),
        "left_shoulder": np.stack([-0.2 + 0 * t, -0.35 + 0 * t], axis=1),
        "right_shoulder": np.stack([0.2 + 0 * t, -0.35 + 0 * t], axis=1),
    }
    for side, name in enumerate(("left_hand", "right_hand")):
        sign = 1 - 2 * side
        swing = _smooth_noise(rng, n_frames, 0.15, 30)
        x = -sign * (0.25 + 0.3 * reach[:, side]) + swing
        y = 0.3 - 0.9 * reach[:, side] + _smooth_noise(rng, n_frames, 0.1, 30)
        camera[name] = np.stack([x, y], axis=1)
        _drop_out(rng, camera[name], bursts=2)
    for name in ("head", "torso", "left_shoulder", "right_shoulder"):
        camera[name] = camera[name] + rng.normal(0, 0.005, camera[name].shape)
    return camera, map_tracks, objects


def _paths_only(bag_input: list[np.ndarray], paths: GraphPathParams) -> int:
    """The arcs and graph paths of each graph, without labels or texts; returns the path count.

    This is the part of ``document_codewords`` that enumerates; timing it on its own shows how
    the rest (labels, grouping by text, hashing) compares.
    """
    graph, subject, obj, _, start, end = bag_input
    triples = np.stack([graph, subject, obj], axis=1)
    _, row = np.unique(triples, axis=0, return_inverse=True)
    found = 0
    for name in np.unique(graph):
        members = np.flatnonzero(graph == name)
        arcs = interval_arcs(start[members], end[members])
        levels = graph_paths(
            len(members), arcs, row.reshape(-1)[members], paths.max_length, paths.max_rows
        )
        found += sum(len(level) for level in levels)
    return found


def _encode(document, qsr: QSRParams, paths: GraphPathParams) -> tuple[dict[str, float], dict]:
    """Encode one document; the seconds of each stage, and the sizes of what it made."""
    camera, map_tracks, objects = document
    clock = [time.perf_counter()]
    cam = camera_intervals(camera, qsr)
    clock.append(time.perf_counter())
    mp = map_intervals(map_tracks, objects, qsr)
    clock.append(time.perf_counter())
    columns = [np.concatenate([getattr(cam, f), getattr(mp, f)]) for f in
               ("graph", "subject", "obj", "value", "start", "end")]  # fmt: skip
    bag = document_codewords(*columns, params=paths)
    clock.append(time.perf_counter())
    _paths_only(columns, paths)  # again, on its own: not part of the total
    clock.append(time.perf_counter())
    stats = {
        "frames": len(camera["torso"]),
        "intervals": len(cam) + len(mp),
        "arcs": len(bag.edge_src),
        "paths": int(bag.count.sum()),
        "codewords": len(bag.text),
    }
    return {
        "TPCC -> filter -> intervals (camera)": clock[1] - clock[0],
        "QDC+QTC -> filter -> intervals (map)": clock[2] - clock[1],
        "graph -> paths -> codewords": clock[3] - clock[2],
        "  of which arcs and paths": clock[4] - clock[3],
        "total": clock[3] - clock[0],
    }, stats


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=2000)
    parser.add_argument("--documents", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    qsr, paths = QSRParams(), GraphPathParams()

    documents = [synthetic_document(args.frames, seed) for seed in range(args.documents)]
    _encode(documents[0], qsr, paths)  # warm-up: imports, numpy caches
    per_repeat: dict[str, list[float]] = {}  # seconds for all documents, per repeat
    per_doc: dict[str, list[int]] = {}
    for repeat in range(args.repeats):
        sums: dict[str, float] = {}
        for document in documents:
            seconds, stats = _encode(document, qsr, paths)
            for stage, value in seconds.items():
                sums[stage] = sums.get(stage, 0.0) + value
            if repeat == 0:
                for key, value in stats.items():
                    per_doc.setdefault(key, []).append(value)
        for stage, value in sums.items():
            per_repeat.setdefault(stage, []).append(value)

    frames = sum(per_doc["frames"])
    print(
        f"{args.documents} synthetic documents x {args.frames} frames; "
        f"{len(qsr.tpcc_referents)} camera rows, "
        f"{len(qsr.qdc_subjects)} x {len(OBJECTS)} map rows; median of {args.repeats} repeats"
    )
    for stage, values in per_repeat.items():
        median = statistics.median(values)
        print(
            f"  {stage:38s} {median / args.documents * 1e3:8.1f} ms/doc"
            f"  {frames / median:10.0f} frames/s"
        )
    print(f"per document: {'min':>8s} {'25%':>8s} {'median':>8s} {'75%':>8s} {'max':>8s}")
    for key, values in per_doc.items():
        if key == "frames":
            continue
        q1, q2, q3 = np.percentile(values, [25, 50, 75])
        print(f"  {key:11s} {min(values):8d} {q1:8.0f} {q2:8.0f} {q3:8.0f} {max(values):8d}")


if __name__ == "__main__":
    main()
