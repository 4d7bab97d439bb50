"""What reading a source gives back: its bronze tables, dated, and its ``raw_files`` row.

Every reader (:mod:`ingest.api` for logs, :mod:`ingest.leeds`, :mod:`ingest.cad120`,
:mod:`ingest.annotations_csv`)
collects rows into a :class:`SourceResult` and ends with :func:`finish`, which builds the
tables, masks missing joints, adds each row's local ``date`` and the source's ledger row. The
readers import this module, not the dispatcher that picks them.
"""

from __future__ import annotations

import datetime as dt
import math
import zoneinfo
from dataclasses import dataclass, field

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from ingest.recordings import recording_key
from ingest.sources import Source
from warehouse.tables import TABLES


@dataclass(frozen=True)
class IngestOptions:
    """How sources are read.

    Attributes
    ----------
    topic_roles : dict of str to str
        Topic -> role overrides.
    time_zone : str
        The partitioning time zone.
    tracker_gap_s : float
        openni_tracker, Azure Kinect and mapped trackers: a person number unseen for longer
        starts a new track (:mod:`ingest.people`), seconds.
    azure_joints : dict of str to str
        Our joint -> Azure Kinect body-tracking joint, over the defaults (:mod:`ingest.k4abt`).
    trackers : dict of str to dict of str to str
        ``[ingest.trackers.<name>]`` mappings (:mod:`ingest.tracker_mapping`).
    """

    topic_roles: dict[str, str] = field(default_factory=dict)
    time_zone: str = "UTC"
    tracker_gap_s: float = 2.0
    azure_joints: dict[str, str] = field(default_factory=dict)
    trackers: dict[str, dict[str, str]] = field(default_factory=dict)


@dataclass
class TopicCount:
    topic: str
    msgtype: str
    role: str | None
    messages: int = 0
    dead_letters: int = 0


@dataclass
class SourceResult:
    """What one source gave: its bronze tables (each with a ``date`` column) and its ledger row."""

    source: Source
    sha256: str
    file_id: str
    size: int
    format: str
    profile: str = ""
    status: str = "ok"
    error: str | None = None
    topics: dict[str, TopicCount] = field(default_factory=dict)
    first_time_ns: int | None = None
    last_time_ns: int | None = None
    tables: dict[str, pa.Table] = field(default_factory=dict)

    @property
    def messages(self) -> int:
        return sum(t.messages for t in self.topics.values())


def local_dates(log_time_ns: np.ndarray, time_zone: str) -> pa.Array:
    """The local calendar date (date32) of each time, nanoseconds since the epoch."""
    ns = np.asarray(log_time_ns, np.int64)
    offset_ns = 0
    if time_zone != "UTC" and len(ns):
        zone = zoneinfo.ZoneInfo(time_zone)
        first, last = (dt.datetime.fromtimestamp(int(t) // 10**9, zone) for t in (ns.min(),
                                                                              ns.max()))
        if first.utcoffset() != last.utcoffset():
            # A clock change inside the span: let Arrow apply the zone rules per row.
            stamps = pa.array(ns).cast(pa.timestamp("ns", tz="UTC"))
            return pc.local_timestamp(stamps.cast(pa.timestamp("ns", tz=time_zone))).cast(
                pa.date32())
        offset_ns = int(first.utcoffset().total_seconds()) * 10**9
    days = np.floor_divide(ns + offset_ns, 86_400 * 10**9).astype(np.int32)
    return pa.array(days, pa.date32())


def repeated_text(text: str, n: int) -> pa.Array:
    """``text`` n times, as a dictionary array: no n Python strings are made."""
    return pa.DictionaryArray.from_arrays(pa.array(np.zeros(n, np.int32)), pa.array([text]))


def _skeleton_table(file_id: str, parts: list) -> pa.Table:
    """The rows of the fast skeleton decoder's parts (connection, log times, columns), with
    missing joints masked."""
    tables = []
    for connection, times, fast in parts:
        n = len(fast.message_index)
        tables.append(pa.table({
            "file_id": repeated_text(file_id, n),
            "topic": repeated_text(connection.topic, n),
            "log_time_ns": times[fast.message_index], "stamp_ns": fast.stamp_ns,
            "uuid": fast.uuid, "user_id": fast.user_id, "frame_id": fast.frame_id,
            "joint": fast.joint,
            **_masked_joints(fast.xyz[:, 0], fast.xyz[:, 1], fast.xyz[:, 2], fast.confidence),
        }))
    return pa.concat_tables(tables)


def _masked_joints(x: np.ndarray, y: np.ndarray, z: np.ndarray,
                   confidence: np.ndarray) -> dict[str, pa.Array]:
    """Columns x, y, z (float64, metres) and confidence (float32 or float64, NaN where
    unknown), each shape (n,), as Arrow arrays in which a joint with confidence 0 or
    non-finite coordinates is NULL, not zeros (DESIGN §7)."""
    missing = ~(np.isfinite(x) & np.isfinite(y) & np.isfinite(z)) | ~(confidence > 0)
    columns = {name: pa.array(values, pa.float64(), mask=missing)
               for name, values in (("x", x), ("y", y), ("z", z))}
    columns["confidence"] = pa.array(confidence.astype(np.float32, copy=False), pa.float32(),
                                     mask=~np.isfinite(confidence))
    return columns


