"""The experiments report: the paper's Tables 1 to 3 and its figures beside ours.

Runs are found in ``model_runs`` by their experiment (``exp1``, ``exp2a``, ``exp2b``,
``sensitivity``, ``exp3``), their scores in ``evaluations``, their scree data and parameters in
``model_runs.params``, their topics in ``topic_words`` and ``document_topics``. Where an
experiment has several runs of a method, the one in the latest date partition is shown (ties:
the run over the most model seeds, then the smallest run id). A run over several model seeds
wrote one run per seed, ``...:seed<s>``: the seeds of the run shown are gathered and each
figure reads ``mean ± sd`` (the sample standard deviation over the seeds); figures drawn from
one run's topics (confusion matrices, similarity and consistency matrices, topic words) show
its first seed. An experiment that has not run says how to run it. The paper's figures arrive
as :class:`PaperFigures` (the pipeline owns them).
"""

from __future__ import annotations

import datetime as dt
import json
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from warehouse.lake import Warehouse

from . import figures, html
from .context import ReportSettings, lit, params_of, provenance_section, rows
from .words import codeword_sentence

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
TOPIC_WORDS_SHOWN = 3
GROUP_ORDER = ("default", "calculus", "excluded", "qdc_delta", "eta_rho", "qtc_quantisation")
SECTIONS = (
    ("table1", "Table 1: Experiment 1, clustering the annotated clips"),
    ("confusion", "Confusion matrices"),
    ("scree", "Scree plots"),
    ("exp2a", "Experiment 2A: clip topics against concatenated topics"),
    ("exp2b", "Experiment 2B: topics of whole observations against labels"),
    ("table2", "Table 2: sensitivity of the encoding"),
    ("table3", "Table 3: Experiment 3, incremental against batch learning"),
    ("topics", "Topic-word summaries"),
    ("provenance", "Provenance"),
)
"""(anchor, heading) of each section, in page order."""


@dataclass(frozen=True)
class PaperFigures:
    """The paper's published figures (Duckworth et al.), the Mobile Robot Dataset.

    Attributes
    ----------
    table1 : metric -> method -> (learned objects, manual objects)
    exp2a : method -> mean matched cosine similarity
    table2 : (group, value) -> (codebook size, LSA, LDA, SVM V-measure)
    table3 : method (lda, vb, svm) -> V-measure
    """

    table1: Mapping[str, Mapping[str, tuple[float, float]]] = field(default_factory=dict)
    exp2a: Mapping[str, float] = field(default_factory=dict)
    table2: Mapping[tuple[str, str], tuple[float, ...]] = field(default_factory=dict)
    table3: Mapping[str, float] = field(default_factory=dict)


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


def _runs(warehouse: Warehouse, experiment: str) -> list[Run]:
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


def _latest_by(runs: list[Run], key) -> dict[Any, Run]:
    """The first run (latest date, smallest id) of each key."""
    out: dict[Any, Run] = {}
    for run in runs:
        out.setdefault(key(run), run)
    return out


def _seed_groups(runs: list[Run], picked: Mapping[Any, Run]) -> dict[Any, list[Run]]:
    """Per key, every seed of the picked run: the runs of its date sharing its group."""
    return {key: [r for r in runs if r.date == run.date and r.group == run.group]
            for key, run in picked.items()}


def _mean_sd(scores: dict[str, dict[str, Any]], runs: list[Run], metric: str
             ) -> tuple[float | None, float | None]:
    """A metric's mean over the seeds of a run and its sample sd (None for a single run)."""
    values = [scores.get(r.run_id, {}).get(metric) for r in runs]
    values = [v for v in values if v is not None and v == v]
    if not values:
        return None, None
    if len(runs) == 1:
        return values[0], None
    return float(np.mean(values)), float(np.std(values, ddof=1)) if len(values) > 1 else 0.0


