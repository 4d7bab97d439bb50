"""Learning the key-object map of a night, and scoring it against the manual file (§7).

``learn_objects`` fuses the night's registered sweeps, removes the large planes and clusters
the rest (:mod:`transforms.objects`), counts where hands come close and slow down
(:mod:`transforms.objects_evidence`), keeps stable ids across nights by matching to the
previous night's candidates, and writes the ``learned`` set (and the ``candidate`` state the
next night starts from) into ``key_objects``. ``evaluate_objects`` matches the learned set to a
manual file within a radius (Hungarian) and keeps precision, recall and the mean position
error in ``evaluations``.
"""

from __future__ import annotations

import datetime as dt
import json
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from pipeline.config import Config, evidence_params, segmentation_params
from pipeline.day_inputs import day_buffers, place_day
from pipeline.errors import PipelineError
from pipeline.objects import read_key_object_file
from pipeline.workspace import StageRun
from transforms.errors import TransformError
from transforms.objects_evidence import (
    MapEvaluation,
    evaluate_map,
    hand_speeds,
    interaction_support,
    match_within,
    merged_candidates,
)
from transforms.observations import JOINT_INDEX
from transforms.poses import MAP_FRAME
from warehouse.lake import Warehouse
from warehouse.ledger import fingerprint
from warehouse.tables import TABLES

if TYPE_CHECKING:
    from transforms.objects import Candidates  # loads Open3D: only where it is used

log = logging.getLogger(__name__)


LEARNED = "learned"
CANDIDATE = "candidate"
"""``key_objects.source`` of the learner's state: every candidate seen, with the support it has
accumulated. The learned set is the candidates whose support reaches ``objects.min_support``;
the encoder never reads candidate rows."""

HANDS = ("left_hand", "right_hand")


class NoSweepsError(PipelineError):
    def __init__(self, date: dt.date, reason: str) -> None:
        self.date = date
        super().__init__(
            f"no usable point-cloud sweeps on {date} ({reason}) and no earlier learned map; "
            "ingest logs with sweeps of that day (PointCloud2 on a point_cloud topic), or use "
            "objects.source = 'manual'")


class NoLearnedMapError(PipelineError):
    def __init__(self, date: dt.date) -> None:
        super().__init__(f"no learned key objects on or before {date}; learn them first with "
                         f"`awh objects --date {date}`")


@dataclass
class LearnSummary:
    """What :func:`learn_objects` did on one date."""

    date: dt.date
    clouds: int = 0
    skipped_clouds: list[str] = field(default_factory=list)
    fused_points: int = 0
    downsampled_points: int = 0
    planes: int = 0
    object_points: int = 0
    candidates: int = 0
    new_ids: int = 0
    carried: int = 0
    merged: int = 0
    """Tonight's clusters dropped as merges of known candidates that they did not match."""
    kept: int = 0
    hand_samples: int = 0
    poses_from: str = "poses"
    kept_map_of: dt.date | None = None
    """Set when the date had no usable sweeps: the map of this earlier date stays in use."""
    seconds: float = 0.0


def registered_clouds(warehouse: Warehouse, config: Config, date: dt.date
                      ) -> tuple[list[np.ndarray], list[str], list[str]]:
    """The sweeps of ``date`` in the map frame, each checked; a bad cloud is skipped.

    Returns
    -------
    clouds : list of ndarray of shape (n_i, 3), map frame, metres
    names : list of str
        ``file_id/cloud_id`` of each cloud used.
    skipped : list of str
        One line per cloud that could not be used, with the reason.
    """
    headers = warehouse.read_partition("point_clouds", date).sort_by(
        [("file_id", "ascending"), ("stamp_ns", "ascending"), ("cloud_id", "ascending")])
    if not headers.num_rows:
        return [], [], []
    points = warehouse.read_partition("cloud_points", date)
    key = pc.binary_join_element_wise(points["file_id"], points["cloud_id"], "/")
    encoded = pc.dictionary_encode(key).combine_chunks()
    codes = encoded.indices.to_numpy()
    order = np.argsort(codes, kind="stable")
    bounds = np.searchsorted(codes[order], np.arange(len(encoded.dictionary) + 1))
    where = {name: k for k, name in enumerate(encoded.dictionary.to_pylist())}
    xyz = np.stack([points[k].to_numpy() for k in "xyz"], axis=1)
    from transforms.objects import check_cloud  # Open3D loads only for the stage that uses it

    sources, buffers = day_buffers(warehouse, config, date,
                                   set(headers["file_id"].to_pylist()))
    clouds, names, skipped = [], [], []
    for row in headers.select(["file_id", "cloud_id", "stamp_ns", "frame_id"]).to_pylist():
        name = f"{row['file_id']}/{row['cloud_id']}"
        k = where.get(name)
        own = xyz[order[bounds[k]:bounds[k + 1]]] if k is not None else np.zeros((0, 3))
        try:
            finite = check_cloud(own, name)
            source = sources.get(row["file_id"])
            buffer = buffers.get(source.recording if source else row["file_id"])
            if buffer is None:
                raise TransformError(f"point cloud {name!r}: its source has no tf; it is skipped")
            rigid = buffer.lookup(MAP_FRAME, row["frame_id"], np.array([row["stamp_ns"]]))
        except TransformError as err:
            log.warning("%s", err)
            skipped.append(str(err))
            continue
        clouds.append(rigid.apply(finite[None])[0])
        names.append(name)
    return clouds, names, skipped


