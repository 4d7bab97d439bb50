"""What the transform of one date reads, wherever it was logged (DESIGN §7).

A date partition holds the messages whose log time falls on that local date, but placing the
day's people in the map needs more than that:

- the static transforms of each recording, published once when it started (latched
  ``/tf_static``), however many days or files back;
- the dynamic transforms, robot poses and pan-tilt states from just before the day's first
  minute and just after its last, which lie in the neighbouring partitions;
- every file of a recording that a recorder split by size or duration, read together, so that
  an observation or a tf time series runs on across a split.

``raw_files`` says which recording each source belongs to (``recording``), the span of its log
times and whether it logged static transforms; this module reads exactly those files of the
bronze tables that the day needs, and cuts the dynamic rows to the day's window widened by a
margin on each side.
"""

from __future__ import annotations

import datetime as dt
import zoneinfo
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from pipeline.config import Config
from pipeline.errors import PipelineError
from transforms.object_poses import ObjectPoses, ObjectRows, place_objects
from transforms.observations import Frames, ObservationSpans, pivot_frames, split_observations
from transforms.poses import MapPoses, RobotTrack, map_poses
from transforms.split_tracks import join_split_tracks
from transforms.tf_buffer import TransformBuffer
from warehouse.lake import SOURCE_LEDGER, Warehouse
from warehouse.table_cache import read_all
from warehouse.tables import TABLES

_DAY = dt.timedelta(days=1)


@dataclass(frozen=True)
class DayWindow:
    """A local date as an interval of log times, with the margin read on each side.

    Attributes
    ----------
    date : datetime.date
    start_ns, stop_ns : int
        Local midnight of ``date`` and of the next day, nanoseconds since the epoch (the day is
        ``[start_ns, stop_ns)``; 23 or 25 hours on a clock change).
    margin_ns : int
        How far beyond each edge dynamic transforms and robot states are read.
    """

    date: dt.date
    start_ns: int
    stop_ns: int
    margin_ns: int

    @property
    def lo_ns(self) -> int:
        return self.start_ns - self.margin_ns

    @property
    def hi_ns(self) -> int:
        return self.stop_ns + self.margin_ns


def local_midnight_ns(date: dt.date, time_zone: str) -> int:
    """Nanoseconds since the epoch at the start of ``date`` in ``time_zone``."""
    midnight = dt.datetime.combine(date, dt.time(), tzinfo=zoneinfo.ZoneInfo(time_zone))
    return int(midnight.timestamp()) * 1_000_000_000


def day_window(date: dt.date, time_zone: str, margin_s: float) -> DayWindow:
    """The log-time window of local ``date``, with ``margin_s`` seconds on each side."""
    return DayWindow(date, local_midnight_ns(date, time_zone),
                     local_midnight_ns(date + _DAY, time_zone), int(margin_s * 1e9))


@dataclass(frozen=True)
class SourceSpan:
    """One ingested source as the transform stage sees it.

    Attributes
    ----------
    file_id, recording : str
    first_ns, last_ns : int
        First and last log time, nanoseconds since the epoch.
    static_transforms : int
        /tf_static transforms it logged.
    dates : tuple of datetime.date
        The partitions its rows are in (from raw_files' date to its last message's).
    """

    file_id: str
    recording: str
    first_ns: int
    last_ns: int
    static_transforms: int
    dates: tuple[dt.date, ...]