def _seed_cell(mean: float | None, sd: float | None, digits: int = 2) -> html.Cell:
    """``mean ± sd`` over several seeds, the value alone for one."""
    if sd is None or mean is None:
        return html.num(mean, digits)
    return html.Cell(f"{mean:.{digits}f} ± {sd:.{digits}f}", "num")


def _seeds_note(groups: Mapping[Any, list[Run]], with_lsa: bool = True) -> str:
    """What a ``±`` means, where some figure is over several seeds."""
    n = max((len(g) for g in groups.values()), default=1)
    if n < 2:
        return ""
    lsa = "; LSA is deterministic and fitted once" if with_lsa else ""
    return html.para(f"Over {n} model seeds: each figure reads mean ± standard deviation{lsa}.",
                     "note")


def _held_out_note(run: Run | None) -> str:
    """How the held-out perplexity of a run was measured, where it was."""
    held_out = float(run.params.get("held_out", 0)) if run is not None else 0.0
    if not held_out:
        return ""
    return html.para(f"Held-out perplexity: the model fitted again on {1 - held_out:.0%} of the "
                     f"clips, scored on the other {held_out:.0%} (a split seeded by the "
                     "configured seed) by document completion; lower is better.", "note")


def _scores(warehouse: Warehouse, run_ids: list[str]) -> dict[str, dict[str, Any]]:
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


def _ours_paper(ours: float | None, paper: float | None, integer: bool = False,
                sd: float | None = None, digits: int = 2) -> list:
    """Our cell (``mean ± sd`` when ``sd`` is given) and the paper's."""
    if sd is None:
        mine = html.num(int(ours) if integer and ours is not None else ours, digits)
    else:
        mine = _seed_cell(ours, sd, 0 if integer else digits)
    if paper is None:
        return [mine, html.Cell("", "num paper")]
    return [mine, html.Cell(f"{int(paper)}" if integer else f"{paper:.2f}", "num paper")]


def _notes(runs) -> str:
    """The runs' own notes (a skipped method says why), one line each."""
    lines = [f"{TITLES.get(r.method, r.method)}: {r.params['note']}" for r in runs
             if r.params.get("note")]
    return "".join(html.para(line, "note") for line in lines)


# -- Experiment 1 ----------------------------------------------------------------------------


def _exp1_sets(warehouse: Warehouse
               ) -> tuple[dict[str, dict[str, Run]], dict[str, dict[str, list[Run]]]]:
    """objects source -> method -> run, for the latest date of each source; and the same with
    every seed of each run."""
    by_source: dict[str, list[Run]] = {}
    for run in _runs(warehouse, "exp1"):
        by_source.setdefault(str(run.params.get("objects", "configured")), []).append(run)
    out, groups = {}, {}
    for source, runs in sorted(by_source.items()):
        latest = [r for r in runs if r.date == runs[0].date]
        out[source] = _latest_by(latest, lambda r: r.method)
        groups[source] = _seed_groups(latest, out[source])
    return out, groups


