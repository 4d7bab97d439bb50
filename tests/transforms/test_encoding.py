"""One document's tracks to its intervals and codewords, end to end."""

from __future__ import annotations

import numpy as np
import pytest

from transforms.codewords import document_codewords
from transforms.encoding import encode_intervals
from transforms.errors import MissingTrackError
from transforms.intervals import combine_map_values, encode_values, episodes, filter_strings
from transforms.qsr import TPCC_RELATIONS, QSRParams, qdc, qtc_b

N_FRAMES = 120


def _tracks():
    """A person stands at the sink; the right hand reaches it between frames 40 and 80."""
    t = np.arange(N_FRAMES, dtype=float)
    reach = np.clip(np.minimum(t - 20, 100 - t) / 20, 0, 1)  # 0, up to 1 (40..80), 0
    sink = np.array([1.0, 0.0, 1.0])
    torso = np.tile([0.0, 0.0, 1.1], (N_FRAMES, 1))
    rest = np.array([0.1, -0.3, 0.8])
    right = rest + reach[:, None] * (sink + np.array([-0.05, 0.0, 0.0]) - rest)
    left = np.tile([0.1, 0.3, 0.8], (N_FRAMES, 1))
    left[60:70] = np.nan  # tracking lost for a moment
    map_tracks = {"torso": torso, "left_hand": left, "right_hand": right}
    camera = {
        "head": np.tile([0.0, -0.55], (N_FRAMES, 1)),
        "torso": np.zeros((N_FRAMES, 2)),
        "left_shoulder": np.tile([-0.2, -0.35], (N_FRAMES, 1)),
        "right_shoulder": np.tile([0.2, -0.35], (N_FRAMES, 1)),
        "left_hand": np.tile([-0.25, 0.3], (N_FRAMES, 1)),
        "right_hand": np.stack([0.25 + 0.3 * reach, 0.3 - 0.9 * reach], axis=1),
    }
    objects = {"sink": sink, "fridge": np.array([5.0, 5.0, 1.0])}
    return camera, map_tracks, objects


def test_intervals_of_a_reach():
    # The synthetic hand moves a few cm a frame: quantise finer than the 0.1 m default.
    table = encode_intervals(*_tracks(), QSRParams(qtc_quantisation=0.01))
    assert len(table) > 0
    camera = table.graph == "camera"
    assert set(table.obj[camera]) == {"head-torso"}
    assert set(table.subject[camera]) == {
        "left_hand",
        "right_hand",
        "left_shoulder",
        "right_shoulder",
    }
    assert set(table.value[camera]) <= set(TPCC_RELATIONS)
    mapped = ~camera
    assert (table.start[mapped] >= 1).all()  # the map sequence starts at frame 1
    assert not any(v.startswith("ignore") for v in table.value)
    assert "fridge" not in set(table.obj[mapped])  # always beyond 1 m: every interval dropped
    right = mapped & (table.subject == "right_hand")
    values = table.value[right].tolist()
    assert any(v.startswith("touch|") for v in values)
    # The hand comes (-) and goes (+) while near the sink, in that order.
    assert values.index(next(v for v in values if v.endswith("|-,0"))) < values.index(
        next(v for v in values if v.endswith("|+,0"))
    )
    # Intervals are inclusive, ordered by row then start, and do not overlap within a row.
    for graph, subject, obj in set(zip(table.graph, table.subject, table.obj, strict=True)):
        row = (table.graph == graph) & (table.subject == subject) & (table.obj == obj)
        starts, ends = table.start[row], table.end[row]
        assert (starts <= ends).all() and (starts[1:] > ends[:-1]).all()


def test_a_lost_joint_leaves_a_gap():
    table = encode_intervals(*_tracks())
    left = (table.graph == "map") & (table.subject == "left_hand") & (table.obj == "sink")
    covered = set()
    for s, e in zip(table.start[left], table.end[left], strict=True):
        covered |= set(range(s, e + 1))
    # Frames 60..69 are missing, and so is the QTC step from 69 to 70.
    assert covered.isdisjoint(range(60, 71))


def test_codewords_of_the_document():
    table = encode_intervals(*_tracks())
    bag = document_codewords(
        table.graph, table.subject, table.obj, table.value, table.start, table.end
    )
    assert len(bag.text) > 0 and (bag.count >= 1).all()
    assert any(t.startswith("map:hand:sink:touch|") for t in bag.text)
    assert any(t.startswith("camera:hand:head-torso:") for t in bag.text)
    assert bag.edge_src.max() < len(table) and bag.edge_dst.max() < len(table)


def test_qdc_alone_and_tpcc_alone():
    qdc_only = encode_intervals(*_tracks(), QSRParams(calculi=("qdc",)))
    assert set(qdc_only.graph) == {"map"}
    assert "|" not in "".join(qdc_only.value)
    assert qdc_only.start.min() == 0  # without QTC, frame 0 has a value
    tpcc_only = encode_intervals(*_tracks(), QSRParams(calculi=("tpcc",)))
    assert set(tpcc_only.graph) == {"camera"}


def test_a_missing_track_is_named():
    camera, map_tracks, objects = _tracks()
    del map_tracks["torso"]
    with pytest.raises(MissingTrackError, match="'torso'"):
        encode_intervals(camera, map_tracks, objects)


def test_map_rows_in_one_batch_equal_the_per_row_string_pipeline():
    """encoding.map_intervals runs all rows as one long track; do it row by row instead."""
    camera, map_tracks, objects = _tracks()
    map_tracks["left_hand"][:, 2] = np.nan  # a planar track among 3-D ones
    params = QSRParams(qtc_quantisation=0.0)
    table = encode_intervals(camera, map_tracks, objects, params)
    rows = [(s, o) for s in params.qdc_subjects for o in objects]
    distance = np.stack(
        [qdc(map_tracks[s], objects[o], params.qdc_boundaries, params.qdc_labels) for s, o in rows]
    )
    motion = np.stack([qtc_b(map_tracks[s], objects[o], 0.0) for s, o in rows])
    values = combine_map_values(
        filter_strings(distance, params.filter_window),
        filter_strings(motion, params.filter_window),
        params.ignore_label,
    )
    codes, vocabulary = encode_values(values)
    found = episodes(codes)
    want = sorted(
        (rows[r][0], rows[r][1], vocabulary[v], s, e)
        for r, v, s, e in zip(found.row, found.value, found.start, found.end, strict=True)
    )
    mapped = table.graph == "map"
    got = sorted(
        zip(
            table.subject[mapped].tolist(),
            table.obj[mapped].tolist(),
            table.value[mapped].tolist(),
            table.start[mapped].tolist(),
            table.end[mapped].tolist(),
            strict=True,
        )
    )
    assert got == [(s, o, str(v), int(a), int(b)) for s, o, v, a, b in want]
