"""One source in, its bronze tables out: ``read_source`` (DESIGN §6).

Messages are read first and grouped by connection; each connection's role and decoder are then
chosen once. Skeletons take the fast path of :mod:`ingest.skeleton_decoder`, with the generic
decoder for the messages it cannot place and ``dead_letters`` for those neither can decode.
Every table comes back with a ``date`` column (the local date of the row's log time in the
configured time zone) that the caller partitions by.
"""

from __future__ import annotations

import datetime as dt
import math
import zoneinfo
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from ingest import convert
from ingest.decode import Decoders, NoDefinitionError
from ingest.errors import DamagedSourceError, NotALogError
from ingest.mcap_reader import McapReader
from ingest.reader import Connection, LogReader, MessageBatch, Payloads
from ingest.recordings import recording_key
from ingest.roles import SKELETON_TYPES, Role, role_of
from ingest.skeleton_decoder import decode_skeletons
from ingest.sources import Source, SourceFormat, file_id_of
from ingest.state_decoder import TYPES_BY_ROLE as STATE_TYPES
from ingest.state_decoder import StateColumns, decode_state
from warehouse.tables import TABLES

ROLE_TABLE = {
    Role.SKELETON: "skeleton_joints",
    Role.TF: "tf",
    Role.ROBOT_POSE: "robot_poses",
    Role.JOINT_STATES: "joint_states",
    Role.IMAGE: "images",
}
_ROW_CONVERTERS: dict[Role, Callable] = {
    Role.TF: convert.tf_rows,
    Role.ROBOT_POSE: convert.robot_pose_rows,
    Role.JOINT_STATES: convert.joint_state_rows,
    Role.IMAGE: convert.image_rows,
}


@dataclass(frozen=True)
class IngestOptions:
    """How sources are read: the topic-role overrides and the partitioning time zone."""

    topic_roles: dict[str, str] = field(default_factory=dict)
    time_zone: str = "UTC"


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


def _reader(source: Source) -> LogReader:
    from ingest.rosbag_reader import RosbagReader

    if source.format is SourceFormat.MCAP:
        return McapReader(source.path)
    if source.format in (SourceFormat.ROSBAG1, SourceFormat.ROSBAG2):
        return RosbagReader(source.path, ros1=source.format is SourceFormat.ROSBAG1)
    raise NotALogError(source.path, source.reason or f"no reader for {source.format}")


def read_source(source: Source, options: IngestOptions, sha256: str | None = None) -> SourceResult:
    """Read one source into bronze tables. Never raises for bad content: the status says.

    Parameters
    ----------
    source : Source
    options : IngestOptions
    sha256 : str, optional
        The content hash when the caller already computed it.
    """
    digest = sha256 or source.sha256()
    result = SourceResult(source, digest, file_id_of(digest), source.size(), source.format.value)
    if source.format is SourceFormat.LEEDS:
        from ingest.leeds import read_leeds

        return read_leeds(result, options)
    if source.format is SourceFormat.ANNOTATIONS:
        from ingest.annotations_csv import read_annotations_csv

        return read_annotations_csv(result, options)
    try:
        reader = _reader(source)
        result.format = reader.format
        grouped: dict[Connection, list[MessageBatch]] = defaultdict(list)
        try:
            for batch in reader.batches():
                grouped[batch.connection].append(batch)
        except DamagedSourceError as err:
            result.status, result.error = "partial", err.reason
        result.profile = reader.profile
        warnings = reader.warnings()
        if warnings and result.status == "ok":
            result.status, result.error = "partial", "; ".join(warnings[:3])
    except NotALogError as err:
        result.status, result.error = "failed", err.reason
        return finish(result, {}, [], options)
    rows: dict[str, list] = defaultdict(list)
    letters: list[dict] = []
    decoders = Decoders()
    for connection, batches in grouped.items():
        times = np.concatenate([b.log_times for b in batches])
        _decode_connection(result, connection, times, Payloads.of_batches(batches), decoders,
                           options, rows, letters)
    return finish(result, rows, letters, options)


def _count(result: SourceResult, connection: Connection, role: Role | None) -> TopicCount:
    key = f"{connection.topic}\0{connection.msgtype}"
    if key not in result.topics:
        result.topics[key] = TopicCount(connection.topic, connection.msgtype,
                                        role.value if role else None)
    return result.topics[key]


