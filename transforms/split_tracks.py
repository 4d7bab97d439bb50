"""Tracks of trackers without ids of their own, joined across the files a recorder split.

openni_tracker and the Azure Kinect driver number people, they do not name them: the reader
makes a track's uuid from the tracker, recording, user number and the track's first stamp in
the file (:func:`ingest.people.track_uuids`), since a file is read on its own. A person followed
across a split therefore arrives as two uuids, one per file. Here, before frames become
observations, a track of one (recording, topic, user number) that starts within ``gap_ns`` of
where the previous one stopped takes that one's uuid, which is the reader's own rule (a new
track only after a longer break) applied across the files; the observation then runs on across
the split, as it does for the STRANDS skeleton topic, whose uuids are the tracker's.
"""

from __future__ import annotations

import itertools
from collections.abc import Collection, Mapping

import pyarrow as pa
import pyarrow.compute as pc

__all__ = ["join_split_tracks"]


def _keys(file_id: pa.ChunkedArray, topic: pa.ChunkedArray) -> pa.ChunkedArray:
    return pc.binary_join_element_wise(file_id, topic, "\0")


def join_split_tracks(joints: pa.Table, recordings: Mapping[str, str],
                      numbered: Collection[tuple[str, str]], gap_ns: int) -> pa.Table:
    """``joints`` with the uuids of split tracks joined.

    Parameters
    ----------
    joints : pyarrow.Table
        ``skeleton_joints`` rows (``file_id, topic, uuid, user_id, stamp_ns`` are read).
    recordings : mapping of file_id to recording
        A source not in it is a recording of its own.
    numbered : collection of (file_id, topic)
        The topics whose uuids the reader made from user numbers (``tracker_joints``); other
        rows are left as they are.
    gap_ns : int
        The reader's track gap (``ingest.tracker_gap_s``), nanoseconds.

    Returns
    -------
    pyarrow.Table
        The same rows; a continued track's ``uuid`` replaced by that of the track it continues.
    """
    if joints.num_rows == 0 or not numbered:
        return joints
    wanted = pa.array(sorted({f"{f}\0{t}" for f, t in numbered}), pa.string())
    mask = pc.is_in(_keys(joints["file_id"], joints["topic"]), value_set=wanted)
    rows = joints.filter(mask)
    if rows.num_rows == 0:
        return joints
    files = pc.unique(rows["file_id"])
    recording = pc.take(pa.array([recordings.get(f, f) for f in files.to_pylist()], pa.string()),
                        pc.index_in(rows["file_id"], value_set=files))
    tracks = pa.table({"recording": recording, "topic": rows["topic"],
                       "user_id": rows["user_id"], "uuid": rows["uuid"],
                       "stamp_ns": rows["stamp_ns"]}).group_by(
        ["recording", "topic", "user_id", "uuid"]).aggregate(
        [("stamp_ns", "min"), ("stamp_ns", "max")]).to_pylist()
    tracks.sort(key=lambda t: (t["recording"], t["topic"], t["user_id"], t["stamp_ns_min"]))
    joined: dict[str, str] = {}
    for before, track in itertools.pairwise(tracks):  # a loop over tracks, not frames
        same_person = (before["recording"], before["topic"], before["user_id"]) == (
            track["recording"], track["topic"], track["user_id"])
        if same_person and track["stamp_ns_min"] - before["stamp_ns_max"] <= gap_ns:
            joined[track["uuid"]] = joined.get(before["uuid"], before["uuid"])
    if not joined:
        return joints
    old = pa.array(list(joined), pa.string())
    index = pc.index_in(joints["uuid"], value_set=old)
    new = pc.take(pa.array(list(joined.values()), pa.string()), index)
    uuid = pc.if_else(pc.and_(mask, pc.is_valid(index)), new, joints["uuid"])
    return joints.set_column(joints.schema.get_field_index("uuid"), "uuid",
                             uuid.cast(joints.schema.field("uuid").type))
