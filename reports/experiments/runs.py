"""The runs of the experiments in the gold tables, and the cells every section shows."""

from __future__ import annotations

import datetime as dt
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from warehouse.lake import Warehouse

from .. import html
from ..context import lit, params_of, rows

METHODS = ("random", "kmeans", "lsa", "lda", "svm")
TITLES = {"random": "random", "kmeans": "k-means", "lsa": "LSA", "lda": "LDA", "svm": "SVM",
          "vb": "incremental VB"}
TABLE1_METRICS = ("n_classified", "v_measure", "homogeneity", "completeness", "mutual_info",
                  "nmi", "accuracy", "perplexity")
TABLE3_METRICS = ("n_classified", "v_measure", "mutual_info", "nmi", "accuracy", "perplexity")
METRIC_TITLES = {"n_classified": "# classified", "v_measure": "V-measure",
                 "homogeneity": "homogeneity", "completeness": "completeness",
                 "mutual_info": "mutual information", "nmi": "NMI", "accuracy": "accuracy",
                 "perplexity": "held-out perplexity"}
DIGITS = {"n_classified": 0, "perplexity": 1}
"""Decimals shown, where not 2."""
_SEED_SUFFIX = re.compile(r":seed\d+$")


@dataclass(frozen=True)
class PaperFigures:
    """The paper's published figures (Duckworth et al.), the Mobile Robot Dataset.

    Attributes
    ----------
    table1 : metric -> method -> (learned objects, manual objects)
    exp2a : method -> mean matched cosine similarity
    table2 : (group, value) -> (codebook size, LSA, LDA, SVM V-measure)
    table3 : method (lda, vb, svm) -> V-measure
    table1_cad120 : metric -> method -> value, the CAD-120 half of Table 1
    """

    table1: Mapping[str, Mapping[str, tuple[float, float]]] = field(default_factory=dict)
    exp2a: Mapping[str, float] = field(default_factory=dict)
    table2: Mapping[tuple[str, str], tuple[float, ...]] = field(default_factory=dict)
    table3: Mapping[str, float] = field(default_factory=dict)
    table1_cad120: Mapping[str, Mapping[str, float]] = field(default_factory=dict)


@dataclass(frozen=True)
class Run:
    run_id: str
    method: str
    date: dt.date
    params: dict[str, Any]
    topics: int
    vocabulary_size: int
    n_documents: int
    input_fingerprint: str
    code_version: str

    @property
    def group(self) -> str:
        """The run id without its ``:seed<s>`` suffix: the same for every seed of one run."""
        return _SEED_SUFFIX.sub("", self.run_id)


def find_runs(warehouse: Warehouse, experiment: str) -> list[Run]:
    """Every run of one experiment, latest date first, then the runs over the most model
    seeds (the most telling figures), then by run id."""
    found = rows(warehouse, f"""
        SELECT run_id, date, params, topics, vocabulary_size, n_documents, input_fingerprint,
               code_version
        FROM model_runs WHERE experiment = {lit(experiment)} ORDER BY date DESC, run_id""")
    runs = [Run(r["run_id"], r["run_id"].split(":")[1] if ":" in r["run_id"] else "",
                r["date"], params_of(r["params"]), r["topics"] or 0, r["vocabulary_size"] or 0,
                r["n_documents"] or 0, r["input_fingerprint"] or "", r["code_version"] or "")
            for r in found]
    return sorted(runs, key=lambda r: (-r.date.toordinal(), -len(r.params.get("seeds", [0])),
                                       r.run_id))


def latest_by(runs: list[Run], key) -> dict[Any, Run]:
    """The first run (latest date, smallest id) of each key."""
    out: dict[Any, Run] = {}
    for run in runs:
        out.setdefault(key(run), run)
    return out


def seed_groups(runs: list[Run], picked: Mapping[Any, Run]) -> dict[Any, list[Run]]:
    """Per key, every seed of the picked run: the runs of its date sharing its group."""
    return {key: [r for r in runs if r.date == run.date and r.group == run.group]
            for key, run in picked.items()}


def mean_sd(scores: dict[str, dict[str, Any]], runs: list[Run], metric: str
            ) -> tuple[float | None, float | None]:
    """A metric's mean over the seeds of a run and its sample sd (None for a single run)."""
    values = [scores.get(r.run_id, {}).get(metric) for r in runs]
    values = [v for v in values if v is not None and v == v]
    if not values:
        return None, None
    if len(runs) == 1:
        return values[0], None
    return float(np.mean(values)), float(np.std(values, ddof=1)) if len(values) > 1 else 0.0


def seed_cell(mean: float | None, sd: float | None, digits: int = 2) -> html.Cell:
    """``mean ± sd`` over several seeds, the value alone for one."""
    if sd is None or mean is None:
        return html.num(mean, digits)
    return html.Cell(f"{mean:.{digits}f} ± {sd:.{digits}f}", "num")


def seeds_note(groups: Mapping[Any, list[Run]], with_lsa: bool = True) -> str:
    """What a ``±`` means, where some figure is over several seeds."""
    n = max((len(g) for g in groups.values()), default=1)
    if n < 2:
        return ""
    lsa = "; LSA is deterministic and fitted once" if with_lsa else ""
    return html.para(f"Over {n} model seeds: each figure reads mean ± standard deviation{lsa}.",
                     "note")


def held_out_note(run: Run | None) -> str:
    """How the held-out perplexity of a run was measured, where it was."""
    held_out = float(run.params.get("held_out", 0)) if run is not None else 0.0
    if not held_out:
        return ""
    return html.para(f"Held-out perplexity: the model fitted again on {1 - held_out:.0%} of the "
                     f"clips, scored on the other {held_out:.0%} (a split seeded by the "
                     "configured seed) by document completion; lower is better.", "note")


def scores_of(warehouse: Warehouse, run_ids: list[str]) -> dict[str, dict[str, Any]]:
    """run id -> metric -> value, and ``run id -> '_detail:' + metric`` -> detail JSON."""
    if not run_ids:
        return {}
    wanted = ", ".join(lit(r) for r in sorted(set(run_ids)))
    out: dict[str, dict[str, Any]] = {}
    for r in rows(warehouse, f"SELECT run_id, metric, value, detail FROM evaluations "
                             f"WHERE run_id IN ({wanted}) ORDER BY run_id, metric, date"):
        out.setdefault(r["run_id"], {})[r["metric"]] = r["value"]
        out[r["run_id"]]["_detail:" + r["metric"]] = r["detail"]
    return out


def ours_paper(ours: float | None, paper: float | None, integer: bool = False,
               sd: float | None = None, digits: int = 2) -> list:
    """Our cell (``mean ± sd`` when ``sd`` is given) and the paper's."""
    if sd is None:
        mine = html.num(int(ours) if integer and ours is not None else ours, digits)
    else:
        mine = seed_cell(ours, sd, 0 if integer else digits)
    if paper is None:
        return [mine, html.Cell("", "num paper")]
    return [mine, html.Cell(f"{int(paper)}" if integer else f"{paper:.2f}", "num paper")]


def notes(runs) -> str:
    """The runs' own notes (a skipped method says why), one line each."""
    lines = [f"{TITLES.get(r.method, r.method)}: {r.params['note']}" for r in runs
             if r.params.get("note")]
    return "".join(html.para(line, "note") for line in lines)