def _table1(warehouse: Warehouse, sets: dict[str, dict[str, Run]],
            groups: dict[str, dict[str, list[Run]]], paper: PaperFigures) -> str:
    if not sets:
        return html.not_run("Experiment 1", "awh experiment exp1")
    parts = []
    for source, by_method in sets.items():
        column = 1 if source == "manual" else 0
        methods = [m for m in METHODS if m in by_method]
        seeds = groups[source]
        scores = _scores(warehouse, [r.run_id for g in seeds.values() for r in g])
        any_run = next(iter(by_method.values()))
        parts.append(f"<h3>{html.esc(source)} key objects</h3>")
        parts.append(html.para(
            f"{any_run.n_documents:,} clip documents, vocabulary {any_run.vocabulary_size:,} "
            f"codewords after the low-pass filter; runs of {any_run.date}. Each cell: ours, "
            "then the paper's (grey)."))
        parts.append(_held_out_note(by_method.get("lda")))
        parts.append(_seeds_note(seeds))
        headers = ["metric"] + [h for m in methods for h in (TITLES[m], "paper")]
        table_rows = []
        for metric in TABLE1_METRICS:
            line: list[Any] = [METRIC_TITLES[metric]]
            for m in methods:
                mean, sd = _mean_sd(scores, seeds[m], metric)
                p = paper.table1.get(metric, {}).get(m)
                line += _ours_paper(mean, p[column] if p else None,
                                    integer=metric == "n_classified", sd=sd,
                                    digits=DIGITS.get(metric, 2))
            table_rows.append(line)
        parts.append(html.table(headers, table_rows, wide=True))
        parts.append(_notes(by_method[m] for m in methods))
        ours = [_mean_sd(scores, seeds[m], "v_measure")[0] for m in methods]
        theirs = [(paper.table1.get("v_measure", {}).get(m) or (np.nan, np.nan))[column]
                  for m in methods]
        png = figures.paired_bars([TITLES[m] for m in methods],
                                  [np.nan if v is None else v for v in ours], theirs,
                                  "V-measure")
        parts.append(html.figure(png, "bars of V-measure, ours beside the paper's",
                                 f"V-measure by method, {source} key objects: ours (blue), "
                                 "the paper's (grey)."))
    return "\n".join(parts)


def _dominant(warehouse: Warehouse, run_id: str) -> list[dict[str, Any]]:
    """Per document of a run: its label and its dominant topic (ties: the smallest id)."""
    return rows(warehouse, f"""
        WITH dt AS (SELECT doc_id, topic_id, proportion FROM document_topics
                    WHERE run_id = {lit(run_id)}),
             top AS (SELECT doc_id, max(proportion) AS p FROM dt GROUP BY doc_id),
             dom AS (SELECT dt.doc_id, min(dt.topic_id) AS topic_id
                     FROM dt JOIN top ON dt.doc_id = top.doc_id AND dt.proportion = top.p
                     GROUP BY dt.doc_id)
        SELECT d.label, dom.topic_id, count(*) AS n
        FROM dom JOIN documents d ON d.doc_id = dom.doc_id
        WHERE d.label IS NOT NULL GROUP BY ALL ORDER BY d.label, dom.topic_id""")


def _confusion(warehouse: Warehouse, run: Run) -> tuple[list[str], list[int], np.ndarray]:
    found = _dominant(warehouse, run.run_id)
    labels = sorted({r["label"] for r in found})
    topics = list(range(run.topics)) if run.topics else sorted({r["topic_id"] for r in found})
    topics = sorted(set(topics) | {r["topic_id"] for r in found})
    counts = np.zeros((len(labels), len(topics)))
    for r in found:
        counts[labels.index(r["label"]), topics.index(r["topic_id"])] += r["n"]
    return labels, topics, counts


def _confusion_section(warehouse: Warehouse, sets: dict[str, dict[str, Run]]) -> str:
    if not sets:
        return html.not_run("Experiment 1", "awh experiment exp1")
    parts = [html.para("Each clip's dominant topic (cluster, or predicted label for the SVM) "
                       "against its annotated label. Normalised by label, a row shows where "
                       "one activity's clips went; normalised by topic, a column shows what "
                       "one topic holds.")]
    for source, by_method in sets.items():
        for m in ("kmeans", "lsa", "lda", "svm"):
            run = by_method.get(m)
            if run is None:
                continue
            labels, topics, counts = _confusion(warehouse, run)
            if not labels:
                continue
            columns = ([str(x) for x in run.params.get("labels", [])] if m == "svm"
                       else [f"topic {t}" for t in topics])
            if len(columns) != len(topics):
                columns = [f"topic {t}" for t in topics]
            with np.errstate(invalid="ignore", divide="ignore"):
                by_label = np.nan_to_num(counts / counts.sum(axis=1, keepdims=True))
                by_topic = np.nan_to_num(counts / counts.sum(axis=0, keepdims=True))
            parts.append(f"<h3>{TITLES[m]}, {html.esc(source)} key objects</h3>")
            what = "predicted label" if m == "svm" else "dominant topic"
            shown = []
            for title, values in (("normalised by label (rows sum to 1)", by_label),
                                  ("normalised by topic (columns sum to 1)", by_topic)):
                png = figures.matrix(values, labels, columns, f"{TITLES[m]}: {title}", what,
                                     "annotated label")
                shown.append(html.figure(png, f"confusion matrix of {TITLES[m]}, {title}",
                                         f"{TITLES[m]} ({run.run_id}), {title}."))
            parts.append(html.pair(*shown))
    return "\n".join(parts)


