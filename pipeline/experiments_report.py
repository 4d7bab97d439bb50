"""The experiments' figures as text lines, ours beside the paper's (printed by the CLI)."""

from __future__ import annotations

import math

import numpy as np

from pipeline.config import Config
from pipeline.experiments import (
    METHODS,
    PAPER_EXP2A,
    PAPER_TABLE1,
    Exp1Result,
    Exp2aResult,
    Exp2bResult,
)
from pipeline.experiments_sensitivity import SENSITIVITY_METHODS, SensitivityResult

TITLES = {"random": "random", "kmeans": "k-means", "lsa": "LSA", "lda": "LDA", "svm": "SVM"}

PAPER_TABLE2 = {
    # (group, value) -> (codebook size, LSA, LDA, SVM), the Mobile Robot Dataset, manual objects
    ("default", "configured"): (3594, 0.65, 0.71, 0.73),
    ("calculus", "qdc"): (1917, 0.66, 0.66, 0.70),
    ("calculus", "tpcc"): (1083, 0.20, 0.23, 0.34),
    ("calculus", "qtc_b"): (75, 0.65, 0.12, 0.04),
    ("excluded", "- qdc"): (1094, 0.21, 0.17, 0.34),
    ("excluded", "- tpcc"): (1915, 0.66, 0.66, 0.70),
    ("excluded", "- qtc_b"): (3597, 0.62, 0.69, 0.72),
    ("qdc_delta", "[0.15, 0.5, 1]"): (3010, 0.53, 0.60, 0.69),
    ("qdc_delta", "[0.4, 0.5, 1]"): (3693, 0.67, 0.65, 0.69),
    ("qdc_delta", "[0.25, 0.35, 1]"): (2916, 0.60, 0.59, 0.74),
    ("qdc_delta", "[0.25, 0.75, 1]"): (3582, 0.65, 0.68, 0.72),
    ("qdc_delta", "[0.25, 0.5, 0.75]"): (3148, 0.62, 0.61, 0.73),
    ("qdc_delta", "[0.25, 0.5, 1.25]"): (3491, 0.66, 0.64, 0.73),
    ("eta_rho", "eta=3, rho=1"): (316, 0.61, 0.68, 0.76),
    ("eta_rho", "eta=5, rho=1"): (488, 0.61, 0.63, 0.76),
    ("eta_rho", "eta=3, rho=2"): (2701, 0.60, 0.65, 0.73),
    ("eta_rho", "eta=4, rho=3"): (6566, 0.69, 0.63, 0.69),
}


def _f(value: float | None, digits: int = 2) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    return f"{value:.{digits}f}"


def _scree(name: str, values: list[float], digits: int = 3) -> str:
    return f"  {name}: " + " ".join(f"{v:.{digits}g}" for v in values)


def exp1_lines(result: Exp1Result) -> list[str]:
    """Table 1, ours (the paper's in brackets: the same object source)."""
    column = 1 if result.objects == "manual" else 0
    lines = [f"experiment 1: {result.n_documents} clip documents, {result.n_labels} labels, "
             f"{result.objects} key objects; codebook {result.codebook:,} codewords, "
             f"{result.vocabulary:,} after the low-pass filter; stored under {result.date}",
             "  (the paper's Mobile Robot Dataset figures in brackets)",
             f"  {'metric':<14}" + "".join(f"{TITLES[m]:>16}" for m in METHODS)]
    metrics = ("n_classified", "v_measure", "homogeneity", "completeness", "mutual_info",
               "nmi", "accuracy")
    for metric in metrics:
        cells = []
        for method in METHODS:
            r = result.results[method]
            if metric == "accuracy":
                ours = r.accuracy
                if method == "random":
                    ours = None
            else:
                ours = getattr(r.scores, metric) if r.scores is not None else None
            paper = PAPER_TABLE1.get(metric, {}).get(method)
            text = (str(int(ours)) if metric == "n_classified" and ours is not None
                    else _f(ours) if ours is not None else "-")
            if paper is not None:
                p = paper[column]
                text += f" ({p})" if metric == "n_classified" else f" ({p:.2f})"
            cells.append(f"{text:>16}")
        lines.append(f"  {metric:<14}" + "".join(cells))
    lsa, km, lda = result.results["lsa"], result.results["kmeans"], result.results["lda"]
    lines.append(f"topics: LDA K = {lda.topics} (the number of labels); LSA rank {lsa.topics} "
                 f"({lsa.params['elbow']}); k-means k = {km.topics} ({km.params['elbow']})")
    lines.append("scree data:")
    if lsa.scree:
        lines.append(_scree("LSA singular values", lsa.scree["singular_values"]))
        lines.append(_scree("LSA ||C - C_r||^2, r = 1..", lsa.scree["approximation_error"]))
    v = {m: result.results[m].scores.v_measure if result.results[m].scores else float("nan")
         for m in METHODS}
    order = (v["random"] < v["kmeans"] < min(v["lsa"], v["lda"])
             and max(v["lsa"], v["lda"]) <= v["svm"])
    lines.append("ordering random < k-means < LSA, LDA <= SVM (V-measure): "
                 + ("holds" if order else "does not hold"))
    lines.append("runs: " + ", ".join(result.run_ids[m] for m in METHODS))
    return lines


