"""The experiments' figures as text lines, ours beside the paper's (printed by the CLI).

Under several model seeds a figure reads ``mean ± sd`` (:mod:`.summary`: the sample standard
deviation over the seeds), the paper's in brackets after it; under one seed, the value alone.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from pipeline.config import TRACKED, Config
from pipeline.experiments.core import METHODS
from pipeline.experiments.exp1 import Exp1Result
from pipeline.experiments.exp2 import Exp2aResult, Exp2bResult
from pipeline.experiments.joints import JointsResult
from pipeline.experiments.paper import (
    PAPER_CAD120_CODEBOOK,
    PAPER_EXP2A,
    PAPER_TABLE1,
    PAPER_TABLE1_CAD120,
    PAPER_TABLE2,
    PAPER_TABLE3,
)
from pipeline.experiments.sensitivity import SENSITIVITY_METHODS, SensitivityResult
from pipeline.experiments.summary import Spread, metric_values, seeds_line

if TYPE_CHECKING:  # exp3 imports torch, which the other experiments do not need
    from pipeline.experiments.exp3 import Exp3Result
    from pipeline.experiments.vb_study import VBStudyResult

TITLES = {"random": "random", "kmeans": "k-means", "lsa": "LSA", "lda": "LDA", "svm": "SVM"}


def _held_out_line(held_out: float, what: str) -> str:
    return (f"  held-out perplexity ({what}; lower is better): refitted on {1 - held_out:.0%} "
            f"of the clips, scored on the other {held_out:.0%} by document completion; the "
            "split is seeded by the configured seed")


def _scree(name: str, values: list[float], digits: int = 3) -> str:
    return f"  {name}: " + " ".join(f"{v:.{digits}g}" for v in values)


def _with_seeds(lines: list[str], seeds: tuple[int, ...], with_lsa: bool = True) -> list[str]:
    note = seeds_line(seeds, with_lsa)
    return [lines[0], note, *lines[1:]] if note else lines


def exp1_lines(result: Exp1Result) -> list[str]:
    """Table 1, ours (the paper's in brackets: the same object source; under the named
    configuration ``cad120``, or with only tracked objects, the paper's CAD-120 row)."""
    column = 1 if result.objects == "manual" else 0
    # Only CAD-120 has moving objects and no static ones: the Mobile Robot row would mislead.
    cad120 = result.config_name == "cad120" or result.objects == TRACKED
    many = len(result.seeds) > 1
    width = 20 if many else 16
    where = (f"configuration {result.config_name}, " if result.config_name else "")
    paper_note = ("  (the paper's CAD-120 figures in brackets; its codebook: "
                  f"{PAPER_CAD120_CODEBOOK[0]:,} codewords, {PAPER_CAD120_CODEBOOK[1]:,} after "
                  "the low-pass filter, 124 clips, 10 activities)" if cad120 else
                  "  (the paper's Mobile Robot Dataset figures in brackets)")
    lines = [f"experiment 1: {result.n_documents} clip documents, {result.n_labels} labels, "
             f"{where}{result.objects} key objects; codebook {result.codebook:,} codewords, "
             f"{result.vocabulary:,} after the low-pass filter; stored under {result.date}",
             paper_note,
             _held_out_line(result.held_out, "LDA"),
             f"  {'metric':<14}" + "".join(f"{TITLES[m]:>{width}}" for m in METHODS)]
    metrics = ("n_classified", "v_measure", "homogeneity", "completeness", "mutual_info",
               "nmi", "accuracy", "perplexity")
    for metric in metrics:
        cells = []
        for method in METHODS:
            values = metric_values(result.results[method], metric)
            if (metric == "accuracy" and method == "random") or not values.n:
                text = "-"
            elif metric == "perplexity":
                text = values.text(digits=1)
            else:
                text = values.text(digits=0 if metric == "n_classified" else 2)
            if cad120:
                p = PAPER_TABLE1_CAD120.get(metric, {}).get(method)
            else:
                paper = PAPER_TABLE1.get(metric, {}).get(method)
                p = None if paper is None else paper[column]
            if p is not None:
                text += f" ({p})" if metric == "n_classified" else f" ({p:.2f})"
            cells.append(f"{text:>{width}}")
        lines.append(f"  {metric:<14}" + "".join(cells))
    lsa, km = result.results["lsa"][0], result.results["kmeans"][0]
    lda = result.results["lda"][0]
    lines.append(f"topics: LDA K = {lda.topics} (the number of labels); LSA rank {lsa.topics} "
                 f"({lsa.params['elbow']}); k-means k = {km.topics} ({km.params['elbow']})")
    lines.append("scree data:")
    if lsa.scree:
        lines.append(_scree("LSA singular values", lsa.scree["singular_values"]))
        lines.append(_scree("LSA ||C - C_r||^2, r = 1..", lsa.scree["approximation_error"]))
    v = {m: metric_values(result.results[m], "v_measure").mean for m in METHODS}
    order = (v["random"] < v["kmeans"] < min(v["lsa"], v["lda"])
             and max(v["lsa"], v["lda"]) <= v["svm"])
    what = "mean V-measure" if len(result.seeds) > 1 else "V-measure"
    lines.append(f"ordering random < k-means < LSA, LDA <= SVM ({what}): "
                 + ("holds" if order else "does not hold"))
    lines.append("runs: " + ", ".join(r for m in METHODS for r in result.run_ids[m]))
    return _with_seeds(lines, result.seeds)


def exp2a_lines(result: Exp2aResult) -> list[str]:
    """Experiment 2A: mean matched cosine similarity per method, the paper's beside it."""
    built = ("each observation's clip bags summed, the clips' own encoding" if
             result.concat == "summed" else "the joined frames encoded as one sequence")
    lines = [f"experiment 2A: clip corpus {result.shapes['clip'][0]} x "
             f"{result.shapes['clip'][1]}, concat corpus {result.shapes['concat'][0]} x "
             f"{result.shapes['concat'][1]} ({result.shared_codewords:,} codewords in both; topics "
             f"compared over the union, a missing codeword weighs 0); {result.n_topics} LDA "
             f"topics; stored under {result.date}",
             f"  concat documents: {built} (--concat {result.concat})"]
    for method in ("lda", "lsa"):
        matches = result.matches[method]
        mean = Spread.of(m.mean_similarity for m in matches)
        first = matches[0]
        lines.append(f"  {method.upper()}: mean matched cosine similarity {mean.text()} "
                     f"(paper {PAPER_EXP2A[method]:.2f}) over {len(first.pairs)} pairs")
        seed = f" (seed {result.seeds[0]})" if len(matches) > 1 else ""
        lines.append(f"    matched{seed}: " + " ".join(
            f"{i}-{j}:{s:.2f}" for (i, j), s in zip(first.pairs.tolist(),
                                                    first.similarities.tolist(), strict=True)))
    lines.append("runs: " + ", ".join(f"{m} {n} {rid}" for m, ids in result.run_ids.items()
                                      for n, rids in ids.items() for rid in rids))
    return _with_seeds(lines, result.seeds)


def exp2b_lines(result: Exp2bResult) -> list[str]:
    """Experiment 2B: per low-pass filter, the single-label scores and the consistency matrix."""
    lines = [f"experiment 2B: {result.n_documents} whole observations ({result.n_unlabelled} "
             f"with no annotated activity), {result.n_topics} LDA topics; stored under "
             f"{result.date}"]
    for c in result.filters:
        v = Spread.of(s.v_measure if s else None for s in c.scores)
        classified = Spread.of(s.n_classified if s else 0 for s in c.scores)
        seed = f" (seed {result.seeds[0]})" if len(c.scores) > 1 else ""
        lines.append(f"low-pass filter {c.low_pass}: term-frequency matrix {c.shape[0]} x "
                     f"{c.shape[1]}; single-label observations: V-measure {v.text()}, "
                     f"{classified.text(digits=0)} classified; runs {', '.join(c.run_ids)}")
        lines.append("  consistency (sum of proportions > 0.5 of the observations holding "
                     f"each label), topics 0..{seed}")
        width = max(len(label) for label in c.labels)
        for i, label in enumerate(c.labels):
            row = c.matrix[i]
            best = int(np.argmax(row)) if row.sum() else -1
            share = row.max() / row.sum() if row.sum() else 0.0
            cells = " ".join(f"{x:5.1f}" for x in row)
            lines.append(f"  {label:<{width}} ({c.label_documents[i]:>3}) {cells}   "
                         f"best {best} ({share:.0%})")
    return _with_seeds(lines, result.seeds, with_lsa=False)


def sensitivity_lines(result: SensitivityResult, config: Config) -> list[str]:
    """Table 2: V-measure of each grid point, the paper's in brackets."""
    width = 20 if len(result.seeds) > 1 else 14
    lines = [f"sensitivity ({result.grid} grid): {result.n_documents} clip documents, "
             f"{result.n_labels} labels; V-measure, the paper's in brackets; stored under "
             f"{result.date}",
             f"  {'parameter':<18}{'value':<20}{'codebook':>24}"
             + "".join(f"{TITLES[m]:>{width}}" for m in SENSITIVITY_METHODS)]
    for row in result.rows:
        v = row.variant
        paper = PAPER_TABLE2.get((v.group, v.value))
        if v.qsr is None:
            lines.append(f"  {v.group:<18}{v.value:<20}{'n/a':>24}   {v.note}")
            continue
        size = f"{row.vocabulary:,}/{row.codebook:,}"
        if paper:
            size += f" ({paper[0]})"
        cells = []
        for k, method in enumerate(SENSITIVITY_METHODS):
            text = metric_values(row.results.get(method, ()), "v_measure").text()
            if paper:
                text += f" ({paper[k + 1]:.2f})"
            cells.append(f"{text:>{width}}")
        lines.append(f"  {v.group:<18}{v.value:<20}{size:>24}" + "".join(cells))
    lines.append("  codebook: after the low-pass filter / before it")
    if result.best_quantisation is not None:
        lines.append(f"best QTC quantisation (mean V-measure of LSA, LDA, SVM): "
                     f"{result.best_quantisation:g} m (configured "
                     f"{config.qsr.qtc_quantisation_m:g} m)")
    return _with_seeds(lines, result.seeds)


def exp3_lines(result: Exp3Result) -> list[str]:
    """Table 3, side by side with the paper's V-measures."""
    many = len(result.seeds) > 1
    w = 13 if many else 6
    vb = result.results["vb"]
    history = ", ".join(f"{r.learned.get('topics_per_day')}"
                        + (f" (seed {r.seed})" if many else "") for r in vb)
    lines = [f"Experiment 3: {result.n_documents} clip documents over {len(result.days)} days; "
             f"topics per day {history}; final vocabulary {result.vocabulary:,}",
             _held_out_line(result.held_out, "standard LDA and incremental VB, over the "
                            "low-pass vocabulary"),
             f"{'method':<18} {'# classified':>{max(w, 12)}} {'V-measure':>{max(w, 10)}} "
             f"{'paper':>6} {'MI':>{w}} {'NMI':>{w}} {'perplexity':>{max(w, 10) + 4}}"]
    titles = {"lda": "standard LDA", "vb": "incremental VB", "svm": "SVM (supervised)"}
    for key in ("lda", "vb", "svm"):
        results = result.results[key]
        if not metric_values(results, "v_measure").n:
            continue

        def cell(metric: str, width: int, digits: int = 2, results=results) -> str:
            values = metric_values(results, metric)
            return f"{values.text(digits) if values.n else '-':>{width}}"

        lines.append(f"{titles[key]:<18} {cell('n_classified', max(w, 12), 0)} "
                     f"{cell('v_measure', max(w, 10))} {PAPER_TABLE3[key]:>6.2f} "
                     f"{cell('mutual_info', w)} {cell('nmi', w)} "
                     f"{cell('perplexity', max(w, 10) + 4, 1)}")
    accuracy = metric_values(result.results["svm"], "accuracy")
    if accuracy.n and not math.isnan(accuracy.mean):
        lines.append(f"SVM accuracy {accuracy.text()} (5-fold cross-validation)")
    return _with_seeds(lines, result.seeds, with_lsa=False)


def vb_study_lines(result: VBStudyResult) -> list[str]:
    """The VB study: per grid point, VB's V-measure, its gap to batch LDA, its topics at the
    end and its held-out perplexity."""
    lda_v = metric_values(result.lda, "v_measure")
    lda_p = metric_values(result.lda, "perplexity")
    lines = [f"VB study ({result.grid} grid): Experiment 3's incremental VB on "
             f"{result.n_documents} clip documents under {len(result.points)} settings; stored "
             f"under {result.date}",
             f"  batch LDA (the reference): V-measure {lda_v.text()}, held-out perplexity "
             f"{lda_p.text(1)} (paper: VB {PAPER_TABLE3['vb']:.2f}, LDA "
             f"{PAPER_TABLE3['lda']:.2f})",
             "  gap = batch LDA's V-measure - VB's, per seed, then averaged; lower perplexity "
             "is better",
             f"  {'point':<32} {'VB V-measure':>14} {'gap':>14} {'topics':>10} "
             f"{'perplexity':>16}  changes from the configuration"]
    for point in result.points:
        runs = result.vb[point.name]
        gap = Spread.of([lda.scores.v_measure - vb.scores.v_measure
                         if lda.scores is not None and vb.scores is not None else None
                         for lda, vb in zip(result.lda, runs, strict=True)])
        topics = Spread.of([r.topics for r in runs])
        lines.append(f"  {point.name:<32} {metric_values(runs, 'v_measure').text():>14} "
                     f"{gap.text():>14} {topics.text(1):>10} "
                     f"{metric_values(runs, 'perplexity').text(1):>16}  "
                     f"{point.changes(result.configured)}")
    return _with_seeds(lines, result.seeds, with_lsa=False)


def joints_lines(result: JointsResult) -> list[str]:
    """Table 1 on the tracker's joints beside Table 1 on the refined joints."""
    tracker, refined = result.results["tracker"], result.results["refined"]
    width = 15 if len(tracker.seeds) < 2 else 31  # a cell holds two values (and their ±)
    lines = [f"experiment 1 on the tracker's joints and on the refined joints: "
             f"{tracker.n_documents} clip documents, {tracker.n_labels} labels, "
             f"{tracker.objects} key objects; codebook {tracker.codebook:,} / {refined.codebook:,}"
             f" codewords, {tracker.vocabulary:,} / {refined.vocabulary:,} after the low-pass "
             f"filter; stored under {tracker.date}",
             f"  the {result.encoded_in_memory} joints' clips encoded in memory; cells: tracker"
             " | refined",
             f"  {'metric':<14}" + "".join(f"{TITLES[m]:>{width}}" for m in METHODS)]
    for metric in ("v_measure", "homogeneity", "completeness", "nmi", "accuracy"):
        cells = []
        for method in METHODS:
            if metric == "accuracy" and method == "random":
                cells.append(f"{'-':>{width}}")
                continue
            pair = [metric_values(r.results[method], metric) for r in (tracker, refined)]
            text = " | ".join(v.text(digits=2) if v.n else "-" for v in pair)
            cells.append(f"{text:>{width}}")
        lines.append(f"  {metric:<14}" + "".join(cells))
    if result.pixel_errors is not None:
        lines += ["mean 2D error against the true joints, pixels (failing: snapped hands, and "
                  "the left and right joints of frames the tracker mirrored):",
                  f"  {'joints':<16}{'count':>9}{'tracker':>9}{'refined':>9}{'reduction':>11}"]
        for group, errors in result.pixel_errors.items():
            lines.append(f"  {group:<16}{errors.joints:>9,}{errors.tracker_px:>9.1f}"
                         f"{errors.model_px:>9.1f}{errors.reduction:>11.0%}")
    return _with_seeds(lines, tracker.seeds)