def _scree_section(sets: dict[str, dict[str, Run]]) -> str:
    if not sets:
        return html.not_run("Experiment 1", "awh experiment exp1")
    parts = []
    for source, by_method in sets.items():
        shown: list[str] = []
        lsa, km = by_method.get("lsa"), by_method.get("kmeans")
        if lsa is not None and lsa.params.get("scree", {}).get("singular_values"):
            s = lsa.params["scree"]
            values = s["singular_values"]
            png = figures.scree(range(1, len(values) + 1), values, lsa.topics,
                                f"LSA singular values ({source} objects)", "component",
                                "singular value")
            shown.append(html.figure(png, "LSA scree plot with its elbow",
                                     f"LSA: the elbow picks rank {lsa.topics} "
                                     f"({lsa.params.get('elbow', 'fixed')}); k-means "
                                     f"takes k = {km.topics if km else lsa.topics}."))
            if s.get("approximation_error"):
                err = s["approximation_error"]
                png = figures.scree(range(1, len(err) + 1), err, lsa.topics,
                                    "LSA approximation error ||C - C_r||^2", "rank r",
                                    "squared error")
                shown.append(html.figure(png, "LSA approximation error by rank",
                                         "The error of the rank-r approximation."))
        if shown:
            parts.append(f"<h3>{html.esc(source)} key objects</h3>" + html.pair(*shown))
    return "\n".join(parts) or html.para("The runs hold no scree data.", "note")


# -- Experiment 2 ----------------------------------------------------------------------------


def _topic_vectors(warehouse: Warehouse, run_id: str) -> dict[int, dict[int, float]]:
    out: dict[int, dict[int, float]] = {}
    for r in rows(warehouse, f"SELECT topic_id, codeword_id, weight FROM topic_words "
                             f"WHERE run_id = {lit(run_id)} ORDER BY topic_id, codeword_id"):
        out.setdefault(r["topic_id"], {})[r["codeword_id"]] = r["weight"]
    return out


def _cosines(a: dict[int, dict[int, float]], b: dict[int, dict[int, float]]) -> np.ndarray:
    words = sorted({w for v in (*a.values(), *b.values()) for w in v})
    index = {w: i for i, w in enumerate(words)}

    def dense(vectors: dict[int, dict[int, float]]) -> np.ndarray:
        m = np.zeros((len(vectors), len(words)))
        for row, t in enumerate(sorted(vectors)):
            for w, x in vectors[t].items():
                m[row, index[w]] = x
        norms = np.linalg.norm(m, axis=1, keepdims=True)
        return m / np.where(norms > 0, norms, 1.0)

    return np.abs(dense(a) @ dense(b).T) if a and b else np.zeros((len(a), len(b)))


