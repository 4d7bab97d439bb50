"""One source in, its bronze tables out: ``read_source`` (DESIGN §6).

Messages are read first and grouped by connection; each connection's role and decoder are then
chosen once. Skeletons take the fast path of :mod:`ingest.skeleton_decoder`, with the generic
decoder for the messages it cannot place and ``dead_letters`` for those neither can decode.
People from other trackers (openni_tracker's tf frames, the Azure Kinect driver's markers, a
configured mapping) are read by :mod:`ingest.tracker_topics` into the same rows.
Every table comes back with a ``date`` column (the local date of the row's log time in the
configured time zone) that the caller partitions by.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable

import numpy as np
import pyarrow as pa

from ingest import convert
from ingest.azure import MARKER_ARRAY
from ingest.decode import Decoders, NoDefinitionError
from ingest.errors import DamagedSourceError, NotALogError
from ingest.log_readers import open_log
from ingest.reader import Connection, MessageBatch, Payloads
from ingest.recordings import recording_key
from ingest.results import IngestOptions, SourceResult, TopicCount, finish, repeated_text
from ingest.roles import SKELETON_TYPES, Role, role_of
from ingest.skeleton_decoder import decode_skeletons
from ingest.sources import Source, SourceFormat, file_id_of
from ingest.state_decoder import TYPES_BY_ROLE as STATE_TYPES
from ingest.state_decoder import StateColumns, decode_state
from ingest.tracker_mapping import TrackerMapping, mappings_of
from ingest.tracker_topics import read_mapped, read_markers, take_openni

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
    if source.format is SourceFormat.CAD120:
        from ingest.cad120 import read_cad120

        return read_cad120(result, options)
    if source.format is SourceFormat.ANNOTATIONS:
        from ingest.annotations_csv import read_annotations_csv

        return read_annotations_csv(result, options)
    try:
        reader = open_log(source)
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
    recording = recording_key(source.path, source.path.is_dir())
    mappings = mappings_of(options.trackers)
    for connection, batches in grouped.items():
        times = np.concatenate([b.log_times for b in batches])
        _decode_connection(result, connection, times, Payloads.of_batches(batches), decoders,
                           options, rows, letters, _Trackers(recording, mappings))
    take_openni(rows, recording, options, result.topics)
    return finish(result, rows, letters, options)


class _Trackers:
    """What reading the other trackers' topics needs: the recording and the mappings."""

    def __init__(self, recording: str, mappings: dict[str, TrackerMapping]) -> None:
        self.recording = recording
        self.mappings = mappings


def _count(result: SourceResult, connection: Connection, role: Role | None) -> TopicCount:
    key = f"{connection.topic}\0{connection.msgtype}"
    if key not in result.topics:
        result.topics[key] = TopicCount(connection.topic, connection.msgtype,
                                        role.value if role else None)
    return result.topics[key]


def _decode_connection(result: SourceResult, connection: Connection, times: np.ndarray,
                       payloads: Payloads, decoders: Decoders, options: IngestOptions,
                       rows: dict[str, list], letters: list[dict], trackers: _Trackers) -> None:
    """Decode one connection's messages (log ``times``, int64 ns, shape (n,)) into ``rows``
    (per table) and ``letters`` (dead letters)."""
    mapping = trackers.mappings.get(connection.topic)
    role = Role.SKELETON if mapping is not None else role_of(
        connection.topic, connection.msgtype, options.topic_roles)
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

    if mapping is not None or (role is Role.SKELETON and connection.msgtype == MARKER_ARRAY):
        decoder, missing = None, ""
        try:
            decoder = decoders.for_connection(connection)
        except NoDefinitionError as err:
            missing = str(err)
        if mapping is not None:
            read_mapped(mapping, result.file_id, trackers.recording, connection, times,
                        payloads, decoder, options, counts, rows, dead, no_decoder=missing)
        else:
            read_markers(result.file_id, trackers.recording, connection, times, payloads,
                         decoder, options, counts, rows, dead, no_decoder=missing)
        return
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


def _state_table(file_id: str, connection: Connection, times: np.ndarray,
                 state: StateColumns) -> pa.Table:
    """The bronze rows of a state channel decoded by :func:`decode_state`."""
    n = len(state.message_index)
    table = pa.table({"file_id": repeated_text(file_id, n),
                      "topic": repeated_text(connection.topic, n),
                      "log_time_ns": times[state.message_index], **state.columns})
    if "child" in state.columns:  # a tf channel
        is_static = connection.topic.rstrip("/").endswith("tf_static")
        table = table.append_column("is_static", pa.array(np.full(n, is_static)))
    return table
