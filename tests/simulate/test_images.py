"""Camera images (``awh simulate --images``): written by the real writer, read back with the mcap
library, decoded with OpenCV; they draw the true bodies, the skeletons keep the tracker's faults."""

from __future__ import annotations

import datetime as dt
from pathlib import Path

import cv2
import numpy as np
import pyarrow.parquet as pq
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from ingest.api import read_source
from ingest.results import IngestOptions
from ingest.sources import discover
from simulate.api import SimulationParams, simulate
from simulate.body import J
from simulate.camera_images import SHOWS, palettes
from simulate.clock import midnight_ns
from simulate.day import DayResult, simulate_day
from simulate.errors import SimulationParamsError
from simulate.geometry import CameraModel
from simulate.rgb_render import (
    HAIR,
    LEFT_HAND,
    RIGHT_HAND,
    ROOM,
    SKIN,
    TORSO,
    light_gain,
    render_frame,
    room_view,
)
from simulate.streams import CAMERA_INFO_TOPIC, IMAGE_TOPIC, OPTICAL, SKELETON_TOPIC
from simulate.world import default_world

DATE = dt.date(2026, 12, 7)
# A small day with hand snaps and swaps in view (seed 0, 12 visitors: about 3,300 frames).
SEED, PEOPLE = 0, 12
FAR_PX = 20.0  # a fault counts where the reported joint is this far from the truth, pixels


def _params(out: Path, **kw: object) -> SimulationParams:
    return SimulationParams(out=out, days=1, start_date=DATE, seed=SEED, people_per_day=PEOPLE,
                            **kw)  # type: ignore[arg-type]


def _read(path: Path) -> dict[str, list]:
    """(stamp_ns, log_ns, message) by topic."""
    out: dict[str, list] = {}
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages():
            stamp = decoded.header.stamp.sec * 1_000_000_000 + decoded.header.stamp.nanosec \
                if hasattr(decoded, "header") else message.log_time
            out.setdefault(channel.topic, []).append((stamp, message.log_time, decoded))
    return out


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    base = tmp_path_factory.mktemp("images")
    simulate(_params(base / "plain"))
    simulate(_params(base / "images", images=True))
    return {"plain": base / "plain", "images": base / "images"}


@pytest.fixture(scope="module")
def images_run(runs: dict[str, Path]) -> tuple[dict[str, list], dict[str, np.ndarray]]:
    (path,) = sorted(runs["images"].glob("robot_1/*/*.mcap"))
    table = pq.read_table(runs["images"] / "ground_truth" / "joints_2d.parquet")
    columns = {c: table[c].to_numpy(zero_copy_only=False) for c in table.column_names}
    return _read(path), columns


