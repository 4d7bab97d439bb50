"""The experiments report over real runs of Experiments 1 (under two model seeds), 2A, 2B, 3
and the VB study (two model seeds), on a copy of the two-night warehouse, so the other tests
still see no experiment run."""

from __future__ import annotations

import json
import re
import shutil
import statistics

import pytest

from pipeline.config import load_config
from pipeline.experiments.paper import PAPER_EXP2A, PAPER_TABLE1, PAPER_TABLE3
from pipeline.reporting import write_experiments_report
from reports.index import experiments_path
from warehouse.catalog import query
from warehouse.lake import Warehouse

from ..conftest import invoke_awh
from .conftest import awh


@pytest.fixture(scope="module")
def with_experiments(two_nights, tmp_path_factory) -> Warehouse:
    root = tmp_path_factory.mktemp("experiments") / "wh"
    shutil.copytree(two_nights.root, root, ignore=shutil.ignore_patterns("reports"))
    # In this process (the real command line through click's runner): five experiments in
    # child processes would spend half a minute importing.
    invoke_awh("experiment", "exp1", "--seeds", "0,1", warehouse=root)
    for name in ("exp2a", "exp2b", "exp3"):
        invoke_awh("experiment", name, warehouse=root)
    invoke_awh("experiment", "vbstudy", "--seeds", "0,1", warehouse=root)
    awh("report", "experiments", warehouse=root)
    return Warehouse(root)


def _section(text: str, anchor: str) -> str:
    found = re.search(rf'<section id="{anchor}">(.*?)</section>', text, re.S)
    assert found, f"no section {anchor}"
    return found.group(1)


def test_experiments_are_shown_beside_the_paper(with_experiments) -> None:
    text = experiments_path(with_experiments).read_text()
    table1 = _section(text, "table1")
    per_seed = query(with_experiments, """
        SELECT e.run_id, e.metric, e.value FROM evaluations e JOIN model_runs r USING (run_id)
        WHERE r.experiment = 'exp1' AND e.run_id LIKE 'exp1:lda:%'
          AND e.metric IN ('v_measure', 'perplexity') ORDER BY e.run_id""").to_pylist()
    # One LDA run per seed; the table shows their mean ± sample sd.
    assert {r["run_id"].rsplit(":", 1)[1] for r in per_seed} == {"seed0", "seed1"}
    for metric, digits in (("v_measure", 2), ("perplexity", 1)):
        values = [r["value"] for r in per_seed if r["metric"] == metric]
        cell = (f"{statistics.mean(values):.{digits}f} ± "
                f"{statistics.stdev(values):.{digits}f}")
        assert f'<td class="num">{cell}</td>' in table1, metric
    assert "Over 2 model seeds" in table1 and "Held-out perplexity" in table1
    manual = PAPER_TABLE1["v_measure"]["lda"][1]
    assert f'<td class="num paper">{manual:.2f}</td>' in table1
    exp2a = _section(text, "exp2a")
    assert f"{PAPER_EXP2A['lda']:.2f}" in exp2a and "not run yet" not in exp2a
    # k-means, LSA and LDA at least (the SVM needs two clips of every label).
    for anchor, figures in (("confusion", 6), ("scree", 2), ("exp2a", 2), ("exp2b", 2)):
        body = _section(text, anchor)
        assert body.count("data:image/png;base64,") >= figures, anchor
    assert "normalised by label" in text and "normalised by topic" in text
    topics = _section(text, "topics")
    assert "<li>The " in topics
    # What has not run still says how to run it.
    assert "not run yet: <code>awh experiment sensitivity</code>" in text
    table3 = _section(text, "table3")
    assert "incremental VB" in table3 and "standard LDA" in table3
    assert f'<td class="num paper">{PAPER_TABLE3["vb"]:.2f}</td>' in table3
    # Held-out perplexity of standard LDA and incremental VB, each once (one seed).
    perplexity = query(with_experiments, """
        SELECT e.run_id, e.value FROM evaluations e JOIN model_runs r USING (run_id)
        WHERE r.experiment = 'exp3' AND e.metric = 'perplexity' ORDER BY e.run_id""")
    assert sorted(r.split(":")[1] for r in perplexity["run_id"].to_pylist()) == ["lda", "vb"]
    for value in perplexity["value"].to_pylist():
        assert f'<td class="num">{value:.1f}</td>' in table3
    assert "not run yet: <code>awh experiment exp1</code>" not in text


def _study_scores(warehouse: Warehouse) -> list[dict]:
    return query(warehouse, """
        SELECT r.run_id, r.params, e.value FROM model_runs r JOIN evaluations e USING (run_id)
        WHERE r.experiment = 'vb_study' AND e.metric = 'v_measure' ORDER BY r.run_id""").to_pylist()


def test_the_vb_study_runs_experiment_3_under_each_point(with_experiments) -> None:
    runs = [r | {"params": json.loads(r["params"])} for r in _study_scores(with_experiments)]
    lda = {r["params"]["seed"]: r["value"] for r in runs
           if r["run_id"].startswith("vb_study:lda:")}
    vb = [r for r in runs if r["run_id"].startswith("vb_study:vb:")]
    assert sorted(lda) == [0, 1]
    by_point = {(r["params"]["point"], r["params"]["seed"]): r for r in vb}
    assert sorted(by_point) == [("configured", 0), ("configured", 1), ("paper", 0), ("paper", 1)]
    # Each point ran under its own [vb] settings: the paper's priors, no filter, new topics at
    # the prior; the configured point under the warehouse's.
    config = load_config(with_experiments.config_path)
    paper = by_point[("paper", 0)]["params"]
    assert (paper["alpha"], paper["eta"], paper["min_documents"], paper["new_topic_mass"]) == (
        0.005, 0.01, 1, 0.0)
    configured = by_point[("configured", 0)]["params"]
    assert (configured["alpha"], configured["min_documents"]) == (config.vb.alpha,
                                                                  config.vb.min_documents)
    assert paper["changes"].startswith("alpha = 0.005") and configured["changes"] == "(none)"
    # The configured point is Experiment 3's own VB run: the same clips, seed and settings.
    exp3 = query(with_experiments, """
        SELECT e.value FROM evaluations e JOIN model_runs r USING (run_id)
        WHERE r.experiment = 'exp3' AND e.run_id LIKE 'exp3:vb:%'
          AND e.metric = 'v_measure'""")["value"].to_pylist()
    assert exp3 == [pytest.approx(by_point[("configured", 0)]["value"], abs=1e-12)]
    # The report shows each point's VB V-measure and its gap to batch LDA, seed by seed.
    study = _section(experiments_path(with_experiments).read_text(), "vbstudy")
    for point in ("paper", "configured"):
        values = [by_point[(point, s)]["value"] for s in (0, 1)]
        gaps = [lda[s] - v for s, v in zip((0, 1), values, strict=True)]
        row = re.search(rf"<tr><td>{point}</td>(.*?)</tr>", study, re.S)
        assert row, point
        for cell in (f"{statistics.mean(values):.2f} ± {statistics.stdev(values):.2f}",
                     f"{statistics.mean(gaps):.2f} ± {statistics.stdev(gaps):.2f}"):
            assert f'<td class="num">{cell}</td>' in row.group(1), (point, cell)
    assert "Over 2 model seeds" in study


def test_the_experiments_report_regenerates_byte_identical(with_experiments) -> None:
    path = experiments_path(with_experiments)
    before = path.read_bytes()
    write_experiments_report(with_experiments, load_config(with_experiments.config_path))
    assert path.read_bytes() == before
