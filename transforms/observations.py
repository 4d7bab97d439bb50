"""Skeleton joints into frames, frames into observations, observations into the map (DESIGN §7).

The ``skeleton_joints`` table is long (one row per joint per message). The encoder wants, per
observation, arrays of shape (T, 15, 3). :func:`pivot_frames` turns the long rows into frames
with one sort, and :func:`split_observations` cuts each tracked uuid into observations where
the gap between frames exceeds the configured time. Missing joints are NaN, never zeros.

A track is one uuid within one *recording*: the files a recorder split a recording into are
read as one, so an observation runs on across a split. A track that crosses local midnight is
cut there: the date partitions hold the frames of their own day, and each day's part is an
observation of its own, with an ``obs_id`` that names the date (no frame is lost or counted
twice, and a day can be recomputed without its neighbours).
"""

from __future__ import annotations

import datetime as dt
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
from numpy.typing import NDArray

from warehouse.tables import JOINT_NAMES

JOINT_INDEX = {name: k for k, name in enumerate(JOINT_NAMES)}


@dataclass(frozen=True)
class Frames:
    """Skeleton messages as frames, sorted by (recording, uuid, stamp).

    Attributes
    ----------
    file_id, recording, uuid, frame_id : ndarray of object (str), shape (F,)
    log_time_ns, stamp_ns : ndarray of int64, shape (F,)
    camera : ndarray of float64, shape (F, 15, 3)
        Joints in the camera's optical frame, metres; NaN where missing. Joint order is
        :data:`warehouse.tables.JOINT_NAMES`.
    confidence : ndarray of float32, shape (F, 15)
        NaN where the joint was not in the message.
    """

    file_id: NDArray[np.object_]
    recording: NDArray[np.object_]
    uuid: NDArray[np.object_]
    frame_id: NDArray[np.object_]
    log_time_ns: NDArray[np.int64]
    stamp_ns: NDArray[np.int64]
    camera: NDArray[np.float64]
    confidence: NDArray[np.float32]

    def __len__(self) -> int:
        return len(self.stamp_ns)

    def take(self, index: NDArray[np.int64]) -> Frames:
        return Frames(*(getattr(self, name)[index] for name in
                        ("file_id", "recording", "uuid", "frame_id", "log_time_ns",
                         "stamp_ns", "camera", "confidence")))


def _encoded(column: pa.ChunkedArray) -> tuple[NDArray[np.object_], NDArray[np.int64]]:
    """(distinct values, code of each row) of a string column, by Arrow's dictionary encoding."""
    encoded = pc.dictionary_encode(column.combine_chunks() if isinstance(column, pa.ChunkedArray)
                                   else column)
    if isinstance(encoded, pa.ChunkedArray):
        encoded = encoded.combine_chunks()
    values = np.asarray(encoded.dictionary.to_pylist(), dtype=object)
    return values, encoded.indices.to_numpy(zero_copy_only=False).astype(np.int64)


def _floats(column: pa.ChunkedArray) -> NDArray[np.float64]:
    return pc.fill_null(column, np.nan).to_numpy().astype(np.float64, copy=False)


