"""People from openni_tracker, the Azure Kinect driver and a configured mapping (DESIGN §6).

Every log here is written by a real writer (the simulator's MCAP writer, rosbags' bag
writers) with messages serialised by rosbags from the typestores' definitions, then read back
by ``read_source``. Expected values are built by hand from the conventions: the K4ABT joint
numbers, openni_tracker's frame names and axes, the mapping's paths.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pytest
from rosbags.rosbag2 import Writer as Rosbag2Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from scipy.spatial.transform import Rotation

from ingest.api import read_source
from ingest.k4abt import DEFAULT_JOINTS, K4ABT_JOINTS, JointMapError, joint_slots
from ingest.msgs.definitions import JOINT_NAMES, ros2_typestore
from ingest.people import track_uuids
from ingest.results import IngestOptions
from ingest.sources import discover
from ingest.tracker_mapping import TrackerMappingError, mappings_of
from simulate.api import SimulationParams, simulate
from simulate.tracker_streams import optical_to_link
from simulate.writers.mcap import McapFile

from .logs import plain

T0 = 1_796_000_000 * 10**9
MARKERS = "visualization_msgs/msg/MarkerArray"


def _read(path: Path, options: IngestOptions | None = None):
    (source,) = discover([path])
    return read_source(source, options or IngestOptions())


def _roles(result) -> dict[str, str | None]:
    return {c.topic: c.role for c in result.topics.values()}


# --- the simulated day, each tracker, each container -------------------------------------

@pytest.fixture(scope="module")
def day(tmp_path_factory) -> dict[tuple[str, str], Path]:
    root = tmp_path_factory.mktemp("tracker_day")
    out = {}
    for fmt, tracker in (("mcap", "skeleton"), ("mcap", "openni"), ("mcap", "azure"),
                         ("rosbag1", "openni"), ("rosbag1", "azure"), ("rosbag2", "openni"),
                         ("rosbag2", "azure")):
        folder = root / f"{fmt}_{tracker}"
        simulate(SimulationParams(out=folder, days=1, seed=5, people_per_day=8, sweeps=False,
                                  state_period_s=10.0, format=fmt, tracker=tracker))
        out[(fmt, tracker)] = folder / "robot_1"
    return out


def _mapping(result) -> dict[tuple[str, str], tuple[str, str]]:
    """(topic, our joint) -> (tracker, its joint), from the source's ``tracker_joints``."""
    d = result.tables["tracker_joints"].select(["topic", "joint", "tracker", "source_joint"])
    return {(t, j): (k, s) for t, j, k, s in zip(*d.to_pydict().values(), strict=True)}


def _joints(result) -> dict[tuple[int, str], tuple[float, float, float]]:
    """(stamp ns, joint) -> camera xyz of every tracked joint (people apart by position)."""
    table = plain(result.tables["skeleton_joints"])
    table = table.filter(pc.is_valid(table["x"]))
    d = table.select(["stamp_ns", "joint", "x", "y", "z"]).to_pydict()
    return {(s, j, round(x, 9)): (x, y, z) for s, j, x, y, z in zip(*d.values(), strict=True)}


@pytest.mark.parametrize("fmt", ["mcap", "rosbag1", "rosbag2"])
def test_azure_markers_carry_the_skeleton_topics_joints(day, fmt: str) -> None:
    skeleton, azure = _read(day[("mcap", "skeleton")]), _read(day[(fmt, "azure")])
    assert azure.status == "ok" and "dead_letters" not in azure.tables
    assert _roles(azure)["/body_tracking_data"] == "skeleton:azure"
    want, got = _joints(skeleton), _joints(azure)
    assert len(want) > 1000 and got.keys() == want.keys()
    assert max(abs(np.subtract(want[k], got[k])).max() for k in want) == 0.0
    frames = set(plain(azure.tables["skeleton_joints"])["frame_id"].to_pylist())
    assert frames == {"head_xtion_depth_optical_frame"}
    # The mapping read is kept with the source: the driver's joint behind each of ours.
    mapped = _mapping(azure)
    assert mapped[("/body_tracking_data", "torso")] == ("azure", "SPINE_NAVEL")
    assert mapped[("/body_tracking_data", "left_hand")] == ("azure", "HAND_LEFT")
    assert mapped[("/body_tracking_data", "right_foot")] == ("azure", "FOOT_RIGHT")
    assert len(mapped) == 15


