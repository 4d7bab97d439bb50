"""The transform stage of one date: bronze skeletons to observations, poses, documents,
intervals, interval edges, codeword counts and the codebook (DESIGN §7, §8); bronze object
tracks (CAD-120's moving objects) to ``object_poses``, each observation encoded against its
own moving objects beside the date's static key objects.

Everything written is a whole partition of date D, replaced atomically, and computed from D's
skeletons, the transforms and robot states D needs wherever they were logged (a recording's
static transforms, its neighbours' edges: :mod:`pipeline.day_inputs`), the key objects, the
annotations and the configuration alone, so a rerun of D writes identical bytes. The codebook
is append-only: D's partition holds the codewords first seen on D, i.e. those of D's documents
that no earlier partition holds.
"""

from __future__ import annotations

import datetime as dt
import logging
from dataclasses import dataclass, field, replace

import numpy as np
import pyarrow as pa

from pipeline.config import Config, graph_path_params, qsr_params
from pipeline.day_inputs import place_day
from pipeline.executor import ExecutorSpec, imap_batched, open_executor
from pipeline.late_data import clear_stale
from pipeline.objects import key_objects_for
from pipeline.progress import StageProgress
from pipeline.workspace import StageRun
from transforms.codewords import DocumentCodewords, GraphPathParams
from transforms.documents import Annotation, Document, observation_documents
from transforms.encoding import IntervalTable, document_objects, encode_document
from transforms.object_poses import ObjectPoses, object_tracks_of
from transforms.observations import Frames, ObservationSpans
from transforms.params import QSRParams
from transforms.poses import MapPoses, waypoint_name
from warehouse.lake import Warehouse
from warehouse.ledger import fingerprint
from warehouse.tables import JOINT_NAMES, TABLES

log = logging.getLogger(__name__)

ENCODE_S_PER_OBSERVATION = 0.015
ENCODE_S_PER_FRAME = 3.5e-5
"""Seconds to encode an observation, and each of its frames (one core, the simulated default
days: 20 ms for a typical one); only how observations are batched into tasks depends on them."""


@dataclass
class TransformSummary:
    date: dt.date
    observations: int = 0
    failed_observations: int = 0
    documents: dict[str, int] = field(default_factory=dict)
    frames: int = 0
    codewords: int = 0
    new_codewords: int = 0
    seconds: float = 0.0


def _annotations(warehouse: Warehouse) -> list[Annotation]:
    """Every annotation with a time span, once: the same segment from two sources (a Leeds
    folder's labels.txt and a ground-truth CSV beside it) counts once."""
    found: dict[tuple, Annotation] = {}
    for day in warehouse.partitions("annotations"):
        rows = warehouse.read_partition("annotations", day).sort_by("annotation_id").to_pylist()
        for r in rows:
            if r["start_ns"] is None or r["end_ns"] is None:
                continue
            key = (r["uuid"], r["label"], r["start_ns"], r["end_ns"])
            found.setdefault(key, Annotation(r["annotation_id"], r["uuid"], r["label"],
                                             r["start_ns"], r["end_ns"]))
    return sorted(found.values(), key=lambda a: a.annotation_id)


