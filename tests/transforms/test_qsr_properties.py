"""Properties of the calculi: TPCC is invariant under similarity, QDC is monotone."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from transforms.qsr import qdc, tpcc

coordinate = st.floats(min_value=-50, max_value=50, allow_nan=False)
point = st.tuples(coordinate, coordinate)


def _boundary_margin(origin, relatum, referent) -> float:
    """How far the configuration is from changing relation: the angle from a sector boundary
    (radians), its sine from a "straight" threshold, and the two distances from each other
    (relative)."""
    ray = math.atan2(relatum[1] - origin[1], relatum[0] - origin[0])
    towards = math.atan2(referent[1] - relatum[1], referent[0] - relatum[0])
    angle = (towards - ray) % (2 * math.pi)
    to_boundary = abs(angle / (math.pi / 4) - round(angle / (math.pi / 4))) * (math.pi / 4)
    base = math.dist(origin, relatum)
    dist = math.dist(referent, relatum)
    sine = abs(math.sin(angle))
    to_straight = min(abs(sine - 1e-5), abs(sine - 0.99999))
    return min(to_boundary, to_straight, abs(dist - base) / max(base, dist, 1e-9))


@settings(max_examples=300, deadline=None)
@given(
    origin=point,
    relatum=point,
    referent=point,
    rotation=st.floats(min_value=0, max_value=2 * math.pi),
    shift=point,
    scale=st.floats(min_value=0.01, max_value=100),
)
def test_tpcc_is_invariant_under_rotation_translation_and_scale(
    origin, relatum, referent, rotation, shift, scale
):
    # Far from every boundary (sector edges, the "straight" bands and d/c), so that rounding in
    # the transformed coordinates cannot move the relation across one.
    assume(math.dist(origin, relatum) > 1e-3 and math.dist(referent, relatum) > 1e-3)
    assume(_boundary_margin(origin, relatum, referent) > 1e-6)
    c, s = math.cos(rotation), math.sin(rotation)
    matrix = np.array([[c, -s], [s, c]]) * scale

    def move(p):
        return np.asarray(p) @ matrix.T + np.asarray(shift)

    before = tpcc(np.array([origin]), np.array([relatum]), np.array([referent]))
    after = tpcc(move([origin]), move([relatum]), move([referent]))
    assert before[0] != "sam"
    assert before[0] == after[0]


labels = ("touch", "near", "medium", "ignore")


@settings(max_examples=200, deadline=None)
@given(
    distances=st.lists(st.floats(min_value=0, max_value=5), min_size=2, max_size=30),
    boundaries=st.lists(
        st.floats(min_value=0.01, max_value=4), min_size=3, max_size=3, unique=True
    ).map(sorted),
    direction=st.floats(min_value=0, max_value=2 * math.pi),
)
def test_qdc_is_monotone_in_distance(distances, boundaries, direction):
    ordered = np.sort(np.asarray(distances))
    unit = np.array([math.cos(direction), math.sin(direction), 0.0])
    subject = ordered[:, None] * unit[None, :]
    regions = [labels.index(v) for v in qdc(subject, (0.0, 0.0, 0.0), boundaries, labels)]
    assert regions == sorted(regions)
    # And each value is the region that the distance itself falls in.
    distance = np.sqrt(np.square(subject).sum(axis=1))
    for d, region in zip(distance, regions, strict=True):
        assert region == sum(d > b for b in boundaries)
