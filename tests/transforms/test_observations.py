"""Frames from long joint rows, observations split at gaps, documents cut from annotations."""

from __future__ import annotations

import datetime as dt

import numpy as np
import pyarrow as pa

from transforms.documents import Annotation, observation_documents
from transforms.observations import pivot_frames, split_observations
from warehouse.tables import JOINT_NAMES, TABLES


def _joint_rows(messages: list[tuple[str, str, int]], missing: set[tuple[int, str]]) -> pa.Table:
    rows = []
    for m, (file_id, uuid, stamp) in enumerate(messages):
        for j, name in enumerate(JOINT_NAMES):
            gone = (m, name) in missing
            rows.append({"file_id": file_id, "topic": "/s", "log_time_ns": stamp + 5,
                         "stamp_ns": stamp, "uuid": uuid, "user_id": 0, "frame_id": "cam",
                         "joint": name, "x": None if gone else m + 0.01 * j,
                         "y": None if gone else 1.0, "z": None if gone else 2.0,
                         "confidence": 0.0 if gone else 0.9})
    rows.append(dict(rows[0], joint="nose"))  # a joint the tracker does not have: ignored
    rng = np.random.default_rng(0)
    order = rng.permutation(len(rows))
    return pa.Table.from_pylist([rows[i] for i in order], schema=TABLES["skeleton_joints"].schema)


def test_pivot_and_split() -> None:
    s = 10**9
    messages = [("f1", "u1", 0), ("f1", "u1", s), ("f1", "u1", 5 * s), ("f1", "u2", 2 * s),
                ("f2", "u1", 3 * s)]
    frames = pivot_frames(_joint_rows(messages, missing={(1, "left_hand")}))
    assert len(frames) == 5
    assert list(zip(frames.file_id, frames.uuid, frames.stamp_ns, strict=True)) == [
        ("f1", "u1", 0), ("f1", "u1", s), ("f1", "u1", 5 * s), ("f1", "u2", 2 * s),
        ("f2", "u1", 3 * s)]
    assert frames.camera.shape == (5, 15, 3)
    np.testing.assert_allclose(frames.camera[2, JOINT_NAMES.index("neck")], [2.01, 1, 2])
    assert np.isnan(frames.camera[1, JOINT_NAMES.index("left_hand")]).all()
    spans = split_observations(frames, gap_ns=2 * s, date=dt.date(2026, 12, 7))
    assert list(zip(spans.start, spans.stop, strict=True)) == [(0, 2), (2, 3), (3, 4), (4, 5)]
    assert list(spans.obs_id) == ["u1-20261207-0", "u1-20261207-1", "u2-20261207-0",
                                  "u1-20261207-2"]


def test_documents_from_annotations() -> None:
    stamps = np.arange(0, 100, 10, dtype=np.int64)  # 10 frames
    annotations = [Annotation("a2", "u", "towel", 61, 85), Annotation("a1", "u", "wash", 10, 30),
                   Annotation("x", "other", "wash", 0, 90), Annotation("late", "u", "x", 200, 300)]
    docs = observation_documents("o", "u", stamps, annotations)
    assert [(d.doc_id, d.segmentation, d.frame_ranges, d.label) for d in docs] == [
        ("o/whole", "whole", ((0, 9),), None),
        ("o/clip/a1", "clip", ((1, 3),), "wash"),
        ("o/clip/a2", "clip", ((7, 8),), "towel"),
        ("o/concat", "concat", ((1, 3), (7, 8)), "wash+towel"),
    ]
    assert docs[-1].n_frames == 5
    assert docs[-1].frame_index().tolist() == [1, 2, 3, 7, 8]
