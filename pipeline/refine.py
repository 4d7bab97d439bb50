"""The refine stage of one date: the tracker's joints moved to a 2D pose model's pixels (§3.2).

The depth tracker's joints go wrong where people touch things (a hand snapped onto the object)
or turn their back (left and right swapped). ``awh refine --date D`` crops each tracked person
from the RGB frame logged with the skeleton, runs a 2D pose model on the crop, and writes
``refined_joints``: every ``skeleton_joints`` row of D, its joint moved to the model's pixel at
the tracker's depth of the same body joint where the model is sure of it (:mod:`pose.merge`
says which joints keep the tracker's position, and why, and whose depth a joint takes when the
tracker mirrored the person). ``refine.use`` makes the transform read these joints.

Images come from the sources themselves (bronze ``images`` holds references only), read as a
stream and decoded a batch at a time, so a day of 20,000 frames is never held decoded. A
skeleton message's image is the one of the same source whose header stamp is nearest its own,
within ``refine.image_tolerance_s``.

The tracker's joints are projected with the intrinsics of the image's camera, and the model's
pixels back-projected with them. Where the skeletons are in the image's own optical frame (the
simulator's camera, OpenNI with depth registration on), a refined joint's z is exactly a
tracker's z. Where they are in another frame (a depth camera beside the RGB one), the source's tf
(static and dynamic, as the transform stage reads it) takes them into the image's frame at
each message's stamp, the joint keeps its depth there, and comes back; where tf has no path
between the two frames they are taken as registered, and a warning says so.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import functools
import hashlib
import logging
import os
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from pipeline.config import Config
from pipeline.day_inputs import day_buffers
from pipeline.errors import PipelineError
from pipeline.progress import StageProgress
from pipeline.refine_people import DayMessages, PeopleBatch, day_messages, refine_batch
from pipeline.workspace import StageRun
from pose.merge import JointChoice, choose_joints, nearest_stamps
from transforms.tf_buffer import TransformBuffer, TransformError
from warehouse.lake import Warehouse
from warehouse.ledger import fingerprint
from warehouse.table_cache import read_all
from warehouse.tables import TABLES

if TYPE_CHECKING:
    from ingest.images import CameraInfo, LoggedImage
    from pose.model_file import PoseModel

log = logging.getLogger(__name__)

DEPTH_ENCODINGS = frozenset({"16uc1", "32fc1", "mono16"})
"""Raw image encodings of depth images: never a pose model's input."""


class NoPoseModelError(PipelineError):
    def __init__(self) -> None:
        super().__init__("no pose model to refine with: pass --model FILE or set refine.model "
                         "in awh.toml")


@dataclass
class RefineSummary:
    """What a refine run did.

    Attributes
    ----------
    messages, with_image : int
        Skeleton messages (one person each) of the date, and those with an image.
    joints, refined, kept_weak, kept_no_image, kept_untracked : int
        Joint rows, and how many took the model's pixel or kept the tracker's, and why.
    crops : int
        Person crops run through the model.
    model_seconds : float
        Time spent decoding, cropping and running the model, seconds.
    """

    date: dt.date
    model: str = ""
    device: str = ""
    messages: int = 0
    with_image: int = 0
    joints: int = 0
    refined: int = 0
    kept_weak: int = 0
    kept_no_image: int = 0
    kept_untracked: int = 0
    crops: int = 0
    model_seconds: float = 0.0
    seconds: float = 0.0
    warnings: list[str] = field(default_factory=list)

    @property
    def crops_per_s(self) -> float:
        return self.crops / self.model_seconds if self.model_seconds > 0 else 0.0