def exp2a_lines(result: Exp2aResult) -> list[str]:
    lines = [f"experiment 2A: clip corpus {result.shapes['clip'][0]} x "
             f"{result.shapes['clip'][1]}, concat corpus {result.shapes['concat'][0]} x "
             f"{result.shapes['concat'][1]} ({result.shared_codewords:,} codewords in both; topics "
             f"compared over the union, a missing codeword weighs 0); {result.n_topics} LDA "
             f"topics; stored under {result.date}"]
    for method in ("lda", "lsa"):
        match = result.matches[method]
        lines.append(f"  {method.upper()}: mean matched cosine similarity "
                     f"{match.mean_similarity:.2f} (paper {PAPER_EXP2A[method]:.2f}) over "
                     f"{len(match.pairs)} pairs")
        lines.append("    matched: " + " ".join(f"{i}-{j}:{s:.2f}" for (i, j), s in
                                               zip(match.pairs.tolist(),
                                                   match.similarities.tolist(), strict=True)))
    lines.append("runs: " + ", ".join(f"{m} {n} {rid}" for m, ids in result.run_ids.items()
                                      for n, rid in ids.items()))
    return lines


def exp2b_lines(result: Exp2bResult) -> list[str]:
    lines = [f"experiment 2B: {result.n_documents} whole observations ({result.n_unlabelled} "
             f"with no annotated activity), {result.n_topics} LDA topics; stored under "
             f"{result.date}"]
    for c in result.filters:
        scores = c.scores
        lines.append(f"low-pass filter {c.low_pass}: term-frequency matrix {c.shape[0]} x "
                     f"{c.shape[1]}; single-label observations: V-measure "
                     f"{_f(scores.v_measure if scores else None)}, "
                     f"{scores.n_classified if scores else 0} classified; run {c.run_id}")
        lines.append("  consistency (sum of proportions > 0.5 of the observations holding "
                     "each label), topics 0..")
        width = max(len(label) for label in c.labels)
        for i, label in enumerate(c.labels):
            row = c.matrix[i]
            best = int(np.argmax(row)) if row.sum() else -1
            share = row.max() / row.sum() if row.sum() else 0.0
            cells = " ".join(f"{x:5.1f}" for x in row)
            lines.append(f"  {label:<{width}} ({c.label_documents[i]:>3}) {cells}   "
                         f"best {best} ({share:.0%})")
    return lines


def sensitivity_lines(result: SensitivityResult, config: Config) -> list[str]:
    lines = [f"sensitivity ({result.grid} grid): {result.n_documents} clip documents, "
             f"{result.n_labels} labels; V-measure, the paper's in brackets; stored under "
             f"{result.date}",
             f"  {'parameter':<18}{'value':<20}{'codebook':>24}"
             + "".join(f"{TITLES[m]:>14}" for m in SENSITIVITY_METHODS)]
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
            r = row.results.get(method)
            text = _f(r.scores.v_measure if r and r.scores else None)
            if paper:
                text += f" ({paper[k + 1]:.2f})"
            cells.append(f"{text:>14}")
        lines.append(f"  {v.group:<18}{v.value:<20}{size:>24}" + "".join(cells))
    lines.append("  codebook: after the low-pass filter / before it")
    if result.best_quantisation is not None:
        lines.append(f"best QTC quantisation (mean V-measure of LSA, LDA, SVM): "
                     f"{result.best_quantisation:g} m (configured "
                     f"{config.qsr.qtc_quantisation_m:g} m)")
    return lines