def _exp2a(warehouse: Warehouse, paper: PaperFigures) -> tuple[str, list[Run]]:
    runs = _runs(warehouse, "exp2a")
    if not runs:
        return html.not_run("Experiment 2A", "awh experiment exp2a"), []
    latest = [r for r in runs if r.date == runs[0].date]
    by_id = {r.run_id: r for r in latest}
    # Concat runs from before the concat build was a parameter used the stored encoding.
    concats = _latest_by([r for r in latest if r.params.get("documents") == "concat"],
                         lambda r: (r.method, str(r.params.get("concat", "encoded"))))
    groups = _seed_groups(latest, concats)
    scores = _scores(warehouse, [r.run_id for g in groups.values() for r in g])
    parts, table_rows, used = [], [], []
    for method in ("lda", "lsa"):
        for build in ("summed", "encoded"):
            concat = concats.get((method, build))
            if concat is None:
                continue
            s = scores.get(concat.run_id, {})
            detail = json.loads(s.get("_detail:matched_cosine") or "{}")
            clip = by_id.get(detail.get("clip_run", ""))
            if clip is None:
                continue
            used += [clip, *groups[(method, build)]]
            pairs = [tuple(p) for p in detail.get("pairs", [])]
            mean, sd = _mean_sd(scores, groups[(method, build)], "matched_cosine")
            table_rows.append([TITLES[method], build,
                               *_ours_paper(mean, paper.exp2a.get(method), sd=sd),
                               html.num(len(pairs))])
            a = _topic_vectors(warehouse, clip.run_id)
            b = _topic_vectors(warehouse, concat.run_id)
            png = figures.matrix(_cosines(a, b), [f"clip {t}" for t in sorted(a)],
                                 [f"concat {t}" for t in sorted(b)],
                                 f"{TITLES[method]} ({build}): cosine similarity of topics",
                                 "concat topic", "clip topic", marks=pairs)
            parts.append(html.figure(png, f"similarity matrix of {TITLES[method]} topics",
                                     f"{TITLES[method]}, {build} concats: |cosine| between "
                                     "clip topics and concat topics over their stored "
                                     "heaviest codewords; outlined: the Hungarian matching."))
    head = html.table(["method", "concat documents", "mean matched cosine", "paper", "pairs"],
                      table_rows)
    note = html.para("Concat documents: summed, each observation's clip bags added up (the "
                     "clips' own encoding); encoded, the joined frames encoded as one "
                     "sequence.", "note")
    return head + note + _seeds_note(groups) + html.pair(*parts), used


def _exp2b(warehouse: Warehouse) -> tuple[str, list[Run]]:
    runs = _runs(warehouse, "exp2b")
    if not runs:
        return html.not_run("Experiment 2B", "awh experiment exp2b"), []
    latest = [r for r in runs if r.date == runs[0].date]
    pick = _latest_by(latest, lambda r: int(r.params.get("low_pass", 0)))
    groups = _seed_groups(latest, pick)
    scores = _scores(warehouse, [r.run_id for g in groups.values() for r in g])
    parts, table_rows = [], []
    for f in sorted(pick):
        run = pick[f]
        s = scores.get(run.run_id, {})
        table_rows.append([html.num(f), html.num(run.n_documents), html.num(run.vocabulary_size),
                           html.num(run.topics),
                           _seed_cell(*_mean_sd(scores, groups[f], "v_measure")),
                           _seed_cell(*_mean_sd(scores, groups[f], "n_classified"), digits=0)])
        detail = json.loads(next((v for k, v in sorted(s.items())
                                  if k.startswith("_detail:") and v), None) or "{}")
        labels, matrix = detail.get("labels", []), np.asarray(detail.get("matrix", []), float)
        if labels and matrix.size:
            png = figures.matrix(matrix, labels, [f"topic {k}" for k in range(matrix.shape[1])],
                                 f"consistency, low-pass filter {f}", "LDA topic",
                                 "annotated label", digits=1, cmap="magma")
            parts.append(html.figure(
                png, f"consistency matrix, low-pass filter {f}",
                "Per label, the summed topic proportions above "
                f"{detail.get('consistency_threshold', 0.5)} of the whole observations that "
                "hold the label (the paper's Fig. 14)."))
    head = html.table(["low-pass filter", "documents", "vocabulary", "topics",
                       "V-measure (one-label observations)", "classified"], table_rows)
    used = [r for g in groups.values() for r in g]
    return head + _seeds_note(groups, with_lsa=False) + html.pair(*parts), used


