"""Moving objects in the map, aligned with the observations' frames (DESIGN §7, §8).

A dataset with object detections (CAD-120's ``object_tracks``) gives, per video frame and
object, a position in the camera frame. Each row is matched to the frame of an observation of
the same ``uuid`` logged at the same stamp, and placed in the map through the same transforms
as that observation's joints (:func:`transforms.poses.points_to_map`). The encoder then relates
the observation's joints to each of its tracked objects frame by frame
(:func:`transforms.encoding.encode_document` takes a track in place of a fixed point).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from transforms.errors import TransformError
from transforms.observations import Frames, ObservationSpans
from transforms.poses import MapPoses, RobotTrack, points_to_map
from transforms.tf_buffer import TransformBuffer

__all__ = ["ObjectPoses", "ObjectRows", "object_tracks_of", "place_objects"]


@dataclass(frozen=True)
class ObjectRows:
    """Object positions as the bronze table gives them, one row per object and frame.

    Attributes
    ----------
    uuid, frame_id, object_id : ndarray of object (str), shape (N,)
        The person (video) the row belongs to, the frame of its coordinates, the object.
    stamp_ns : ndarray of int64, shape (N,)
    xyz : ndarray of float64, shape (N, 3)
        Camera-frame position, metres, NaN where unknown.
    """

    uuid: NDArray[np.object_]
    frame_id: NDArray[np.object_]
    object_id: NDArray[np.object_]
    stamp_ns: NDArray[np.int64]
    xyz: NDArray[np.float64]


@dataclass(frozen=True)
class ObjectPoses:
    """Placed object rows: the ``object_poses`` table's columns.

    Attributes
    ----------
    observation : ndarray of int64, shape (M,)
        Index of the observation (into the day's spans).
    frame : ndarray of int64, shape (M,)
        Frame within the observation, from 0.
    object_id : ndarray of object (str), shape (M,)
    xyz : ndarray of float64, shape (M, 3)
        Map-frame position, metres, NaN where unknown.

    Rows are sorted by observation, object, frame.
    """

    observation: NDArray[np.int64]
    frame: NDArray[np.int64]
    object_id: NDArray[np.object_]
    xyz: NDArray[np.float64]


def _empty() -> ObjectPoses:
    return ObjectPoses(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0, object),
                       np.zeros((0, 3)))


def _match(frames: Frames, spans: ObservationSpans, rows: ObjectRows
           ) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """For each row, the frame (into ``frames``) of its uuid at its stamp, -1 where none; and
    the observation that frame belongs to."""
    frame_of = np.full(len(rows.stamp_ns), -1, np.int64)
    for uuid in np.unique(rows.uuid):  # one pass per person (video), not per frame
        mine = np.flatnonzero(rows.uuid == uuid)
        candidates = np.flatnonzero(frames.uuid == uuid)
        if not len(candidates):
            continue
        order = candidates[np.argsort(frames.stamp_ns[candidates], kind="stable")]
        stamps = frames.stamp_ns[order]
        at = np.minimum(np.searchsorted(stamps, rows.stamp_ns[mine]), len(order) - 1)
        hit = stamps[at] == rows.stamp_ns[mine]
        frame_of[mine[hit]] = order[at[hit]]
    observation = np.searchsorted(spans.stop, frame_of, side="right")
    return frame_of, np.where(frame_of >= 0, observation, -1)


def place_objects(frames: Frames, spans: ObservationSpans, placed: MapPoses, rows: ObjectRows,
                  buffers: dict[str, TransformBuffer], robots: dict[str, RobotTrack],
                  camera_height_m: float) -> ObjectPoses:
    """The object rows that belong to a placed observation's frame, in the map.

    A row belongs to the frame of an observation with its ``uuid`` and the same stamp; rows of
    no such frame, and rows of observations that could not be placed, are left out. An
    observation whose objects cannot be placed (their frame has no path to the map) keeps its
    objects out, with its joints as they were.
    """
    if not len(rows.stamp_ns):
        return _empty()
    frame_of, observation = _match(frames, spans, rows)
    ok = np.array([e is None for e in placed.error], bool)
    keep = np.flatnonzero(observation >= 0)
    keep = keep[ok[observation[keep]]]
    xyz = np.full((len(keep), 3), np.nan)
    placed_ok = np.zeros(len(keep), bool)
    groups = np.stack([observation[keep], np.unique(rows.frame_id[keep],
                                                    return_inverse=True)[1]], axis=1)
    for obs, group in np.unique(groups, axis=0):  # one lookup per observation and camera frame
        members = np.flatnonzero((groups[:, 0] == obs) & (groups[:, 1] == group))
        index = keep[members]
        first = int(spans.start[obs])
        try:
            mapped, _ = points_to_map(
                frames.recording[first], rows.frame_id[index[0]], rows.stamp_ns[index],
                rows.xyz[index][:, None, :], buffers, robots, camera_height_m)
        except TransformError:
            continue
        xyz[members] = mapped[:, 0, :]
        placed_ok[members] = True
    keep, xyz = keep[placed_ok], xyz[placed_ok]
    frame = frame_of[keep] - spans.start[observation[keep]]
    order = np.lexsort((frame, rows.object_id[keep].astype(str), observation[keep]))
    return ObjectPoses(observation[keep][order].astype(np.int64), frame[order].astype(np.int64),
                       rows.object_id[keep][order], xyz[order])


def object_tracks_of(poses: ObjectPoses, observation: int, n_frames: int
                     ) -> dict[str, NDArray[np.float64]]:
    """One observation's moving objects as tracks ``{object_id: (n_frames, 3)}``, map metres,
    NaN at frames without a row; sorted by object id."""
    lo, hi = np.searchsorted(poses.observation, [observation, observation + 1])
    mine = np.arange(lo, hi)
    tracks = {}
    for name in sorted(set(poses.object_id[mine].tolist())):
        rows = mine[poses.object_id[mine] == name]
        track = np.full((n_frames, 3), np.nan)
        track[poses.frame[rows]] = poses.xyz[rows]
        tracks[name] = track
    return tracks