def source_spans(warehouse: Warehouse, time_zone: str) -> dict[str, SourceSpan]:
    """Every source that gave messages, by file_id, with the recording it belongs to.

    Split files of one recording follow each other in time. Two sources under one recording
    name whose spans overlap are not pieces of one recording (two robots with the same
    recorder settings, or a copy of a piece): each of the later ones is then a recording of its
    own, so that their transforms never mix.
    """
    rows = read_all(warehouse, SOURCE_LEDGER, [
        "file_id", "recording", "first_time_ns", "last_time_ns", "static_transforms",
        "status"]).to_pylist()
    rows = [r for r in rows if r["status"] != "failed" and r["first_time_ns"] is not None]
    rows.sort(key=lambda r: (r["recording"] or "", r["first_time_ns"], r["file_id"]))
    spans: dict[str, SourceSpan] = {}
    last_of: dict[str, int] = {}
    for r in rows:
        recording = r["recording"] or r["file_id"]
        if r["first_time_ns"] < last_of.get(recording, r["first_time_ns"]):
            recording = f"{recording}#{r['file_id']}"
        last_of[recording] = max(last_of.get(recording, r["last_time_ns"]), r["last_time_ns"])
        first = _local_date(r["first_time_ns"], time_zone)
        last = _local_date(r["last_time_ns"], time_zone)
        dates = tuple(first + dt.timedelta(days=k) for k in range((last - first).days + 1))
        spans[r["file_id"]] = SourceSpan(r["file_id"], recording, r["first_time_ns"],
                                         r["last_time_ns"], r["static_transforms"] or 0, dates)
    return spans


def dates_reading(warehouse: Warehouse, config: Config, file_ids: list[str]) -> set[dt.date]:
    """Every date whose transform reads rows of the sources ``file_ids``.

    That is more than the dates of their rows: a day reads dynamic transforms and robot states
    up to ``observations.tf_margin_s`` beyond each edge, and every day of a recording reads the
    static transforms of the source that logged them. A source that arrives late must make
    each of those dates stale, not only its own.
    """
    time_zone = config.warehouse.time_zone
    margin = int(config.observations.tf_margin_s * 1e9)
    sources = source_spans(warehouse, time_zone)
    dates: set[dt.date] = set()
    for file_id in file_ids:
        span = sources.get(file_id)
        if span is None:
            continue
        first = _local_date(span.first_ns - margin, time_zone)
        last = _local_date(span.last_ns + margin, time_zone)
        dates.update(first + dt.timedelta(days=k) for k in range((last - first).days + 1))
        if span.static_transforms:
            dates.update(d for other in sources.values() if other.recording == span.recording
                         for d in other.dates)
    return dates


def _local_date(ns: int, time_zone: str) -> dt.date:
    return dt.datetime.fromtimestamp(ns / 1e9, zoneinfo.ZoneInfo(time_zone)).date()


def recording_of(file_ids: np.ndarray, spans: dict[str, SourceSpan]) -> np.ndarray:
    """The recording of each file_id (its own id for a source raw_files does not know)."""
    lookup = {f: (spans[f].recording if f in spans else f) for f in np.unique(file_ids)}
    return np.array([lookup[f] for f in file_ids], dtype=object)


def read_day_rows(warehouse: Warehouse, table: str, window: DayWindow,
                  spans: dict[str, SourceSpan], recordings: set[str], reads: list[Path]
                  ) -> pa.Table:
    """Rows of a stamped bronze table (``tf``, ``robot_poses``, ``joint_states``) that the
    recordings in ``recordings`` logged for ``window``'s day.

    Dynamic rows are those stamped within the widened window, from the partitions of the day
    and its neighbours; for ``tf`` the static rows of the recordings come along from whichever
    partitions hold them. Each file read is appended to ``reads`` (the run's input
    fingerprint).
    """
    near = {window.date - _DAY, window.date, window.date + _DAY}
    parts = []
    schema = TABLES[table].schema
    for span in sorted(spans.values(), key=lambda s: (s.recording, s.first_ns, s.file_id)):
        if span.recording not in recordings:
            continue
        overlaps = span.first_ns <= window.hi_ns and span.last_ns >= window.lo_ns
        wants_static = table == "tf" and span.static_transforms > 0
        if not (overlaps or wants_static):
            continue
        for date in span.dates if wants_static else sorted(near & set(span.dates)):
            path = warehouse.partition_dir(table, date) / f"{span.file_id}.parquet"
            if not path.is_file():
                continue
            rows = pq.read_table(path, schema=schema, columns=list(schema.names))
            reads.append(path)
            keep = pc.and_(pc.greater_equal(rows["stamp_ns"], window.lo_ns),
                           pc.less_equal(rows["stamp_ns"], window.hi_ns))
            if table == "tf":
                keep = pc.or_(rows["is_static"], keep) if date in near else rows["is_static"]
            parts.append(rows.filter(keep))
    return pa.concat_tables(parts) if parts else schema.empty_table()