# -- Tables 2 and 3 --------------------------------------------------------------------------


def _table2(warehouse: Warehouse, paper: PaperFigures) -> tuple[str, list[Run]]:
    runs = _runs(warehouse, "sensitivity")
    if not runs:
        return html.not_run("The sensitivity study", "awh experiment sensitivity"), []

    def key(r: Run) -> tuple[str, str, str]:
        v = r.params.get("variant", {})
        return (str(v.get("group", "")), str(v.get("value", "")), r.method)

    pick = _latest_by(runs, key)
    groups = _seed_groups(runs, pick)
    scores = _scores(warehouse, [r.run_id for g in groups.values() for r in g])
    paper_order = {gv: k for k, gv in enumerate(paper.table2)}

    def order(gv: tuple[str, str]) -> tuple[int, int, str]:
        group = GROUP_ORDER.index(gv[0]) if gv[0] in GROUP_ORDER else len(GROUP_ORDER)
        return (group, paper_order.get(gv, len(paper_order)), gv[1])

    variants = sorted({k[:2] for k in pick}, key=order)
    methods = ("lsa", "lda", "svm")
    headers = ["parameter", "value", "vocabulary", "paper codebook"] + [
        h for m in methods for h in (TITLES[m], "paper")]
    table_rows = []
    for group, value in variants:
        p = paper.table2.get((group, value))
        some = next(pick[(group, value, m)] for m in methods if (group, value, m) in pick)
        line: list[Any] = [group.replace("_", " "), value, html.num(some.vocabulary_size),
                           html.Cell(f"{int(p[0]):,}" if p else "", "num paper")]
        for k, m in enumerate(methods):
            mean, sd = _mean_sd(scores, groups.get((group, value, m), []), "v_measure")
            line += _ours_paper(mean, p[k + 1] if p else None, sd=sd)
        table_rows.append(line)
    return (html.para("V-measure of each variant of the encoder; the vocabulary is after the "
                      "low-pass filter.") + _seeds_note(groups)
            + html.table(headers, table_rows, wide=True),
            [r for g in groups.values() for r in g])


def _table3(warehouse: Warehouse, paper: PaperFigures) -> tuple[str, list[Run]]:
    runs = _runs(warehouse, "exp3")
    if not runs:
        return html.not_run("Experiment 3", "awh experiment exp3"), []
    latest = [r for r in runs if r.date == runs[0].date]
    pick = _latest_by(latest, lambda r: r.method)
    groups = _seed_groups(latest, pick)
    scores = _scores(warehouse, [r.run_id for g in groups.values() for r in g])
    headers = ["method"] + [METRIC_TITLES[m] for m in TABLE3_METRICS] + ["paper V-measure"]
    table_rows = []
    for m in ("lda", "vb", "svm"):
        if m not in pick:
            continue
        line: list[Any] = [TITLES[m] if m != "lda" else "standard LDA"]
        for metric in TABLE3_METRICS:
            mean, sd = _mean_sd(scores, groups[m], metric)
            if sd is None and metric == "n_classified" and mean is not None:
                line.append(html.num(int(mean)))
            else:
                line.append(_seed_cell(mean, sd, DIGITS.get(metric, 2)))
        p = paper.table3.get(m)
        line.append(html.Cell(f"{p:.2f}" if p is not None else "", "num paper"))
        table_rows.append(line)
    body = (html.table(headers, table_rows) + _notes(pick[m] for m in sorted(pick))
            + _held_out_note(pick.get("vb")) + _seeds_note(groups, with_lsa=False))
    history = pick["vb"].params.get("topics_per_day") if "vb" in pick else None
    if history:
        body += html.para("Topics of the incremental model day by day: "
                          + ", ".join(str(n) for n in history) + ".")
    return body, [r for g in groups.values() for r in g]


