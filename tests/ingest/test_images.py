"""Camera images read back from the logs (``ingest.images``): the simulator's JPEGs from an
MCAP, a ROS 1 bag and a rosbag2 folder, each compared with the file read by another library
and decoded with OpenCV directly; the intrinsics against the simulator's camera; the raw
``sensor_msgs/Image`` encodings; and unreadable images."""

from __future__ import annotations

import datetime as dt
from pathlib import Path

import cv2
import numpy as np
import pytest
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from ingest.images import (
    COMPRESSED,
    RAW,
    ImageDecodeError,
    ImageStream,
    LoggedImage,
    decode_rgb,
    read_images,
)
from simulate.api import SimulationParams, simulate
from simulate.geometry import CameraModel
from simulate.streams import IMAGE_TOPIC, OPTICAL

DATE = dt.date(2026, 12, 7)
FORMATS = ("mcap", "rosbag1", "rosbag2")
STORE = get_typestore(Stores.ROS2_HUMBLE)


def _source(root: Path, fmt: str) -> Path:
    day = root / "robot_1" / DATE.isoformat()
    return {"mcap": day / f"robot_1_{DATE}.mcap", "rosbag1": day / f"robot_1_{DATE}.bag",
            "rosbag2": day / f"robot_1_{DATE}"}[fmt]


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """One small day (two visitors, about 140 frames) in each robot log format."""
    base = tmp_path_factory.mktemp("image_logs")
    out = {}
    for fmt in FORMATS:
        simulate(SimulationParams(out=base / fmt, days=1, start_date=DATE, seed=0,
                                  people_per_day=2, images=True, format=fmt, sweeps=False))
        out[fmt] = _source(base / fmt, fmt)
    return out