def _by_recording(table: pa.Table, spans: dict[str, SourceSpan]) -> dict[str, pa.Table]:
    """The rows of a bronze table grouped by the recording of their source."""
    recordings = recording_of(table["file_id"].to_numpy(zero_copy_only=False), spans)
    groups = {}
    for recording in sorted(set(recordings.tolist())):
        groups[recording] = table.filter(pa.array(recordings == recording))
    return groups


def transform_buffers(tf: pa.Table, spans: dict[str, SourceSpan] | None = None
                      ) -> dict[str, TransformBuffer]:
    """One transform buffer per recording, from rows of the ``tf`` table (without ``spans``,
    every source is a recording of its own)."""
    buffers = {}
    for recording, rows in _by_recording(tf, spans or {}).items():
        columns = {name: rows[name].to_numpy(zero_copy_only=False) for name in rows.column_names}
        buffers[recording] = TransformBuffer(
            columns["parent"], columns["child"], columns["stamp_ns"],
            np.stack([columns[k] for k in ("tx", "ty", "tz")], axis=1),
            np.stack([columns[k] for k in ("qx", "qy", "qz", "qw")], axis=1),
            columns["is_static"])
    return buffers


def robot_tracks(poses: pa.Table, states: pa.Table, spans: dict[str, SourceSpan] | None = None
                 ) -> dict[str, RobotTrack]:
    """Robot pose and pan-tilt per recording, for sources without tf."""
    robots = {}
    state_groups = _by_recording(states, spans or {})
    for recording, p in _by_recording(poses, spans or {}).items():
        p = p.sort_by("stamp_ns")
        s = state_groups.get(recording, states.schema.empty_table()).sort_by("stamp_ns")
        pan = s.filter(pc.equal(s["name"], "ptu_pan"))
        tilt = s.filter(pc.equal(s["name"], "ptu_tilt"))
        if pan.num_rows != tilt.num_rows or not pan.num_rows:
            continue
        robots[recording] = RobotTrack(
            p["stamp_ns"].to_numpy(), np.stack([p[k].to_numpy() for k in "xyz"], axis=1),
            np.stack([p[k].to_numpy() for k in ("qx", "qy", "qz", "qw")], axis=1),
            pan["stamp_ns"].to_numpy(), pan["position"].to_numpy(), tilt["position"].to_numpy())
    return robots


@dataclass(frozen=True)
class DayPlacement:
    """The frames of one date, cut into observations and placed in the map.

    Attributes
    ----------
    frames : Frames
    spans : ObservationSpans
    placed : MapPoses
    reads : list of Path
        Every bronze file read (the input fingerprint of whatever is computed from them).
    objects : ObjectPoses
        The day's moving objects (``object_tracks``) on the observations' frames, in the map
        through the same transforms as the joints; empty for a day without tracks.
    """

    frames: Frames
    spans: ObservationSpans
    placed: MapPoses
    reads: list[Path]
    objects: ObjectPoses


def place_day(warehouse: Warehouse, config: Config, date: dt.date) -> DayPlacement:
    """Observations of ``date`` in the map, through every transform the day needs."""
    sources = source_spans(warehouse, config.warehouse.time_zone)
    reads = list(warehouse.partition_files("skeleton_joints", date))
    recording_of_file = {f: s.recording for f, s in sources.items()}
    numbered = read_all(warehouse, "tracker_joints", ["file_id", "topic"])
    joints = warehouse.read_partition("skeleton_joints", date)
    if config.refine.use:
        joints = with_refined_joints(warehouse, date, joints, reads)
    joints = join_split_tracks(
        joints, recording_of_file,
        set(zip(numbered["file_id"].to_pylist(), numbered["topic"].to_pylist(), strict=True)),
        round(config.ingest.tracker_gap_s * 1e9))
    frames = pivot_frames(joints, recording_of_file)
    spans = split_observations(frames, int(config.observations.gap_split_s * 1e9), date)
    window = day_window(date, config.warehouse.time_zone, config.observations.tf_margin_s)
    recordings = set(frames.recording.tolist())
    tf, poses, states = (read_day_rows(warehouse, table, window, sources, recordings, reads)
                         for table in ("tf", "robot_poses", "joint_states"))
    buffers, robots = transform_buffers(tf, sources), robot_tracks(poses, states, sources)
    height = config.observations.camera_height_m
    placed = map_poses(frames, spans, buffers, robots, height)
    tracks = warehouse.partition_files("object_tracks", date)
    reads.extend(tracks)  # none on a day without tracks: its fingerprint stays as it was
    objects = place_objects(frames, spans, placed,
                            object_rows(warehouse.read_partition("object_tracks", date)),
                            buffers, robots, height)
    return DayPlacement(frames, spans, placed, reads, objects)


