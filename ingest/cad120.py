"""One CAD-120 video (the Cornell activities dataset) into the same bronze tables as logs.

A video (:mod:`ingest.cad120_layout`) gives:

- ``skeleton_joints``: one person, uuid = the video id, in the camera's optical frame
  ``cad120/<id>/camera_optical`` (x right, y down, z depth, metres: OpenNI's ``(x, -y, z)``
  / 1000), the dataset's joint order mapped to :data:`warehouse.tables.JOINT_NAMES` by name;
- ``tf``: the video's global transform as one static row ``map`` -> that frame, so that the
  transform stage places CAD-120 skeletons (and object tracks) in the map as it places any
  logged camera. ``M`` acts on the frame (x right, y depth, z up) in millimetres, which is
  the optical frame turned by ``S`` (``(x, y, z) -> (x, z, -y)``): the row holds the rotation
  ``R S`` and the translation ``t / 1000``. A matrix that is not rigid cannot be a tf row:
  the video then has no map frame, and says so (``partial``);
- ``object_tracks``: per object and frame, the box used (the last valid one where a frame's box
  is empty or out of range) and the 3D position (:mod:`ingest.cad120_depth`), in the same
  optical frame; the object id is the object's type from ``activityLabel.txt`` (as the paper
  names dynamic objects), with ``_<k>`` added where a video has two objects of a type;
- ``annotations``: the high-level activity (the folder's name) over the whole video, the
  clip the experiments learn; ``subactivities``: the segments of ``labeling.txt``.

Frames count from 1 in the files and from 0 in the tables; times come from the video id and
the frame rate (:func:`ingest.cad120_parse.video_start_ns`). A malformed skeleton or object
line is skipped, named with its file and line in ``raw_files.error`` (the first three problems)
and in ``dead_letters`` (every one); a missing ``END`` marks the video ``partial`` with its rows
kept.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import pyarrow as pa
from scipy.spatial.transform import Rotation

from ingest import cad120_depth as depth_model
from ingest import cad120_layout as layout
from ingest.cad120_parse import (
    CAD_JOINTS,
    VideoLabel,
    frame_times_ns,
    parse_activity_label,
    parse_objects,
    parse_segments,
    parse_skeleton,
    parse_transform,
    rigid_parts,
    video_start_ns,
)
from ingest.errors import Cad120FormatError
from ingest.results import IngestOptions, SourceResult, TopicCount, finish, local_dates
from warehouse.tables import JOINT_NAMES, TABLES

SKELETON_TOPIC, SKELETON_TYPE = "cad120/skeleton", "cad120/skeleton_txt"
OBJECTS_TOPIC, OBJECTS_TYPE = "cad120/objects", "cad120/object_txt"
TRANSFORM_TOPIC = "cad120/global_transform"
MAP_FRAME = "map"
# Optical (x right, y down, z depth) to the dataset's (x right, y depth, z up).
OPTICAL_TO_DATASET = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
_CAD_INDEX = np.array([CAD_JOINTS.index(name) for name in JOINT_NAMES])


def camera_frame(video: str) -> str:
    return f"cad120/{video}/camera_optical"


@dataclass
class _Report:
    """What went wrong reading a video: ``problems`` for ``raw_files.error``, and a
    ``dead_letters`` row for each skeleton or object line skipped, dated at the video's start
    (a line that does not parse has no trustworthy frame)."""

    file_id: str
    start_ns: int
    problems: list[str] = field(default_factory=list)
    letters: list[dict] = field(default_factory=list)

    def bad_lines(self, topic: str, msgtype: str, errors: list[Cad120FormatError]) -> None:
        for err in errors:
            self.problems.append(str(err))
            if err.line is not None:
                self.letters.append({"file_id": self.file_id, "topic": topic,
                                     "log_time_ns": self.start_ns, "msgtype": msgtype,
                                     "error": str(err)})

    def error(self) -> str:
        more = len(self.problems) - 3
        return "; ".join(self.problems[:3]) + (f" (+{more} more)" if more > 0 else "")


def _text(path: Path) -> str:
    try:
        return path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as err:
        raise Cad120FormatError(path.name, f"not text (byte {err.start} is not UTF-8)") from None


def read_cad120(result: SourceResult, options: IngestOptions) -> SourceResult:
    """Read one CAD-120 video (``result.source.path`` is its skeleton file) into ``result``'s
    tables. Never raises for bad content: the status and error say."""
    skeleton_path = result.source.path
    video = layout.video_id(skeleton_path)
    result.format = result.profile = "cad120"
    start_ns = video_start_ns(video)
    report = _Report(result.file_id, start_ns)
    try:
        skeleton = parse_skeleton(_text(skeleton_path), skeleton_path.name)
    except (Cad120FormatError, OSError) as err:
        result.status, result.error = "failed", str(err)
        return finish(result, {}, [], options)
    report.bad_lines(SKELETON_TOPIC, SKELETON_TYPE, skeleton.problems)
    skeleton_count = TopicCount(SKELETON_TOPIC, SKELETON_TYPE, "skeleton",
                                len(skeleton.frame), skeleton.bad_lines)
    result.topics = {SKELETON_TOPIC: skeleton_count}
    if not len(skeleton.frame):
        result.status = "failed"
        result.error = report.error() or f"{skeleton_path.name}: no skeleton frames"
        return finish(result, {}, report.letters, options)
    order = np.argsort(skeleton.frame, kind="stable")
    frames = skeleton.frame[order]
    times = frame_times_ns(start_ns, frames)
    result.first_time_ns, result.last_time_ns = int(times[0]), int(times[-1])
    rows: dict[str, list] = {"_skeleton_joints_tables": [_skeleton_table(
        result.file_id, video, times, skeleton.xyz[order], skeleton.confidence[order])]}

    tf_row = _transform_row(result, skeleton_path, video, int(times[0]), report.problems)
    if tf_row is not None:
        rows["tf"] = [tf_row]
        result.topics[TRANSFORM_TOPIC] = TopicCount(TRANSFORM_TOPIC, "cad120/global_transform_txt",
                                                    "tf", 1)
    label = _label(skeleton_path, video, report.problems)
    tracks, object_count = _object_tracks(skeleton_path, video, label, report)
    if tracks is not None:
        rows["_object_tracks_fast"] = [tracks]
        result.topics[OBJECTS_TOPIC] = object_count
    dated = _annotations(result, skeleton_path, video, frames, times, report.problems,
                         options)
    if report.problems:
        result.status, result.error = "partial", report.error()
    return finish(result, rows, report.letters, options, dated)


def _skeleton_table(file_id: str, video: str, times: np.ndarray, xyz_mm: np.ndarray,
                    confidence: np.ndarray) -> pa.Table:
    """``skeleton_joints`` rows of the frames at ``times`` (n,), from positions (n, 15, 3) in
    millimetres (OpenNI frame, dataset order) and confidences (n, 15)."""
    n = len(times)
    ours = xyz_mm[:, _CAD_INDEX] / 1000.0  # JOINT_NAMES order, metres
    optical = np.stack([ours[..., 0], -ours[..., 1], ours[..., 2]], axis=-1).reshape(-1, 3)
    stamps = np.repeat(times, len(JOINT_NAMES))
    rows = len(stamps)
    return pa.table({
        "file_id": pa.array([file_id] * rows, pa.string()),
        "topic": pa.array([SKELETON_TOPIC] * rows, pa.string()),
        "log_time_ns": stamps, "stamp_ns": stamps,
        "uuid": pa.array([video] * rows, pa.string()),
        "user_id": pa.array(np.zeros(rows, np.int32)),
        "frame_id": pa.array([camera_frame(video)] * rows, pa.string()),
        "joint": pa.array(list(JOINT_NAMES) * n, pa.string()),
        "x": optical[:, 0], "y": optical[:, 1], "z": optical[:, 2],
        "confidence": pa.array(confidence[:, _CAD_INDEX].ravel().astype(np.float32)),
    }, schema=TABLES["skeleton_joints"].schema)


def _transform_row(result: SourceResult, skeleton: Path, video: str, stamp_ns: int,
                   problems: list[str]) -> dict | None:
    """The static tf row ``map`` -> the video's optical frame, or None (with the reason in
    ``problems``) when the global transform is missing, malformed or not rigid."""
    path = layout.transform_file(skeleton)
    try:
        rotation, translation_mm = rigid_parts(parse_transform(_text(path), path.name),
                                               path.name)
    except FileNotFoundError:
        problems.append(f"{path.name}: missing; the video has no map frame")
        return None
    except (Cad120FormatError, OSError) as err:
        problems.append(f"{err}; the video has no map frame")
        return None
    qx, qy, qz, qw = Rotation.from_matrix(rotation @ OPTICAL_TO_DATASET).as_quat()
    tx, ty, tz = translation_mm / 1000.0
    return {"file_id": result.file_id, "topic": TRANSFORM_TOPIC, "log_time_ns": stamp_ns,
            "stamp_ns": stamp_ns, "parent": MAP_FRAME, "child": camera_frame(video),
            "tx": tx, "ty": ty, "tz": tz, "qx": qx, "qy": qy, "qz": qz, "qw": qw,
            "is_static": True}


def _label(skeleton: Path, video: str, problems: list[str]) -> VideoLabel | None:
    path = skeleton.parent / layout.LABELS_FILE
    try:
        return parse_activity_label(_text(path), path.name, video)
    except (Cad120FormatError, OSError) as err:
        problems.append(f"{err}; object types unknown")
        return None


def _object_names(numbers: list[int], label: VideoLabel | None) -> dict[int, tuple[str, str]]:
    """(object_id, object_type) by object number: the type, ``_<k>`` added where repeated."""
    types = {k: (label.objects.get(k, "unknown") if label else "unknown") for k in numbers}
    repeated = {t for t in types.values() if list(types.values()).count(t) > 1}
    return {k: (f"{t}_{k}" if t in repeated else t, t) for k, t in types.items()}


def _object_tracks(skeleton: Path, video: str, label: VideoLabel | None, report: _Report
                   ) -> tuple[pa.Table | None, TopicCount]:
    """The ``object_tracks`` rows of a video's object files (None when it has none)."""
    count = TopicCount(OBJECTS_TOPIC, OBJECTS_TYPE, "object_track")
    files = layout.object_files(skeleton)
    if not files:
        return None, count
    names = _object_names(list(files), label)
    parsed = {}
    for k, path in files.items():
        try:
            parsed[k] = parse_objects(_text(path), path.name)
        except (Cad120FormatError, OSError) as err:
            report.problems.append(str(err))
            continue
        report.bad_lines(OBJECTS_TOPIC, OBJECTS_TYPE, parsed[k].problems)
        count.dead_letters += len(parsed[k].problems)
    if not parsed:
        return None, count
    numbers = np.concatenate([np.full(len(o.frame), k) for k, o in parsed.items()])
    frames = np.concatenate([o.frame for o in parsed.values()])
    own = np.concatenate([depth_model.boxes_in_image(o.box) for o in parsed.values()])
    # The box each line uses: its own, else its track's last valid one (a row of -1: none).
    used = [depth_model.last_valid(o.box) for o in parsed.values()]
    boxes = np.concatenate([np.where(u[:, None] >= 0, o.box[u], -1) for u, o in
                            zip(used, parsed.values(), strict=True)]).reshape(-1, 4)
    xyz, n_points = _positions(frames, boxes, layout.depth_images(skeleton), skeleton,
                               report.problems)
    order = np.lexsort((numbers, frames))
    times = frame_times_ns(report.start_ns, frames[order])
    n = len(order)
    count.messages = n
    has_box = boxes[order, 0] >= 0
    located = np.isfinite(xyz[order, 0])
    object_id, object_type = (np.array([names[k][i] for k in numbers[order].tolist()],
                                       object) for i in (0, 1))
    table = pa.table({
        "file_id": pa.array([report.file_id] * n, pa.string()),
        "topic": pa.array([OBJECTS_TOPIC] * n, pa.string()),
        "log_time_ns": times, "stamp_ns": times,
        "uuid": pa.array([video] * n, pa.string()),
        "frame": (frames[order] - 1).astype(np.int32),
        "frame_id": pa.array([camera_frame(video)] * n, pa.string()),
        "object_id": pa.array(object_id, pa.string()),
        "object_type": pa.array(object_type, pa.string()),
        "object_number": numbers[order].astype(np.int32),
        **{name: pa.array(boxes[order, i].astype(np.int32), mask=~has_box)
           for i, name in enumerate(("u1", "v1", "u2", "v2"))},
        "box_reused": ~own[order],
        **{name: pa.array(xyz[order, i], pa.float64(), mask=~located)
           for i, name in enumerate("xyz")},
        "n_points": n_points[order],
    }, schema=TABLES["object_tracks"].schema)
    return table, count


