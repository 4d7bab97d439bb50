"""The topics of the trackers other than the STRANDS skeleton message, read into rows.

:mod:`ingest.api` hands over here: a MarkerArray topic (Azure Kinect body tracking,
:mod:`ingest.azure`), a topic with a configured mapping (:mod:`ingest.tracker_mapping`), and
at the end of a source its tf rows (openni_tracker's joint frames, :mod:`ingest.openni`).
Every one gives whole ``skeleton_joints`` tables (``rows["_skeleton_joints_tables"]``, masked
by :func:`ingest.results.finish`), its ``tracker_joints`` rows (which of the tracker's joints
each of ours came from) and (message index, error) failures for dead letters.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pyarrow.compute as pc

from ingest import azure, openni
from ingest.k4abt import K4ABT_JOINTS, joint_slots
from ingest.marker_decoder import MarkerColumns, decode_markers, has_humble_fields
from ingest.reader import Connection, Payloads
from ingest.results import IngestOptions, TopicCount, collected
from ingest.tracker_mapping import TrackerMapping, mapped_rows
from warehouse.tables import JOINT_NAMES

Dead = Callable[[list[int], str], None]


def record_joints(rows: dict[str, list], file_id: str, topic: str, tracker: str,
                  pairs: dict[str, str], first_ns: int) -> None:
    """Keep which tracker joint each of ours was read from (``tracker_joints``): ``pairs``
    maps our joint name to the tracker's."""
    rows.setdefault("tracker_joints", []).extend(
        {"file_id": file_id, "topic": topic, "tracker": tracker, "joint": ours,
         "source_joint": theirs, "log_time_ns": first_ns}
        for ours, theirs in sorted(pairs.items(), key=lambda p: JOINT_NAMES.index(p[0])))


def _gap_ns(options: IngestOptions) -> int:
    return round(options.tracker_gap_s * 1e9)


def _decoded(decoder: Callable[[bytes], Any], payloads: Payloads, dead: Dead,
             numbers: list[int] | None = None) -> tuple[list[int], list[Any]]:
    """Every message decoded generically; the undecodable ones are dead letters. ``numbers``
    are the messages' own numbers (default: their places in ``payloads``)."""
    index, messages = [], []
    for k in range(len(payloads)):
        i = numbers[k] if numbers is not None else k
        try:
            messages.append(decoder(payloads[k]))
            index.append(i)
        except Exception as err:  # any decoder failure is a dead letter
            dead([i], f"{type(err).__name__}: {str(err).splitlines()[0] if str(err) else ''}")
    return index, messages


def read_markers(file_id: str, recording: str, connection: Connection, times: np.ndarray,
                 payloads: Payloads, decoder: Callable[[bytes], Any] | None,
                 options: IngestOptions, counts: TopicCount, rows: dict[str, list],
                 dead: Dead, no_decoder: str = "") -> None:
    """A MarkerArray topic: body tracking read into rows, or (not body tracking) counted."""
    ros1 = connection.encoding == "ros1"
    if connection.encoding not in ("cdr", "ros1"):
        columns = MarkerColumns.empty(np.arange(len(times), dtype=np.int64))
    else:
        columns = decode_markers(payloads, ros1, has_humble_fields(connection.definition, ros1))
    if len(columns.failed):  # what the fast path cannot place: the generic decoder
        if decoder is None:
            dead(columns.failed.tolist(), no_decoder)
        else:
            index, messages = _decoded(decoder, _subset(payloads, columns.failed), dead,
                                       columns.failed.tolist())
            columns = columns.merged(azure.columns_of_decoded(messages, index))
    if not azure.is_body_tracking(connection.topic, columns):
        counts.role = None  # some other visualisation: counted, not read
        return
    counts.role = f"skeleton:{azure.SOURCE}"
    slots = joint_slots(options.azure_joints)
    record_joints(rows, file_id, connection.topic, azure.SOURCE,
                  {JOINT_NAMES[ours]: K4ABT_JOINTS[number]
                   for number, ours in enumerate(slots.tolist()) if ours >= 0},
                  int(times[0]))
    got = azure.marker_rows(file_id, connection.topic, recording, times, columns, slots,
                            _gap_ns(options))
    if got.table is not None:
        rows["_skeleton_joints_tables"].append(got.table)
    for k, error in got.failures:
        dead([k], f"{connection.topic}: {error}")


def _subset(payloads: Payloads, index: np.ndarray) -> Payloads:
    return Payloads.of_bytes([payloads[int(i)] for i in index])


def read_mapped(mapping: TrackerMapping, file_id: str, recording: str, connection: Connection,
                times: np.ndarray, payloads: Payloads, decoder: Callable[[bytes], Any] | None,
                options: IngestOptions, counts: TopicCount, rows: dict[str, list],
                dead: Dead, no_decoder: str = "") -> None:
    """A topic with a configured mapping, read into rows."""
    counts.role = f"skeleton:{mapping.name}"
    every = list(range(len(times)))
    if connection.msgtype != mapping.msgtype:
        dead(every, f"{connection.topic}: [ingest.trackers.{mapping.name}] declares "
                    f"{mapping.msgtype!r} but the topic carries {connection.msgtype!r}; fix "
                    "msgtype in awh.toml")
        return
    if decoder is None:
        dead(every, f"{connection.topic}: {no_decoder}")
        return
    record_joints(rows, file_id, connection.topic, mapping.name,
                  {ours: theirs for theirs, ours in mapping.joint_map.items()}, int(times[0]))
    index, messages = _decoded(decoder, payloads, dead)
    got = mapped_rows(mapping, file_id, recording, times[index], messages, _gap_ns(options))
    if got.table is not None:
        rows["_skeleton_joints_tables"].append(got.table)
    for k, error in got.failures:
        dead([index[k]], error)


def take_openni(rows: dict[str, list], recording: str, options: IngestOptions,
                topics: dict[str, TopicCount]) -> None:
    """Move openni_tracker's joint frames out of a source's tf rows into skeleton rows."""
    tf = collected(rows, "tf")
    if tf is None:
        return
    rest, joints = openni.split_tf(tf, recording, _gap_ns(options))
    if joints is None:
        return
    rows["_tf_fast"], rows["tf"] = [rest], []
    rows["_skeleton_joints_tables"].append(joints)
    carriers = set(joints["topic"].unique().to_pylist())
    file_id = joints["file_id"][0].as_py()
    for topic in sorted(carriers):
        first = pc.min(pc.filter(joints["log_time_ns"], pc.equal(joints["topic"], topic)))
        record_joints(rows, file_id, topic, openni.SOURCE,
                      {ours: f"{ours}_<user>" for ours in JOINT_NAMES}, first.as_py())
    for count in topics.values():
        if count.topic in carriers and count.role == "tf":
            count.role = f"tf+skeleton:{openni.SOURCE}"