class NoRefinedJointsError(PipelineError):
    def __init__(self, date: dt.date, problem: str) -> None:
        super().__init__(f"refine.use is true but {problem}; run `awh refine --date {date}` "
                         "(or set refine.use = false)")


_JOINT_KEY = ["file_id", "topic", "log_time_ns", "uuid", "joint"]


def with_refined_joints(warehouse: Warehouse, date: dt.date, joints: pa.Table,
                        reads: list[Path]) -> pa.Table:
    """``skeleton_joints`` rows with x, y, z of the date's ``refined_joints`` (``refine.use``).

    Rows are matched on (file_id, topic, log_time_ns, uuid, joint) and keep their order; the
    refined partition's files join ``reads``, so the transform's fingerprint says which joints
    it read. A date without that partition, or whose skeletons were ingested again after it
    was written (a row without its refined row), is an error naming the command to run.
    """
    files = warehouse.partition_files("refined_joints", date)
    if not files:
        raise NoRefinedJointsError(date, f"{date} has no refined_joints partition")
    reads.extend(files)
    refined = warehouse.read_partition("refined_joints", date, [*_JOINT_KEY, "x", "y", "z"])
    right = refined.rename_columns([*_JOINT_KEY, "_x", "_y", "_z"]).append_column(
        "_found", pa.array(np.ones(refined.num_rows, bool)))
    left = joints.select(_JOINT_KEY).append_column(
        "_row", pa.array(np.arange(joints.num_rows, dtype=np.int64)))
    # A join does not keep row order: the row number puts it back.
    joined = left.join(right, _JOINT_KEY, join_type="left outer").sort_by("_row")
    if joined.num_rows != joints.num_rows or joined["_found"].null_count:
        raise NoRefinedJointsError(
            date, f"refined_joints of {date} does not match its skeleton_joints (ingested "
            "again since?)")
    for name in ("x", "y", "z"):
        joints = joints.set_column(joints.schema.get_field_index(name), name,
                                   joined[f"_{name}"].cast(pa.float64()))
    return joints


def object_rows(table: pa.Table) -> ObjectRows:
    """The columns of ``object_tracks`` rows that placing them needs."""
    def strings(name: str) -> np.ndarray:
        return np.array(table[name].to_pylist(), dtype=object)

    xyz = np.stack([table[k].to_numpy(zero_copy_only=False).astype(np.float64)
                    for k in "xyz"], axis=1) if table.num_rows else np.zeros((0, 3))
    return ObjectRows(strings("uuid"), strings("frame_id"), strings("object_id"),
                      table["stamp_ns"].to_numpy().astype(np.int64), xyz)


def day_buffers(warehouse: Warehouse, config: Config, date: dt.date, file_ids: set[str]
                ) -> tuple[dict[str, SourceSpan], dict[str, TransformBuffer]]:
    """The sources, and the transform buffer of each recording among ``file_ids``' for
    ``date`` (point clouds are placed with them)."""
    sources = source_spans(warehouse, config.warehouse.time_zone)
    recordings = {sources[f].recording if f in sources else f for f in file_ids}
    window = day_window(date, config.warehouse.time_zone, config.observations.tf_margin_s)
    tf = read_day_rows(warehouse, "tf", window, sources, recordings, [])
    return sources, transform_buffers(tf, sources)
