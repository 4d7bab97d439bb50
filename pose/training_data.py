"""Person crops with known 2D joints, from a simulator output folder, for ``awh pose train``.

The folder is what ``awh simulate --images`` writes:

- ``ground_truth/joints_2d.parquet`` (:mod:`simulate.writers.joints_2d`): per skeleton message
  and joint the true pixel, whether it is seen, the tracker's pixel and its faults;
- ``ground_truth/recordings.csv``: the robot and recording of every log file, by its path
  relative to the folder (daily layout: the recording is the file's stem, or a rosbag2
  folder's name; a deployed recorder's split files share their recording's name);
- the logs themselves (MCAP, ROS 1 bags, rosbag2 folders), anywhere under the folder, with one
  camera image per skeleton message, stamped as the message is.

A message's image is found by (robot, recording, stamp). Without ``recordings.csv`` the robot is
the log's first folder under the output folder and images are matched by (robot, stamp).

Each message is cropped as inference crops it: a box around the *reported* joints
(:func:`pose.crops.person_boxes`), so the crops carry the tracker's errors in framing too. The
crop is stored with a margin (:func:`margin_of`) so that training can jitter the box without
going back to the image.
"""

from __future__ import annotations

import csv
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from ingest.images import read_images
from ingest.msgs.definitions import JOINT_NAMES
from ingest.sources import Source, SourceFormat, discover
from pose.crops import crop_people, crop_to_image_affines, person_boxes
from pose.errors import TrainingDataError
from pose.evaluation import in_image

JOINTS_2D = Path("ground_truth") / "joints_2d.parquet"
RECORDINGS = Path("ground_truth") / "recordings.csv"
#: Log formats that carry camera images.
LOG_FORMATS = frozenset({SourceFormat.MCAP, SourceFormat.ROSBAG1, SourceFormat.ROSBAG2})
#: Share of the box added on each side of a stored crop (covers the jitter of ``train``).
MARGIN = 0.18
#: Fewer samples than this cannot train a model worth exporting.
MIN_SAMPLES = 16

Progress = Callable[[str], None]


@dataclass(frozen=True)
class PoseSamples:
    """Person crops and their joints, one per skeleton message.

    Attributes
    ----------
    crops : ndarray of uint8, shape (n, H + 2 * mh, W + 2 * mw, 3)
        RGB: the inference crop with a margin of (mh, mw) = :attr:`margin` pixels around it.
    to_image : ndarray of float64, shape (n, 2, 3)
        The inference crop's pixels (without the margin) to image pixels.
    true_uv, reported_uv : ndarray of float64, shape (n, 15, 2)
        The true joints and the tracker's, image pixels (NaN: behind the camera, not tracked).
    visible : ndarray of bool, shape (n, 15)
        The true joint's pixel shows its body part.
    inside : ndarray of bool, shape (n, 15)
        The true joint's pixel is finite and inside the image.
    snapped : ndarray of bool, shape (n, 15)
    swapped : ndarray of bool, shape (n,)
    track : ndarray of int64, shape (n,)
        The track (robot, recording, uuid) as a number, for splits that keep a track together.
    input_size : (int, int)
        The model's (H, W), pixels.
    margin : (int, int)
        (mh, mw), pixels.
    """

    crops: np.ndarray
    to_image: np.ndarray
    true_uv: np.ndarray
    reported_uv: np.ndarray
    visible: np.ndarray
    inside: np.ndarray
    snapped: np.ndarray
    swapped: np.ndarray
    track: np.ndarray
    input_size: tuple[int, int]
    margin: tuple[int, int]

    def __len__(self) -> int:
        return len(self.crops)

    def subset(self, index: np.ndarray) -> PoseSamples:
        """The samples at ``index`` (int or bool array)."""
        arrays = {name: getattr(self, name)[index] for name in _ARRAYS}
        return PoseSamples(**arrays, input_size=self.input_size, margin=self.margin)


_ARRAYS = ("crops", "to_image", "true_uv", "reported_uv", "visible", "inside", "snapped",
           "swapped", "track")


def margin_of(input_size: tuple[int, int]) -> tuple[int, int]:
    """The stored margin (rows, columns) of crops of ``input_size``: whole pixels, so that the
    inference crop is the stored one shifted by integers (no resampling)."""
    return tuple(round(MARGIN * s) for s in input_size)  # type: ignore[return-value]