def _hands_from_poses(poses: pa.Table) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    hands = poses.filter(pc.is_in(poses["joint"], value_set=pa.array(HANDS)))
    hands = hands.sort_by([("obs_id", "ascending"), ("joint", "ascending"),
                           ("frame", "ascending")])
    track_key = pc.binary_join_element_wise(hands["obs_id"].cast(pa.string()),
                                            hands["joint"].cast(pa.string()), "/")
    track = pc.dictionary_encode(track_key).combine_chunks().indices.to_numpy()
    xyz = np.stack([hands[k].to_numpy(zero_copy_only=False) for k in "xyz"], axis=1)
    return track.astype(np.int64), hands["log_time_ns"].to_numpy(), xyz.astype(np.float64)


def _hands_from_bronze(warehouse: Warehouse, config: Config, date: dt.date
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Map-frame hands computed as the transform stage does, for a date not transformed yet
    (the learned map of the first night is needed before that night's transform)."""
    day = place_day(warehouse, config, date)
    frames, spans, placed = day.frames, day.spans, day.placed
    obs = np.repeat(np.arange(len(spans)), spans.stop - spans.start)
    tracks, stamps, xyz = [], [], []
    for h, joint in enumerate(HANDS):
        tracks.append(obs * len(HANDS) + h)
        stamps.append(frames.log_time_ns)
        xyz.append(placed.xyz[:, JOINT_INDEX[joint]])
    track = np.concatenate(tracks)
    order = np.lexsort((np.concatenate(stamps), track))
    return track[order], np.concatenate(stamps)[order], np.concatenate(xyz)[order]


def hand_samples(warehouse: Warehouse, config: Config, date: dt.date
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, str]:
    """Hand tracks of ``date`` (track, log time ns, map xyz) and where they came from."""
    poses = warehouse.read_partition("poses", date)
    if poses.num_rows:
        return (*_hands_from_poses(poses), "poses")
    if warehouse.read_partition("skeleton_joints", date).num_rows:
        return (*_hands_from_bronze(warehouse, config, date), "skeletons")
    empty = np.zeros(0, np.int64)
    return empty, empty.copy(), np.zeros((0, 3)), "none"


def _object_number(object_id: str) -> int:
    return int(object_id.split(":", 1)[1])


def _previous_candidates(warehouse: Warehouse, date: dt.date) -> tuple[dt.date | None, pa.Table]:
    for day in reversed(warehouse.partitions("key_objects")):
        if day >= date:
            continue
        table = warehouse.read_partition("key_objects", day)
        chosen = table.filter(pc.equal(table["source"], CANDIDATE))
        if chosen.num_rows:
            return day, chosen.sort_by("object_id")
    return None, TABLES["key_objects"].schema.empty_table()


def _next_number(warehouse: Warehouse, date: dt.date) -> int:
    """The first object number no partition before ``date`` has used."""
    used = [0]
    for day in warehouse.partitions("key_objects"):
        if day < date:
            table = warehouse.read_partition("key_objects", day)
            ids = table.filter(pc.is_in(table["source"], value_set=pa.array([CANDIDATE,
                                                                              LEARNED])))
            used += [_object_number(i) + 1 for i in ids["object_id"].to_pylist()]
    return max(used)


def _ransac_seed(config: Config, date: dt.date) -> int:
    return (config.warehouse.seed * 1_000_003 + date.toordinal()) % (2**31 - 1)


@dataclass(frozen=True)
class _Tracked:
    rows: list[dict]
    """Candidate rows, tonight's and the carried ones, by object number."""
    new_ids: int
    merged: int
    carried: int


def _track(cand: Candidates, tonight: np.ndarray, previous: pa.Table, radius_m: float,
           number: int) -> _Tracked:
    """Tonight's candidates with ids and accumulated support from the previous night's.

    Matched candidates keep their id and add tonight's support to theirs; unmatched previous
    candidates with support are carried over; a new cluster whose box holds one of those is
    a merge of known objects and is dropped; the other new ones are numbered from ``number``.
    """
    prev_xyz = np.stack([previous[k].to_numpy() for k in "xyz"], axis=1).reshape(-1, 3)
    prev_support = previous["support"].to_numpy().astype(np.int64)
    prev_ids = previous["object_id"].to_pylist()
    i_new, i_prev, _ = match_within(cand.centroid, prev_xyz, radius_m)
    ids: list[str] = [""] * len(cand)
    support = np.asarray(tonight, np.int64).copy()
    for a, b in zip(i_new.tolist(), i_prev.tolist(), strict=True):
        ids[a] = prev_ids[b]
        support[a] += prev_support[b]
    unmatched = np.setdiff1d(np.arange(len(previous)), i_prev)
    unmatched = unmatched[prev_support[unmatched] > 0]
    merged = merged_candidates(cand.box_min, cand.box_max, prev_xyz[unmatched])
    merged[i_new] = False
    new_ids = 0
    for a in range(len(cand)):
        if not ids[a] and not merged[a]:
            ids[a] = f"{LEARNED}:{number + new_ids}"
            new_ids += 1
    rows = [{"object_id": ids[a], "name": f"object_{_object_number(ids[a])}",
             "x": float(cand.centroid[a, 0]), "y": float(cand.centroid[a, 1]),
             "z": float(cand.centroid[a, 2]), "extent_x": float(cand.extent[a, 0]),
             "extent_y": float(cand.extent[a, 1]), "extent_z": float(cand.extent[a, 2]),
             "source": CANDIDATE, "support": int(support[a])} for a in range(len(cand))
            if not merged[a]]
    previous_rows = previous.to_pylist()
    rows += [previous_rows[k] for k in unmatched.tolist()]
    rows.sort(key=lambda r: _object_number(r["object_id"]))
    return _Tracked(rows, new_ids, int(merged.sum()), len(unmatched))


def learn_objects(run: StageRun, config: Config, date: dt.date) -> LearnSummary:
    """Learn the key-object map of ``date`` and write it to ``key_objects`` (DESIGN §7).

    Tonight's sweeps are fused, cleared of planes and clustered into candidates; slow hands
    within reach are counted for the nearest; candidates are matched to the previous night's
    (within ``objects.match_radius_m``) and keep their id and accumulated support; the previous
    night's candidates not seen tonight are carried over while they have support, and a new
    cluster whose box holds one of those is a merge of known objects (two objects a bad night
    did not separate, or an object and a leftover of a surface) and is dropped. The
    ``candidate`` rows are all of them, the ``learned`` rows those with enough support.

    A date without usable sweeps keeps the previous map (nothing is written) and says so.
    """
    from transforms.objects import segment_candidates

    warehouse = run.warehouse
    summary = LearnSummary(date)
    started = time.perf_counter()
    seg_params = segmentation_params(config, seed=_ransac_seed(config, date))
    ev_params = evidence_params(config)
    clouds, names, summary.skipped_clouds = registered_clouds(warehouse, config, date)
    summary.clouds = len(clouds)
    prev_date, previous = _previous_candidates(warehouse, date)
    if not clouds:
        reason = (f"all {len(summary.skipped_clouds)} clouds unusable" if summary.skipped_clouds
                  else "no point clouds ingested")
        if prev_date is None:
            raise NoSweepsError(date, reason)
        log.warning("no usable sweeps on %s (%s); keeping the learned map of %s", date, reason,
                    prev_date)
        summary.kept_map_of = prev_date
        summary.seconds = time.perf_counter() - started
        return summary

    run.input_fingerprint = fingerprint(
        [str(p) for t in ("point_clouds", "cloud_points", "tf", "poses", "skeleton_joints")
         for p in warehouse.partition_files(t, date)], names, seg_params, ev_params,
        str(prev_date))
    found = segment_candidates(clouds, seg_params)
    cand = found.candidates
    track, stamps, hands, summary.poses_from = hand_samples(warehouse, config, date)
    if summary.poses_from == "none":
        log.warning("no poses or skeletons on %s: no interaction evidence tonight", date)
    speed = hand_speeds(track, stamps, hands, ev_params.max_gap_s)
    tonight = interaction_support(found.points, found.member, len(cand), hands, speed, ev_params)

    tracked = _track(cand, tonight, previous, ev_params.match_radius_m,
                     _next_number(warehouse, date))
    rows = tracked.rows
    learned = [dict(r, source=LEARNED) for r in rows if r["support"] >= ev_params.min_support]
    table = pa.Table.from_pylist(rows + learned, schema=TABLES["key_objects"].schema)
    existing = warehouse.read_partition("key_objects", date)
    others = existing.filter(pc.invert(pc.is_in(existing["source"],
                                                value_set=pa.array([CANDIDATE, LEARNED]))))
    warehouse.write_partition("key_objects", date, pa.concat_tables([others, table]))
    run.wrote("key_objects", table.num_rows)

    summary.fused_points = found.fused_points
    summary.downsampled_points = found.downsampled_points
    summary.planes = int((found.planes.removed > 0).sum())
    summary.object_points = found.object_points
    summary.candidates = len(cand) - tracked.merged
    summary.new_ids, summary.merged, summary.carried = (tracked.new_ids, tracked.merged,
                                                        tracked.carried)
    summary.kept = len(learned)
    summary.hand_samples = int(np.isfinite(hands).all(axis=1).sum())
    summary.seconds = time.perf_counter() - started
    return summary


def learned_positions(warehouse: Warehouse, date: dt.date) -> tuple[dt.date, pa.Table]:
    """The newest learned set dated on or before ``date``, and its date."""
    for day in reversed(warehouse.partitions("key_objects")):
        if day > date:
            continue
        table = warehouse.read_partition("key_objects", day)
        chosen = table.filter(pc.equal(table["source"], LEARNED))
        if chosen.num_rows:
            return day, chosen.sort_by("object_id")
    raise NoLearnedMapError(date)


def evaluate_objects(run: StageRun, config: Config, date: dt.date, path: Path
                     ) -> MapEvaluation:
    """Compare the learned set of ``date`` with a manual file and keep the figures.

    Hungarian matching within ``objects.evaluation_radius_m``; ``evaluations`` gets, under
    run id ``objects:<date>``, the metrics precision, recall and position_error (metres, the
    mean over matched pairs), with the counts in ``detail`` (JSON).
    """
    reference = read_key_object_file(path)
    map_date, learned = learned_positions(run.warehouse, date)
    xyz = np.stack([learned[k].to_numpy() for k in "xyz"], axis=1)
    ref_xyz = np.array([[o.x, o.y, o.z] for o in reference])
    result = evaluate_map(xyz, ref_xyz, config.objects.evaluation_radius_m)
    names = learned["name"].to_pylist()
    detail = json.dumps({
        "file": str(path), "map_date": map_date.isoformat(),
        "radius_m": config.objects.evaluation_radius_m, "matched": result.matched,
        "learned": result.n_learned, "reference": result.n_reference,
        "pairs": {names[i]: reference[j].name for i, j in
                  zip(result.learned_index.tolist(), result.reference_index.tolist(),
                      strict=True)}}, sort_keys=True)
    run_id = f"objects:{date.isoformat()}"
    error = result.position_error_m
    rows = pa.table({
        "run_id": [run_id] * 3,
        "metric": ["precision", "recall", "position_error"],
        "value": pa.array([result.precision, result.recall, error], pa.float64(),
                          mask=np.isnan([0.0, 0.0, error])),
        "detail": [detail] * 3})
    existing = run.warehouse.read_partition("evaluations", date)
    others = existing.filter(pc.not_equal(existing["run_id"], run_id))
    run.warehouse.write_partition("evaluations", date,
                                  pa.concat_tables([others, rows.cast(others.schema)]))
    run.wrote("evaluations", rows.num_rows)
    return result