def _mask_missing_joints(table: pa.Table) -> pa.Table:
    """``table`` (skeleton_joints rows built one by one) with missing joints masked."""
    x, y, z = (table.column(k).to_numpy() for k in "xyz")
    confidence = table.column("confidence").to_numpy(zero_copy_only=False).astype(np.float64)
    for name, column in _masked_joints(x, y, z, confidence).items():
        table = table.set_column(table.schema.get_field_index(name), name, column)
    return table


def collected(rows: dict[str, list], name: str) -> pa.Table | None:
    """Table ``name``'s rows collected so far, whole tables (``rows["_<name>_fast"]``) and
    row dicts (``rows[name]``) together, in its schema; None when there are none."""
    schema = TABLES[name].schema
    parts = [t.cast(schema) for t in rows.get(f"_{name}_fast", [])]
    if rows.get(name):
        parts.append(pa.Table.from_pylist(rows[name], schema=schema))
    if not parts:
        return None
    return parts[0] if len(parts) == 1 else pa.concat_tables(parts)


def finish(result: SourceResult, rows: dict[str, list], letters: list[dict],
           options: IngestOptions, dated: dict[str, pa.Table] | None = None) -> SourceResult:
    """Turn collected rows into tables with their ``date`` column, and the raw_files row.

    ``dated`` holds tables that already carry their ``date`` (a Leeds folder's annotations).
    ``rows["_<table>_fast"]`` and ``rows["_skeleton_joints_tables"]`` hold whole Arrow tables
    of a table's schema, for readers that build columns rather than rows.
    """
    tables: dict[str, pa.Table] = {}
    skeleton_parts = [_mask_missing_joints(pa.Table.from_pylist(
        rows["skeleton_joints"], schema=TABLES["skeleton_joints"].schema))] \
        if rows.get("skeleton_joints") else []
    # Whole tables of the skeleton_joints schema (a dataset reader's columns), masked alike.
    skeleton_parts += [_mask_missing_joints(t) for t in rows.get("_skeleton_joints_tables", [])]
    if rows.get("_skeleton_fast"):
        skeleton_parts.insert(0, _skeleton_table(result.file_id, rows["_skeleton_fast"]))
    if skeleton_parts:
        # Mixed parts (fast and generic) are joined as plain strings; a lone fast part keeps
        # its dictionary-encoded strings all the way to Parquet.
        joined = skeleton_parts[0] if len(skeleton_parts) == 1 else pa.concat_tables(
            [t.cast(TABLES["skeleton_joints"].schema) for t in skeleton_parts])
        tables["skeleton_joints"] = joined
    for name in ("tf", "robot_poses", "joint_states", "images", "point_clouds",
                 "object_tracks", "tracker_joints"):
        table = collected(rows, name)
        if table is not None:
            tables[name] = table
    if rows.get("_cloud_points"):
        points = pa.concat_tables(rows["_cloud_points"])
        tables["cloud_points"] = points
    if letters:
        tables["dead_letters"] = pa.Table.from_pylist(letters, schema=TABLES["dead_letters"].schema)
    for name, table in list(tables.items()):
        times_column = "_log_time_ns" if name == "cloud_points" else "log_time_ns"
        dates = local_dates(table.column(times_column).to_numpy(), options.time_zone)
        if name == "cloud_points":
            table = table.drop_columns(["_log_time_ns"])
        tables[name] = table.append_column("date", dates)
    tables.update(dated or {})
    result.tables = tables
    tables["raw_files"] = raw_files_row(result, options)
    return result


def _static_transforms(tf: pa.Table | None) -> int:
    """How many /tf_static transforms a source logged: the transform stage reads the static
    rows of a recording from the sources that have some, wherever they are partitioned."""
    if tf is None:
        return 0
    return int(pc.sum(tf["is_static"].cast(pa.int64())).as_py() or 0)


def raw_files_row(result: SourceResult, options: IngestOptions) -> pa.Table:
    """The source's row of ``raw_files``, dated by its first message (else by today)."""
    from warehouse.ledger import code_version

    topic_counts = [vars(t) for t in sorted(result.topics.values(),
                                            key=lambda t: (t.topic, t.msgtype))]
    now = dt.datetime.now(dt.UTC)
    first = result.first_time_ns
    row = {
        "file_id": result.file_id, "path": str(result.source.path), "size": result.size,
        "sha256": result.sha256, "format": result.format, "profile": result.profile,
        "topic_counts": topic_counts, "first_time_ns": first,
        "last_time_ns": result.last_time_ns,
        "first_time": None if first is None else first // 1000,
        "last_time": None if result.last_time_ns is None else result.last_time_ns // 1000,
        "status": result.status, "error": result.error,
        "recording": recording_key(result.source.path, result.source.path.is_dir()),
        "static_transforms": _static_transforms(result.tables.get("tf")),
        "ingested_at": int(now.timestamp() * 1e6), "code_version": code_version(),
    }
    table = pa.Table.from_pylist([row], schema=TABLES["raw_files"].schema)
    when = np.array([first if first is not None else math.floor(now.timestamp()) * 10**9])
    return table.append_column("date", local_dates(when, options.time_zone))
