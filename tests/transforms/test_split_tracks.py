"""Tracks of numbered trackers joined across split files, worked out by hand."""

from __future__ import annotations

import pyarrow as pa

from transforms.split_tracks import join_split_tracks
from warehouse.tables import TABLES

S = 1_000_000_000
GAP = 2 * S


def _rows(*tracks: tuple[str, str, str, int, list[float]]) -> pa.Table:
    """(file_id, topic, uuid, user_id, stamps in seconds) -> skeleton_joints rows, a joint each."""
    rows = [{"file_id": f, "topic": t, "uuid": u, "user_id": n, "stamp_ns": round(s * S),
             "log_time_ns": round(s * S), "joint": "torso", "x": 1.0, "y": 2.0, "z": 3.0,
             "confidence": 1.0, "frame_id": "cam"}
            for f, t, u, n, stamps in tracks for s in stamps]
    return pa.Table.from_pylist(rows, schema=TABLES["skeleton_joints"].schema)


def _uuids(table: pa.Table) -> list[str]:
    return table["uuid"].to_pylist()


def test_a_track_cut_by_a_split_takes_the_uuid_of_its_first_part() -> None:
    joints = _rows(("a", "/tf", "u1", 1, [8.0, 9.0, 9.9]),   # file a ends at 10 s
                   ("b", "/tf", "u2", 1, [10.1, 11.0]),      # the same person in file b
                   ("b", "/tf", "u3", 1, [16.0, 17.0]),      # user 1 again after 5 s: another
                   ("b", "/tf", "u4", 2, [10.2, 11.0]))      # user 2 was not in file a
    numbered = {("a", "/tf"), ("b", "/tf")}
    out = join_split_tracks(joints, {"a": "rec", "b": "rec"}, numbered, GAP)
    assert _uuids(out) == ["u1"] * 5 + ["u3"] * 2 + ["u4"] * 2
    assert out.drop_columns(["uuid"]).equals(joints.drop_columns(["uuid"]))


def test_chains_of_splits_keep_the_first_uuid() -> None:
    joints = _rows(("a", "/t", "u1", 3, [1.0, 2.0]), ("b", "/t", "u2", 3, [3.0, 4.0]),
                   ("c", "/t", "u3", 3, [5.0]))
    out = join_split_tracks(joints, {f: "rec" for f in "abc"},
                            {(f, "/t") for f in "abc"}, GAP)
    assert _uuids(out) == ["u1"] * 5


def test_other_recordings_topics_and_uuids_of_the_tracker_are_left_alone() -> None:
    joints = _rows(("a", "/t", "u1", 1, [1.0, 2.0]),
                   ("b", "/t", "u2", 1, [2.5]),            # another recording
                   ("c", "/skeleton", "s1", 1, [1.0, 2.0]),  # uuids of the tracker's own
                   ("d", "/skeleton", "s2", 1, [2.5]))
    out = join_split_tracks(joints, {"a": "r1", "b": "r2", "c": "r3", "d": "r3"},
                            {("a", "/t"), ("b", "/t")}, GAP)
    assert _uuids(out) == _uuids(joints)
    assert join_split_tracks(joints, {}, set(), GAP) is joints
