"""Experiment 3's choices, studied: online VB's κ, τ0, priors and topic rules against batch LDA.

``python -m benchmarks.vb_study [--seeds 0,1,2] [--grid full|quick] [--workers 2] [--cache FILE]``
simulates the default week (every source of difficulty on) in memory for each simulator seed,
encodes its annotated clips with the warehouse's encoder (`benchmarks.calibration.encode_day`:
the manual key objects, the default parameters; day 0 is Experiment 3's "day 1"), and runs
Experiment 3 on them for each point of a grid over the ``[vb]`` keys: the paper's values, the
configured defaults, one key at a time around the defaults, then a few combinations. It prints a
markdown table: per point, the mean over the seeds and the spread (min-max) of incremental VB's
V-measure, batch LDA's, the gap between them (batch minus VB), the topics VB ends the week with,
and both models' held-out perplexity; then each seed's figures under the defaults.

Experiment 3 is run as `awh experiment vbstudy` runs it on a warehouse
(`pipeline.experiments.vb_study`: its grid, and exp3's `vb_result` for each point): the clips of
day 1 seed as many topics as key objects (12) by collapsed Gibbs with the seed priors, each
later day is one `OnlineLDA.nightly_update`, VB's topic proportions of every clip are scored
against the labels, and held-out perplexity is exp3's (20 % of the clips held out, document
completion over the batch low-pass vocabulary). The reference is batch collapsed Gibbs LDA on
every clip, fitted as exp3 fits it. One difference from a warehouse: a day's clips are learned
in the order the simulator annotates them (by start time), where a warehouse orders them by
document id (by track uuid).

Encoding takes ~40 s per simulated week on 2 cores; ``--cache FILE`` keeps the encoded clips in a
pickle for later runs (written when missing, read when present; delete it after changing the
simulator or the encoder). The full grid takes ~4 minutes more on 2 cores.
"""

from __future__ import annotations

import argparse
import datetime as dt
import multiprocessing
import pickle
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from numpy.typing import NDArray

from benchmarks.calibration import START, encode_day
from models.corpus import Corpus, build_corpus, low_pass
from pipeline.config import Config, VBSection
from pipeline.experiments.core import FitSettings, fit_method
from pipeline.experiments.exp3 import ClipDays, vb_result
from pipeline.experiments.heldout import HELD_OUT, HeldOutSplit, held_out_split
from pipeline.experiments.vb_study import Point, grid
from simulate.difficulty import Difficulty
from simulate.world import default_world

Clip = tuple[str, np.ndarray, np.ndarray]  # (label, codeword ids, counts)


# eq=False: it holds arrays.
@dataclass(frozen=True, eq=False)
class Week:
    """One simulated week's clips as Experiment 3 takes them.

    ``corpus`` holds every clip (rows in day order, unfiltered), ``filtered`` the low-pass
    filtered one (batch LDA's, and the vocabulary perplexity is scored over), ``row_days`` each
    row's day (0 = day 1), ``split`` the held-out rows.
    """

    seed: int
    corpus: Corpus
    filtered: Corpus
    labels: NDArray[np.str_]
    row_days: NDArray[np.int64]
    split: HeldOutSplit


def encode_weeks(seeds: Sequence[int], days: int, workers: int, cache: Path | None
                 ) -> dict[int, list[list[Clip]]]:
    """Each seed's simulated days' clips (from `cache` when it holds them)."""
    if cache is not None and cache.is_file():
        with open(cache, "rb") as handle:
            stored = pickle.load(handle)
        if all(s in stored and len(stored[s]) >= days for s in seeds):
            return {s: stored[s][:days] for s in seeds}
    tasks = [(Difficulty(), seed, day, {}) for seed in seeds for day in range(days)]
    with multiprocessing.get_context("spawn").Pool(workers) as pool:
        encoded = pool.map(encode_day, tasks, chunksize=1)
    weeks = {s: encoded[k * days:(k + 1) * days] for k, s in enumerate(seeds)}
    if cache is not None:
        with open(cache, "wb") as handle:
            pickle.dump(weeks, handle)
    return weeks


def build_week(seed: int, days: list[list[Clip]], config: Config) -> Week:
    """The clip corpus of one week, as `pipeline.experiments.exp3` builds it from a warehouse."""
    clips = [(day, clip) for day, day_clips in enumerate(days) for clip in day_clips]
    doc_ids = [f"d{day:02d}c{k:05d}" for k, (day, _) in enumerate(clips)]  # sorted: day order
    rows = np.concatenate([np.full(len(words), doc, dtype=object)
                           for doc, (_, (_, words, _)) in zip(doc_ids, clips, strict=True)])
    corpus = build_corpus(rows, np.concatenate([words for _, (_, words, _) in clips]),
                          np.concatenate([counts for _, (_, _, counts) in clips]),
                          documents=doc_ids)
    filtered, _ = low_pass(corpus, min_documents=config.models.low_pass_min_docs)
    return Week(seed, corpus, filtered, np.array([label for _, (label, _, _) in clips]),
                np.array([day for day, _ in clips], dtype=np.int64),
                held_out_split(corpus.shape[0], HELD_OUT, config.warehouse.seed))


def clip_days(week: Week, config: Config) -> ClipDays:
    """The week as exp3 takes a warehouse's clips: each row's date (day 0 = ``START``), the
    seed topics ``vb.initial_topics``, else the key objects."""
    n_days = int(week.row_days.max()) + 1
    days = [START + dt.timedelta(days=d) for d in range(n_days)]
    return ClipDays(week.corpus, np.array(days, dtype=object)[week.row_days], days,
                    config.vb.initial_topics or len(default_world().key_objects))