@dataclass(frozen=True)
class _Messages:
    """The skeleton messages of one folder, as arrays (one row per message)."""

    key: list[tuple[str, str, int]]  # (robot, recording, stamp_ns)
    track: list[tuple[str, str, str]]
    true_uv: np.ndarray
    reported_uv: np.ndarray
    visible: np.ndarray
    snapped: np.ndarray
    swapped: np.ndarray
    boxes: np.ndarray


def _read_messages(folder: Path, aspect: float) -> _Messages:
    path = folder / JOINTS_2D
    if not path.is_file():
        raise TrainingDataError(f"{folder}: no {JOINTS_2D} (simulate with `awh simulate "
                                "--images` to get images with known 2D joints)")
    # Columns as numpy arrays: a Python object per cell would cost gigabytes for a week.
    read = pq.read_table(path)
    table = {name: read.column(name).to_numpy(zero_copy_only=False) for name in read.column_names}
    k = len(JOINT_NAMES)
    n = len(table["joint"]) // k
    if n == 0 or len(table["joint"]) != n * k \
            or not (table["joint"].reshape(n, k) == np.array(JOINT_NAMES, object)).all():
        raise TrainingDataError(f"{path}: rows are not 15 joints per message in "
                                f"{', '.join(JOINT_NAMES)} order")

    def joints(*names: str, dtype: type = np.float64) -> np.ndarray:
        cols = [np.asarray(table[c], dtype=dtype).reshape(n, k) for c in names]
        return np.stack(cols, axis=-1) if len(cols) > 1 else cols[0]

    first = slice(0, n * k, k)
    robots, recordings = table["robot"][first].tolist(), table["recording"][first].tolist()
    stamps, uuids = table["stamp_ns"][first].tolist(), table["uuid"][first].tolist()
    reported = joints("reported_u", "reported_v")
    return _Messages(
        key=list(zip(robots, recordings, stamps, strict=True)),
        track=list(zip(robots, recordings, uuids, strict=True)),
        true_uv=joints("u", "v"), reported_uv=reported,
        visible=joints("visible", dtype=bool), snapped=joints("snapped", dtype=bool),
        swapped=np.asarray(table["swapped"][first], dtype=bool),
        boxes=person_boxes(reported, np.isfinite(reported).all(axis=-1), aspect))


def _recording_of_files(folder: Path) -> dict[Path, tuple[str, str]]:
    """Log file (absolute) -> (robot, recording), from ``recordings.csv``."""
    path = folder / RECORDINGS
    if not path.is_file():
        return {}
    with path.open(newline="", encoding="utf-8") as f:
        return {(folder / row["file"]).absolute(): (row["robot"], row["recording"])
                for row in csv.DictReader(f)}


def _source_recording(source: Source, folder: Path,
                      recordings: dict[Path, tuple[str, str]]) -> tuple[str, str | None]:
    for file in [source.path, *source.files()]:
        if file.absolute() in recordings:
            return recordings[file.absolute()]
    # No recordings.csv row: the simulator's logs are <robot>/<date>/<file>.
    return source.path.absolute().relative_to(folder.absolute()).parts[0], None


def load_samples(dirs: list[Path], input_size: tuple[int, int], max_samples: int | None = None,
                 seed: int = 0, progress: Progress | None = None) -> PoseSamples:
    """Crops and joints of every skeleton message with an image in the simulator folders.

    Parameters
    ----------
    dirs : list of Path
        Simulator output folders (the layout in the module's docstring).
    input_size : (int, int)
        The model's (H, W), pixels.
    max_samples : int, optional
        Keep at most this many messages, drawn at random (seeded) before any image is read.
    seed : int
        Seeds that draw.
    progress : callable of str, optional
        Told what is being read.

    Returns
    -------
    PoseSamples
        In folder order, each folder's in its log files' order.

    Raises
    ------
    TrainingDataError
        A folder without ``joints_2d.parquet`` or logs, no image matching the messages, or
        fewer than :data:`MIN_SAMPLES` crops in all.
    """
    height, width = input_size
    messages = [_read_messages(folder, width / height) for folder in dirs]
    usable = [np.flatnonzero(np.isfinite(m.boxes).all(axis=1)) for m in messages]
    offsets = np.cumsum([0] + [len(u) for u in usable])
    total = int(offsets[-1])
    if max_samples is not None and total > max_samples:
        drawn = np.sort(np.random.default_rng(seed).choice(total, max_samples, replace=False))
    else:
        drawn = np.arange(total)
    parts = []
    for i, (folder, m) in enumerate(zip(dirs, messages, strict=True)):
        mine = drawn[(drawn >= offsets[i]) & (drawn < offsets[i + 1])] - offsets[i]
        parts.append(_crop_folder(folder, i, m, usable[i][mine], input_size, progress))
    samples = _concatenate(parts, input_size)
    if len(samples) < MIN_SAMPLES:
        raise TrainingDataError(f"{len(samples)} person crops in {', '.join(map(str, dirs))}: "
                                f"at least {MIN_SAMPLES} are needed (simulate more days or "
                                "people)")
    return samples


