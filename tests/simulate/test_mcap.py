"""MCAP output: opens in the reference reader, geometry through tf, activities at their objects."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import yaml

from simulate.api import SimulationSummary
from simulate.day import DayResult
from simulate.streams import OPTICAL
from simulate.world import default_world
from tests.simulate.readers import TfBuffer, skeleton_arrays

TOPICS = {"/skeleton_data/incremental", "/tf", "/tf_static", "/robot_pose", "/ptu/state",
          "/head_xtion/depth_registered/points"}


def test_reference_reader_decodes_every_topic(mcap_run: tuple[Path, SimulationSummary],
                                              mcap_messages: dict[str, list]) -> None:
    _, summary = mcap_run
    msgs = mcap_messages
    assert set(msgs) == TOPICS
    assert len(msgs["/skeleton_data/incremental"]) == summary.skeleton_messages
    assert len(msgs["/tf_static"]) == 1
    clouds = msgs["/head_xtion/depth_registered/points"]
    assert len(clouds) >= 8 and all(c.header.frame_id == OPTICAL for _, c in clouds)
    assert sum(c.width for _, c in clouds) == summary.cloud_points
    joint_state = msgs["/ptu/state"][0][1]
    assert list(joint_state.name) == ["ptu_pan", "ptu_tilt"]
    times = [t for topic in msgs.values() for t, _ in topic]
    assert min(times) > 0


def test_joints_through_tf_land_where_the_simulator_put_them(
        mcap_messages: dict[str, list], day_in_memory: DayResult) -> None:
    msgs = mcap_messages
    tf = TfBuffer(msgs["/tf"], msgs["/tf_static"])
    skel = skeleton_arrays(msgs["/skeleton_data/incremental"])
    errors = []
    for track in day_in_memory.recordings[0].tracks:
        stamps, cam, conf = skel[track.uuid]
        np.testing.assert_array_equal(stamps, day_in_memory.stamp_ns(track.frame))
        for k in range(0, len(stamps), 7):
            good = conf[k] == 1.0
            world = tf.to_map(OPTICAL, int(stamps[k]), cam[k][good])
            errors.append(np.linalg.norm(world - track.truth[k][good], axis=1))
    err = np.concatenate(errors)
    assert len(err) > 1000
    # Depth noise at 2-4 m is a few centimetres; outliers are rare.
    assert np.median(err) < 0.05, np.median(err)
    assert np.quantile(err, 0.95) < 0.2


def test_tf_tree_agrees_with_the_design_formula(mcap_messages: dict[str, list]) -> None:
    """map = Rz(yaw + pan) Ry(pitch + tilt) [cz, -cx, -cy] + (x, y, z + 1.66), DESIGN §5."""
    msgs = mcap_messages
    tf = TfBuffer(msgs["/tf"], msgs["/tf_static"])
    rng = np.random.default_rng(1)
    pairs = list(zip(msgs["/robot_pose"], msgs["/ptu/state"], strict=True))
    for (t, pose), (_, js) in pairs[::997]:
        q = pose.pose.orientation
        yaw = 2 * np.arctan2(q.z, q.w)
        pan, tilt = js.position
        c = rng.normal(size=(5, 3)) + np.array([0.0, 0.0, 3.0])
        p = np.stack([c[:, 2], -c[:, 0], -c[:, 1]], -1)
        a, b = yaw + pan, tilt
        rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
        ry = np.array([[np.cos(b), 0, np.sin(b)], [0, 1, 0], [-np.sin(b), 0, np.cos(b)]])
        expected = p @ (rz @ ry).T + [pose.pose.position.x, pose.pose.position.y, 1.66]
        np.testing.assert_allclose(tf.to_map(OPTICAL, t, c), expected, atol=1e-9)


def test_labelled_activities_happen_near_their_key_object(
        mcap_run: tuple[Path, SimulationSummary], day_in_memory: DayResult) -> None:
    out, _ = mcap_run
    world = default_world()
    with (out / "ground_truth" / "annotations.csv").open() as f:
        anns = list(csv.DictReader(f))
    assert anns
    tracks = {t.uuid: t for t in day_in_memory.recordings[0].tracks}
    near = []
    for a in anns:
        tr = tracks[a["uuid"]]
        s, e = int(a["start_frame"]), int(a["end_frame"])
        hands = tr.truth[s : e + 1][:, [5, 8]].reshape(-1, 3)  # left_hand, right_hand
        target = a["target"]
        point = (world.key_objects[target].interaction if target in world.key_objects
                 else world.places[target])
        near.append(np.min(np.linalg.norm(hands - point, axis=1)))
    near = np.array(near)
    assert np.quantile(near, 0.9) < 0.3, near


def test_key_object_file(mcap_run: tuple[Path, SimulationSummary]) -> None:
    out, _ = mcap_run
    objects = yaml.safe_load((out / "ground_truth" / "key_objects.yaml").read_text())
    assert len(objects) == 12
    by_name = {o["name"]: o for o in objects}
    for o in objects:
        assert {"name", "x", "y", "z"} <= set(o)
    mw, wc = by_name["microwave"], by_name["water_cooler"]
    assert np.hypot(mw["x"] - wc["x"], mw["y"] - wc["y"]) < 0.8