def model_id(path: Path) -> str:
    """First 16 hex digits of the model file's SHA-256: which model refined a row."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()[:16]


def model_path_of(config: Config, model: Path | str | None) -> Path:
    """The model to refine with: ``model``, else ``refine.model``; neither is an error."""
    chosen = model or config.refine.model
    if not chosen:
        raise NoPoseModelError()
    return Path(chosen).expanduser()


def _image_topic(rows: pa.Table, frames: set[str]) -> str | None:
    """The image topic of one source that its skeletons are matched against.

    Depth images are left out; of the others, a topic in the skeletons' own frame first, then
    the one with the most images, then the first by name.
    """
    formats = pc.utf8_lower(rows["format"]).to_pylist()
    topics = rows["topic"].to_pylist()
    frame_ids = rows["frame_id"].to_pylist()
    counts: dict[str, list[int]] = {}
    for topic, fmt, frame in zip(topics, formats, frame_ids, strict=True):
        if fmt in DEPTH_ENCODINGS:
            continue
        entry = counts.setdefault(topic, [0, 0])
        entry[0] += (frame or "").lstrip("/") in frames
        entry[1] += 1
    if not counts:
        return None
    return min(counts, key=lambda t: (-min(counts[t][0], 1), -counts[t][1], t))


def _source_rows(warehouse: Warehouse) -> dict[str, dict]:
    rows = read_all(warehouse, "raw_files", ["file_id", "path", "format"]).to_pylist()
    return {r["file_id"]: r for r in rows}


def run_refine(run: StageRun, config: Config, date: dt.date,
               model_path: Path | str | None = None) -> RefineSummary:
    """Write the ``refined_joints`` partition of ``date``.

    Parameters
    ----------
    run : StageRun
    config : Config
        ``refine`` gives the model's overrides, the thresholds and the batch size.
    date : datetime.date
    model_path : Path, optional
        The pose model file; default ``refine.model``.

    Raises
    ------
    NoPoseModelError
        Neither ``model_path`` nor ``refine.model``.
    pose.errors.ModelFileError
        A model file that cannot be used.
    """
    from pose.model_file import load_model  # onnxruntime and torch load only for this stage

    started = time.monotonic()
    params = config.refine
    path = model_path_of(config, model_path)
    model = load_model(path, device=params.device, joint_set=params.joint_set or None,
                       input_size=tuple(params.input_size) or None,  # type: ignore[arg-type]
                       batch_size=params.batch_size)
    summary = RefineSummary(date, model=model_id(path), device=model.device)
    warehouse = run.warehouse
    joints = warehouse.read_partition("skeleton_joints", date)
    images = warehouse.read_partition("images", date)
    reads = [p for table in ("skeleton_joints", "images", "tf")
             for p in warehouse.partition_files(table, date)]
    # Where it runs and whether the encoder reads it do not change what refine writes.
    settings = {k: v for k, v in dataclasses.asdict(params).items()
                if k not in ("use", "model", "device")}
    run.input_fingerprint = fingerprint(sorted(str(p) for p in reads), summary.model, settings)

    day = day_messages(joints)
    tolerance = round(params.image_tolerance_s * 1e9)
    sources = _source_rows(warehouse)

    @functools.cache
    def transforms() -> tuple[dict[str, str], dict[str, TransformBuffer]]:
        # Read only for a day whose skeletons and images are in different frames.
        spans, buffers = day_buffers(warehouse, config, date, set(day.file_id.tolist()))
        return {f: span.recording for f, span in spans.items()}, buffers
    with StageProgress(f"refine {date}", day.n_messages, "messages") as progress, \
            ThreadPoolExecutor(min(8, os.cpu_count() or 1)) as pool:
        for file_id in sorted(set(day.file_id.tolist())):
            mine = np.flatnonzero(day.file_id == file_id)
            work = _SourceWork(day, model, params.padding, summary, pool, progress,
                               transforms)
            work.run(mine, file_id, images, sources.get(file_id), tolerance)
            progress.advance(len(mine) - work.done, detail=f"{summary.crops:,} crops")

    choice = choose_joints(day.tracked, day.has_image, day.model_xyz, day.score,
                           params.min_score)
    table = refined_table(joints, day, choice, summary.model)
    warehouse.write_partition("refined_joints", date, table)
    run.wrote("refined_joints", table.num_rows)

    rows = day.row_slots()
    summary.messages, summary.joints = day.n_messages, joints.num_rows
    summary.with_image = int((day.image_log_time_ns >= 0).sum())
    summary.refined = int(choice.refined[rows].sum())
    summary.kept_weak = int(choice.weak[rows].sum())
    summary.kept_no_image = int(choice.no_image[rows].sum())
    summary.kept_untracked = joints.num_rows - summary.refined - summary.kept_weak \
        - summary.kept_no_image
    summary.seconds = time.monotonic() - started
    return summary


@dataclass
class _SourceWork:
    """The model run on the people of one source's skeleton messages."""

    day: DayMessages
    model: PoseModel
    padding: float
    summary: RefineSummary
    pool: ThreadPoolExecutor
    progress: StageProgress
    transforms: Callable[[], tuple[dict[str, str], dict[str, TransformBuffer]]]
    """The recording of each source and the transform buffer of each recording."""
    done: int = 0
    """Messages of the source run through the model so far (the progress shown)."""

    def run(self, mine: np.ndarray, file_id: str, images: pa.Table, source: dict | None,
            tolerance_ns: int) -> None:
        """Refine messages ``mine`` (indices into the day's) of source ``file_id``."""
        from ingest.images import ImageStream

        day, summary = self.day, self.summary
        rows = images.filter(pc.equal(images["file_id"], file_id))
        frames = set(day.frame_id[mine].tolist())
        topic = _image_topic(rows, frames)
        if topic is None or source is None:
            return
        rows = rows.filter(pc.equal(rows["topic"], topic)).sort_by("stamp_ns")
        match = nearest_stamps(day.stamp_ns[mine], rows["stamp_ns"].to_numpy(), tolerance_ns)
        matched, which = mine[match >= 0], match[match >= 0]
        if not len(matched):
            return
        path = Path(source["path"])
        if not path.exists():
            _warn(summary, f"{path} ({file_id}) is gone: its {len(matched)} skeleton messages "
                  "keep the tracker's joints")
            return
        image_frames = {(f or "").lstrip("/") for f in rows["frame_id"].to_pylist()}
        if not image_frames <= frames:
            self._frame_transforms(matched, file_id, image_frames)
        people: dict[int, list[int]] = {}
        log_times = rows["log_time_ns"].to_numpy()[which]
        for message, log_time in zip(matched.tolist(), log_times.tolist(), strict=True):
            people.setdefault(log_time, []).append(message)

        stream = ImageStream(path, source["format"], {topic: set(people)})
        batch = PeopleBatch()
        for image in stream:
            batch.add(image, people.pop(image.log_time_ns, []))
            if batch.n_people >= self.model.batch_size:
                self._run(batch.take_ready(stream.cameras))
        self._run(batch.take_ready(stream.cameras))
        if stream.damage:
            _warn(summary, f"{path} ({file_id}) is damaged ({stream.damage}): the images before "
                  f"the damage were used; {sum(map(len, people.values()))} skeleton messages "
                  "keep the tracker's joints")
        if batch.n_people:
            _warn(summary, f"{file_id}: no camera_info for frame(s) {sorted(batch.frames())}: "
                  f"{batch.n_people} skeleton messages keep the tracker's joints")

    def _frame_transforms(self, matched: np.ndarray, file_id: str,
                          image_frames: set[str]) -> None:
        """Where the skeletons are in another frame than the images' camera, the transform
        between the two from the source's tf, at each message's stamp; where tf has none, the
        frames are taken as registered, with a warning."""
        day = self.day
        (image_frame,) = image_frames if len(image_frames) == 1 else (None,)
        recording_of, buffers = self.transforms()
        buffer = buffers.get(recording_of.get(file_id, file_id))
        for frame in sorted(set(day.frame_id[matched].tolist()) - {image_frame}):
            mine = matched[day.frame_id[matched] == frame]
            try:
                if image_frame is None or buffer is None:
                    raise TransformError("no transform buffer")
                rigid = buffer.lookup(image_frame, frame, day.stamp_ns[mine])
            except TransformError as err:
                _warn(self.summary, f"{file_id}: skeletons in {frame!r}, images in "
                      f"{sorted(image_frames)}, and no transform between them ({err}): taken "
                      "as registered")
                continue
            day.to_image[mine, :, :3] = rigid.rotation.as_matrix()
            day.to_image[mine, :, 3] = rigid.translation
            day.framed[mine] = True

    def _run(self, items: list[tuple[LoggedImage, list[int], CameraInfo]]) -> None:
        started = time.monotonic()
        outcome = refine_batch(items, self.day, self.model, self.padding, self.pool)
        self.summary.crops += outcome.crops
        for problem in outcome.problems:
            _warn(self.summary, problem)
        self.summary.model_seconds += time.monotonic() - started
        people = sum(len(messages) for _, messages, _ in items)
        self.done += people
        self.progress.advance(people, detail=f"{self.summary.crops:,} crops")