# -- topics ----------------------------------------------------------------------------------


def _topic_summaries(warehouse: Warehouse, sets: dict[str, dict[str, Run]]) -> str:
    lda_runs = [(s, m["lda"]) for s, m in sets.items() if "lda" in m]
    if not lda_runs:
        return html.not_run("Experiment 1's LDA", "awh experiment exp1")
    parts = []
    for source, run in lda_runs:
        words = rows(warehouse, f"""
            WITH ranked AS (
              SELECT w.topic_id, c.text, row_number() OVER (
                       PARTITION BY w.topic_id
                       ORDER BY (c.text LIKE 'map:%' OR c.text LIKE '% map:%') DESC,
                                w.weight DESC, w.codeword_id) AS k
              FROM topic_words w JOIN codebook c USING (codeword_id)
              WHERE w.run_id = {lit(run.run_id)})
            SELECT topic_id, text FROM ranked WHERE k <= {TOPIC_WORDS_SHOWN}
            ORDER BY topic_id, k""")
        by_topic: dict[int, list[str]] = {}
        for r in words:
            by_topic.setdefault(r["topic_id"], []).append(r["text"])
        labels, topics, counts = _confusion(warehouse, run)
        table_rows = []
        for t in sorted(by_topic):
            held = ""
            if t in topics and labels:
                column = counts[:, topics.index(t)]
                if column.sum():
                    i = int(np.argmax(column))
                    held = f"{labels[i]} ({column[i] / column.sum():.0%} of {int(column.sum())})"
            items = "".join(f"<li>{html.esc(codeword_sentence(x))}</li>" for x in by_topic[t])
            table_rows.append([html.num(t), held or "no clips",
                               html.Cell(f"<ul>{items}</ul>")])
        parts.append(f"<h3>LDA of Experiment 1, {html.esc(source)} key objects</h3>")
        parts.append(html.table(["topic", "mostly (clips whose dominant topic it is)",
                                 "heaviest codewords naming a key object, in plain words"],
                                table_rows, wide=True))
    return "\n".join(parts)


def experiments_report(warehouse: Warehouse, settings: ReportSettings,
                       paper: PaperFigures) -> str:
    """The HTML of the experiments report; sections of experiments not run say so."""
    sets, groups = _exp1_sets(warehouse)
    exp2a, runs2a = _exp2a(warehouse, paper)
    exp2b, runs2b = _exp2b(warehouse)
    table2, runs2 = _table2(warehouse, paper)
    table3, runs3 = _table3(warehouse, paper)
    bodies = {
        "table1": _table1(warehouse, sets, groups, paper),
        "confusion": _confusion_section(warehouse, sets),
        "scree": _scree_section(sets),
        "exp2a": exp2a,
        "exp2b": exp2b,
        "table2": table2,
        "table3": table3,
        "topics": _topic_summaries(warehouse, sets),
    }
    used = [r for m in groups.values() for g in m.values() for r in g]
    used += runs2a + runs2b + runs2 + runs3
    used = list({r.run_id: r for r in used}.values())  # a clip run serves both concat builds
    inputs = [(f"run {r.run_id} ({r.n_documents} documents, {r.vocabulary_size} codewords)",
               r.input_fingerprint, r.code_version) for r in used]
    sections = [html.Section(a, t, bodies[a]) for a, t in SECTIONS if a in bodies]
    sections.append(provenance_section(settings, inputs))
    done = sum(1 for x in (sets, runs2a, runs2b, runs2, runs3) if x)
    return html.page("Experiments: ours beside the paper's",
                     f"{done} of 5 experiments run; figures of Duckworth et al. in grey.",
                     sections, footer="activity warehouse: the experiments report",
                     back_link="index.html")
