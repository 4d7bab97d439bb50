"""``awh simulate --tracker``: each form opens in the reference decoders, as its tracker has it.

The MCAP is read with mcap_ros2's decoder (the schema text the file carries), the ROS 1 bag with
rosbags' AnyReader (the definitions its connections carry): none of the awh readers.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from simulate.api import SimulationParams, simulate
from simulate.errors import SimulationParamsError
from tests.conftest import invoke_awh

OPENNI = {"head", "neck", "torso", "left_shoulder", "left_elbow", "left_hand", "right_shoulder",
          "right_elbow", "right_hand", "left_hip", "left_knee", "left_foot", "right_hip",
          "right_knee", "right_foot"}


def _decoded(path: Path, topic: str) -> list:
    with open(path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        return [m for _, _, _, m in reader.iter_decoded_messages(topics=[topic])]


def test_azure_form_is_the_drivers_marker_array(tmp_path: Path) -> None:
    out = tmp_path / "azure"
    result = invoke_awh("simulate", "--out", str(out), "--days", "1", "--people-per-day", "4",
                        "--tracker", "azure", warehouse=tmp_path / "wh")
    assert result.exit_code == 0, result.output
    (path,) = sorted(out.rglob("*.mcap"))
    arrays = _decoded(path, "/body_tracking_data")
    assert arrays and not _decoded(path, "/skeleton_data/incremental")
    markers = [m for a in arrays for m in a.markers]
    assert {m.type for m in markers} == {2}  # SPHERE
    assert {m.id % 100 for m in markers} == set(range(32))  # every joint of every body
    assert {m.lifetime.nanosec for m in markers} == {250_000_000}
    assert {m.header.frame_id for m in markers} == {"head_xtion_depth_optical_frame"}
    # One capture per message: every marker of a message has the message's stamp.
    for array in arrays[:50]:
        assert len({(m.header.stamp.sec, m.header.stamp.nanosec) for m in array.markers}) == 1
        bodies = {m.id // 100 for m in array.markers}
        assert len(array.markers) == 32 * len(bodies)


def test_openni_form_is_one_joint_frame_per_tf_message(tmp_path: Path) -> None:
    out = tmp_path / "openni"
    simulate(SimulationParams(out=out, days=1, people_per_day=4, sweeps=False,
                              format="rosbag1", tracker="openni"))
    (path,) = sorted(out.rglob("*.bag"))
    joints = []
    with AnyReader([path]) as reader:
        assert "/skeleton_data/incremental" not in {c.topic for c in reader.connections}
        tf = [c for c in reader.connections if c.topic == "/tf"]
        for connection, _, raw in reader.messages(connections=tf):
            message = reader.deserialize(raw, connection.msgtype)
            if message.transforms[0].child_frame_id.rsplit("_", 1)[0] in OPENNI:
                joints.append(message)
    assert joints and all(len(m.transforms) == 1 for m in joints)
    names = {m.transforms[0].child_frame_id for m in joints}
    assert {n.rsplit("_", 1)[0] for n in names} == OPENNI
    assert all(n.rsplit("_", 1)[1].isdigit() for n in names)
    assert {m.transforms[0].header.frame_id for m in joints} == {"head_xtion_link"}
    # In the tracker's axes a person in front of the camera is at x > 0 (forward).
    forward = np.array([m.transforms[0].transform.translation.x for m in joints])
    assert np.nanmin(forward) > 0


def test_trackers_are_for_robot_logs_only(tmp_path: Path) -> None:
    with pytest.raises(SimulationParamsError, match="tracker"):
        SimulationParams(out=tmp_path / "x", format="leeds", tracker="openni")
    with pytest.raises(SimulationParamsError, match="tracker"):
        SimulationParams(out=tmp_path / "x", tracker="kinect")
