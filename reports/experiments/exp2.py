"""Experiment 2's sections: 2A (clip against concat topics) and 2B (whole observations)."""

from __future__ import annotations

import json

import numpy as np

from warehouse.lake import Warehouse

from .. import figures, html
from ..context import lit, rows
from .runs import (
    TITLES,
    PaperFigures,
    Run,
    find_runs,
    latest_by,
    mean_sd,
    ours_paper,
    scores_of,
    seed_cell,
    seed_groups,
    seeds_note,
)


def topic_vectors(warehouse: Warehouse, run_id: str) -> dict[int, dict[int, float]]:
    out: dict[int, dict[int, float]] = {}
    for r in rows(warehouse, f"SELECT topic_id, codeword_id, weight FROM topic_words "
                             f"WHERE run_id = {lit(run_id)} ORDER BY topic_id, codeword_id"):
        out.setdefault(r["topic_id"], {})[r["codeword_id"]] = r["weight"]
    return out


def cosines(a: dict[int, dict[int, float]], b: dict[int, dict[int, float]]) -> np.ndarray:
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


def exp2a(warehouse: Warehouse, paper: PaperFigures) -> tuple[str, list[Run]]:
    runs = find_runs(warehouse, "exp2a")
    if not runs:
        return html.not_run("Experiment 2A", "awh experiment exp2a"), []
    latest = [r for r in runs if r.date == runs[0].date]
    by_id = {r.run_id: r for r in latest}
    # Concat runs from before the concat build was a parameter used the stored encoding.
    concats = latest_by([r for r in latest if r.params.get("documents") == "concat"],
                         lambda r: (r.method, str(r.params.get("concat", "encoded"))))
    groups = seed_groups(latest, concats)
    scores = scores_of(warehouse, [r.run_id for g in groups.values() for r in g])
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
            mean, sd = mean_sd(scores, groups[(method, build)], "matched_cosine")
            table_rows.append([TITLES[method], build,
                               *ours_paper(mean, paper.exp2a.get(method), sd=sd),
                               html.num(len(pairs))])
            a = topic_vectors(warehouse, clip.run_id)
            b = topic_vectors(warehouse, concat.run_id)
            png = figures.matrix(cosines(a, b), [f"clip {t}" for t in sorted(a)],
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
    return head + note + seeds_note(groups) + html.pair(*parts), used


def exp2b(warehouse: Warehouse) -> tuple[str, list[Run]]:
    runs = find_runs(warehouse, "exp2b")
    if not runs:
        return html.not_run("Experiment 2B", "awh experiment exp2b"), []
    latest = [r for r in runs if r.date == runs[0].date]
    pick = latest_by(latest, lambda r: int(r.params.get("low_pass", 0)))
    groups = seed_groups(latest, pick)
    scores = scores_of(warehouse, [r.run_id for g in groups.values() for r in g])
    parts, table_rows = [], []
    for f in sorted(pick):
        run = pick[f]
        s = scores.get(run.run_id, {})
        table_rows.append([html.num(f), html.num(run.n_documents), html.num(run.vocabulary_size),
                           html.num(run.topics),
                           seed_cell(*mean_sd(scores, groups[f], "v_measure")),
                           seed_cell(*mean_sd(scores, groups[f], "n_classified"), digits=0)])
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
    return head + seeds_note(groups, with_lsa=False) + html.pair(*parts), used


