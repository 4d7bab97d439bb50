"""Clip documents encoded again in memory, under other encoder parameters (never written).

A :class:`Variant` is the encoder's parameters (:class:`transforms.params.QSRParams`,
:class:`transforms.codewords.GraphPathParams`) and key-object source of one grid point of the
sensitivity study (:mod:`.sensitivity`), or of Experiment 1 under the other object source. The
documents are encoded again from the ``poses`` and ``documents`` partitions with
:func:`transforms.encoding.encode_document`, one task per observation on the executor (every
variant of it in one task, so its poses travel once); nothing is written to the silver tables.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
from numpy.typing import NDArray

from models.corpus import Corpus, build_corpus
from pipeline.config import Config, graph_path_params, qsr_params
from pipeline.executor import ExecutorSpec, open_executor
from pipeline.experiments.core import ExperimentError
from pipeline.objects import key_objects_for
from pipeline.progress import StageProgress
from transforms.codewords import GraphPathParams
from transforms.errors import InvalidParameterError
from transforms.params import QSRParams
from warehouse.lake import Warehouse
from warehouse.tables import JOINT_NAMES

log = logging.getLogger(__name__)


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



@dataclass(frozen=True)
class ClipTask:
    """One observation's poses, its clips, and the variants to encode them with; picklable."""

    camera: NDArray[np.float64]
    map_xyz: NDArray[np.float64]
    clips: list[tuple[str, NDArray[np.int64]]]
    objects: dict[str, dict[str, NDArray[np.float64]]]
    variants: list[tuple[QSRParams, GraphPathParams, str]]
    tracks: dict[str, NDArray[np.float64]] = dataclasses.field(default_factory=dict)
    """The observation's moving objects (``object_poses``), (T, 3) each, beside any source's."""


def encode_clip_task(task: ClipTask) -> list[list[tuple[str, NDArray, NDArray]]]:
    """Per variant, per clip: (doc_id, codeword ids, counts)."""
    from transforms.encoding import document_objects, encode_document

    out = []
    for qsr, paths, source in task.variants:
        words = []
        objects = {**task.objects[source], **task.tracks}  # as the transform stage joins them
        for doc_id, index in task.clips:
            _, bag = encode_document(task.camera[index], task.map_xyz[index],
                                     document_objects(objects, index), qsr, paths)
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


def _object_tracks(rows: pa.Table, n_frames: int) -> dict[str, NDArray[np.float64]]:
    """One observation's ``object_poses`` rows as ``{object_id: (n_frames, 3)}``, map metres,
    NaN where unknown; sorted by object id, as the transform stage orders them."""
    names = np.array(rows["object_id"].to_pylist(), dtype=object)
    frames = rows["frame"].to_numpy()
    xyz = np.stack([rows[k].to_numpy(zero_copy_only=False).astype(np.float64) for k in "xyz"],
                   axis=1) if rows.num_rows else np.zeros((0, 3))
    tracks = {}
    for name in sorted(set(names.tolist())):
        mine = names == name
        track = np.full((n_frames, 3), np.nan)
        track[frames[mine]] = xyz[mine]
        tracks[name] = track
    return tracks


PoseArrays = dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]]
"""Per observation id its (T, 15, 3) camera and map joints, metres, NaN where missing."""
PosesOf = Callable[[dt.date, pa.Array], PoseArrays]
"""The poses of a date's observations (the ids given), as arrays."""


def stored_poses(warehouse: Warehouse) -> PosesOf:
    """The poses of the ``poses`` partitions: those the transform stage encoded."""
    def poses_of(day: dt.date, wanted: pa.Array) -> PoseArrays:
        poses = warehouse.read_partition("poses", day)
        return _pose_arrays(poses.filter(pc.is_in(poses["obs_id"], value_set=wanted)))
    return poses_of


def _tasks(warehouse: Warehouse, documents: pa.Table, variants: Sequence[Variant],
           poses_of: PosesOf) -> list[ClipTask]:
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
        arrays = poses_of(day, wanted)
        moving = warehouse.read_partition("object_poses", day)
        moving = moving.filter(pc.is_in(moving["obs_id"], value_set=wanted))
        for obs_id in sorted(by_obs):
            if obs_id not in arrays:
                raise ExperimentError(f"no poses for observation {obs_id!r} of {day}; run "
                                      f"`awh transform --date {day}` again")
            camera, mapped = arrays[obs_id]
            tracks = _object_tracks(moving.filter(pc.equal(moving["obs_id"], obs_id)),
                                    len(camera))
            tasks.append(ClipTask(camera, mapped, by_obs[obs_id], objects, encodable, tracks))
    return tasks


def encode_clips(warehouse: Warehouse, documents: pa.Table, variants: Sequence[Variant],
                 executor: ExecutorSpec | None = None, poses_of: PosesOf | None = None
                 ) -> list[Corpus]:
    """Each variant's (unfiltered) corpus of the clip ``documents``, encoded in memory from
    ``poses_of`` (default: :func:`stored_poses`)."""
    tasks = _tasks(warehouse, documents, variants, poses_of or stored_poses(warehouse))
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
