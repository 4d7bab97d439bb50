"""How hard the simulated week is: Experiment 1's figures with each source of difficulty off.

``python -m benchmarks.calibration [--seeds 0,1,2] [--days 7] [--rows all|quick]`` simulates the
default week in memory for each row (every source on, every source off, and each source off in
turn), encodes its annotated clips with the warehouse's encoder (the manual key objects, the
default parameters), and fits Experiment 1's methods on them: random, k-means, LSA, LDA and the
supervised SVM. It prints, per row, the mean over the seeds and the spread (min to max) of the
SVM's accuracy and of each method's V-measure, and whether the paper's ordering (random <
k-means < min(LSA, LDA), max(LSA, LDA) <= SVM) holds on every seed: the README's calibration
table.

The week is read from the simulator's tracks, not from logs: each track's reported joints are
taken to the map with the camera pose of its session (what the warehouse's transform tree gives)
and its clips are the annotations' frame ranges, so the figures are those of ``awh experiment
exp1`` on the same week up to the observation splitting of ingest (checked on the default week:
see the README). The target of the default week (every source on) is the paper's: SVM accuracy
0.75 to 0.85 (the paper: 0.80) and V-measure 0.65 to 0.80 (0.73).
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import datetime as dt
import multiprocessing
import time
from collections.abc import Sequence

import numpy as np

from models.corpus import build_corpus, low_pass
from pipeline.config import config_from_dict, graph_path_params, qsr_params
from pipeline.experiments.core import FitSettings, fit_method
from pipeline.experiments.paper import PAPER_TABLE1
from simulate import difficulty as knobs
from simulate.activities import PAPER_COUNTS
from simulate.api import DEFAULT_PEOPLE_PER_DAY
from simulate.day import simulate_day
from simulate.difficulty import Difficulty
from simulate.world import default_world
from transforms.encoding import encode_document

START = dt.date(2026, 12, 7)
METHODS = ("random", "kmeans", "lsa", "lda", "svm")
#: The paper's Table 1 (manual key objects): V-measure per method, and the SVM's accuracy.
PAPER = {m: v[1] for m, v in PAPER_TABLE1["v_measure"].items()} | {
    "accuracy": PAPER_TABLE1["accuracy"]["svm"][1]}


def rows(kind: str) -> list[tuple[str, Difficulty]]:
    """The table's rows: (name, difficulty)."""
    out = [("every source", Difficulty())]
    if kind != "default":
        out.append(("no source", Difficulty.none()))
    if kind == "all":
        out += [(f"without {name}", dataclasses.replace(Difficulty(), **{name: False}))
                for name in Difficulty.sources()]
    return out


def encode_day(task: tuple[Difficulty, int, int, dict[str, object]]
               ) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """One simulated day's clips: (label, codeword ids, counts) each.

    The task's last item sets magnitudes of :mod:`simulate.difficulty` (``--set``) first.
    """
    difficulty, seed, day, magnitudes = task
    for name, value in magnitudes.items():
        setattr(knobs, name, value)
    config = config_from_dict({})
    qsr, paths = qsr_params(config), graph_path_params(config)
    world = default_world()
    objects = {o.name: np.array(o.location) for o in world.key_objects.values()}
    result = simulate_day(START + dt.timedelta(days=day), seed=seed,
                          people=DEFAULT_PEOPLE_PER_DAY, robots=1, n_waypoints=4,
                          log_period=8 / 30, sweeps=False, world=world, difficulty=difficulty)
    recording = result.recordings[0]
    tracks = {tr.uuid: tr for tr in recording.tracks}
    out = []
    for ann in recording.annotations:
        track = tracks[ann.uuid]
        camera = recording.day.sessions[track.session].camera
        index = slice(ann.start_frame, ann.end_frame + 1)
        cam = track.cam[index]
        _, bag = encode_document(cam, camera.to_map(cam), objects, qsr, paths)
        out.append((ann.label, bag.codeword_id, bag.count))
    return out


