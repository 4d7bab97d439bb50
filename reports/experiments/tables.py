"""Tables 2 and 3: the sensitivity of the encoding, incremental against batch learning."""

from __future__ import annotations

from typing import Any

import numpy as np

from warehouse.lake import Warehouse

from .. import html
from .runs import (
    DIGITS,
    METRIC_TITLES,
    TABLE3_METRICS,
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
    seed_cell,
    seed_groups,
    seeds_note,
)

GROUP_ORDER = ("default", "calculus", "excluded", "qdc_delta", "eta_rho", "qtc_quantisation")
"""Table 2's parameter groups, in the paper's order."""


def table2(warehouse: Warehouse, paper: PaperFigures) -> tuple[str, list[Run]]:
    runs = find_runs(warehouse, "sensitivity")
    if not runs:
        return html.not_run("The sensitivity study", "awh experiment sensitivity"), []

    def key(r: Run) -> tuple[str, str, str]:
        v = r.params.get("variant", {})
        return (str(v.get("group", "")), str(v.get("value", "")), r.method)

    pick = latest_by(runs, key)
    groups = seed_groups(runs, pick)
    scores = scores_of(warehouse, [r.run_id for g in groups.values() for r in g])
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
            mean, sd = mean_sd(scores, groups.get((group, value, m), []), "v_measure")
            line += ours_paper(mean, p[k + 1] if p else None, sd=sd)
        table_rows.append(line)
    return (html.para("V-measure of each variant of the encoder; the vocabulary is after the "
                      "low-pass filter.") + seeds_note(groups)
            + html.table(headers, table_rows, wide=True),
            [r for g in groups.values() for r in g])


def table3(warehouse: Warehouse, paper: PaperFigures) -> tuple[str, list[Run]]:
    runs = find_runs(warehouse, "exp3")
    if not runs:
        return html.not_run("Experiment 3", "awh experiment exp3"), []
    latest = [r for r in runs if r.date == runs[0].date]
    pick = latest_by(latest, lambda r: r.method)
    groups = seed_groups(latest, pick)
    scores = scores_of(warehouse, [r.run_id for g in groups.values() for r in g])
    headers = ["method"] + [METRIC_TITLES[m] for m in TABLE3_METRICS] + ["paper V-measure"]
    table_rows = []
    for m in ("lda", "vb", "svm"):
        if m not in pick:
            continue
        line: list[Any] = [TITLES[m] if m != "lda" else "standard LDA"]
        for metric in TABLE3_METRICS:
            mean, sd = mean_sd(scores, groups[m], metric)
            if sd is None and metric == "n_classified" and mean is not None:
                line.append(html.num(int(mean)))
            else:
                line.append(seed_cell(mean, sd, DIGITS.get(metric, 2)))
        p = paper.table3.get(m)
        line.append(html.Cell(f"{p:.2f}" if p is not None else "", "num paper"))
        table_rows.append(line)
    body = (html.table(headers, table_rows) + notes(pick[m] for m in sorted(pick))
            + held_out_note(pick.get("vb")) + seeds_note(groups, with_lsa=False))
    history = pick["vb"].params.get("topics_per_day") if "vb" in pick else None
    if history:
        body += html.para("Topics of the incremental model day by day: "
                          + ", ".join(str(n) for n in history) + ".")
    return body, [r for g in groups.values() for r in g]




def vb_study(warehouse: Warehouse, paper: PaperFigures) -> tuple[str, list[Run]]:
    """The VB study's grid: per point, VB's figures and its gap to batch LDA, per seed."""
    runs = find_runs(warehouse, "vb_study")
    if not runs:
        return html.not_run("The VB study", "awh experiment vbstudy --grid full"), []
    latest = [r for r in runs if r.date == runs[0].date]
    pick = latest_by(latest, lambda r: r.params.get("point", "") if r.method == "vb" else "")
    groups = seed_groups(latest, pick)
    scores = scores_of(warehouse, [r.run_id for g in groups.values() for r in g])
    reference = groups.get("", [])
    lda_v = {r.params.get("seed"): scores.get(r.run_id, {}).get("v_measure")
             for r in reference}
    points = sorted((k for k in pick if k), key=lambda k: (pick[k].params.get("order", 0), k))
    table_rows = []
    for point in points:
        seeds = groups[point]
        gaps = [lda_v.get(r.params.get("seed")) - v for r in seeds
                if (v := scores.get(r.run_id, {}).get("v_measure")) is not None
                and lda_v.get(r.params.get("seed")) is not None]
        gap = (float(np.mean(gaps)) if gaps else None,
               float(np.std(gaps, ddof=1)) if len(gaps) > 1 else None)
        topics = [float(r.topics) for r in seeds]
        table_rows.append([
            point, pick[point].params.get("changes", ""),
            seed_cell(*mean_sd(scores, seeds, "v_measure")), seed_cell(*gap),
            seed_cell(float(np.mean(topics)),
                      float(np.std(topics, ddof=1)) if len(topics) > 1 else None, 1),
            seed_cell(*mean_sd(scores, seeds, "perplexity"), digits=1)])
    lda_line = ""
    if reference:
        v, v_sd = mean_sd(scores, reference, "v_measure")
        p, p_sd = mean_sd(scores, reference, "perplexity")
        lda_line = html.para(
            f"The reference, batch LDA on the same {reference[0].n_documents:,} clips: "
            f"V-measure {_figure(v, v_sd)}, held-out perplexity "
            f"{_figure(p, p_sd, 1)} (the paper: LDA {paper.table3.get('lda', 0):.2f}, "
            f"incremental VB {paper.table3.get('vb', 0):.2f}).")
    head = html.para(
        "Experiment 3's incremental VB run under each point's [vb] settings on the same clips "
        "(Gibbs seed on the first day, one online update a day, topics added and pruned, the "
        "online low-pass filter), scored as Table 3 scores it. Gap: batch LDA's V-measure "
        "minus VB's under the same model seed; topics: VB's at the end of the last day; "
        "lower perplexity is better. The configured values were chosen by this grid over "
        "three simulated weeks.")
    table = html.table(["point", "changes from the configuration", "VB V-measure",
                        "gap to batch LDA", "VB topics", "VB held-out perplexity"], table_rows)
    return (head + lda_line + seeds_note(groups, with_lsa=False) + table,
            [r for g in groups.values() for r in g])


def _figure(mean: float | None, sd: float | None, digits: int = 2) -> str:
    """``mean ± sd`` as text, the value alone for one seed, ``n/a`` for none."""
    if mean is None:
        return "n/a"
    return f"{mean:.{digits}f}" + (f" ± {sd:.{digits}f}" if sd is not None else "")