def pivot_frames(joints: pa.Table, recordings: Mapping[str, str] | None = None) -> Frames:
    """One frame per skeleton message from long ``skeleton_joints`` rows.

    Parameters
    ----------
    joints : pyarrow.Table
        Columns ``file_id, uuid, frame_id, log_time_ns, stamp_ns, joint, x, y, z, confidence``
        (the ``skeleton_joints`` schema). A message is one (file, uuid, log time). Joints that
        are not among the 15 known names are ignored; NULL coordinates become NaN.
    recordings : mapping of file_id to recording, optional
        The recording each source belongs to; a source not in it (or every source, without
        it) is a recording of its own.

    The same message found in two sources (a piece copied twice, two dumps that overlap: the
    same uuid at the same stamp) is kept once, from the first source in (recording, file_id)
    order.
    """
    file_values, file_code = _encoded(joints["file_id"])
    uuid_values, uuid_code = _encoded(joints["uuid"])
    frame_values, frame_code = _encoded(joints["frame_id"])
    log_time = joints["log_time_ns"].to_numpy().astype(np.int64, copy=False)
    stamp = joints["stamp_ns"].to_numpy().astype(np.int64, copy=False)
    joint_index = pc.fill_null(pc.index_in(joints["joint"], value_set=pa.array(JOINT_NAMES)),
                               -1).to_numpy().astype(np.int64)
    order = np.lexsort((log_time, uuid_code, file_code))
    key = np.stack([file_code[order], uuid_code[order], log_time[order]])
    new_frame = np.ones(len(order), bool)
    if len(order) > 1:
        new_frame[1:] = np.any(key[:, 1:] != key[:, :-1], axis=0)
    frame_of_row = np.cumsum(new_frame) - 1
    first_rows = order[new_frame]
    n_frames = len(first_rows)
    camera = np.full((n_frames, len(JOINT_NAMES), 3), np.nan)
    conf = np.full((n_frames, len(JOINT_NAMES)), np.nan, np.float32)
    known = joint_index[order] >= 0
    rows, frames, slots = order[known], frame_of_row[known], joint_index[order][known]
    coordinates = np.stack([_floats(joints[c]) for c in "xyz"], axis=1)
    camera[frames, slots] = coordinates[rows]
    conf[frames, slots] = _floats(joints["confidence"])[rows]
    file_ids = file_values[file_code[first_rows]]
    recording_values = np.array([(recordings or {}).get(f, f) for f in file_values], object)
    frames_out = Frames(
        file_id=file_ids,
        recording=recording_values[file_code[first_rows]],
        uuid=uuid_values[uuid_code[first_rows]],
        frame_id=frame_values[frame_code[first_rows]],
        log_time_ns=log_time[first_rows],
        stamp_ns=stamp[first_rows],
        camera=camera,
        confidence=conf,
    )
    # Within one (recording, uuid) the frames go by header stamp, which is when they were seen.
    _, recording_code = np.unique(recording_values, return_inverse=True)
    recording_code = recording_code[file_code[first_rows]]
    _, file_rank = np.unique(file_values, return_inverse=True)
    file_rank = file_rank[file_code[first_rows]]
    uuid_rank = np.argsort(np.argsort(uuid_values.astype(str), kind="stable"))[
        uuid_code[first_rows]]
    order = np.lexsort((file_rank, frames_out.stamp_ns, uuid_rank, recording_code))
    frames_out = frames_out.take(order)
    return frames_out.take(_first_of_each_message(frames_out, uuid_rank[order]))


def _first_of_each_message(frames: Frames, uuid_rank: NDArray[np.int64]) -> NDArray[np.int64]:
    """Indices of ``frames`` without repeats of a (uuid, stamp) already seen, in order."""
    order = np.lexsort((np.arange(len(frames)), frames.stamp_ns, uuid_rank))
    repeat = np.zeros(len(order), bool)
    if len(order) > 1:
        repeat[1:] = (uuid_rank[order][1:] == uuid_rank[order][:-1]) & (
            frames.stamp_ns[order][1:] == frames.stamp_ns[order][:-1])
    return np.sort(order[~repeat])


@dataclass(frozen=True)
class ObservationSpans:
    """Observations as runs of consecutive frames of :class:`Frames`.

    Attributes
    ----------
    start, stop : ndarray of int64, shape (n_obs,)
        Half-open ``[start, stop)`` frame ranges.
    obs_id : ndarray of object (str), shape (n_obs,)
        ``<uuid>-<YYYYMMDD>-<k>``: the k-th observation of that uuid on that local date, in
        order of (recording, start). It names no source, so the same deployment gives the same
        ids however its recorder split the files, and it is unique in the warehouse as long as
        the tracker's uuids are (the STRANDS tracker draws a UUID per track).
    """

    start: NDArray[np.int64]
    stop: NDArray[np.int64]
    obs_id: NDArray[np.object_]

    def __len__(self) -> int:
        return len(self.start)


def split_observations(frames: Frames, gap_ns: int, date: dt.date) -> ObservationSpans:
    """Cut each (recording, uuid) of ``date``'s frames into observations where frames are more
    than ``gap_ns`` apart."""
    n = len(frames)
    if n == 0:
        return ObservationSpans(np.zeros(0, np.int64), np.zeros(0, np.int64),
                                np.zeros(0, object))
    same_track = np.ones(n, bool)
    same_track[0] = False
    same_track[1:] = (frames.recording[1:] == frames.recording[:-1]) & (
        frames.uuid[1:] == frames.uuid[:-1])
    gap = np.zeros(n, bool)
    gap[1:] = np.diff(frames.stamp_ns) > gap_ns
    starts = np.flatnonzero(~same_track | gap)
    stops = np.append(starts[1:], n)
    day = date.strftime("%Y%m%d")
    seen: dict[str, int] = {}
    ids = []
    for s in starts:  # a loop over observations, not frames
        uuid = frames.uuid[s]
        k = seen.get(uuid, 0)
        seen[uuid] = k + 1
        ids.append(f"{uuid}-{day}-{k}")
    obs_id = np.array(ids, dtype=object)
    return ObservationSpans(starts.astype(np.int64), stops.astype(np.int64), obs_id)
