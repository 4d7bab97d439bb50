"""People from openni_tracker: the tf frames ``<joint>_<user>`` it broadcasts on /tf.

openni_tracker (ROS 1 ``openni_tracker``, and its ROS 2 port) publishes no skeleton message.
For every tracked user N it broadcasts, on each pass of its 30 Hz loop, one transform per
joint: child frame ``head_N``, ``neck_N``, ``torso_N``, ``left_shoulder_N``,
``left_elbow_N``, ``left_hand_N``, ``right_shoulder_N``, ``right_elbow_N``, ``right_hand_N``,
``left_hip_N``, ``left_knee_N``, ``left_foot_N``, ``right_hip_N``, ``right_knee_N``,
``right_foot_N`` (our 15 joints, by the same names), parent frame the tracker's
``camera_frame_id`` parameter (default ``openni_depth_frame``; the ROS 2 port names it
``frame_id``, default ``camera_depth_frame``, and is read here as long as it keeps the frame
names). The translation is the
joint's position in metres in that frame, which is x forward, y left, z up (the tracker turns
NITE's millimetres, x right/y up/z forward, into ``(z, -x, y) / 1000``); the rotation is the
joint's orientation. Left and right are the person's own: the tracker swaps NITE's mirror-image
sides. The default user is broadcast a second time without the ``_N`` suffix; those frames are
skipped here (they repeat one of the numbered users). No confidence is published (the tracker
sends every joint of a user NITE tracks, whatever NITE's per-joint confidence), so a joint
read here has confidence 1.

Detection is by content: any non-static transform whose child frame matches the pattern
above is a joint, wherever the tf messages are logged (MCAP, bags; ROS 1 or 2) and whichever
decoder read them. Those rows leave the ``tf`` table (they are people, not the robot) and
become ``skeleton_joints`` rows: ``user_id`` N, ``joint`` the name, x/y/z the translation
turned into the optical convention (x right, y down, z forward: ``(-y, -z, x)``) that the
other trackers' rows have and the TPCC calculus reads (DESIGN §8: the image plane is camera
x, y). Their ``frame_id`` is ``<parent>.optical`` (:func:`optical_frame`), and the source's
``tf`` gets the static transform from the parent to it, REP 103's optical rotation
:data:`OPTICAL_ROTATION`, so the camera-to-map lookup reaches the same place. The
transforms of one user within :data:`FRAME_WINDOW_NS` of each other make one frame (stamped
by its first); frames become tracks and uuids as :mod:`ingest.people` says.
"""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from ingest.people import frames_of_rows, track_uuids
from warehouse.tables import JOINT_NAMES, TABLES

SOURCE = "openni"
#: ``<joint>_<user>``: the child frames openni_tracker broadcasts.
FRAME_PATTERN = rf"^(?P<joint>{'|'.join(JOINT_NAMES)})_(?P<user>[0-9]+)$"
#: Transforms of one user this close in time are one pass of the tracker's loop (its passes
#: are 33 ms apart at 30 Hz; one pass's joints microseconds apart), nanoseconds.
FRAME_WINDOW_NS = 10_000_000
#: (x, y, z, w) of the rotation from a frame with x forward, y left, z up to its optical frame
#: (x right, y down, z forward): REP 103's camera optical frame.
OPTICAL_ROTATION = (-0.5, 0.5, -0.5, 0.5)


def optical_frame(parent: str) -> str:
    """The frame the joints of openni_tracker's ``parent`` frame are given in. The dot keeps
    it apart from any frame a robot names (ROS frame names do not use one)."""
    return f"{parent}.optical"


def is_joint_frame(child: pa.Array | pa.ChunkedArray, is_static: pa.Array | pa.ChunkedArray
                   ) -> np.ndarray:
    """Which tf rows are openni_tracker joints (bool, shape (n,))."""
    matches = pc.match_substring_regex(child, FRAME_PATTERN)
    joint = pc.and_(pc.fill_null(matches, False), pc.invert(pc.fill_null(is_static, False)))
    return joint.to_numpy(zero_copy_only=False)