def _jpeg(data: object) -> np.ndarray:
    raw = np.frombuffer(bytes(data), np.uint8)  # type: ignore[arg-type]
    return cv2.cvtColor(cv2.imdecode(raw, cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)


def _reference(path: Path, fmt: str) -> dict[int, np.ndarray]:
    """Log time -> pixels, read with the mcap library or rosbags and decoded with OpenCV."""
    if fmt == "mcap":
        from mcap_ros2.decoder import DecoderFactory

        with path.open("rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            return {m.log_time: _jpeg(d.data) for _, _, m, d in
                    reader.iter_decoded_messages(topics=[IMAGE_TOPIC])}
    with AnyReader([path], default_typestore=STORE) as reader:
        chosen = [c for c in reader.connections if c.topic == IMAGE_TOPIC]
        return {t: _jpeg(reader.deserialize(raw, c.msgtype).data)
                for c, t, raw in reader.messages(connections=chosen)}


@pytest.mark.parametrize("fmt", FORMATS)
def test_pixels_are_the_logged_jpegs(logs: dict[str, Path], fmt: str) -> None:
    images, cameras = read_images(logs[fmt], fmt)
    expected = _reference(logs[fmt], fmt)
    assert len(images) == len(expected) > 50
    assert [i.log_time_ns for i in images] == sorted(expected)
    for image in images[:: len(images) // 10]:
        assert (image.topic, image.frame_id, image.msgtype) == (IMAGE_TOPIC, OPTICAL, COMPRESSED)
        assert image.stamp_ns == image.log_time_ns  # the simulator logs at the header stamp
        np.testing.assert_array_equal(image.rgb(), expected[image.log_time_ns])
    assert set(cameras) == {OPTICAL}


@pytest.mark.parametrize("fmt", FORMATS)
def test_intrinsics_are_the_simulated_camera(logs: dict[str, Path], fmt: str) -> None:
    _, cameras = read_images(logs[fmt], fmt, wanted={})
    info = cameras[OPTICAL]
    model = CameraModel()
    # The simulator's camera is a pinhole of the given fields of view; ROS puts the centre of
    # pixel (0, 0) at (0, 0), so the optical axis meets the image at (W/2 - 0.5, H/2 - 0.5).
    fx = (model.width / 2) / np.tan(model.h_fov / 2)
    fy = (model.height / 2) / np.tan(model.v_fov / 2)
    expected = np.array([[fx, 0, model.width / 2 - 0.5], [0, fy, model.height / 2 - 0.5],
                         [0, 0, 1]])
    np.testing.assert_allclose(info.k, expected, rtol=1e-12)
    assert (info.width, info.height, info.frame_id) == (model.width, model.height, OPTICAL)
    assert info.distortion_model == "plumb_bob" and not np.any(info.d)


def test_a_source_cut_short_yields_the_images_before_the_cut(logs: dict[str, Path],
                                                             tmp_path: Path) -> None:
    every, _ = read_images(logs["mcap"], "mcap")
    cut = tmp_path / "cut.mcap"
    data = logs["mcap"].read_bytes()
    cut.write_bytes(data[: len(data) // 2])  # a copy that stopped half-way
    stream = ImageStream(cut, "mcap")
    got = list(stream)
    assert stream.damage and 0 < len(got) < len(every)
    assert [i.log_time_ns for i in got] == [i.log_time_ns for i in every[:len(got)]]
    assert np.array_equal(got[-1].rgb(), every[len(got) - 1].rgb())
    assert ImageStream(logs["mcap"], "mcap").damage == ""


def test_only_the_wanted_images_are_read(logs: dict[str, Path]) -> None:
    every, _ = read_images(logs["mcap"], "mcap")
    times = {every[3].log_time_ns, every[40].log_time_ns}
    stream = ImageStream(logs["mcap"], "mcap", {IMAGE_TOPIC: times})
    chosen = list(stream)
    assert [i.log_time_ns for i in chosen] == sorted(times)
    assert OPTICAL in stream.cameras
    assert read_images(logs["mcap"], "mcap", {"/other": times})[0] == []


def _raw(encoding: str, pixels: np.ndarray, step_pad: int = 0, big: bool = False) -> object:
    height, width = pixels.shape[:2]
    rows = pixels.astype(">u2" if big else "<u2") if pixels.dtype == np.uint16 else pixels
    data = rows.reshape(height, -1).view(np.uint8)
    data = np.concatenate([data, np.zeros((height, step_pad), np.uint8)], axis=1)
    t = STORE.types
    header = t["std_msgs/msg/Header"](t["builtin_interfaces/msg/Time"](1, 2), "cam")
    return t["sensor_msgs/msg/Image"](header, height, width, encoding, int(big),
                                      data.shape[1], data.ravel())


def test_raw_encodings() -> None:
    rng = np.random.default_rng(0)
    rgb = rng.integers(0, 256, (5, 7, 3), dtype=np.uint8)
    gray = rng.integers(0, 256, (5, 7), dtype=np.uint8)
    deep = rng.integers(0, 65536, (5, 7), dtype=np.uint16)

    def decoded(message: object) -> np.ndarray:
        return decode_rgb(RAW, message, "/camera at 0")

    np.testing.assert_array_equal(decoded(_raw("rgb8", rgb)), rgb)
    np.testing.assert_array_equal(decoded(_raw("rgb8", rgb, step_pad=3)), rgb)  # padded rows
    np.testing.assert_array_equal(decoded(_raw("bgr8", np.ascontiguousarray(rgb[..., ::-1]))),
                                  rgb)
    np.testing.assert_array_equal(decoded(_raw("mono8", gray)), np.repeat(gray[..., None], 3, 2))
    high = (deep >> 8).astype(np.uint8)  # 16 bits shown as their high byte
    for big in (False, True):
        np.testing.assert_array_equal(decoded(_raw("mono16", deep, big=big)),
                                      np.repeat(high[..., None], 3, 2))
    with pytest.raises(ImageDecodeError, match="'32FC1' is not read"):
        decoded(_raw("32FC1", rgb))
    short = _raw("rgb8", rgb)
    short.data = short.data[:-1]  # type: ignore[attr-defined]
    with pytest.raises(ImageDecodeError, match="do not hold a 7x5 rgb8 image"):
        decoded(short)


def test_a_corrupt_jpeg_is_an_image_decode_error(logs: dict[str, Path]) -> None:
    (first, *_), _ = read_images(logs["mcap"], "mcap")
    good = bytes(first.message.data)  # type: ignore[attr-defined]
    t = STORE.types
    broken = t["sensor_msgs/msg/CompressedImage"](
        first.message.header, "jpeg", np.frombuffer(good[: len(good) // 8], np.uint8).copy())
    image = LoggedImage(IMAGE_TOPIC, 5, 5, OPTICAL, COMPRESSED, broken)
    with pytest.raises(ImageDecodeError, match=f"{IMAGE_TOPIC} at 5: the jpeg image cannot"):
        image.rgb()
    empty = t["sensor_msgs/msg/CompressedImage"](first.message.header, "jpeg",
                                                 np.zeros(0, np.uint8))
    with pytest.raises(ImageDecodeError):
        decode_rgb(COMPRESSED, empty, "here")
