"""The text files of one CAD-120 video, parsed into arrays (pure functions over text).

Conventions followed, from the dataset's readme and the readers published with it and after it
(Cornell's ``readData`` feature code, the C++ ``CAD120Reader`` of the pcml package, Leeds'
QSRlib ``CAD120_Data_Reader``):

- skeleton ``<id>.txt``: ``frame,`` then joints 1-11 as a 3x3 orientation (row order), its
  confidence, a position ``x,y,z`` and its confidence (14 values each), then joints 12-15 as a
  position and its confidence (4 values each): 171 values, a trailing comma, millimetres in
  OpenNI's real-world frame (x right in the image, y up, z depth); the last line is ``END``.
  Joint order: :data:`CAD_JOINTS`.
- object ``<id>_obj<k>.txt``: ``frame,object_id,x1,y1,x2,y2,t1,...,t6,``: a box in the
  640x480 image (column, row of two corners) and a SIFT transform to the previous frame (not
  kept); a box of zeros means "not seen".
- ``activityLabel.txt``: ``id,activity,subject,objId:objType,...,``.
- ``labeling.txt``: ``id,start_frame,end_frame,subactivity,affordance,...`` with 1-based,
  inclusive frames and one affordance per object.
- ``<id>_globalTransform.txt``: 16 numbers, a row-major 4x4 matrix M applied as
  ``M [x y z 1]^T`` to points in millimetres in the frame (x right, y depth, z up), the
  skeleton's (x, z, y); it makes z vertical. This is how the Cornell code's point clouds and the
  pcml reader use it (``transform * v`` after swapping the skeleton's y and z); a later Python
  reader multiplies row vectors (``p @ M``, i.e. ``M^T``), which this module does not follow.

Every line that does not parse is a :class:`~ingest.errors.Cad120FormatError` naming the file
and line, collected beside what did parse; nothing here raises for one bad line.
"""

from __future__ import annotations

import contextlib
import datetime as dt
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ingest.errors import Cad120FormatError

CAD_JOINTS = (
    "head", "neck", "torso", "left_shoulder", "left_elbow", "right_shoulder", "right_elbow",
    "left_hip", "left_knee", "right_hip", "right_knee",
    "left_hand", "right_hand", "left_foot", "right_foot",
)  # fmt: skip
"""The 15 joints in the order of a skeleton line (the first 11 carry an orientation)."""
_WITH_ORIENTATION = 11
SKELETON_VALUES = 1 + _WITH_ORIENTATION * 14 + (len(CAD_JOINTS) - _WITH_ORIENTATION) * 4
"""Values on a skeleton line, the frame number included: 171."""
OBJECT_VALUES = 12
END = "END"
_RIGID_TOLERANCE = 1e-3
# Where each joint's x, y, z and position confidence sit on a skeleton line.
_POSITION_AT = np.array([1 + 14 * j + 10 if j < _WITH_ORIENTATION
                         else 1 + 14 * _WITH_ORIENTATION + 4 * (j - _WITH_ORIENTATION)
                         for j in range(len(CAD_JOINTS))])
_XYZ_COLUMNS = _POSITION_AT[:, None] + np.arange(3)
_CONFIDENCE_COLUMNS = _POSITION_AT + 3


@dataclass
class SkeletonFile:
    """One skeleton file.

    Attributes
    ----------
    frame : ndarray of int64, shape (n,)
        Frame numbers as written (from 1), in file order.
    xyz : ndarray of float64, shape (n, 15, 3)
        Joint positions in millimetres, OpenNI real-world frame, :data:`CAD_JOINTS` order.
    confidence : ndarray of float64, shape (n, 15)
        Position confidences (0 = not tracked).
    ended : bool
        Whether the ``END`` line was found.
    bad_lines : int
    problems : list of Cad120FormatError
    """

    frame: NDArray[np.int64]
    xyz: NDArray[np.float64]
    confidence: NDArray[np.float64]
    ended: bool
    bad_lines: int = 0
    problems: list[Cad120FormatError] = field(default_factory=list)


def _tokens(line: str) -> list[str]:
    """The comma-separated values of a line, without the trailing comma the dataset writes."""
    text = line.strip()
    if text.endswith(","):
        text = text[:-1]
    return [t.strip() for t in text.split(",")]