def split_tf(tf: pa.Table, recording: str, gap_ns: int) -> tuple[pa.Table, pa.Table | None]:
    """Take openni_tracker's joint frames out of a source's ``tf`` rows.

    Parameters
    ----------
    tf : pyarrow.Table
        The source's ``tf`` rows (the ``tf`` schema, without ``date``).
    recording : str
        The recording the source belongs to (the uuids' namespace).
    gap_ns : int
        Track break, nanoseconds (:func:`ingest.people.track_uuids`).

    Returns
    -------
    tf : pyarrow.Table
        The rows that are not joints (the same table when there are none).
    joints : pyarrow.Table or None
        ``skeleton_joints`` rows (schema without ``date``), one per joint transform; None when
        there are none.
    """
    joint = is_joint_frame(tf["child"], tf["is_static"])
    if not joint.any():
        return tf, None
    rows = tf.filter(pa.array(joint))
    parts = pc.extract_regex(rows["child"], FRAME_PATTERN)
    names = pc.struct_field(parts, "joint")
    users = pc.cast(pc.struct_field(parts, "user"), pa.int64(), safe=False).to_numpy()
    parent = pc.dictionary_encode(rows["parent"]).combine_chunks() if isinstance(
        rows["parent"], pa.ChunkedArray) else pc.dictionary_encode(rows["parent"])
    parent_code = parent.indices.to_numpy().astype(np.int64)
    # Two cameras (two trackers) number their users independently: key users by frame too.
    key = parent_code * (1 << 32) + users
    stamp = rows["stamp_ns"].to_numpy()
    log_time = rows["log_time_ns"].to_numpy()
    frame, first = frames_of_rows(key, stamp, FRAME_WINDOW_NS)
    frame_stamp = stamp[first]
    uuids = np.empty(len(first), dtype=object)
    parents = parent.dictionary.to_pylist()
    for code, name in enumerate(parents):  # a loop over camera frames, not rows
        mine = parent_code[first] == code
        uuids[mine] = track_uuids(f"{SOURCE}:{name}", recording, users[first][mine],
                                  frame_stamp[mine], gap_ns)
    n = rows.num_rows
    frame_ids = pa.array([optical_frame(p) for p in parents], pa.string())
    table = pa.table({
        "file_id": rows["file_id"], "topic": rows["topic"],
        "log_time_ns": pa.array(log_time[first][frame], pa.int64()),
        "stamp_ns": pa.array(frame_stamp[frame], pa.int64()),
        "uuid": pa.array(uuids[frame], pa.string()),
        "user_id": pa.array(users.astype(np.int32), pa.int32()),
        "frame_id": pa.DictionaryArray.from_arrays(pa.array(parent_code.astype(np.int32)),
                                                   frame_ids),
        "joint": names,
        # (x forward, y left, z up) -> optical (x right, y down, z forward).
        "x": pc.negate(rows["ty"]), "y": pc.negate(rows["tz"]), "z": rows["tx"],
        "confidence": pa.array(np.ones(n, np.float32), pa.float32()),
    })
    schema = TABLES["skeleton_joints"].schema
    table = table.cast(pa.schema([schema.field(name) for name in table.column_names]))
    return pa.concat_tables([tf.filter(pa.array(~joint)),
                             _optical_transforms(rows, parent_code, parents)]), table


def _optical_transforms(rows: pa.Table, parent_code: np.ndarray, parents: list[str]) -> pa.Table:
    """One static ``tf`` row per parent frame: parent -> :func:`optical_frame`, stamped by the
    first joint transform of that frame."""
    first = [int(np.flatnonzero(parent_code == code)[0]) for code in range(len(parents))]
    head = rows.take(pa.array(first, pa.int64()))
    k = len(parents)
    qx, qy, qz, qw = OPTICAL_ROTATION
    table = pa.table({
        "file_id": head["file_id"], "topic": head["topic"],
        "log_time_ns": head["log_time_ns"], "stamp_ns": head["stamp_ns"],
        "parent": pa.array(parents, pa.string()),
        "child": pa.array([optical_frame(p) for p in parents], pa.string()),
        **{name: pa.array(np.full(k, value), pa.float64()) for name, value in (
            ("tx", 0.0), ("ty", 0.0), ("tz", 0.0), ("qx", qx), ("qy", qy), ("qz", qz),
            ("qw", qw))},
        "is_static": pa.array(np.ones(k, bool)),
    })
    return table.cast(TABLES["tf"].schema)