def _warn(summary: RefineSummary, text: str) -> None:
    log.warning("%s", text)
    summary.warnings.append(text)


def refined_table(joints: pa.Table, day: DayMessages, choice: JointChoice, model: str
                  ) -> pa.Table:
    """The ``refined_joints`` rows: one per ``skeleton_joints`` row, in its order."""
    msg, slot = day.row_message, day.row_joint
    known = slot >= 0
    safe = np.where(known, slot, 0)
    refined = choice.refined[msg, safe] & known

    def kept_or(name: str, axis: int) -> pa.Array:
        values = joints[name].to_numpy(zero_copy_only=False).astype(np.float64)
        tracker_null = joints[name].is_null().to_numpy(zero_copy_only=False)
        # A refined z is the tracker's depth of the same body joint (pose.merge), exactly where
        # skeleton and image share a frame.
        values = np.where(refined, day.model_xyz[msg, safe, axis], values)
        return pa.array(values, pa.float64(), mask=tracker_null & ~refined)

    def model_column(values: np.ndarray, where: np.ndarray, dtype: pa.DataType) -> pa.Array:
        return pa.array(np.where(where, values, 0).astype(dtype.to_pandas_dtype()), dtype,
                        mask=~where)

    ran = day.has_image[msg] & known
    image_time = day.image_log_time_ns[msg]
    return pa.table({
        "file_id": joints["file_id"], "topic": joints["topic"],
        "log_time_ns": joints["log_time_ns"], "stamp_ns": joints["stamp_ns"],
        "uuid": joints["uuid"], "joint": joints["joint"],
        "x": kept_or("x", 0), "y": kept_or("y", 1), "z": kept_or("z", 2),
        "u": model_column(day.model_uv[msg, safe, 0], refined, pa.float64()),
        "v": model_column(day.model_uv[msg, safe, 1], refined, pa.float64()),
        "score": model_column(np.nan_to_num(day.score[msg, safe]), ran, pa.float32()),
        "refined": pa.array(refined, pa.bool_()),
        "image_log_time_ns": model_column(image_time, image_time >= 0, pa.int64()),
        "model": pa.array([model] * joints.num_rows, pa.string()),
    }, schema=TABLES["refined_joints"].schema)