def _value_lines(text: str, name: str, expected: int, problems: list[Cad120FormatError],
                 ends: bool = False) -> Iterator[tuple[int, list[str]]]:
    """(line number, values) of each non-blank line with ``expected`` values; a line with
    another count is a problem. Where the format ``ends`` with ``END``, that line is yielded
    as ``[END]`` and nothing after it."""
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        tokens = _tokens(line)
        if ends and tokens == [END]:
            yield number, tokens
            return
        if len(tokens) != expected:
            problems.append(Cad120FormatError(
                name, f"{len(tokens)} values, expected {expected}", number))
            continue
        yield number, tokens


def _frame_number(token: str) -> int:
    value = float(token)
    if not value.is_integer() or value < 1 or value > 2**31 - 1:
        raise ValueError(token)
    return int(value)


def parse_skeleton(text: str, name: str) -> SkeletonFile:
    """A skeleton file's frames; a line with another count of values, a value that is not a
    number or a repeated frame is a problem and is skipped, and a missing ``END`` is one too
    (the file may have been cut short: what came before is kept)."""
    rows, frames, problems = [], [], []
    seen: set[int] = set()
    ended = False
    for number, tokens in _value_lines(text, name, SKELETON_VALUES, problems, ends=True):
        if tokens == [END]:
            ended = True
            break
        try:
            values = np.array(tokens, dtype=np.float64)
            frame = _frame_number(tokens[0])
        except ValueError:
            problems.append(Cad120FormatError(name, "a value is not a number", number))
            continue
        if frame in seen:
            problems.append(Cad120FormatError(name, f"frame {frame} again", number))
            continue
        seen.add(frame)
        frames.append(frame)
        rows.append(values)
    bad_lines = len(problems)
    if not ended:
        problems.append(Cad120FormatError(name, f"no {END} line: the file may be cut short"))
    table = np.array(rows, dtype=np.float64).reshape(-1, SKELETON_VALUES)
    return SkeletonFile(np.array(frames, np.int64), table[:, _XYZ_COLUMNS],
                        table[:, _CONFIDENCE_COLUMNS], ended, bad_lines, problems)


@dataclass
class ObjectFile:
    """One object file: per line the frame number (from 1) and the box ``x1, y1, x2, y2``
    (image column and row of two corners, pixels), shapes (n,) and (n, 4)."""

    frame: NDArray[np.int64]
    box: NDArray[np.int64]
    problems: list[Cad120FormatError] = field(default_factory=list)


def parse_objects(text: str, name: str) -> ObjectFile:
    """An object file's boxes; malformed lines are problems and skipped. Blank lines are
    skipped (the dataset's own reader stops at the first one; nothing follows it there)."""
    frames, boxes, problems = [], [], []
    for number, tokens in _value_lines(text, name, OBJECT_VALUES, problems):
        try:
            frame = _frame_number(tokens[0])
            box = [int(t) for t in tokens[2:6]]
            [float(t) for t in tokens[6:]]
        except ValueError:
            problems.append(Cad120FormatError(name, "a value is not a number", number))
            continue
        if not all(abs(v) < 2**31 for v in box):
            problems.append(Cad120FormatError(name, "a box corner is out of range", number))
            continue
        frames.append(frame)
        boxes.append(box)
    return ObjectFile(np.array(frames, np.int64), np.array(boxes, np.int64).reshape(-1, 4),
                      problems)


@dataclass(frozen=True)
class VideoLabel:
    """A video's line of ``activityLabel.txt``: activity and subject as written, and the
    object types by object number k."""

    activity: str
    subject: str
    objects: dict[int, str]


def parse_activity_label(text: str, name: str, video: str) -> VideoLabel:
    """``video``'s line of an ``activityLabel.txt``; raises if it has none or it is malformed."""
    for number, line in enumerate(text.splitlines(), start=1):
        tokens = [t for t in _tokens(line) if t]
        if not tokens or tokens[0] != video:
            continue
        if len(tokens) < 3:
            raise Cad120FormatError(name, "expected id,activity,subject,objId:objType,...",
                                    number)
        objects = {}
        for token in tokens[3:]:
            k, colon, kind = token.partition(":")
            if not colon or not k.strip().isdigit() or not kind.strip():
                raise Cad120FormatError(name, f"{token!r} is not objId:objType", number)
            objects[int(k)] = kind.strip()
        return VideoLabel(tokens[1], tokens[2], objects)
    raise Cad120FormatError(name, f"no line for video {video!r}")


