"""One document's poses to its QSR intervals: calculi, filter and episodes together (DESIGN §8).

This is the composition the pipeline runs per document, kept here so that it stays a pure
function of arrays:

* camera rows: TPCC of each referent joint against the plane spanned by the origin and relatum
  joints (``head-torso``), in the camera's (x, y);
* map rows: for each subject joint and key object, QDC and (when on) QTC, each filtered on its
  own as QSRlib filters each calculus, then joined per frame (``near|-,0``); frames in the
  "ignore" QDC region are dropped. A key object is a fixed point or, for a moving object (the
  dynamic objects of CAD-120), a track over the document's frames: QDC then takes each frame's
  distance and QTC's second symbol is the object's own motion relative to the joint.

Each sequence is smoothed by the mode filter, then cut into intervals (see
:mod:`transforms.intervals`); everything runs on integer relation codes, and strings are looked
up only for the intervals. Frame numbers are positions in the document's frame arrays; a map
interval never starts at frame 0, where QTC has no value. With QDC on and QTC off, map values
are the QDC labels alone and frame 0 counts.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from transforms._tracks import MISSING_CODE
from transforms.codewords import DocumentCodewords, GraphPathParams, document_codewords
from transforms.errors import LengthMismatchError, MissingTrackError, ShapeError
from transforms.intervals import combine_map_codes, episodes, filter_rows
from transforms.params import QSRParams
from transforms.qsr import TPCC_RELATIONS, qdc_codes, tpcc_codes
from transforms.qtc import QTC_RELATIONS, qtc_codes
from warehouse.tables import JOINT_NAMES

__all__ = [
    "CAMERA",
    "MAP",
    "IntervalTable",
    "camera_intervals",
    "document_objects",
    "encode_document",
    "encode_intervals",
    "joint_tracks",
    "map_intervals",
]

CAMERA = "camera"
"""The ``graph`` value of the TPCC rows."""
MAP = "map"
"""The ``graph`` value of the QDC/QTC rows."""


@dataclass(frozen=True)
class IntervalTable:
    """The intervals of one document, as the columns of the ``qsr_intervals`` table.

    Attributes
    ----------
    graph, subject, obj, value : ndarray of str, shape (N,)
        Row and relation of each interval (``obj`` is the table's ``object`` column).
    start, end : ndarray of int64, shape (N,)
        First and last frame, inclusive, as positions in the document's frames.

    Intervals are ordered by row (camera rows first, in parameter order), then by start; an
    interval's position is its ``interval_id``.
    """

    graph: NDArray[np.str_]
    subject: NDArray[np.str_]
    obj: NDArray[np.str_]
    value: NDArray[np.str_]
    start: NDArray[np.int64]
    end: NDArray[np.int64]

    def __len__(self) -> int:
        return len(self.start)


def _rows_to_table(
    graph: str, rows: list[tuple[str, str]], codes: NDArray[np.int64], vocabulary: ArrayLike
) -> IntervalTable:
    """Intervals of a code matrix of shape (R, T) whose rows are (subject, object) pairs."""
    found = episodes(codes) if rows else episodes(np.zeros((0, 0), dtype=np.int64))
    subjects = np.array([s for s, _ in rows], dtype=str)
    objects = np.array([o for _, o in rows], dtype=str)
    return IntervalTable(
        graph=np.full(len(found), graph, dtype=f"<U{len(graph)}"),
        subject=subjects[found.row],
        obj=objects[found.row],
        value=np.asarray(vocabulary, dtype=str)[found.value],
        start=found.start,
        end=found.end,
    )


def _concat(tables: list[IntervalTable]) -> IntervalTable:
    return IntervalTable(
        *(
            np.concatenate([getattr(t, name) for t in tables])
            for name in ("graph", "subject", "obj", "value", "start", "end")
        )
    )


def _tracks(tracks: Mapping[str, ArrayLike], joints: list[str], frame: str) -> dict[str, NDArray]:
    """The tracks of ``joints`` as float arrays of shape (T, D), D >= 2; refuse what is missing."""
    out = {}
    for joint in joints:
        if joint not in tracks:
            raise MissingTrackError(joint, frame)
        track = np.asarray(tracks[joint], dtype=np.float64)
        if track.ndim != 2 or track.shape[1] not in (2, 3):
            raise ShapeError(f"{frame} track of {joint!r}", track.shape, "(T, 2) or (T, 3)")
        out[joint] = track
    return out


def _xyz(points: NDArray[np.float64]) -> NDArray[np.float64]:
    """Points of shape (..., 2) or (..., 3) as (..., 3), z NaN (unknown) where not given."""
    if points.shape[-1] == 3:
        return points
    return np.concatenate([points, np.full((*points.shape[:-1], 1), np.nan)], axis=-1)


def _object_track(name: str, point: ArrayLike, n_frames: int) -> NDArray[np.float64]:
    """A key object's position per frame, shape (n_frames, 3), z NaN if only (x, y) is known.

    A fixed point (3,) or (2,) is the same point at every frame; a track (n_frames, 3) or
    (n_frames, 2) is one position per frame of the document, NaN where it is unknown.
    """
    array = np.asarray(point, dtype=np.float64)
    if array.shape in ((2,), (3,)):
        return np.broadcast_to(_xyz(array), (n_frames, 3))
    if array.ndim != 2 or array.shape[1] not in (2, 3) or len(array) != n_frames:
        raise ShapeError(f"key object {name!r}", array.shape,
                         f"(3,), (2,), ({n_frames}, 3) or ({n_frames}, 2)")
    return _xyz(array)


def document_objects(objects: Mapping[str, ArrayLike], index: NDArray[np.int64]
                     ) -> dict[str, NDArray[np.float64]]:
    """The key objects of a document cut from an observation's frames ``index``: a track
    (T, 3) keeps the rows of ``index``, a fixed point (3,) stays as it is."""
    out = {}
    for name, point in objects.items():
        array = np.asarray(point, dtype=np.float64)
        out[name] = array[index] if array.ndim == 2 else array
    return out


def camera_intervals(camera: Mapping[str, ArrayLike], params: QSRParams) -> IntervalTable:
    """TPCC intervals of each referent joint (camera graph); empty if TPCC is off."""
    referents = list(params.tpcc_referents) if "tpcc" in params.calculi else []
    if not referents:
        return _rows_to_table(CAMERA, [], np.zeros((0, 0), dtype=np.int64), TPCC_RELATIONS)
    tracks = _tracks(camera, [params.tpcc_origin, params.tpcc_relatum, *referents], CAMERA)
    plane = f"{params.tpcc_origin}-{params.tpcc_relatum}"
    origin = tracks[params.tpcc_origin][:, :2]
    relatum = tracks[params.tpcc_relatum][:, :2]
    codes = np.stack([tpcc_codes(origin, relatum, tracks[j][:, :2]) for j in referents])
    codes = filter_rows(codes, params.filter_window)
    return _rows_to_table(CAMERA, [(j, plane) for j in referents], codes, TPCC_RELATIONS)


def map_intervals(
    map_tracks: Mapping[str, ArrayLike], objects: Mapping[str, ArrayLike], params: QSRParams
) -> IntervalTable:
    """QDC(+QTC) intervals of each subject joint and key object (map graph); empty if QDC is off.

    ``objects`` maps a key object's name to its position, metres: a fixed point, shape (3,)
    or (2,), or a moving object's track, shape (T, 3) or (T, 2) over the same frames as the
    joints, NaN where unknown (no relation at those frames, as for a missing joint). A track
    that stands still encodes exactly as the fixed point.
    """
    subjects = list(params.qdc_subjects) if "qdc" in params.calculi else []
    tracks = _tracks(map_tracks, subjects, MAP)
    rows = [(s, name) for s in subjects for name in objects]
    frame_counts = {len(t) for t in tracks.values()}
    if len(frame_counts) > 1:
        raise LengthMismatchError("map tracks", {j: len(t) for j, t in tracks.items()})
    n_frames = frame_counts.pop() if frame_counts else 0
    no_rows = np.zeros((0, 0), dtype=np.int64)
    if not rows or n_frames == 0 or (params.qtc and n_frames == 1):  # QTC needs one step
        return _rows_to_table(MAP, [], no_rows, [])

    # All rows in one call: the R tracks end to end, each against its object, as R*T "frames".
    subject_points = np.concatenate([_xyz(tracks[s]) for s, _ in rows])
    points = {name: _object_track(name, point, n_frames) for name, point in objects.items()}
    object_points = np.concatenate([points[o] for _, o in rows])
    distance = qdc_codes(subject_points, object_points, params.qdc_boundaries, params.qdc_labels)
    distance = filter_rows(distance.reshape(len(rows), n_frames), params.filter_window)
    if params.qtc is None:
        ignore = params.qdc_labels.index(params.ignore_label)
        codes = np.where(distance == ignore, MISSING_CODE, distance)
        return _rows_to_table(MAP, rows, codes, params.qdc_labels)

    steps = qtc_codes(
        subject_points, object_points, params.qtc, params.qtc_quantisation,
        params.qtc_distance_threshold,
    )  # fmt: skip
    # Step i goes from "frame" i to i+1; the steps from one row's last frame to the next row's
    # first are not motion, and the reshape below leaves them out.
    motion = np.append(steps, MISSING_CODE).reshape(len(rows), n_frames)[:, :-1]
    motion = filter_rows(motion, params.filter_window)
    codes, vocabulary = combine_map_codes(
        distance, params.qdc_labels, motion, QTC_RELATIONS[params.qtc], params.ignore_label
    )
    return _rows_to_table(MAP, rows, codes, vocabulary)


def encode_intervals(
    camera: Mapping[str, ArrayLike],
    map_tracks: Mapping[str, ArrayLike],
    objects: Mapping[str, ArrayLike],
    params: QSRParams | None = None,
) -> IntervalTable:
    """All QSR intervals of one document, camera rows then map rows.

    Parameters
    ----------
    camera : mapping of str to array_like of shape (T, 2) or (T, 3)
        Camera-frame position of each joint per frame, metres, NaN where not tracked. Only the
        TPCC joints are needed.
    map_tracks : mapping of str to array_like of shape (T, 3)
        Map-frame position of each joint per frame, metres, NaN where not tracked. Only the QDC
        subjects are needed.
    objects : mapping of str to array_like of shape (3,) or (T, 3)
        Map-frame position of each key object, metres, in the order their rows should take:
        fixed, or per frame for a moving object (NaN where unknown).
    params : QSRParams, optional
        The paper's defaults if omitted.

    Returns
    -------
    IntervalTable
    """
    params = QSRParams() if params is None else params
    return _concat([camera_intervals(camera, params), map_intervals(map_tracks, objects, params)])


def joint_tracks(points: NDArray[np.float64]) -> dict[str, NDArray[np.float64]]:
    """Per-joint tracks ``{name: (T, 3)}`` of an array (T, 15, 3) in the order of JOINT_NAMES."""
    return {name: points[:, k, :] for k, name in enumerate(JOINT_NAMES)}


def encode_document(
    camera: NDArray[np.float64],
    map_xyz: NDArray[np.float64],
    objects: Mapping[str, ArrayLike],
    qsr: QSRParams,
    paths: GraphPathParams,
) -> tuple[IntervalTable, DocumentCodewords]:
    """A document's intervals and its bag of codewords.

    Parameters
    ----------
    camera, map_xyz : ndarray of shape (T, 15, 3)
        The document's joints in the camera's optical frame and in the map, metres, NaN where
        missing; joint order of :data:`warehouse.tables.JOINT_NAMES`.
    objects : mapping of str to array_like of shape (3,) or (T, 3)
        Key objects in the map, metres: a fixed point, or a moving object's track over the
        document's frames, NaN where unknown.
    qsr, paths : the encoder's parameters.
    """
    intervals = encode_intervals(joint_tracks(camera), joint_tracks(map_xyz), objects, qsr)
    codewords = document_codewords(intervals.graph, intervals.subject, intervals.obj,
                                   intervals.value, intervals.start, intervals.end, paths)
    return intervals, codewords