def _decode(message: object) -> np.ndarray:
    data = np.frombuffer(bytes(message.data), np.uint8)  # type: ignore[attr-defined]
    return cv2.cvtColor(cv2.imdecode(data, cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)


def test_one_image_per_skeleton_frame_with_its_stamp(images_run: tuple) -> None:
    topics, _ = images_run
    images, skeletons = topics[IMAGE_TOPIC], topics[SKELETON_TOPIC]
    assert len(images) == len({s for s, _, _ in skeletons}) > 1000
    assert [s for s, _, _ in images] == sorted({s for s, _, _ in skeletons})
    assert all(stamp == log for stamp, log, _ in images)
    model = CameraModel()
    for _, _, msg in images[:: len(images) // 20]:
        assert msg.format == "jpeg" and msg.header.frame_id == OPTICAL
        assert _decode(msg).shape == (model.height, model.width, 3)


def test_each_image_has_its_camera_info(images_run: tuple) -> None:
    topics, _ = images_run
    infos = topics[CAMERA_INFO_TOPIC]
    assert [s for s, _, _ in infos] == [s for s, _, _ in topics[IMAGE_TOPIC]]
    model = CameraModel()
    _, _, info = infos[0]
    assert (info.width, info.height, info.header.frame_id) == (model.width, model.height,
                                                               OPTICAL)
    k = np.array(info.k).reshape(3, 3)
    assert k[0, 0] == pytest.approx(model.fx) and k[1, 1] == pytest.approx(model.fy)
    assert (k[0, 2], k[1, 2]) == (model.width / 2 - 0.5, model.height / 2 - 0.5)
    # K applied to a joint gives the 2D ground truth's pixel.
    xyz = np.array([0.3, -0.2, 2.5])
    uvw = k @ xyz
    expected = model.project(xyz) - 0.5
    assert uvw[:2] / uvw[2] == pytest.approx(expected)


def _raw(path: Path) -> dict[str, list[tuple[int, bytes]]]:
    """(log_ns, serialised message) by topic."""
    out: dict[str, list] = {}
    with path.open("rb") as f:
        for _, channel, message in make_reader(f).iter_messages():
            out.setdefault(channel.topic, []).append((message.log_time, message.data))
    return out


def test_the_default_day_has_no_images_and_the_same_other_messages(runs: dict[str, Path]
                                                                   ) -> None:
    (plain_path,) = sorted(runs["plain"].glob("robot_1/*/*.mcap"))
    (images_path,) = sorted(runs["images"].glob("robot_1/*/*.mcap"))
    plain, images = _raw(plain_path), _raw(images_path)
    assert IMAGE_TOPIC not in plain
    assert not (runs["plain"] / "ground_truth" / "joints_2d.parquet").exists()
    assert set(images) - set(plain) == {IMAGE_TOPIC, CAMERA_INFO_TOPIC}
    for topic, messages in plain.items():
        assert messages == images[topic], topic
    for name in ("frames.parquet", "annotations.csv", "observations.csv"):
        a = (runs["plain"] / "ground_truth" / name).read_bytes()
        assert a == (runs["images"] / "ground_truth" / name).read_bytes(), name


def _expected_skin(columns: dict[str, np.ndarray], rows: np.ndarray, role: int = SKIN
                   ) -> np.ndarray:
    """The drawn colour (skin, or another palette ``role``) of each row's person at full shade,
    RGB (rows, 3)."""
    ids = columns["person_id"][rows]
    skin = {i: p[role] for i, p in palettes(SEED, DATE, sorted(set(ids.tolist()))).items()}
    gain = light_gain((columns["stamp_ns"][rows] - midnight_ns(DATE, "UTC")) / 1e9)
    return np.stack([skin[int(i)] for i in ids]) * gain[:, None]


def _on_skin(pixels: np.ndarray, skin: np.ndarray) -> np.ndarray:
    """Whether decoded pixels are the skin colour, lit (core) or in shadow (rim)."""
    best = np.min([np.abs(pixels - skin * s).max(axis=1) for s in (0.7, 0.85, 1.0)], axis=0)
    return best < 30


def _pixels(topics: dict[str, list], columns: dict[str, np.ndarray], rows: np.ndarray,
            u: str, v: str) -> np.ndarray:
    by_stamp = {s: m for s, _, m in topics[IMAGE_TOPIC]}
    out = []
    for r in rows:
        image = _decode(by_stamp[int(columns["stamp_ns"][r])])
        col, row = np.floor(np.array([columns[u][r], columns[v][r]]) + 0.5).astype(int)
        out.append(image[row, col].astype(float))
    return np.array(out)


def test_true_hands_lie_on_the_persons_skin_and_heads_on_skin_or_hair(images_run: tuple
                                                                      ) -> None:
    topics, c = images_run
    joint = c["joint"]
    for names in (["left_hand", "right_hand"], ["head"]):
        rows = np.flatnonzero(np.isin(joint, names) & c["visible"])
        rows = rows[:: max(1, len(rows) // 300)]
        pixels = _pixels(topics, c, rows, "u", "v")
        hits = _on_skin(pixels, _expected_skin(c, rows))
        if names == ["head"]:
            hits |= _on_skin(pixels, _expected_skin(c, rows, HAIR))
        assert hits.mean() > 0.95, names


def test_a_person_facing_away_shows_hair_where_the_face_would_be(images_run: tuple) -> None:
    # The tracker swaps left and right while a person faces away: those frames' heads are hair.
    topics, c = images_run
    rows = np.flatnonzero((c["joint"] == "head") & c["visible"] & c["swapped"])
    rows = rows[:: max(1, len(rows) // 200)]
    pixels = _pixels(topics, c, rows, "u", "v")
    hair = _on_skin(pixels, _expected_skin(c, rows, HAIR))
    face = _on_skin(pixels, _expected_skin(c, rows))
    assert hair.mean() > 0.8 and face.mean() < 0.2


def test_snapped_hands_are_reported_off_the_hand(images_run: tuple) -> None:
    topics, c = images_run
    far = np.hypot(c["reported_u"] - c["u"], c["reported_v"] - c["v"]) > FAR_PX
    inside = (c["reported_u"] >= -0.5) & (c["reported_u"] < 639.5) \
        & (c["reported_v"] >= -0.5) & (c["reported_v"] < 479.5)
    rows = np.flatnonzero(c["snapped"] & c["visible"] & far & inside)
    assert len(rows) >= 10
    rows = rows[:: max(1, len(rows) // 200)]
    reported = _on_skin(_pixels(topics, c, rows, "reported_u", "reported_v"),
                        _expected_skin(c, rows))
    true = _on_skin(_pixels(topics, c, rows, "u", "v"), _expected_skin(c, rows))
    assert true.mean() > 0.9 and reported.mean() < 0.2


def test_swapped_frames_report_the_other_hand(images_run: tuple) -> None:
    _, c = images_run
    far = np.hypot(c["reported_u"] - c["u"], c["reported_v"] - c["v"]) > FAR_PX
    left = np.flatnonzero((c["joint"] == "left_hand") & c["swapped"] & c["visible"] & far
                          & ~c["snapped"])
    assert len(left) >= 10
    # The reported left hand lies near the true right hand (same message, 3 joints on).
    right = left + (J["right_hand"] - J["left_hand"])
    assert (c["joint"][right] == "right_hand").all()
    near = np.hypot(c["reported_u"][left] - c["u"][right],
                    c["reported_v"][left] - c["v"][right])
    assert np.median(near) < FAR_PX / 2


@pytest.fixture(scope="module")
def day() -> DayResult:
    """The images run's day, in memory (true bodies and tracks)."""
    return simulate_day(DATE, seed=SEED, people=PEOPLE, robots=1, n_waypoints=4,
                        log_period=8 / 30, sweeps=False, world=default_world())


def test_render_draws_each_joint_on_its_part_and_nearer_people_in_front(day: DayResult
                                                                        ) -> None:
    world, model = default_world(), CameraModel()
    rec = day.recordings[0]
    tr = max(rec.tracks, key=lambda t: int(t.conf.sum()))
    camera = rec.day.sessions[tr.session].camera
    person = next(p for p in day.people if p.person_id == tr.person_id)
    cams = camera.to_camera(person.joints)
    in_view = np.flatnonzero(model.in_view(cams).all(axis=1))
    room = room_view(world, camera, model)
    palette = np.stack([palettes(SEED, DATE, [tr.person_id])[tr.person_id]])
    empty = render_frame(room, camera, model, np.zeros((0, 15, 3)), palette[:0], 1.0)
    assert (empty.owner == -1).all() and (empty.part == ROOM).all()
    assert np.array_equal(empty.rgb, room.rgb)
    shown = []
    for r in in_view[:: max(1, len(in_view) // 40)]:
        frame = render_frame(room, camera, model, person.joints[r][None], palette, 1.0)
        u, v = np.floor(model.project(cams[r])).astype(int).T
        shown.append(SHOWS[np.arange(15), frame.part[v, u]] & (frame.owner[v, u] == 0))
    # Seen from the side, an arm hides the neck and the far hand hides behind a leg.
    share = np.mean(shown, axis=0)
    assert share.mean() > 0.85 and share[J["head"]] > 0.95 and share[J["torso"]] > 0.9
    r = int(in_view[0])
    body = person.joints[r]
    u, v = np.floor(model.project(cams[r])).astype(int).T
    # The same body again half a metre farther along the camera's ray: hidden behind the first.
    ray = body[J["torso"]] - camera.origin
    behind = body + 0.5 * ray / np.linalg.norm(ray)
    both = render_frame(room, camera, model, np.stack([behind, body]),
                        np.concatenate([palette, palette]), 1.0)
    tu, tv = u[J["torso"]], v[J["torso"]]
    assert both.owner[tv, tu] == 1 and both.part[tv, tu] == TORSO


def test_the_image_draws_the_true_body_not_the_reported_one(day: DayResult) -> None:
    world = default_world()
    rec = day.recordings[0]
    model = CameraModel()
    colours = palettes(SEED, DATE, [p.person_id for p in day.people])
    checked = 0
    for tr in rec.tracks:
        camera = rec.day.sessions[tr.session].camera
        person = next(p for p in day.people if p.person_id == tr.person_id)
        for r in np.flatnonzero(tr.swapped)[::25]:
            body = person.joints[np.searchsorted(person.frame, tr.frame[r])]
            frame = render_frame(room_view(world, camera, model), camera, model, body[None],
                                 colours[tr.person_id][None], 1.0)
            true_uv = model.project(camera.to_camera(body))
            reported_uv = model.project(tr.cam[r])
            if np.hypot(*(true_uv[J["left_hand"]] - reported_uv[J["left_hand"]])) < FAR_PX:
                continue
            u, v = np.floor(true_uv[J["left_hand"]]).astype(int)
            ru, rv = np.floor(reported_uv[J["left_hand"]]).astype(int)
            if not (0 <= u < 640 and 0 <= v < 480 and 0 <= ru < 640 and 0 <= rv < 480):
                continue
            if frame.part[v, u] != LEFT_HAND or tr.conf[r, J["left_hand"]] == 0:
                continue  # hidden behind the trunk
            assert frame.part[rv, ru] != LEFT_HAND
            checked += frame.part[rv, ru] == RIGHT_HAND
    assert checked >= 3


def test_images_only_for_robot_logs(tmp_path: Path) -> None:
    with pytest.raises(SimulationParamsError, match="images"):
        _params(tmp_path, images=True, format="leeds")


def test_ingest_reads_the_images_as_references(runs: dict[str, Path], images_run: tuple) -> None:
    topics, _ = images_run
    (path,) = sorted(runs["images"].glob("robot_1/*/*.mcap"))
    [source] = discover([path])
    result = read_source(source, IngestOptions())
    assert result.status == "ok", result.error
    images = result.tables["images"]
    assert images.num_rows == len(topics[IMAGE_TOPIC])
    assert set(images.column("topic").to_pylist()) == {IMAGE_TOPIC}
    assert set(images.column("frame_id").to_pylist()) == {OPTICAL}
    assert set(images.column("format").to_pylist()) == {"jpeg"}
    assert sorted(images.column("stamp_ns").to_pylist()) == [s for s, _, _ in topics[IMAGE_TOPIC]]
    assert min(images.column("size_bytes").to_pylist()) > 1000


@pytest.mark.parametrize("fmt", ["rosbag2", "rosbag1"])
def test_rosbags_carry_the_images(tmp_path: Path, fmt: str) -> None:
    out = tmp_path / fmt
    simulate(SimulationParams(out=out, days=1, start_date=DATE, seed=SEED, people_per_day=3,
                              format=fmt, images=True, sweeps=False, state_period_s=10.0))
    [source] = discover([next((out / "robot_1").glob("*/robot_1_*"))])
    result = read_source(source, IngestOptions())
    assert result.status == "ok", result.error
    skeleton = set(result.tables["skeleton_joints"].column("stamp_ns").to_pylist())
    images = result.tables["images"]
    assert sorted(images.column("stamp_ns").to_pylist()) == sorted(skeleton)
    assert set(images.column("format").to_pylist()) == {"jpeg"}
