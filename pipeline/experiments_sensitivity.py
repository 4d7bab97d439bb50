"""The sensitivity study of Experiment 1 (the paper's Table 2), re-encoding clips in memory.

Each grid point is a variant of the encoder's parameters (:class:`transforms.params.QSRParams`,
:class:`transforms.codewords.GraphPathParams`): the calculi used, the QDC thresholds Δ, the
QSTAG path parameters (η, ρ), and the QTC quantisation factor (DESIGN §10: the paper gives
none, its default is picked from this study). The clip documents are encoded again from the
``poses`` and ``documents`` partitions with :func:`transforms.encoding.encode_document`;
nothing is written to the silver tables. Then LSA, LDA and the SVM are fitted on each
variant's corpus, as in Experiment 1, and their runs are written to the gold tables with the
variant's parameters (run ids ``sensitivity:<method>:<fingerprint>``).

Work is spread on the executor twice: encoding, one task per observation (every variant of
it in one task, so its poses travel once), then fitting, one task per variant.

Two of the paper's rows cannot be encoded here: QTC alone and QTC with TPCC ("- QDC"), because
the map graph's intervals exist only where a joint is within a QDC region of an object (the
encoder refuses QTC without QDC). They are listed with a note instead of figures.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import logging
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
from numpy.typing import NDArray

from models.corpus import Corpus, build_corpus, low_pass
from pipeline.config import Config, graph_path_params, qsr_params
from pipeline.executor import ExecutorSpec, open_executor
from pipeline.experiments_core import (
    ExperimentError,
    FitSettings,
    MethodResult,
    NoAnnotatedDocumentsError,
    RunRows,
    check_corpus,
    clip_labels,
    fit_method,
    latest_date,
    load_documents,
)
from pipeline.objects import key_objects_for
from pipeline.progress import StageProgress
from pipeline.workspace import StageRun
from transforms.codewords import GraphPathParams
from transforms.errors import InvalidParameterError
from transforms.params import QSRParams
from warehouse.lake import Warehouse
from warehouse.tables import JOINT_NAMES

log = logging.getLogger(__name__)

SENSITIVITY_METHODS = ("lsa", "lda", "svm")
QTC_QUANTISATIONS = (0.01, 0.1, 0.0)


@dataclass(frozen=True)
class Variant:
    """One grid point: a row of the table and the encoder's parameters for it."""

    group: str
    value: str
    qsr: QSRParams | None
    paths: GraphPathParams
    objects: str
    note: str = ""

    @classmethod
    def from_config(cls, group: str, value: str, config: Config, *, objects: str | None = None,
                    paths: dict[str, Any] | None = None, **qsr: Any) -> Variant:
        """The configured encoder with some parameters changed (``qsr``: QSRParams fields)."""
        base = qsr_params(config)
        try:
            params = dataclasses.replace(base, **qsr) if qsr else base
        except InvalidParameterError as err:
            if err.name != "calculi":
                raise
            # The encoder refuses the combination (QTC without QDC); the row stays, with why.
            log.debug("variant %s %s not encodable: %s", group, value, err)
            return cls(group, value, None, graph_path_params(config),
                       objects or config.objects.source,
                       note="not encodable: the encoder needs QDC beside a QTC variant")
        path_params = graph_path_params(config)
        if paths:
            path_params = dataclasses.replace(path_params, **paths)
        return cls(group, value, params, path_params, objects or config.objects.source)

    def describe(self) -> dict[str, Any]:
        """The variant as JSON-friendly parameters (for ``model_runs.params``)."""
        return {"group": self.group, "value": self.value, "objects": self.objects,
                "qsr": dataclasses.asdict(self.qsr) if self.qsr else None,
                "paths": dataclasses.asdict(self.paths)}


def grid(config: Config, name: str = "paper") -> list[Variant]:
    """The grid points: ``paper`` (every row of Table 2, plus QTC quantisation) or ``quick``."""
    if name not in ("paper", "quick"):
        raise ExperimentError(f"unknown grid {name!r}; use paper or quick")
    q = config.qsr
    qtc = q.qtc_variant
    v = Variant.from_config
    rows = [v("default", "configured", config)]
    single = [("qdc", ["qdc"]), ("tpcc", ["tpcc"]), (qtc, [qtc])]
    excluded = [("- qdc", ["tpcc", qtc]), ("- tpcc", ["qdc", qtc]), (f"- {qtc}", ["tpcc", "qdc"])]
    deltas = [(0.15, 0.5, 1.0), (0.4, 0.5, 1.0), (0.25, 0.35, 1.0), (0.25, 0.75, 1.0),
              (0.25, 0.5, 0.75), (0.25, 0.5, 1.25)]
    paths = [(3, 1), (5, 1), (3, 2), (4, 3)]
    quants = [x for x in QTC_QUANTISATIONS if x != q.qtc_quantisation_m]
    if name == "quick":
        single, excluded = single[:2], excluded[1:]
        deltas, paths = deltas[:2], paths[::2][:1] + paths[2:3]
    rows += [v("calculus", label, config, calculi=c) for label, c in single]
    rows += [v("excluded", label, config, calculi=c) for label, c in excluded]
    rows += [v("qdc_delta", "[" + ", ".join(f"{x:g}" for x in d) + "]", config,
               qdc_boundaries=d) for d in deltas]
    rows += [v("eta_rho", f"eta={e}, rho={r}", config, paths={"max_length": e, "max_rows": r})
             for e, r in paths]
    rows += [v("qtc_quantisation", f"{x:g} m", config, qtc_quantisation=x) for x in quants]
    return rows