def fit_week(clips: list[tuple[str, np.ndarray, np.ndarray]], seed: int) -> dict[str, float]:
    """Experiment 1's figures on one week's clips: V-measure per method, SVM accuracy."""
    config = config_from_dict({})
    doc_ids = np.array([f"c{k:05d}" for k in range(len(clips))], dtype=object)
    ids = np.concatenate([np.full(len(w), d, dtype=object)
                          for d, (_, w, _) in zip(doc_ids, clips, strict=True)])
    full = build_corpus(ids, np.concatenate([w for _, w, _ in clips]),
                        np.concatenate([c for _, _, c in clips]), documents=doc_ids.tolist())
    corpus, _ = low_pass(full, min_documents=config.models.low_pass_min_docs)
    by_id = dict(zip(doc_ids.tolist(), [label for label, _, _ in clips], strict=True))
    labels = np.array([by_id[d] for d in corpus.doc_ids.tolist()])
    settings = FitSettings.from_config(config, len(np.unique(labels)), seed=seed)
    figures: dict[str, float] = {"clips": float(len(clips))}
    for method in METHODS:
        result = fit_method(method, corpus, labels, settings)
        figures[method] = result.scores.v_measure
        if method == "svm":
            figures["accuracy"] = float(result.accuracy)
    return figures


def measure(table: Sequence[tuple[str, Difficulty]], seeds: Sequence[int], days: int,
            workers: int, magnitudes: dict[str, object] | None = None
            ) -> list[tuple[str, list[dict[str, float]]]]:
    """Per row, per seed, the week's figures."""
    tasks = [(diff, seed, day, magnitudes or {}) for _, diff in table for seed in seeds
             for day in range(days)]
    with multiprocessing.get_context("spawn").Pool(workers) as pool:
        encoded = pool.map(encode_day, tasks, chunksize=1)
        weeks = []
        for k in range(len(table) * len(seeds)):
            clips = [c for day in encoded[k * days:(k + 1) * days] for c in day]
            weeks.append((clips, seeds[k % len(seeds)]))
        fitted = pool.starmap(fit_week, weeks, chunksize=1)
    return [(name, fitted[r * len(seeds):(r + 1) * len(seeds)])
            for r, (name, _) in enumerate(table)]


def ordered(f: dict[str, float]) -> bool:
    """The paper's ordering of V-measures."""
    low, high = min(f["lsa"], f["lda"]), max(f["lsa"], f["lda"])
    return f["random"] < f["kmeans"] < low and high <= f["svm"]


def _cell(values: list[float]) -> str:
    a = np.asarray(values)
    return f"{a.mean():.2f} ({a.min():.2f}-{a.max():.2f})"


def print_table(measured: list[tuple[str, list[dict[str, float]]]]) -> None:
    columns = ("accuracy", *METHODS)
    head = "| sources | clips | SVM accuracy | " + " | ".join(
        f"{m} V" for m in METHODS) + " | ordering |"
    print(head)
    print("|" + "---|" * (len(columns) + 3))
    paper = " | ".join(f"{PAPER[c]:.2f}" for c in columns)
    print(f"| the paper | {sum(PAPER_COUNTS.values())} | {paper} | holds |")
    for name, per_seed in measured:
        cells = " | ".join(_cell([f[c] for f in per_seed]) for c in columns)
        clips = np.mean([f["clips"] for f in per_seed])
        holds = sum(ordered(f) for f in per_seed)
        print(f"| {name} | {clips:.0f} | {cells} | {holds} of {len(per_seed)} seeds |")


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0,1,2", help="Simulator seeds, comma-separated.")
    parser.add_argument("--days", type=int, default=7)
    parser.add_argument("--rows", choices=("all", "quick", "default"), default="all",
                        help="all: each source off in turn too; quick: every source, none; "
                             "default: every source.")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--set", dest="magnitudes", action="append", default=[],
                        metavar="NAME=VALUE",
                        help="Change a magnitude of simulate.difficulty (e.g. NEST_PROB=0.6).")
    args = parser.parse_args(argv)
    seeds = [int(s) for s in args.seeds.split(",")]
    magnitudes = {}
    for item in args.magnitudes:
        name, _, value = item.partition("=")
        if not hasattr(knobs, name) or not name.isupper():
            parser.error(f"--set {item}: simulate.difficulty has no magnitude {name!r}")
        magnitudes[name] = ast.literal_eval(value)
    began = time.perf_counter()
    measured = measure(rows(args.rows), seeds, args.days, args.workers, magnitudes)
    print(f"calibration: {args.days} simulated days per week, seeds {args.seeds}; mean over "
          "the seeds (min-max); V = V-measure against the annotated labels"
          + "".join(f"; {k} = {v!r}" for k, v in magnitudes.items()))
    print_table(measured)
    print(f"({time.perf_counter() - began:.0f} s)")


if __name__ == "__main__":
    main()