def _decode_connection(result: SourceResult, connection: Connection, times: np.ndarray,
                       payloads: Payloads, decoders: Decoders, options: IngestOptions,
                       rows: dict[str, list], letters: list[dict]) -> None:
    """Decode one connection's messages (log ``times``, int64 ns, shape (n,)) into ``rows``
    (per table) and ``letters`` (dead letters)."""
    role = role_of(connection.topic, connection.msgtype, options.topic_roles)
    counts = _count(result, connection, role)
    counts.messages += len(times)
    if len(times):
        first, last = int(times.min()), int(times.max())
        result.first_time_ns = first if result.first_time_ns is None else min(
            result.first_time_ns, first)
        result.last_time_ns = last if result.last_time_ns is None else max(
            result.last_time_ns, last)
    if role is None:
        return  # an unknown type: counted, not read

    def dead(index: list[int] | np.ndarray, error: str) -> None:
        counts.dead_letters += len(index)
        letters.extend({"file_id": result.file_id, "topic": connection.topic,
                        "log_time_ns": int(times[i]), "msgtype": connection.msgtype,
                        "error": error} for i in index)

    pending = list(range(len(times)))
    serialised = connection.encoding in ("cdr", "ros1")
    ros1 = connection.encoding == "ros1"
    if role is Role.SKELETON and connection.msgtype in SKELETON_TYPES and serialised:
        fast = decode_skeletons(payloads, ros1=ros1)
        rows["_skeleton_fast"].append((connection, times, fast))
        pending = fast.failed.tolist()
    elif role in STATE_TYPES and connection.msgtype in STATE_TYPES[role] and serialised:
        state = decode_state(role, payloads, ros1=ros1)
        rows[f"_{ROLE_TABLE[role]}_fast"].append(_state_table(result.file_id, connection,
                                                              times, state))
        pending = state.failed.tolist()
    if not pending:
        return
    try:
        decoder = decoders.for_connection(connection)
    except NoDefinitionError as err:
        dead(pending, str(err))
        return
    decoded = []
    for i in pending:
        try:
            decoded.append((int(times[i]), decoder(payloads[i])))
        except Exception as err:  # any decoder failure is a dead letter
            dead([i], f"{type(err).__name__}: {str(err).splitlines()[0] if str(err) else ''}")
    if role is Role.SKELETON:
        rows["skeleton_joints"].extend(convert.skeleton_rows(result.file_id, connection, decoded))
    elif role is Role.POINT_CLOUD:
        first = len(rows["point_clouds"])
        headers, tables, failures = convert.point_cloud_tables(result.file_id, connection,
                                                               decoded, first)
        rows["point_clouds"].extend(headers)
        rows["_cloud_points"].extend(tables)
        for log_time_ns, error in failures:
            counts.dead_letters += 1
            letters.append({"file_id": result.file_id, "topic": connection.topic,
                            "log_time_ns": log_time_ns, "msgtype": connection.msgtype,
                            "error": error})
    else:
        rows[ROLE_TABLE[role]].extend(_ROW_CONVERTERS[role](result.file_id, connection, decoded))


def _repeated(text: str, n: int) -> pa.Array:
    """``text`` n times, as a dictionary array: no n Python strings are made."""
    return pa.DictionaryArray.from_arrays(pa.array(np.zeros(n, np.int32)), pa.array([text]))


def _state_table(file_id: str, connection: Connection, times: np.ndarray,
                 state: StateColumns) -> pa.Table:
    """The bronze rows of a state channel decoded by :func:`decode_state`."""
    n = len(state.message_index)
    table = pa.table({"file_id": _repeated(file_id, n), "topic": _repeated(connection.topic, n),
                      "log_time_ns": times[state.message_index], **state.columns})
    if "child" in state.columns:  # a tf channel
        is_static = connection.topic.rstrip("/").endswith("tf_static")
        table = table.append_column("is_static", pa.array(np.full(n, is_static)))
    return table


def _skeleton_table(file_id: str, parts: list) -> pa.Table:
    """The rows of the fast skeleton decoder's parts (connection, log times, columns), with
    missing joints masked."""
    tables = []
    for connection, times, fast in parts:
        n = len(fast.message_index)
        tables.append(pa.table({
            "file_id": _repeated(file_id, n),
            "topic": _repeated(connection.topic, n),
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


def finish(result: SourceResult, rows: dict[str, list], letters: list[dict],
           options: IngestOptions, dated: dict[str, pa.Table] | None = None) -> SourceResult:
    """Turn collected rows into tables with their ``date`` column, and the raw_files row.

    ``dated`` holds tables that already carry their ``date`` (a Leeds folder's annotations).
    """
    tables: dict[str, pa.Table] = {}
    skeleton_parts = [_mask_missing_joints(pa.Table.from_pylist(
        rows["skeleton_joints"], schema=TABLES["skeleton_joints"].schema))] \
        if rows.get("skeleton_joints") else []
    if rows.get("_skeleton_fast"):
        skeleton_parts.insert(0, _skeleton_table(result.file_id, rows["_skeleton_fast"]))
    if skeleton_parts:
        # Mixed parts (fast and generic) are joined as plain strings; a lone fast part keeps
        # its dictionary-encoded strings all the way to Parquet.
        joined = skeleton_parts[0] if len(skeleton_parts) == 1 else pa.concat_tables(
            [t.cast(TABLES["skeleton_joints"].schema) for t in skeleton_parts])
        tables["skeleton_joints"] = joined
    for name in ("tf", "robot_poses", "joint_states", "images", "point_clouds"):
        schema = TABLES[name].schema
        parts = [t.cast(schema) for t in rows.get(f"_{name}_fast", [])]
        if rows.get(name):
            parts.append(pa.Table.from_pylist(rows[name], schema=schema))
        if parts:
            tables[name] = parts[0] if len(parts) == 1 else pa.concat_tables(parts)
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