# -- encoding clips again --------------------------------------------------------------------


@dataclass(frozen=True)
class ClipTask:
    """One observation's poses, its clips, and the variants to encode them with; picklable."""

    camera: NDArray[np.float64]
    map_xyz: NDArray[np.float64]
    clips: list[tuple[str, NDArray[np.int64]]]
    objects: dict[str, dict[str, NDArray[np.float64]]]
    variants: list[tuple[QSRParams, GraphPathParams, str]]


def encode_clip_task(task: ClipTask) -> list[list[tuple[str, NDArray, NDArray]]]:
    """Per variant, per clip: (doc_id, codeword ids, counts)."""
    from transforms.encoding import encode_document

    out = []
    for qsr, paths, source in task.variants:
        words = []
        for doc_id, index in task.clips:
            _, bag = encode_document(task.camera[index], task.map_xyz[index],
                                     task.objects[source], qsr, paths)
            words.append((doc_id, bag.codeword_id, bag.count))
        out.append(words)
    return out


def _pose_arrays(poses: pa.Table) -> dict[str, tuple[NDArray, NDArray]]:
    """Per observation the (T, 15, 3) camera and map arrays, NaN where a joint is missing."""
    joint_index = {name: i for i, name in enumerate(JOINT_NAMES)}
    obs = pc.dictionary_encode(poses["obs_id"]).combine_chunks()
    joints = pc.dictionary_encode(poses["joint"]).combine_chunks()
    joint_codes = np.array([joint_index[j] for j in joints.dictionary.to_pylist()],
                           np.intp)[joints.indices.to_numpy()]
    codes = obs.indices.to_numpy()
    frames = poses["frame"].to_numpy()
    columns = {name: poses[name].to_numpy(zero_copy_only=False).astype(np.float64)
               for name in ("cx", "cy", "cz", "x", "y", "z")}
    order = np.argsort(codes, kind="stable")
    bounds = np.searchsorted(codes[order], np.arange(len(obs.dictionary) + 1))
    arrays = {}
    for k, obs_id in enumerate(obs.dictionary.to_pylist()):
        rows = order[bounds[k]:bounds[k + 1]]
        n_frames = int(frames[rows].max()) + 1
        camera = np.full((n_frames, len(JOINT_NAMES), 3), np.nan)
        mapped = np.full_like(camera, np.nan)
        for axis, (c, m) in enumerate((("cx", "x"), ("cy", "y"), ("cz", "z"))):
            camera[frames[rows], joint_codes[rows], axis] = columns[c][rows]
            mapped[frames[rows], joint_codes[rows], axis] = columns[m][rows]
        arrays[obs_id] = (camera, mapped)
    return arrays


def _tasks(warehouse: Warehouse, documents: pa.Table, variants: Sequence[Variant]
           ) -> list[ClipTask]:
    encodable = [(v.qsr, v.paths, v.objects) for v in variants]
    sources = sorted({v.objects for v in variants})
    tasks = []
    for day in sorted(set(documents["date"].to_pylist())):
        objects = {s: {o.name: np.array([o.x, o.y, o.z])
                       for o in key_objects_for(warehouse, s, day)} for s in sources}
        clips = documents.filter(pc.equal(documents["date"], pa.scalar(day, pa.date32())))
        by_obs: dict[str, list[tuple[str, NDArray]]] = {}
        for row in clips.select(["doc_id", "obs_id", "frame_ranges"]).to_pylist():
            index = np.concatenate([np.arange(r["start_frame"], r["end_frame"] + 1)
                                    for r in row["frame_ranges"]]).astype(np.int64)
            by_obs.setdefault(row["obs_id"], []).append((row["doc_id"], index))
        wanted = pa.array(sorted(by_obs), pa.string())
        poses = warehouse.read_partition("poses", day)
        poses = poses.filter(pc.is_in(poses["obs_id"], value_set=wanted))
        arrays = _pose_arrays(poses)
        for obs_id in sorted(by_obs):
            if obs_id not in arrays:
                raise ExperimentError(f"no poses for observation {obs_id!r} of {day}; run "
                                      f"`awh transform --date {day}` again")
            camera, mapped = arrays[obs_id]
            tasks.append(ClipTask(camera, mapped, by_obs[obs_id], objects, encodable))
    return tasks


