"""A person's uuid for trackers that only number their users (openni_tracker, Azure Kinect).

The STRANDS skeleton message carries a uuid per track. openni_tracker and the Azure Kinect
driver give a small number instead: NITE hands a lost user's number to the next new user, and
the body-tracking SDK numbers bodies in the order they appear. A number is therefore one
person only while it is seen without a long break. Here a *track* is a run of frames of one
number in one recording whose stamps are at most ``gap_ns`` apart (``[ingest]
tracker_gap_s``, 2 s by default: the gap at which DESIGN §7 splits observations, so a track
never spans a break that an observation would not); a longer break starts a new track.

A track's uuid is the UUID-5 of ``<source>/<recording>/user <N>/<first stamp ns>``: the same
log gives the same uuids on every ingest, two recordings never share one, and the same
number after a break is another person. A track that a recorder's file split cuts in two
becomes two tracks here (each file is read alone); the transform stage joins them
(:mod:`transforms.split_tracks`).
"""

from __future__ import annotations

import uuid

import numpy as np

# A fixed namespace for the UUID-5s (a random one drawn once; changing it renames everyone).
_NAMESPACE = uuid.UUID("6f1c9a52-3d0e-4b7a-9f55-2c8e4d1a7b30")


def frames_of_rows(user_id: np.ndarray, stamp_ns: np.ndarray, window_ns: int
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Group joint rows that arrive one by one (openni_tracker: one tf message per joint)
    into frames.

    Rows of one user whose stamps follow each other within ``window_ns`` form one frame (the
    tracker publishes a user's 15 joints in one loop pass, microseconds apart, and passes are
    a frame period apart).

    Parameters
    ----------
    user_id : ndarray of int64, shape (n,)
    stamp_ns : ndarray of int64, shape (n,)
    window_ns : int

    Returns
    -------
    frame : ndarray of int64, shape (n,)
        The frame of each row, numbered from 0 in (user, stamp) order.
    first : ndarray of int64, shape (n_frames,)
        The row that opens each frame (its earliest).
    """
    order = np.lexsort((np.arange(len(stamp_ns)), stamp_ns, user_id))
    new = np.ones(len(order), bool)
    if len(order) > 1:
        new[1:] = (user_id[order][1:] != user_id[order][:-1]) | (
            np.diff(stamp_ns[order]) > window_ns)
    frame = np.empty(len(order), np.int64)
    frame[order] = np.cumsum(new) - 1
    return frame, order[new]


def track_uuids(source: str, recording: str, user_id: np.ndarray, stamp_ns: np.ndarray,
                gap_ns: int) -> np.ndarray:
    """The uuid of each frame's track (module docstring).

    Parameters
    ----------
    source : str
        The tracker: ``openni``, ``azure`` or a configured mapping's name.
    recording : str
        The recording the source belongs to (:func:`ingest.recordings.recording_key`).
    user_id : ndarray of int64, shape (n_frames,)
        The tracker's number of the person in each frame.
    stamp_ns : ndarray of int64, shape (n_frames,)
        Each frame's stamp, nanoseconds since the epoch.
    gap_ns : int
        A longer break between two frames of one number starts a new track, nanoseconds.

    Returns
    -------
    ndarray of object (str, 32 hex digits), shape (n_frames,)
    """
    n = len(stamp_ns)
    order = np.lexsort((stamp_ns, user_id))
    new = np.ones(n, bool)
    if n > 1:
        new[1:] = (user_id[order][1:] != user_id[order][:-1]) | (
            np.diff(stamp_ns[order]) > gap_ns)
    track = np.cumsum(new) - 1
    firsts = order[new]
    names = np.array([uuid.uuid5(_NAMESPACE, f"{source}/{recording}/user {int(user_id[i])}/"
                                 f"{int(stamp_ns[i])}").hex for i in firsts], dtype=object)
    out = np.empty(n, dtype=object)
    out[order] = names[track] if n else names
    return out