@pytest.mark.parametrize("fmt", ["mcap", "rosbag1", "rosbag2"])
def test_openni_frames_carry_the_skeleton_topics_joints(day, fmt: str) -> None:
    skeleton, openni = _read(day[("mcap", "skeleton")]), _read(day[(fmt, "openni")])
    assert openni.status == "ok" and "dead_letters" not in openni.tables
    assert _roles(openni)["/tf"] == "tf+skeleton:openni"
    want, got = _joints(skeleton), _joints(openni)
    assert len(want) > 1000 and got.keys() == want.keys()
    assert max(abs(np.subtract(want[k], got[k])).max() for k in want) == 0.0
    joints = plain(openni.tables["skeleton_joints"])
    assert set(joints["frame_id"].to_pylist()) == {"head_xtion_link.optical"}
    mapped = _mapping(openni)
    assert len(mapped) == 15 and mapped[("/tf", "left_elbow")] == ("openni", "left_elbow_<user>")
    # The joint frames left the tf table; one static transform takes the tracker's frame (x
    # forward, y left, z up) to the optical one the rows are in.
    tf = plain(openni.tables["tf"])
    assert tf.num_rows == skeleton.tables["tf"].num_rows + 1
    assert not pc.any(pc.match_substring_regex(tf["child"], r"_\d+$")).as_py()
    (row,) = tf.filter(pc.equal(tf["child"], "head_xtion_link.optical")).to_pylist()
    assert row["parent"] == "head_xtion_link" and row["is_static"]
    rotation = Rotation.from_quat([row["qx"], row["qy"], row["qz"], row["qw"]])
    tracked = joints.filter(pc.is_valid(joints["x"]))
    optical = np.column_stack([tracked[c].to_numpy() for c in "xyz"])
    # What the tracker broadcast, in its own axes, is (z, -x, -y) of the optical point.
    assert np.allclose(rotation.apply(optical), optical_to_link(optical), atol=1e-12)
    assert np.allclose(rotation.apply([1.0, 0.0, 0.0]), [0.0, -1.0, 0.0])  # right is -left


def test_trackers_without_uuids_get_stable_uuids_per_track(day) -> None:
    first, again = _read(day[("mcap", "openni")]), _read(day[("mcap", "openni")])
    uuids = plain(first.tables["skeleton_joints"])["uuid"]
    assert uuids.equals(plain(again.tables["skeleton_joints"])["uuid"])
    assert all(len(u) == 32 for u in set(uuids.to_pylist()))
    # Azure bodies and openni users of the same day are other people (other namespaces).
    azure = set(plain(_read(day[("mcap", "azure")]).tables["skeleton_joints"])["uuid"]
                .to_pylist())
    assert azure.isdisjoint(set(uuids.to_pylist()))


def test_a_reused_user_number_after_a_break_is_another_person() -> None:
    second = 10**9
    user = np.array([1, 1, 1, 1, 2, 1], np.int64)
    stamp = np.array([0, 1, 2, 6, 2, 7], np.int64) * second  # user 1 gone 4 s after t = 2 s
    uuids = track_uuids("openni", "robot_1/rec", user, stamp, gap_ns=2 * second)
    assert uuids[0] == uuids[1] == uuids[2]
    assert uuids[3] == uuids[5] != uuids[0]
    assert uuids[4] not in (uuids[0], uuids[3])
    assert list(track_uuids("openni", "robot_1/rec", user, stamp, 2 * second)) == list(uuids)
    other = track_uuids("openni", "robot_1/other", user, stamp, 2 * second)
    assert set(other).isdisjoint(uuids)