@dataclass(frozen=True)
class Segment:
    """A sub-activity: 1-based inclusive frames, label and one affordance per object."""

    start_frame: int
    end_frame: int
    label: str
    affordances: tuple[str, ...]


def parse_segments(text: str, name: str, video: str
                   ) -> tuple[list[Segment], list[Cad120FormatError]]:
    """``video``'s lines of a ``labeling.txt``, in file order, and the problems of its lines."""
    segments, problems = [], []
    for number, line in enumerate(text.splitlines(), start=1):
        tokens = _tokens(line)
        if tokens[0] != video:
            continue
        try:
            start, end = _frame_number(tokens[1]), _frame_number(tokens[2])
            label = tokens[3]
        except (IndexError, ValueError):
            problems.append(Cad120FormatError(
                name, "expected id,start_frame,end_frame,subactivity,affordance...", number))
            continue
        if end < start or not label:
            problems.append(Cad120FormatError(name, f"empty segment {start}..{end}", number))
            continue
        segments.append(Segment(start, end, label, tuple(t for t in tokens[4:] if t)))
    return segments, problems


def parse_transform(text: str, name: str) -> NDArray[np.float64]:
    """The 4x4 matrix of a ``<id>_globalTransform.txt`` (row-major, any separators)."""
    tokens = text.replace(",", " ").split()
    try:
        values = np.array(tokens, dtype=np.float64)
    except ValueError:
        raise Cad120FormatError(name, "a value is not a number") from None
    if values.shape != (16,) or not np.all(np.isfinite(values)):
        raise Cad120FormatError(name, f"{len(tokens)} values, expected 16 finite ones")
    return values.reshape(4, 4)


def rigid_parts(matrix: NDArray[np.float64], name: str
                ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(rotation (3, 3), translation (3,) in the matrix's units) of a rigid 4x4 matrix.

    Raises :class:`Cad120FormatError` when the matrix is not a rotation and a translation
    (within 1e-3 on ``R^T R = I`` and the bottom row ``0 0 0 1``): a tf row cannot hold it.
    """
    rotation, translation = matrix[:3, :3], matrix[:3, 3]
    off = max(float(np.abs(rotation.T @ rotation - np.eye(3)).max()),
              float(np.abs(matrix[3] - [0, 0, 0, 1]).max()))
    if off > _RIGID_TOLERANCE or np.linalg.det(rotation) <= 0:
        raise Cad120FormatError(name, f"the matrix is not rigid (R^T R and the bottom row are "
                                f"off by {off:.3g}, det R = {np.linalg.det(rotation):.3g})")
    return rotation, translation


FRAME_RATE_HZ = 30
"""Frames per second: the files carry no times, so frame f is ``(f - 1) / 30`` s after the
video's start (the Kinect's rate, at which the dataset was recorded)."""
START_YEAR = 2011
"""Video ids read as ``MMDDhhmmss`` (their recording time) carry no year: this one is taken."""


def video_start_ns(video: str) -> int:
    """The time of frame 1, nanoseconds since the epoch: the id as ``MMDDhhmmss`` of
    :data:`START_YEAR`, UTC; an id that is no such time starts at that year's 1 January."""
    start = dt.datetime(START_YEAR, 1, 1)
    # An id that is no time (a month 13...) keeps the year's start.
    with contextlib.suppress(ValueError):
        if len(video) == 10 and video.isdigit():
            start = dt.datetime.strptime(f"{START_YEAR}{video}", "%Y%m%d%H%M%S")
    return int(start.replace(tzinfo=dt.UTC).timestamp()) * 1_000_000_000


def frame_times_ns(start_ns: int, frame: NDArray[np.int64]) -> NDArray[np.int64]:
    """The time of each frame number (from 1) at :data:`FRAME_RATE_HZ`, nanoseconds."""
    return start_ns + (np.asarray(frame, np.int64) - 1) * 1_000_000_000 // FRAME_RATE_HZ
