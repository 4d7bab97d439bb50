"""Experiment 1's sections: Table 1, the confusion matrices, the scree plots, the topics."""

from __future__ import annotations

from typing import Any

import numpy as np

from warehouse.lake import Warehouse

from .. import figures, html
from ..context import lit, rows
from ..words import codeword_sentence
from .runs import (
    DIGITS,
    METHODS,
    METRIC_TITLES,
    TABLE1_METRICS,
    TITLES,
    PaperFigures,
    Run,
    find_runs,
    held_out_note,
    latest_by,
    mean_sd,
    notes,
    ours_paper,
    scores_of,
    seed_groups,
    seeds_note,
)

CAD120_EXPERIMENT = "exp1_cad120"
CAD120_SET = "CAD-120 settings"
"""The runs of ``awh experiment exp1 --config cad120``, shown beside the paper's CAD-120 row."""

TOPIC_WORDS_SHOWN = 3
"""Codewords shown per topic in the topic-word summaries."""


def exp1_sets(warehouse: Warehouse
              ) -> tuple[dict[str, dict[str, Run]], dict[str, dict[str, list[Run]]]]:
    """objects source -> method -> run, for the latest date of each source; and the same with
    every seed of each run."""
    by_source: dict[str, list[Run]] = {}
    for run in find_runs(warehouse, "exp1"):
        by_source.setdefault(str(run.params.get("objects", "configured")), []).append(run)
    cad120 = find_runs(warehouse, CAD120_EXPERIMENT)  # `exp1 --config cad120`
    if cad120:
        by_source[CAD120_SET] = cad120
    out, groups = {}, {}
    for source, runs in sorted(by_source.items()):
        latest = [r for r in runs if r.date == runs[0].date]
        out[source] = latest_by(latest, lambda r: r.method)
        groups[source] = seed_groups(latest, out[source])
    return out, groups


def _paper_value(paper: PaperFigures, source: str, metric: str, method: str) -> float | None:
    """The paper's figure beside a cell: its CAD-120 row for the cad120 runs, else the Mobile
    Robot Dataset's column of the same object source."""
    if source == CAD120_SET:
        return paper.table1_cad120.get(metric, {}).get(method)
    pair = paper.table1.get(metric, {}).get(method)
    return pair[1 if source == "manual" else 0] if pair else None


def table1(warehouse: Warehouse, sets: dict[str, dict[str, Run]],
           groups: dict[str, dict[str, list[Run]]], paper: PaperFigures) -> str:
    if not sets:
        return html.not_run("Experiment 1", "awh experiment exp1")
    parts = []
    for source, by_method in sets.items():
        cad120 = source == CAD120_SET
        methods = [m for m in METHODS if m in by_method]
        seeds = groups[source]
        scores = scores_of(warehouse, [r.run_id for g in seeds.values() for r in g])
        any_run = next(iter(by_method.values()))
        title = f"{source} (configuration cad120; the paper's CAD-120 row)" if cad120 else (
            f"{source} key objects")
        parts.append(f"<h3>{html.esc(title)}</h3>")
        parts.append(html.para(
            f"{any_run.n_documents:,} clip documents, vocabulary {any_run.vocabulary_size:,} "
            f"codewords after the low-pass filter; runs of {any_run.date}. Each cell: ours, "
            "then the paper's (grey)."))
        parts.append(held_out_note(by_method.get("lda")))
        parts.append(seeds_note(seeds))
        headers = ["metric"] + [h for m in methods for h in (TITLES[m], "paper")]
        table_rows = []
        for metric in TABLE1_METRICS:
            line: list[Any] = [METRIC_TITLES[metric]]
            for m in methods:
                mean, sd = mean_sd(scores, seeds[m], metric)
                line += ours_paper(mean, _paper_value(paper, source, metric, m),
                                    integer=metric == "n_classified", sd=sd,
                                    digits=DIGITS.get(metric, 2))
            table_rows.append(line)
        parts.append(html.table(headers, table_rows, wide=True))
        parts.append(notes(by_method[m] for m in methods))
        ours = [mean_sd(scores, seeds[m], "v_measure")[0] for m in methods]
        theirs = [_paper_value(paper, source, "v_measure", m) for m in methods]
        png = figures.paired_bars([TITLES[m] for m in methods],
                                  [np.nan if v is None else v for v in ours],
                                  [np.nan if v is None else v for v in theirs],
                                  "V-measure")
        parts.append(html.figure(png, "bars of V-measure, ours beside the paper's",
                                 f"V-measure by method, {title}: ours (blue), "
                                 "the paper's (grey)."))
    return "\n".join(parts)


def dominant(warehouse: Warehouse, run_id: str) -> list[dict[str, Any]]:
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


def confusion(warehouse: Warehouse, run: Run) -> tuple[list[str], list[int], np.ndarray]:
    found = dominant(warehouse, run.run_id)
    labels = sorted({r["label"] for r in found})
    topics = list(range(run.topics)) if run.topics else sorted({r["topic_id"] for r in found})
    topics = sorted(set(topics) | {r["topic_id"] for r in found})
    counts = np.zeros((len(labels), len(topics)))
    for r in found:
        counts[labels.index(r["label"]), topics.index(r["topic_id"])] += r["n"]
    return labels, topics, counts


def confusion_section(warehouse: Warehouse, sets: dict[str, dict[str, Run]]) -> str:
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
            labels, topics, counts = confusion(warehouse, run)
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


def scree_section(sets: dict[str, dict[str, Run]]) -> str:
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


def topic_summaries(warehouse: Warehouse, sets: dict[str, dict[str, Run]]) -> str:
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
        labels, topics, counts = confusion(warehouse, run)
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


