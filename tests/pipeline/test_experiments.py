"""`awh experiment ...` on a small simulated deployment: what the methods learn, per-seed runs,
rows, reruns, bad input.

The week is small (two days, some 55 clips), so the assertions are about what is learned with
margins that hold on it: the orderings of V-measure, a floor for Experiment 2A's matched cosine,
perplexity against the uniform model's, and that several seeds give per-seed runs whose mean
is the figure shown.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import pickle
import re
from pathlib import Path

import numpy as np
import pyarrow.compute as pc
import pytest

from pipeline.cli import main
from pipeline.config import Config, load_config, to_toml
from pipeline.experiments.core import (
    FitSettings,
    TooFewForTopicsError,
    check_corpus,
    clip_labels,
    load_documents,
    stored_corpus,
)
from pipeline.experiments.encoding import Variant, encode_clips
from pipeline.experiments.exp2 import consistency_matrix, summed_concat
from pipeline.experiments.heldout import held_out_split
from pipeline.experiments.records import seed_group
from pipeline.experiments.sensitivity import FitTask, grid
from pipeline.experiments.summary import Spread
from simulate.api import SimulationParams, simulate
from warehouse.lake import Warehouse

DAYS = [dt.date(2026, 12, 7), dt.date(2026, 12, 8)]


def _awh(capsys, *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture(scope="module")
def root(tmp_path_factory) -> Path:
    base = tmp_path_factory.mktemp("exp")
    logs = base / "logs"
    simulate(SimulationParams(out=logs, days=len(DAYS), start_date=DAYS[0], seed=5,
                              people_per_day=45, sweeps=False))
    config = Config()
    config = dataclasses.replace(config, models=dataclasses.replace(config.models,
                                                                    gibbs_iterations=30))
    (base / "awh.toml").write_text(to_toml(config))
    wh = base / "wh"
    # One worker: on a small day, starting worker processes costs more than it saves.
    for args in (["init", "--config", str(base / "awh.toml")],
                 ["ingest", str(logs), "--quiet-period", "0", "-j", "1"],
                 ["objects", "import", str(logs / "ground_truth" / "key_objects.yaml"),
                  "--date", DAYS[0].isoformat()],
                 *[["transform", "--date", d.isoformat(), "-j", "1"] for d in DAYS]):
        assert main(["--warehouse", str(wh), *args]) == 0, args
    return wh


def _gold_rows(wh: Warehouse, prefix: str) -> dict[str, int]:
    rows = {}
    for table in ("model_runs", "topic_words", "document_topics", "evaluations"):
        data = wh.read_partition(table, DAYS[-1])
        rows[table] = int(pc.sum(pc.starts_with(data["run_id"], prefix)).as_py() or 0)
    return rows


def _metrics(wh: Warehouse, prefix: str) -> dict[str, dict[str, float]]:
    """run id -> metric -> value, for the runs whose id starts with ``prefix``."""
    evaluations = wh.read_partition("evaluations", DAYS[-1])
    mine = evaluations.filter(pc.starts_with(evaluations["run_id"], prefix)).to_pylist()
    out: dict[str, dict[str, float]] = {}
    for row in mine:
        out.setdefault(row["run_id"], {})[row["metric"]] = row["value"]
    return out


def _by_method(metrics: dict[str, dict[str, float]]) -> dict[str, dict[str, float]]:
    """method -> metrics, for runs of one seed each (``<experiment>:<method>:<fp>``)."""
    return {run_id.split(":")[1]: values for run_id, values in metrics.items()}


@pytest.fixture(scope="module")
def exp1_default(root: Path) -> tuple[str, dict[str, dict[str, float]]]:
    """Experiment 1 under the configured seed: its printed lines and its metrics by method."""
    code = main(["--warehouse", str(root), "experiment", "exp1"])
    assert code == 0
    single = {k: v for k, v in _metrics(Warehouse(root), "exp1:").items()
              if seed_group(k) == k}
    return str(root), _by_method(single)


def test_exp1_learns_the_activities(root: Path, exp1_default, capsys) -> None:
    _, by_method = exp1_default
    assert {"random", "kmeans", "lsa", "lda"} <= set(by_method)
    v = {m: by_method[m]["v_measure"] for m in ("random", "kmeans", "lsa", "lda")}
    # The paper's ordering: chance at the bottom, counts clustered above it, topics above that.
    assert v["random"] + 0.1 < v["kmeans"] < v["lda"], v
    assert v["lsa"] > v["random"] + 0.1, v
    assert all(0 <= x <= 1 for x in v.values())
    # The SVM needs two clips of every label; where it ran, supervision bounds the others.
    if "svm" in by_method:
        assert by_method["svm"]["v_measure"] >= max(v["lsa"], v["lda"]) - 0.05
        assert by_method["svm"]["accuracy"] > 0.5
    runs = Warehouse(root).read_partition("model_runs", DAYS[-1])
    lda_run = runs.filter(pc.starts_with(runs["run_id"], "exp1:lda:")).to_pylist()[0]
    # Held-out perplexity: far better than uniform topics (the vocabulary size), above 1.
    assert 1 < by_method["lda"]["perplexity"] < 0.5 * lda_run["vocabulary_size"]
    n_docs = lda_run["n_documents"]
    assert 0 < by_method["lda"]["n_classified"] <= n_docs
    assert by_method["kmeans"]["n_classified"] == n_docs

    wh = Warehouse(root)
    first = _gold_rows(wh, "exp1:")
    # A rerun on the same inputs replaces its rows, with the same figures.
    assert _awh(capsys, "--warehouse", str(root), "experiment", "exp1")[0] == 0
    assert _gold_rows(wh, "exp1:") == first
    again = {k: v for k, v in _metrics(wh, "exp1:").items() if seed_group(k) == k}
    assert _by_method(again) == by_method


def test_exp1_seeds_give_per_seed_runs_and_their_mean(root: Path, exp1_default,
                                                       capsys) -> None:
    _, default = exp1_default
    code, out, err = _awh(capsys, "--warehouse", str(root), "experiment", "exp1",
                          "--seeds", "0,1")
    assert code == 0, err
    per_seed = {k: v for k, v in _metrics(Warehouse(root), "exp1:").items()
                if seed_group(k) != k}
    groups: dict[str, list[str]] = {}
    for run_id in per_seed:
        groups.setdefault(run_id.split(":")[1], []).append(run_id)
    # Every stochastic method once per seed, LSA (deterministic) once.
    for method, ids in groups.items():
        suffixes = sorted(i.rsplit(":", 1)[1] for i in ids)
        assert suffixes == (["seed0"] if method == "lsa" else ["seed0", "seed1"]), method
        assert len({seed_group(i) for i in ids}) == 1
    # Seed 0 is the configured seed: its runs repeat the single-seed run's figures.
    for method, ids in groups.items():
        [zero] = [i for i in ids if i.endswith(":seed0")]
        assert per_seed[zero] == pytest.approx(default[method]), method
    # The figure printed is the mean (± sample sd) of the stored per-seed values.
    lda = [per_seed[i]["v_measure"] for i in sorted(groups["lda"])]
    shown = Spread.of(lda)
    assert shown.mean == pytest.approx(np.mean(lda))
    [row] = [line for line in out.splitlines() if line.strip().startswith("v_measure")]
    cells = re.findall(r"(\d\.\d\d) ± (\d\.\d\d)", row)
    assert (f"{shown.mean:.2f}", f"{shown.sd:.2f}") in cells, row
    assert "mean ± standard deviation over the model seeds (2 seeds: 0, 1)" in out


def test_bad_seeds_are_one_line(root: Path, capsys) -> None:
    for seeds in ("0,0", "1,x"):
        code, _out, err = _awh(capsys, "--warehouse", str(root), "experiment", "exp2a",
                               "--seeds", seeds)
        assert code == 2 and "--seeds" in err, err


def test_summed_concats_add_up_their_clips(root: Path) -> None:
    wh = Warehouse(root)
    clips, concats = load_documents(wh, "clip"), load_documents(wh, "concat")
    clip_corpus = stored_corpus(wh, clips)
    summed = summed_concat(clip_corpus, clips, concats)
    assert set(summed.doc_ids.tolist()) <= set(concats["doc_id"].to_pylist())
    obs_of = dict(zip(clips["doc_id"].to_pylist(), clips["obs_id"].to_pylist(), strict=True))
    for row, doc_id in enumerate(summed.doc_ids.tolist()):
        mine = [i for i, d in enumerate(clip_corpus.doc_ids.tolist())
                if obs_of[d] == doc_id.rsplit("/", 1)[0]]
        expected = np.asarray(clip_corpus.matrix[mine].sum(axis=0)).ravel()
        assert np.array_equal(summed.matrix[row].toarray().ravel(), expected), doc_id
    assert summed.matrix.sum() == clip_corpus.matrix.sum()


def test_exp2a_and_exp2b(root: Path, capsys) -> None:
    code, out, err = _awh(capsys, "--warehouse", str(root), "experiment", "exp2a")
    assert code == 0, err
    assert "(paper 0.90)" in out and "--concat summed" in out
    wh = Warehouse(root)
    cosine = {}
    for run_id, values in _metrics(wh, "exp2a:").items():
        if "matched_cosine" in values:
            cosine[run_id.split(":")[1]] = values["matched_cosine"]
    assert set(cosine) == {"lda", "lsa"}
    # LDA recovers much of the clips' topics from documents holding several activities.
    assert cosine["lda"] >= 0.4, cosine
    assert -1 <= cosine["lsa"] <= 1

    code, out, err = _awh(capsys, "--warehouse", str(root), "experiment", "exp2b",
                          "--low-pass", "2", "--low-pass", "3")
    assert code == 0, err
    assert "low-pass filter 2" in out and "low-pass filter 3" in out
    assert _gold_rows(wh, "exp2b:")["model_runs"] == 2
    v = [m["v_measure"] for m in _metrics(wh, "exp2b:").values() if "v_measure" in m]
    assert len(v) == 2 and all(0 <= x <= 1 for x in v)


def test_reencoding_reproduces_the_stored_counts(root: Path) -> None:
    wh = Warehouse(root)
    config = load_config(wh.config_path)
    documents = load_documents(wh, "clip")
    stored = stored_corpus(wh, documents)
    default = Variant.from_config("default", "configured", config)
    [encoded] = encode_clips(wh, documents, [default])
    assert list(encoded.doc_ids) == list(stored.doc_ids)
    assert np.array_equal(encoded.codeword_ids, stored.codeword_ids)
    assert (encoded.matrix != stored.matrix).nnz == 0


def test_grid_holds_the_paper_rows() -> None:
    rows = grid(Config(), "paper")
    groups = {v.group for v in rows}
    assert groups == {"default", "calculus", "excluded", "qdc_delta", "eta_rho",
                      "qtc_quantisation"}
    quantisations = {v.qsr.qtc_quantisation for v in rows
                     if v.qsr is not None and v.group in ("default", "qtc_quantisation")}
    assert quantisations == {0.01, 0.1, 0.0}
    # QTC without QDC cannot be encoded: listed with a note, not dropped.
    assert any(v.qsr is None and v.note for v in rows)
    assert len(grid(Config(), "quick")) < len(rows)


def test_sensitivity_quick_grid(root: Path, exp1_default, capsys) -> None:
    _, exp1 = exp1_default
    # One worker: on this small week, starting workers costs more than the encoding (the
    # tasks' pickling is checked below, the executor itself in test_executor).
    code, out, err = _awh(capsys, "--warehouse", str(root), "experiment", "sensitivity",
                          "--grid", "quick", "-j", "1")
    assert code == 0, err
    assert "best QTC quantisation" in out
    wh = Warehouse(root)
    runs = wh.read_partition("model_runs", DAYS[-1])
    mine = runs.filter(pc.equal(runs["experiment"], "sensitivity")).to_pylist()
    encodable = [v for v in grid(load_config(root / "awh.toml"), "quick") if v.qsr is not None]
    assert len(mine) == 3 * len(encodable)
    # The configured grid point re-encodes Experiment 1's corpus: the same figures.
    metrics = _metrics(wh, "sensitivity:")
    default = {r["run_id"].split(":")[1]: metrics.get(r["run_id"], {}) for r in mine
               if '"group": "default"' in r["params"]}
    for method in ("lsa", "lda"):
        assert default[method]["v_measure"] == pytest.approx(exp1[method]["v_measure"])


def test_fit_tasks_travel_to_workers(root: Path) -> None:
    wh = Warehouse(root)
    config = load_config(wh.config_path)
    documents = load_documents(wh, "clip")
    corpus = stored_corpus(wh, documents)
    task = FitTask(corpus, clip_labels(documents, corpus), FitSettings.from_config(config, 3),
                   (0, 1))
    back = pickle.loads(pickle.dumps(task))
    assert back.seeds == (0, 1) and (back.corpus.matrix != corpus.matrix).nnz == 0


def test_no_annotated_documents_is_one_line(tmp_path: Path, capsys) -> None:
    root = tmp_path / "empty"
    assert main(["--warehouse", str(root), "init"]) == 0
    capsys.readouterr()
    for command in ("exp1", "exp2a", "exp2b", "sensitivity"):
        code, _out, err = _awh(capsys, "--warehouse", str(root), "experiment", command)
        assert code == 1, command
        assert err.startswith("awh: error: no annotated") and err.count("\n") == 1, err
        assert "Traceback" not in err


def test_fewer_documents_than_topics(root: Path) -> None:
    wh = Warehouse(root)
    corpus = stored_corpus(wh, load_documents(wh, "clip"))
    with pytest.raises(TooFewForTopicsError, match="fewer than the"):
        check_corpus("clip", corpus, corpus.shape[0] + 1)


def test_consistency_matrix_sums_proportions_above_half() -> None:
    theta = np.array([[0.9, 0.1], [0.4, 0.6], [0.5, 0.5]])
    labels = [{"a"}, {"a", "b"}, set()]
    matrix = consistency_matrix(labels, theta, ["a", "b"])
    assert np.allclose(matrix, [[0.9, 0.6], [0.0, 0.6]])


def test_held_out_split_is_seeded_and_disjoint() -> None:
    split = held_out_split(50, 0.2, seed=3)
    assert len(split.test) == 10 and len(split.train) == 40
    assert not set(split.test) & set(split.train)
    assert np.array_equal(held_out_split(50, 0.2, seed=3).test, split.test)
    assert not np.array_equal(held_out_split(50, 0.2, seed=4).test, split.test)


def test_spread_is_the_sample_standard_deviation() -> None:
    assert Spread.of([0.8, 0.82, 0.84]).text() == "0.82 ± 0.02"
    assert Spread.of([0.81]).text() == "0.81"
    assert Spread.of([None, None]).text() == "n/a"