def _positions(frames: np.ndarray, boxes: np.ndarray, images: dict[int, Path], skeleton: Path,
               problems: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """Positions (n, 3) (optical frame, metres, NaN where unknown) and pixels used (n,) of the
    boxes (n, 4) (a row of -1: no box) at frame numbers (n,); each depth image read once."""
    xyz = np.full((len(frames), 3), np.nan)
    n_points = np.zeros(len(frames), np.int32)
    if not images:
        folder = layout.image_folder(skeleton)
        where = f"{folder.parent.parent.name}/{folder.parent.name}/{folder.name}" \
            if folder is not None else "a <subject>_rgbd_images folder"
        problems.append(f"no depth images in {where}: object positions unknown")
        return xyz, n_points
    missing: list[int] = []
    wanted = np.flatnonzero(boxes[:, 0] >= 0)
    for frame in np.unique(frames[wanted]).tolist():
        image = _read_depth(images.get(frame), frame, problems, missing)
        if image is None:
            continue
        for row in wanted[frames[wanted] == frame]:
            position, used = depth_model.box_position(image, boxes[row])
            if position is not None:
                xyz[row], n_points[row] = position, used
    if missing:
        problems.append(f"Depth_<f>.png missing for {len(missing)} frame(s) with a box "
                        f"(first f = {missing[0]}): their object positions are unknown")
    return xyz, n_points


def _read_depth(path: Path | None, frame: int, problems: list[str], missing: list[int]
                ) -> np.ndarray | None:
    """A frame's depth image, 8- or 16-bit (:func:`ingest.cad120_depth.depth_mm`), or None."""
    if path is None:
        missing.append(frame)
        return None
    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if image is not None and image.ndim == 3:
        image = image[:, :, 0]  # a grey image saved with three equal channels
    if image is None or image.shape != (depth_model.HEIGHT, depth_model.WIDTH) \
            or image.dtype not in (np.uint8, np.uint16):
        problems.append(f"{path.name}: not a {depth_model.WIDTH}x{depth_model.HEIGHT} 8- or "
                        "16-bit image")
        return None
    return image


def _annotations(result: SourceResult, skeleton: Path, video: str, frames: np.ndarray,
                 times: np.ndarray, problems: list[str], options: IngestOptions
                 ) -> dict[str, pa.Table]:
    """The activity over the whole video (``annotations``) and its sub-activity segments
    (``subactivities``), each with its ``date``."""
    activity = skeleton.parent.name
    first, last = int(frames[0]), int(frames[-1])
    whole = pa.Table.from_pylist([{
        "annotation_id": f"{result.file_id}-activity", "file_id": result.file_id,
        "uuid": video, "label": activity, "start_frame": first - 1, "end_frame": last - 1,
        "start_ns": int(times[0]), "end_ns": int(times[-1])}],
        schema=TABLES["annotations"].schema)
    dated = {"annotations": whole.append_column("date", local_dates(times[:1],
                                                                    options.time_zone))}
    path = skeleton.parent / layout.SEGMENTS_FILE
    try:
        segments, bad = parse_segments(_text(path), path.name, video)
    except FileNotFoundError:
        return dated  # a video without sub-activity labels
    except (Cad120FormatError, OSError) as err:
        problems.append(str(err))
        return dated
    problems += [str(p) for p in bad]
    if not segments:
        return dated
    start_ns = video_start_ns(video)
    rows = []
    for n, segment in enumerate(segments, start=1):
        # A segment's times are those of its frame numbers, whether or not the skeleton
        # file has those frames.
        span = frame_times_ns(start_ns, np.array([segment.start_frame, segment.end_frame]))
        rows.append({"annotation_id": f"{result.file_id}-{n}", "file_id": result.file_id,
                     "uuid": video, "activity": activity, "label": segment.label,
                     "affordances": list(segment.affordances),
                     "start_frame": segment.start_frame - 1, "end_frame": segment.end_frame - 1,
                     "start_ns": int(span[0]), "end_ns": int(span[1])})
    table = pa.Table.from_pylist(rows, schema=TABLES["subactivities"].schema)
    when = np.array([r["start_ns"] for r in rows], np.int64)
    dated["subactivities"] = table.append_column("date", local_dates(when, options.time_zone))
    return dated