# --- the K4ABT mapping, by hand -------------------------------------------------------------

def test_k4abt_joint_numbers_and_default_mapping() -> None:
    assert len(K4ABT_JOINTS) == 32
    assert (K4ABT_JOINTS[0], K4ABT_JOINTS[1], K4ABT_JOINTS[8], K4ABT_JOINTS[15],
            K4ABT_JOINTS[21], K4ABT_JOINTS[26], K4ABT_JOINTS[31]) == (
        "PELVIS", "SPINE_NAVEL", "HAND_LEFT", "HAND_RIGHT", "FOOT_LEFT", "HEAD", "EAR_RIGHT")
    slots = joint_slots()
    ours = {K4ABT_JOINTS[k]: JOINT_NAMES[s] for k, s in enumerate(slots) if s >= 0}
    assert ours == {v: k for k, v in DEFAULT_JOINTS.items()}
    assert JOINT_NAMES[slots[1]] == "torso" and JOINT_NAMES[slots[8]] == "left_hand"
    assert JOINT_NAMES[slots[25]] == "right_foot" and slots[0] == slots[2] == -1
    moved = joint_slots({"torso": "K4ABT_JOINT_SPINE_CHEST", "left_foot": "20"})
    assert JOINT_NAMES[moved[2]] == "torso" and moved[1] == -1
    assert JOINT_NAMES[moved[20]] == "left_foot" and moved[21] == -1
    with pytest.raises(JointMapError, match="SPINE_MIDDLE"):
        joint_slots({"torso": "SPINE_MIDDLE"})
    with pytest.raises(JointMapError, match="both"):
        joint_slots({"torso": "HEAD"})