def vb_figures(week: Week, point: Point, model_seed: int) -> dict[str, float]:
    """VB's V-measure on every clip, its final topic count and its held-out perplexity."""
    config = point.config(Config())
    result = vb_result(clip_days(week, config), week.filtered, week.labels, config, model_seed,
                       week.split)
    return {"v": result.scores.v_measure, "topics": float(result.topics),
            "perplexity": float(result.perplexity), "classified": float(result.scores.n_classified)}


def lda_figures(week: Week, model_seed: int) -> dict[str, float]:
    """Batch LDA's V-measure on every (filtered) clip and its held-out perplexity: exp3's."""
    config = Config()
    settings = FitSettings.from_config(config, len(np.unique(week.labels)), held_out=HELD_OUT,
                                       seed=model_seed)
    result = fit_method("lda", week.filtered, week.labels, settings)
    return {"v": result.scores.v_measure, "perplexity": float(result.perplexity)}


_WEEKS: dict[int, Week] = {}


def _start_worker(weeks: dict[int, Week]) -> None:
    torch.set_num_threads(1)  # as `vb.threads`: small mini-batches run fastest on one
    _WEEKS.update(weeks)


def _run(task: tuple[str, int, Point | None, int]) -> tuple[str, int, dict[str, float]]:
    name, seed, point, model_seed = task
    week = _WEEKS[seed]
    figures = lda_figures(week, model_seed) if point is None else vb_figures(week, point,
                                                                             model_seed)
    return name, seed, figures


def measure(weeks: dict[int, Week], points: Sequence[Point], model_seed: int, workers: int
            ) -> tuple[dict[int, dict[str, float]], dict[str, dict[int, dict[str, float]]]]:
    """Batch LDA's figures per seed, and VB's per point and seed."""
    tasks: list[tuple[str, int, Point | None, int]] = [
        ("lda", s, None, model_seed) for s in weeks]
    tasks += [(p.name, s, p, model_seed) for p in points for s in weeks]
    with multiprocessing.get_context("spawn").Pool(workers, _start_worker, (weeks,)) as pool:
        done = pool.map(_run, tasks, chunksize=1)
    lda = {seed: figures for name, seed, figures in done if name == "lda"}
    vb: dict[str, dict[int, dict[str, float]]] = {p.name: {} for p in points}
    for name, seed, figures in done:
        if name != "lda":
            vb[name][seed] = figures
    return lda, vb


def _cell(values: Sequence[float], digits: int = 3) -> str:
    a = np.asarray(values, dtype=np.float64)
    return f"{a.mean():.{digits}f} ({a.min():.{digits}f}-{a.max():.{digits}f})"


def print_table(points: Sequence[Point], lda: dict[int, dict[str, float]],
                vb: dict[str, dict[int, dict[str, float]]]) -> None:
    seeds = sorted(lda)
    print("| point | changes from the configuration | VB V | batch LDA V | gap | VB topics "
          "| VB perplexity | LDA perplexity |")
    print("|---|---|---|---|---|---|---|---|")
    lda_v = [lda[s]["v"] for s in seeds]
    lda_p = _cell([lda[s]["perplexity"] for s in seeds], 0)
    for point in points:
        runs = [vb[point.name][s] for s in seeds]
        gap = [lda[s]["v"] - r["v"] for s, r in zip(seeds, runs, strict=True)]
        print(f"| {point.name} | {point.changes(VBSection())} | {_cell([r['v'] for r in runs])} "
              f"| {_cell(lda_v)} | {_cell(gap)} | {_cell([r['topics'] for r in runs], 1)} "
              f"| {_cell([r['perplexity'] for r in runs], 0)} | {lda_p} |")
    print()
    print("| seed | VB V (configured) | batch LDA V | gap | VB topics | VB perplexity "
          "| LDA perplexity |")
    print("|---|---|---|---|---|---|---|")
    for s in seeds:
        r, b = vb["configured"][s], lda[s]
        print(f"| {s} | {r['v']:.3f} | {b['v']:.3f} | {b['v'] - r['v']:.3f} "
              f"| {r['topics']:.0f} | {r['perplexity']:.0f} | {b['perplexity']:.0f} |")


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0,1,2", help="Simulator seeds, comma-separated.")
    parser.add_argument("--days", type=int, default=7)
    parser.add_argument("--grid", choices=("full", "quick"), default="full",
                        help="full: one choice at a time and combinations; quick: the paper's "
                             "values and the configured ones.")
    parser.add_argument("--model-seed", type=int, default=0,
                        help="The model seed of every fit (exp3's default: the configured one).")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--cache", type=Path, default=None,
                        help="Pickle of the encoded clips: read when present, else written.")
    args = parser.parse_args(argv)
    seeds = [int(s) for s in args.seeds.split(",")]
    began = time.perf_counter()
    config = Config()
    clips = encode_weeks(seeds, args.days, args.workers, args.cache)
    weeks = {s: build_week(s, clips[s], config) for s in seeds}
    points = grid(Config(), args.grid)
    lda, vb = measure(weeks, points, args.model_seed, args.workers)
    print(f"vb_study: Experiment 3 on the default simulated week ({args.days} days), simulator "
          f"seeds {args.seeds}, model seed {args.model_seed}; mean over the seeds (min-max); "
          "V = V-measure against the annotated labels; gap = batch LDA V - VB V; perplexity "
          f"held out ({HELD_OUT:.0%} of the clips) by document completion")
    print(f"clips per week: {', '.join(str(w.corpus.shape[0]) for w in weeks.values())}; "
          f"codewords: {', '.join(str(w.corpus.shape[1]) for w in weeks.values())} "
          f"(low-pass: {', '.join(str(w.filtered.shape[1]) for w in weeks.values())})")
    print()
    print_table(points, lda, vb)
    print(f"({time.perf_counter() - began:.0f} s)")


if __name__ == "__main__":
    main()
