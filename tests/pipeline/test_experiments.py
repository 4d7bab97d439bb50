"""`awh experiment ...` on a small simulated deployment: runs, rows, reruns, bad input."""

from __future__ import annotations

import dataclasses
import datetime as dt
from pathlib import Path

import numpy as np
import pyarrow.compute as pc
import pytest

from pipeline.cli import main
from pipeline.config import Config, load_config, to_toml
from pipeline.experiments import consistency_matrix
from pipeline.experiments_core import (
    TooFewForTopicsError,
    check_corpus,
    load_documents,
    stored_corpus,
)
from pipeline.experiments_sensitivity import Variant, encode_clips, grid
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
                              people_per_day=30, sweeps=False))
    config = Config()
    config = dataclasses.replace(config, models=dataclasses.replace(config.models,
                                                                    gibbs_iterations=30))
    (base / "awh.toml").write_text(to_toml(config))
    wh = base / "wh"
    for args in (["init", "--config", str(base / "awh.toml")],
                 ["ingest", str(logs), "--quiet-period", "0"],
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


def test_exp1_prints_table_and_writes_runs_once(root: Path, capsys) -> None:
    code, out, err = _awh(capsys, "--warehouse", str(root), "experiment", "exp1")
    assert code == 0, err
    assert "v_measure" in out and "(0.71)" in out and "LSA rank" in out
    assert "LSA singular values" in out and "(LSA rank)" in out
    wh = Warehouse(root)
    first = _gold_rows(wh, "exp1:")
    runs = wh.read_partition("model_runs", DAYS[-1])
    kinds = set(runs.filter(pc.equal(runs["experiment"], "exp1"))["model_kind"].to_pylist())
    assert kinds == {"random", "kmeans", "lsa", "lda_gibbs", "svm"}
    assert first["model_runs"] == 5 and first["topic_words"] > 0
    assert first["document_topics"] > 0 and first["evaluations"] >= 5 * 6
    evaluations = wh.read_partition("evaluations", DAYS[-1])
    v = evaluations.filter(pc.and_(pc.starts_with(evaluations["run_id"], "exp1:"),
                                   pc.equal(evaluations["metric"], "v_measure")))
    assert all(0 <= x <= 1 for x in v["value"].to_pylist())
    # A rerun on the same inputs replaces its rows.
    assert _awh(capsys, "--warehouse", str(root), "experiment", "exp1")[0] == 0
    assert _gold_rows(wh, "exp1:") == first


def test_exp2a_and_exp2b(root: Path, capsys) -> None:
    code, out, err = _awh(capsys, "--warehouse", str(root), "experiment", "exp2a")
    assert code == 0, err
    assert "mean matched cosine similarity" in out and "(paper 0.90)" in out
    wh = Warehouse(root)
    evaluations = wh.read_partition("evaluations", DAYS[-1])
    cosine = evaluations.filter(pc.equal(evaluations["metric"], "matched_cosine"))
    assert cosine.num_rows == 2
    assert all(-1 <= x <= 1 for x in cosine["value"].to_pylist())

    code, out, err = _awh(capsys, "--warehouse", str(root), "experiment", "exp2b",
                          "--low-pass", "2", "--low-pass", "3")
    assert code == 0, err
    assert "low-pass filter 2" in out and "low-pass filter 3" in out and "consistency" in out
    assert _gold_rows(wh, "exp2b:")["model_runs"] == 2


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


def test_sensitivity_quick_grid(root: Path, capsys) -> None:
    code, out, err = _awh(capsys, "--warehouse", str(root), "experiment", "sensitivity",
                          "--grid", "quick", "-j", "2")
    assert code == 0, err
    assert "qdc_delta" in out and "eta_rho" in out and "best QTC quantisation" in out
    runs = Warehouse(root).read_partition("model_runs", DAYS[-1])
    mine = runs.filter(pc.equal(runs["experiment"], "sensitivity"))
    encodable = [v for v in grid(load_config(root / "awh.toml"), "quick") if v.qsr is not None]
    assert mine.num_rows == 3 * len(encodable)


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