def _marker(store, marker_id: int, xyz: tuple[float, float, float], ns: int,
            kind: int = 2, frame: str = "depth_camera_link"):
    t = store.types
    m = t["visualization_msgs/msg/Marker"]
    from simulate.tracker_streams import _defaults

    values = _defaults(store, "visualization_msgs/msg/Marker")
    values.update(
        header=t["std_msgs/msg/Header"](stamp=t["builtin_interfaces/msg/Time"](
            sec=ns // 10**9, nanosec=ns % 10**9), frame_id=frame),
        id=marker_id, type=kind,
        pose=t["geometry_msgs/msg/Pose"](
            position=t["geometry_msgs/msg/Point"](x=xyz[0], y=xyz[1], z=xyz[2]),
            orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)),
        lifetime=t["builtin_interfaces/msg/Duration"](sec=0, nanosec=250_000_000))
    return m(**values)


def _marker_log(path: Path, frames: list[list[tuple[int, tuple, int]]], topic: str) -> Path:
    """An MCAP with one MarkerArray per frame; a frame is [(id, xyz, type)]."""
    store = ros2_typestore()
    log = McapFile(path, {})
    channel = log.channel(topic, MARKERS)
    for k, markers in enumerate(frames):
        ns = T0 + k * 200_000_000
        message = store.types[MARKERS](markers=[_marker(store, i, xyz, ns, kind)
                                                for i, xyz, kind in markers])
        log.write(channel, ns, k, bytes(store.serialize_cdr(message, MARKERS)))
    log.close()
    return path


def test_k4abt_mapping_by_hand(tmp_path: Path) -> None:
    # Body 3: SPINE_NAVEL (1) at (1, 2, 3), SPINE_CHEST (2) at (4, 5, 6), HAND_LEFT (8) at
    # (7, 8, 9), NOSE (27) at (0, 0, 1): torso, left_hand; the chest and nose are not ours.
    frame = [(301, (1.0, 2.0, 3.0), 2), (302, (4.0, 5.0, 6.0), 2), (308, (7.0, 8.0, 9.0), 2),
             (327, (0.0, 0.0, 1.0), 2)]
    path = _marker_log(tmp_path / "k4a.mcap", [frame, frame], "/k4a/body_tracking_data")
    table = plain(_read(path).tables["skeleton_joints"])
    rows = {j: (x, y, z) for j, x, y, z in zip(*table.select(["joint", "x", "y", "z"])
                                               .to_pydict().values(), strict=True)}
    assert rows == {"torso": (1.0, 2.0, 3.0), "left_hand": (7.0, 8.0, 9.0)}
    assert _mapping(_read(path))[("/k4a/body_tracking_data", "torso")] == ("azure",
                                                                          "SPINE_NAVEL")
    assert set(table["user_id"].to_pylist()) == {3}
    assert set(table["frame_id"].to_pylist()) == {"depth_camera_link"}
    assert table.num_rows == 4 and len(set(table["uuid"].to_pylist())) == 1
    assert table["confidence"].to_pylist() == [1.0] * 4
    chest = plain(_read(path, IngestOptions(azure_joints={"torso": "SPINE_CHEST"}))
                  .tables["skeleton_joints"])
    assert dict(zip(chest["joint"].to_pylist(), chest["x"].to_pylist(), strict=True))[
        "torso"] == 4.0
    overridden = _read(path, IngestOptions(azure_joints={"torso": "SPINE_CHEST"}))
    assert _mapping(overridden)[("/k4a/body_tracking_data", "torso")] == ("azure",
                                                                         "SPINE_CHEST")


def test_a_marker_off_the_convention_is_a_dead_letter_and_the_rest_is_read(tmp_path) -> None:
    good = [(101, (1.0, 0.0, 2.0), 2), (126, (1.0, -0.5, 2.0), 2)]
    bad = [(101, (1.0, 0.0, 2.0), 2), (145, (0.0, 0.0, 0.0), 2)]  # joint 45: no such joint
    cube = [(101, (1.0, 0.0, 2.0), 1)]  # a CUBE
    path = _marker_log(tmp_path / "bad.mcap", [good, bad, good, cube, good],
                       "/body_tracking_data")
    result = _read(path)
    letters = result.tables["dead_letters"]
    assert letters.num_rows == 2
    errors = letters["error"].to_pylist()
    assert all(e.startswith("/body_tracking_data: marker id ") for e in errors)
    assert "marker id 145" in errors[0] and "of type 1" in errors[1]
    assert "not an Azure Kinect body joint" in errors[0]
    assert result.tables["skeleton_joints"].num_rows == 3 * 2  # torso and head
    counts = {c.topic: c for c in result.topics.values()}["/body_tracking_data"]
    assert counts.dead_letters == 2 and counts.messages == 5


def test_other_marker_topics_are_counted_not_read(tmp_path: Path) -> None:
    path = _marker_log(tmp_path / "viz.mcap", [[(7, (0.0, 0.0, 0.0), 1)]] * 3, "/move_base/viz")
    result = _read(path)
    assert "skeleton_joints" not in result.tables and "dead_letters" not in result.tables
    assert _roles(result)["/move_base/viz"] is None


# --- a configured mapping -------------------------------------------------------------------

BODIES = """\
std_msgs/Header header
people_msgs_x/Body[] bodies
================================================================================
MSG: people_msgs_x/Body
int32 body_id
people_msgs_x/BodyJoint[] joints
================================================================================
MSG: people_msgs_x/BodyJoint
string name
geometry_msgs/Point position
float32 confidence
"""
BODIES_TYPE = "people_msgs_x/msg/Bodies"
MAPPING = {"topic": "/people/bodies", "msgtype": BODIES_TYPE, "people": "bodies",
           "person_id": "body_id", "joints": "joints", "joint": "name",
           "position": "position", "confidence": "confidence",
           "head": "HEAD", "torso": "CHEST", "left_hand": "L_HAND"}


def _bodies_bag(path: Path) -> Path:
    store = get_typestore(Stores.ROS2_HUMBLE)
    store.register(get_types_from_msg(BODIES, BODIES_TYPE))
    t = store.types
    Joint, Body = t["people_msgs_x/msg/BodyJoint"], t["people_msgs_x/msg/Body"]
    Point = t["geometry_msgs/msg/Point"]
    with Rosbag2Writer(path, version=Rosbag2Writer.VERSION_LATEST) as writer:
        conn = writer.add_connection("/people/bodies", BODIES_TYPE, typestore=store)
        for k in range(4):
            ns = T0 + k * 100_000_000
            joints = [Joint(name=name, position=Point(x=float(k), y=float(j), z=2.0),
                            confidence=0.75)
                      for j, name in enumerate(("HEAD", "CHEST", "L_HAND", "R_KNEE"))]
            header = t["std_msgs/msg/Header"](stamp=t["builtin_interfaces/msg/Time"](
                sec=ns // 10**9, nanosec=ns % 10**9), frame_id="camera_depth_optical_frame")
            message = t[BODIES_TYPE](header=header, bodies=[Body(body_id=7, joints=joints)])
            writer.write(conn, ns, bytes(store.serialize_cdr(message, BODIES_TYPE)))
    return path


def test_a_configured_mapping_reads_a_trackers_own_message(tmp_path: Path) -> None:
    path = _bodies_bag(tmp_path / "bodies")
    result = _read(path, IngestOptions(trackers={"bodies": MAPPING}))
    assert _roles(result)["/people/bodies"] == "skeleton:bodies"
    table = plain(result.tables["skeleton_joints"])
    assert table.num_rows == 4 * 3  # R_KNEE is not mapped
    first = table.slice(0, 3).to_pydict()
    assert first["joint"] == ["head", "torso", "left_hand"]
    assert first["x"] == [0.0, 0.0, 0.0] and first["y"] == [0.0, 1.0, 2.0]
    assert set(table["user_id"].to_pylist()) == {7}
    assert set(table["confidence"].to_pylist()) == {0.75}
    assert set(table["frame_id"].to_pylist()) == {"camera_depth_optical_frame"}
    assert len(set(table["uuid"].to_pylist())) == 1
    assert _mapping(result) == {("/people/bodies", "head"): ("bodies", "HEAD"),
                                ("/people/bodies", "torso"): ("bodies", "CHEST"),
                                ("/people/bodies", "left_hand"): ("bodies", "L_HAND")}
    assert result.tables["tracker_joints"]["date"].type == pa.date32()


def test_a_mapping_that_does_not_fit_is_a_dead_letter_per_message(tmp_path: Path) -> None:
    path = _bodies_bag(tmp_path / "bodies")
    wrong = {**MAPPING, "position": "pos"}
    result = _read(path, IngestOptions(trackers={"bodies": wrong}))
    letters = result.tables["dead_letters"]
    assert letters.num_rows == 4 and "skeleton_joints" not in result.tables
    error = letters["error"][0].as_py()
    assert error.startswith("tracker mapping [ingest.trackers.bodies] does not fit "
                            "/people/bodies: no field 'pos' in a joint")
    assert "position" in error and error.endswith("fix the mapping in awh.toml")
    other = {**MAPPING, "msgtype": "people_msgs_x/msg/Persons"}
    letters = _read(path, IngestOptions(trackers={"bodies": other})).tables["dead_letters"]
    assert "declares 'people_msgs_x/msg/Persons'" in letters["error"][0].as_py()


def test_a_mapping_is_checked_when_it_is_read() -> None:
    with pytest.raises(TrackerMappingError, match="needs position"):
        mappings_of({"x": {k: v for k, v in MAPPING.items() if k != "position"}})
    with pytest.raises(TrackerMappingError, match="unknown key 'wrist'"):
        mappings_of({"x": {**MAPPING, "wrist": "W"}})
    with pytest.raises(TrackerMappingError, match="none of our joints"):
        mappings_of({"x": {k: v for k, v in MAPPING.items()
                           if k not in ("head", "torso", "left_hand")}})