def encode_clips(warehouse: Warehouse, documents: pa.Table, variants: Sequence[Variant],
                 executor: ExecutorSpec | None = None) -> list[Corpus]:
    """Each variant's (unfiltered) corpus of the clip ``documents``, encoded in memory."""
    tasks = _tasks(warehouse, documents, variants)
    bags: list[list[tuple[str, NDArray, NDArray]]] = [[] for _ in variants]
    with StageProgress("encode clips", len(tasks), "observations") as progress, \
            open_executor(executor or ExecutorSpec(workers=1), tasks=len(tasks)) as pool:
        for encoded in pool.imap(encode_clip_task, tasks):
            for k, words in enumerate(encoded):
                bags[k].extend(words)
            progress.advance(detail=f"x {len(variants)} variants")
    doc_ids = documents["doc_id"].to_pylist()
    corpora = []
    for words in bags:
        ids = [np.full(len(w), d, dtype=object) for d, w, _ in words]
        corpora.append(build_corpus(
            np.concatenate(ids) if ids else np.zeros(0, object),
            np.concatenate([w for _, w, _ in words]) if words else np.zeros(0, np.int64),
            np.concatenate([c for _, _, c in words]) if words else np.zeros(0, np.int64),
            documents=doc_ids))
    return corpora


# -- the study -------------------------------------------------------------------------------


@dataclass(frozen=True)
class FitTask:
    corpus: Corpus
    labels: NDArray
    settings: FitSettings


def fit_variant(task: FitTask) -> list[MethodResult]:
    return [fit_method(m, task.corpus, task.labels, task.settings) for m in SENSITIVITY_METHODS]


@dataclass
class SensitivityRow:
    variant: Variant
    codebook: int = 0
    vocabulary: int = 0
    results: dict[str, MethodResult] = dataclasses.field(default_factory=dict)


@dataclass
class SensitivityResult:
    date: dt.date
    grid: str
    n_documents: int
    n_labels: int
    rows: list[SensitivityRow]
    best_quantisation: float | None


def run_sensitivity(run: StageRun, config: Config, grid_name: str = "paper",
                    executor: ExecutorSpec | None = None) -> SensitivityResult:
    """Every grid point's LSA, LDA and SVM V-measure with its codebook size; writes the runs."""
    warehouse = run.warehouse
    documents = load_documents(warehouse, "clip")
    if documents.num_rows == 0:
        raise NoAnnotatedDocumentsError("clip")
    variants = grid(config, grid_name)
    encodable = [v for v in variants if v.qsr is not None]
    corpora = encode_clips(warehouse, documents, encodable, executor)
    f = config.models.low_pass_min_docs
    filtered = [low_pass(c, min_documents=f)[0] for c in corpora]
    labels = clip_labels(documents, filtered[0])
    n_labels = len(np.unique(labels))
    for corpus in filtered:
        check_corpus("clip", corpus, n_labels)
    settings = FitSettings.from_config(config, n_labels)
    tasks = [FitTask(c, labels, settings) for c in filtered]
    rows = {id(v): SensitivityRow(v) for v in variants}
    records = RunRows()
    with StageProgress("fit variants", len(tasks), "variants") as progress, \
            open_executor(executor or ExecutorSpec(workers=1), tasks=len(tasks)) as pool:
        for variant, full, corpus, results in zip(encodable, corpora, filtered,
                                                  pool.imap(fit_variant, tasks), strict=True):
            row = rows[id(variant)]
            row.codebook, row.vocabulary = full.shape[1], corpus.shape[1]
            for result in results:
                row.results[result.method] = result
                records.add("sensitivity", result, corpus,
                            {"variant": variant.describe(), "low_pass": f})
            progress.advance(detail=f"{variant.group} {variant.value}")
    date = latest_date(documents)
    records.write(run, date)
    table = [rows[id(v)] for v in variants]
    return SensitivityResult(date, grid_name, len(labels), n_labels, table,
                             best_quantisation(table, config))


def best_quantisation(rows: list[SensitivityRow], config: Config) -> float | None:
    """The QTC quantisation whose mean V-measure over LSA, LDA and SVM is highest."""
    scores = {}
    for row in rows:
        if row.variant.qsr is None or not row.results:
            continue
        if row.variant.group == "qtc_quantisation" or row.variant.group == "default":
            values = [r.scores.v_measure for r in row.results.values() if r.scores is not None]
            scores[row.variant.qsr.qtc_quantisation] = float(np.mean(values))
    if not scores:
        return None
    return max(scores, key=lambda x: (scores[x], x == config.qsr.qtc_quantisation_m))