def _crop_folder(folder: Path, folder_index: int, m: _Messages, chosen: np.ndarray,
                 input_size: tuple[int, int], progress: Progress | None) -> dict[str, np.ndarray]:
    """Crop the ``chosen`` messages of one folder out of its logs' images."""
    sources = [s for s in discover([folder]) if s.format in LOG_FORMATS]
    if not sources:
        raise TrainingDataError(f"{folder}: no robot logs (MCAP, ROS 1 bag, rosbag2) under it")
    by_key: dict[tuple[str, str | None, int], list[int]] = {}
    for i in chosen.tolist():
        robot, recording, stamp = m.key[i]
        by_key.setdefault((robot, recording, stamp), []).append(i)
        by_key.setdefault((robot, None, stamp), []).append(i)
    recordings = _recording_of_files(folder)
    (mh, mw), (height, width) = margin_of(input_size), input_size
    stored = (height + 2 * mh, width + 2 * mw)
    rows: list[int] = []
    crops: list[np.ndarray] = []
    inside: list[np.ndarray] = []
    done: set[int] = set()
    for n_source, source in enumerate(sources, 1):
        robot, recording = _source_recording(source, folder, recordings)
        if progress is not None:
            progress(f"reading images of {source.path.name} ({n_source}/{len(sources)})")
        images, _ = read_images(source.path, source.format.value)
        for image in images:
            wanted = [i for i in by_key.get((robot, recording, image.stamp_ns), [])
                      if i not in done]
            if not wanted:
                continue
            rgb = image.rgb()
            boxes = m.boxes[wanted].copy()
            boxes[:, 2] *= stored[1] / width
            boxes[:, 3] *= stored[0] / height
            crops.append(crop_people([rgb], np.zeros(len(wanted), int), boxes, stored)[0])
            inside.append(in_image(m.true_uv[wanted], rgb.shape[:2]))
            rows += wanted
            done.update(wanted)
        del images  # a day's compressed frames: free them before the next log
    if len(chosen) and not rows:
        raise TrainingDataError(f"{folder}: no camera image has the stamp of a skeleton message "
                                f"of {JOINTS_2D} (logs simulated without --images?)")
    index = np.asarray(rows, dtype=np.int64)
    tracks = [m.track[i] for i in rows]
    return {
        "crops": np.concatenate(crops) if crops else np.zeros((0, *stored, 3), np.uint8),
        "to_image": crop_to_image_affines(m.boxes[index], input_size),
        "true_uv": m.true_uv[index], "reported_uv": m.reported_uv[index],
        "visible": m.visible[index],
        "inside": np.concatenate(inside) if inside else np.zeros((0, len(JOINT_NAMES)), bool),
        "snapped": m.snapped[index], "swapped": m.swapped[index],
        # crc32, not hash(): the split must not change with the interpreter's hash seed.
        "track": np.array([zlib.crc32("|".join(t).encode()) for t in tracks], dtype=np.int64)
        + folder_index * 2**32,
    }


def _concatenate(parts: list[dict[str, np.ndarray]], input_size: tuple[int, int]) -> PoseSamples:
    arrays = {name: np.concatenate([p[name] for p in parts]) for name in _ARRAYS}
    return PoseSamples(**arrays, input_size=input_size, margin=margin_of(input_size))
