"""The paper's published figures (Duckworth et al.): the Mobile Robot Dataset, and CAD-120's
row of Table 1.

Kept apart from the experiments, so that the report and the CLI's text lines read them without
importing what the experiments need (torch, for Experiment 3).
"""

from __future__ import annotations

PAPER_TABLE1 = {
    # metric -> method -> (learned objects, manual objects); None where the paper has none.
    "n_classified": {"random": (493, 493), "kmeans": (493, 493), "lsa": (493, 493),
                     "lda": (487, 487), "svm": (493, 493)},
    "v_measure": {"random": (0.05, 0.05), "kmeans": (0.30, 0.41), "lsa": (0.68, 0.65),
                  "lda": (0.63, 0.71), "svm": (0.71, 0.73)},
    "mutual_info": {"random": (0.12, 0.12), "kmeans": (0.31, 0.80), "lsa": (1.46, 1.42),
                    "lda": (1.40, 1.51), "svm": (1.59, 1.63)},
    "nmi": {"random": (0.05, 0.05), "kmeans": (0.54, 0.41), "lsa": (0.68, 0.64),
            "lda": (0.63, 0.71), "svm": (0.71, 0.73)},
    "accuracy": {"random": (0.12, 0.12), "svm": (0.78, 0.80)},
}
"""The Mobile Robot Dataset half of the paper's Table 1."""

PAPER_TABLE1_CAD120 = {
    # metric -> method -> value; the paper gives no "# classified" for CAD-120 (its footnote:
    # the 0.3 threshold applies to the Mobile Robot Dataset only).
    "v_measure": {"random": 0.18, "kmeans": 0.63, "lsa": 0.76, "lda": 0.74, "svm": 0.84},
    "mutual_info": {"random": 0.41, "kmeans": 1.33, "lsa": 1.72, "lda": 1.66, "svm": 1.93},
    "nmi": {"random": 0.18, "kmeans": 0.63, "lsa": 0.76, "lda": 0.75, "svm": 0.84},
    "accuracy": {"random": 0.10, "svm": 0.81},
}
"""The CAD-120 half of the paper's Table 1 (124 clips, 10 activities)."""

PAPER_CAD120_CODEBOOK = (5520, 958)
"""CAD-120's codebook in the paper: codewords, and those left after the low-pass filter."""

PAPER_EXP2A = {"lda": 0.90, "lsa": 0.56}
"""Experiment 2A: the mean matched cosine similarity of clip and concat topics."""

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
"""Table 2: (group, value) -> (codebook size, LSA, LDA, SVM V-measure), manual objects."""

PAPER_TABLE3 = {"lda": 0.71, "vb": 0.66, "svm": 0.73}
"""Table 3: V-measure of standard LDA, incremental VB and the SVM."""