def _ts(ns: np.ndarray) -> pa.Array:
    return pa.array(np.asarray(ns, np.int64) // 1000, pa.timestamp("us", tz="UTC"))


def _observation_table(frames: Frames, spans: ObservationSpans, placed: MapPoses) -> pa.Table:
    start_ns = frames.stamp_ns[spans.start]
    end_ns = frames.stamp_ns[spans.stop - 1]
    return pa.table({
        "obs_id": pa.array(spans.obs_id.tolist(), pa.string()),
        "uuid": pa.array(frames.uuid[spans.start].tolist(), pa.string()),
        "file_id": pa.array(frames.file_id[spans.start].tolist(), pa.string()),
        "start_ns": start_ns, "end_ns": end_ns,
        "start_time": _ts(start_ns), "end_time": _ts(end_ns),
        "n_frames": (spans.stop - spans.start).astype(np.int32),
        "waypoint": pa.array(waypoint_name(placed.robot_xy), pa.string()),
        "robot_x": placed.robot_xy[:, 0], "robot_y": placed.robot_xy[:, 1],
        "status": pa.array(["ok" if e is None else "failed" for e in placed.error], pa.string()),
        "error": pa.array(placed.error, pa.string()),
    }, schema=TABLES["observations"].schema)


def _pose_table(frames: Frames, spans: ObservationSpans, placed: MapPoses,
                ok: np.ndarray) -> pa.Table:
    n_joints = len(JOINT_NAMES)
    index = np.concatenate([np.arange(s, e) for s, e, good in
                            zip(spans.start, spans.stop, ok, strict=True) if good]
                           or [np.zeros(0, np.int64)]).astype(np.int64)
    obs_of_frame = np.repeat(np.flatnonzero(ok), (spans.stop - spans.start)[ok])
    frame_in_obs = index - spans.start[obs_of_frame]
    camera = frames.camera[index].reshape(-1, 3)
    mapped = placed.xyz[index].reshape(-1, 3)
    confidence = frames.confidence[index].ravel()

    def column(values: np.ndarray) -> pa.Array:
        return pa.array(values, pa.float64(), mask=np.isnan(values))

    obs_ids = pa.DictionaryArray.from_arrays(
        pa.array(np.repeat(obs_of_frame, n_joints).astype(np.int32)),
        pa.array(spans.obs_id.tolist(), pa.string()))
    joints = pa.DictionaryArray.from_arrays(
        pa.array(np.tile(np.arange(n_joints, dtype=np.int32), len(index))),
        pa.array(JOINT_NAMES, pa.string()))
    return pa.table({
        "obs_id": obs_ids,
        "frame": np.repeat(frame_in_obs, n_joints).astype(np.int32),
        "log_time_ns": np.repeat(frames.log_time_ns[index], n_joints),
        "joint": joints,
        "cx": column(camera[:, 0]), "cy": column(camera[:, 1]), "cz": column(camera[:, 2]),
        "x": column(mapped[:, 0]), "y": column(mapped[:, 1]), "z": column(mapped[:, 2]),
        "confidence": pa.array(confidence, pa.float32(), mask=np.isnan(confidence)),
    })


def _object_pose_table(frames: Frames, spans: ObservationSpans, objects: ObjectPoses
                       ) -> pa.Table:
    def column(values: np.ndarray) -> pa.Array:
        return pa.array(values, pa.float64(), mask=np.isnan(values))

    index = spans.start[objects.observation] + objects.frame
    return pa.table({
        "obs_id": pa.array(np.asarray(spans.obs_id, object)[objects.observation].tolist(),
                           pa.string()),
        "frame": objects.frame.astype(np.int32),
        "log_time_ns": frames.log_time_ns[index].astype(np.int64),
        "object_id": pa.array(objects.object_id.tolist(), pa.string()),
        "x": column(objects.xyz[:, 0]), "y": column(objects.xyz[:, 1]),
        "z": column(objects.xyz[:, 2]),
    }, schema=TABLES["object_poses"].schema)


def _document_row(doc: Document, stamps_ns: np.ndarray) -> dict:
    first = int(stamps_ns[doc.frame_ranges[0][0]])
    return {"doc_id": doc.doc_id, "obs_id": doc.obs_id, "segmentation": doc.segmentation,
            "frame_ranges": [{"start_frame": s, "end_frame": e} for s, e in doc.frame_ranges],
            "n_frames": doc.n_frames, "label": doc.label, "start_ns": first,
            "start_time": first // 1000}


def _earlier_codewords(warehouse: Warehouse, date: dt.date) -> np.ndarray:
    ids = [warehouse.read_partition("codebook", day, ["codeword_id"])["codeword_id"].to_numpy()
           for day in warehouse.partitions("codebook") if day < date]
    return np.concatenate(ids) if ids else np.zeros(0, np.int64)


@dataclass(frozen=True)
class ObservationTask:
    """What encoding one observation needs; picklable, so any executor can run it."""

    obs_id: str
    uuid: str
    stamps_ns: np.ndarray
    camera: np.ndarray
    map_xyz: np.ndarray
    annotations: list[Annotation]
    objects: dict[str, np.ndarray]  # fixed (3,), or a moving object's track (T, 3)
    qsr: QSRParams
    paths: GraphPathParams


def encode_observation(task: ObservationTask) -> list[tuple[Document, IntervalTable,
                                                            DocumentCodewords]]:
    """Every document of one observation with its intervals and codewords."""
    encoded = []
    for doc in observation_documents(task.obs_id, task.uuid, task.stamps_ns, task.annotations):
        index = doc.frame_index()
        table, words = encode_document(task.camera[index], task.map_xyz[index],
                                       document_objects(task.objects, index), task.qsr,
                                       task.paths)
        # Texts as Python strings: a fixed-width str array pickles every text at the longest's
        # width in UTF-32, and made most of what a worker sent back (16.5 of a day's 18 MB).
        encoded.append((doc, table, replace(words, text=words.text.astype(object))))
    return encoded


def encode_seconds(task: ObservationTask) -> float:
    """Estimated seconds :func:`encode_observation` takes on ``task``."""
    return ENCODE_S_PER_OBSERVATION + ENCODE_S_PER_FRAME * len(task.stamps_ns)


def run_transform(run: StageRun, config: Config, date: dt.date,
                  executor: ExecutorSpec | None = None) -> TransformSummary:
    """Compute and write every silver partition of ``date``.

    Observations are encoded on ``executor`` (default: serial), several to a task; the
    partitions do not depend on which executor ran, nor on how observations were batched.
    """
    warehouse = run.warehouse
    summary = TransformSummary(date)
    qsr, paths = qsr_params(config), graph_path_params(config)
    objects = {o.name: np.array([o.x, o.y, o.z])
               for o in key_objects_for(warehouse, config.objects.source, date)}
    day = place_day(warehouse, config, date)
    frames, spans, placed = day.frames, day.spans, day.placed
    ok = np.array([e is None for e in placed.error], bool)
    annotations = _annotations(warehouse)
    run.input_fingerprint = fingerprint(
        sorted(str(p) for p in day.reads), sorted(objects),
        [a.annotation_id for a in annotations], qsr, paths)

    tasks = []
    for k in np.flatnonzero(ok):
        start, stop = int(spans.start[k]), int(spans.stop[k])
        uuid = frames.uuid[start]
        # The observation's own moving objects beside the date's static ones (a tracked
        # object of a static one's name takes its place, where it is).
        mine = {**objects, **object_tracks_of(day.objects, int(k), stop - start)}
        tasks.append(ObservationTask(
            spans.obs_id[k], uuid, frames.stamp_ns[start:stop], frames.camera[start:stop],
            placed.xyz[start:stop], [a for a in annotations if a.uuid == uuid], mine, qsr,
            paths))
    documents, intervals, edges, counts = [], [], [], []
    codebook: dict[int, tuple[str, int]] = {}
    with StageProgress(f"transform {date}", len(tasks), "observations") as progress, \
            open_executor(executor or ExecutorSpec(workers=1), tasks=len(tasks)) as pool:
        encodings = imap_batched(pool, encode_observation, tasks,
                                 [encode_seconds(task) for task in tasks])
        for task, encoded in zip(tasks, encodings, strict=True):
            for doc, table, words in encoded:
                documents.append(_document_row(doc, task.stamps_ns))
                n = len(table)
                intervals.append(pa.table({
                    "doc_id": pa.array([doc.doc_id] * n, pa.string()),
                    "interval_id": np.arange(n, dtype=np.int32),
                    "graph": table.graph, "subject": table.subject, "object": table.obj,
                    "value": table.value, "start_frame": table.start.astype(np.int32),
                    "end_frame": table.end.astype(np.int32)}))
                edges.append(pa.table({
                    "doc_id": pa.array([doc.doc_id] * len(words.edge_src), pa.string()),
                    "src": words.edge_src.astype(np.int32), "dst": words.edge_dst.astype(np.int32),
                    "allen": words.edge_allen}))
                counts.append(pa.table({
                    "doc_id": pa.array([doc.doc_id] * len(words.codeword_id), pa.string()),
                    "codeword_id": words.codeword_id, "count": words.count.astype(np.int32)}))
                for cid, text, length in zip(words.codeword_id.tolist(), words.text.tolist(),
                                             words.length.tolist(), strict=True):
                    codebook.setdefault(cid, (text, length))
                summary.documents[doc.segmentation] = summary.documents.get(
                    doc.segmentation, 0) + 1
                if doc.segmentation == "whole":
                    summary.frames += doc.n_frames
            progress.advance(detail=f"{summary.frames:,} frames")
        summary.seconds = progress.elapsed_s

    earlier = _earlier_codewords(warehouse, date)
    new_ids = sorted(set(codebook) - set(earlier.tolist()))
    outputs = {
        "observations": _observation_table(frames, spans, placed),
        "poses": _pose_table(frames, spans, placed, ok),
        "object_poses": _object_pose_table(frames, spans, day.objects),
        "documents": pa.Table.from_pylist(documents, schema=TABLES["documents"].schema),
        "qsr_intervals": _concat(intervals, "qsr_intervals"),
        "interval_edges": _concat(edges, "interval_edges"),
        "codeword_counts": _concat(counts, "codeword_counts"),
        "codebook": pa.table({
            "codeword_id": pa.array(new_ids, pa.int64()),
            "text": pa.array([codebook[i][0] for i in new_ids], pa.string()),
            "length": pa.array([codebook[i][1] for i in new_ids], pa.int8()),
            "first_seen": pa.array([date] * len(new_ids), pa.date32())}),
    }
    for name, table in outputs.items():
        warehouse.write_partition(name, date, table)
        run.wrote(name, table.num_rows)
    clear_stale(warehouse, date)
    summary.observations = len(spans)
    summary.failed_observations = int((~ok).sum())
    summary.codewords = len(codebook)
    summary.new_codewords = len(new_ids)
    return summary


def _concat(parts: list[pa.Table], table: str) -> pa.Table:
    schema = TABLES[table].schema
    if not parts:
        return schema.empty_table()
    return pa.concat_tables([p.cast(schema) for p in parts])
