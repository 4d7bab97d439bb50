"""The refine stage's arrays: a day's skeleton messages, and the model run on a batch of them.

:func:`day_messages` pivots the long ``skeleton_joints`` rows into (messages, 15) arrays once;
:func:`refine_batch` fills in the model's pixels for the people of a few images at a time, in
those arrays, so that only a batch of images is ever decoded.
"""

from __future__ import annotations

from concurrent.futures import Executor
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
from scipy.spatial.transform import Rotation

from ingest.images import CameraInfo, ImageDecodeError, LoggedImage
from pose.backproject import backproject, project, undistort_points
from pose.crops import crop_people, normalise, person_boxes
from pose.decode import crop_to_image
from pose.joint_sets import map_to_awh
from pose.merge import mirrored_people, same_joint_depths, tracked_joints
from transforms.tf_buffer import Rigid
from warehouse.tables import JOINT_NAMES

if TYPE_CHECKING:
    from pose.model_file import PoseModel

N_JOINTS = len(JOINT_NAMES)


@dataclass
class DayMessages:
    """A date's skeleton messages as (messages, 15) arrays, and what the model made of them.

    A message is one (file_id, topic, log_time_ns, uuid): one person in one skeleton message.

    Attributes
    ----------
    file_id, frame_id : ndarray of object, shape (m,)
    stamp_ns : ndarray of int64, shape (m,)
        Header stamps, nanoseconds.
    xyz : ndarray of float64, shape (m, 15, 3)
        The tracker's joints, camera optical frame, metres; NaN where missing.
    tracked : ndarray of bool, shape (m, 15)
        :func:`pose.merge.tracked_joints`.
    row_message, row_joint : ndarray of intp, shape (rows,)
        Each ``skeleton_joints`` row's message and joint (-1: a joint name not of the 15).
    image_log_time_ns : ndarray of int64, shape (m,)
        Log time of the image read for the message; -1 where none.
    has_image : ndarray of bool, shape (m,)
        The model ran on the message's person.
    model_uv : ndarray of float64, shape (m, 15, 2)
        The model's pixels in the image (distorted, as the camera saw them); NaN where none.
    model_xyz : ndarray of float64, shape (m, 15, 3)
        Those pixels undistorted and back-projected at the tracker's depth of the same body
        joint (:func:`pose.merge.same_joint_depths`), metres.
    score : ndarray of float64, shape (m, 15)
        The model's scores; NaN where it did not run.
    framed : ndarray of bool, shape (m,)
        The skeleton is in another frame than its image's camera, and ``to_image`` takes it
        there (false: the two are one frame, registered).
    to_image : ndarray of float64, shape (m, 3, 4)
        Where ``framed``, the rigid transform [R | t] from the skeleton's frame to the image's
        camera frame at the message's stamp.
    """

    file_id: np.ndarray
    frame_id: np.ndarray
    stamp_ns: np.ndarray
    xyz: np.ndarray
    tracked: np.ndarray
    row_message: np.ndarray
    row_joint: np.ndarray
    image_log_time_ns: np.ndarray = field(init=False)
    has_image: np.ndarray = field(init=False)
    model_uv: np.ndarray = field(init=False)
    model_xyz: np.ndarray = field(init=False)
    score: np.ndarray = field(init=False)
    framed: np.ndarray = field(init=False)
    to_image: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        m = len(self.file_id)
        self.image_log_time_ns = np.full(m, -1, np.int64)
        self.has_image = np.zeros(m, bool)
        self.model_uv = np.full((m, N_JOINTS, 2), np.nan)
        self.model_xyz = np.full((m, N_JOINTS, 3), np.nan)
        self.score = np.full((m, N_JOINTS), np.nan)
        self.framed = np.zeros(m, bool)
        self.to_image = np.zeros((m, 3, 4))

    @property
    def n_messages(self) -> int:
        return len(self.file_id)

    def row_slots(self) -> tuple[np.ndarray, np.ndarray]:
        """(message, joint) of every row of one of the 15 joints: indexes (m, 15) masks."""
        known = self.row_joint >= 0
        return self.row_message[known], self.row_joint[known]


def _codes(column: pa.ChunkedArray) -> np.ndarray:
    """Integer codes of a string column (equal strings, equal codes)."""
    encoded = pc.dictionary_encode(column.combine_chunks().fill_null(""))
    return encoded.indices.to_numpy(zero_copy_only=False).astype(np.int64)


def day_messages(joints: pa.Table) -> DayMessages:
    """Pivot ``skeleton_joints`` rows into messages (see :class:`DayMessages`)."""
    n = joints.num_rows
    if n == 0:
        empty = np.zeros(0, np.intp)
        return DayMessages(np.zeros(0, object), np.zeros(0, object), np.zeros(0, np.int64),
                           np.zeros((0, N_JOINTS, 3)), np.zeros((0, N_JOINTS), bool), empty,
                           empty)
    keys = np.column_stack([_codes(joints["file_id"]), _codes(joints["topic"]),
                            joints["log_time_ns"].to_numpy(), _codes(joints["uuid"])])
    _, first, row_message = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    row_message = row_message.reshape(-1)
    names = pc.dictionary_encode(joints["joint"].combine_chunks().fill_null(""))
    slot_of = np.array([JOINT_NAMES.index(j) if j in JOINT_NAMES else -1
                        for j in names.dictionary.to_pylist()] or [-1], np.intp)
    row_joint = slot_of[names.indices.to_numpy(zero_copy_only=False)]

    m = len(first)
    xyz = np.full((m, N_JOINTS, 3), np.nan)
    confidence = np.zeros((m, N_JOINTS))
    known = row_joint >= 0
    at = (row_message[known], row_joint[known])
    for axis, name in enumerate("xyz"):
        xyz[(*at, axis)] = joints[name].to_numpy()[known]
    confidence[at] = np.nan_to_num(joints["confidence"].to_numpy(zero_copy_only=False)[known])

    def per_message(name: str) -> np.ndarray:
        return np.array(joints[name].take(pa.array(first)).to_pylist(), dtype=object)

    return DayMessages(per_message("file_id"),
                       np.array([(f or "").lstrip("/") for f in per_message("frame_id")], object),
                       joints["stamp_ns"].to_numpy()[first].astype(np.int64), xyz,
                       tracked_joints(xyz, confidence), row_message.astype(np.intp),
                       row_joint.astype(np.intp))


@dataclass
class PeopleBatch:
    """Images read but not yet run, each with the messages (people) seen in it."""

    images: list[LoggedImage] = field(default_factory=list)
    people: list[list[int]] = field(default_factory=list)

    @property
    def n_people(self) -> int:
        return sum(len(p) for p in self.people)

    def add(self, image: LoggedImage, messages: list[int]) -> None:
        if messages:
            self.images.append(image)
            self.people.append(messages)

    def frames(self) -> set[str]:
        return {image.frame_id for image in self.images}

    def take_ready(self, cameras: dict[str, CameraInfo]
                   ) -> list[tuple[LoggedImage, list[int], CameraInfo]]:
        """The images whose camera's intrinsics are known, taken out of the batch."""
        ready, images, people = [], [], []
        for image, messages in zip(self.images, self.people, strict=True):
            camera = cameras.get(image.frame_id)
            if camera is None:
                images.append(image)
                people.append(messages)
            else:
                ready.append((image, messages, camera))
        self.images, self.people = images, people
        return ready


@dataclass(frozen=True)
class BatchOutcome:
    crops: int
    problems: list[str]


def _rigid(matrices: np.ndarray) -> Rigid:
    """Rigid transforms [R | t] of shape (n, 3, 4) as tf's :class:`transforms.tf_buffer.Rigid`."""
    return Rigid(Rotation.from_matrix(matrices[:, :, :3]), matrices[:, :, 3])


def _decode(image: LoggedImage) -> np.ndarray | ImageDecodeError:
    try:
        return image.rgb()
    except ImageDecodeError as err:
        return err


def refine_batch(items: list[tuple[LoggedImage, list[int], CameraInfo]], day: DayMessages,
                 model: PoseModel, padding: float, pool: Executor | None = None
                 ) -> BatchOutcome:
    """Run ``model`` on the people of ``items`` and store its joints in ``day``.

    Parameters
    ----------
    items : list of (LoggedImage, list of int, CameraInfo)
        Each image, the messages (indices into ``day``) of the people in it, and its camera.
    day : DayMessages
        Updated in place: ``image_log_time_ns``, ``has_image``, ``model_uv``, ``model_xyz``
        and ``score`` of those messages.
    model : pose.model_file.PoseModel
    padding : float
        Growth of each person's box around their projected joints.
    pool : concurrent.futures.Executor, optional
        Threads that decode the images.
    """
    rgbs: list[np.ndarray] = []
    cameras: list[CameraInfo] = []
    image_of: list[int] = []
    messages: list[int] = []
    problems = []
    # OpenCV's decoder lets go of the GIL: threads decode a batch's JPEGs side by side.
    decoded = (pool.map if pool is not None else map)(_decode, [item[0] for item in items])
    for (image, people, camera), rgb in zip(items, decoded, strict=True):
        if isinstance(rgb, ImageDecodeError):
            problems.append(f"{rgb}: its {len(people)} skeleton messages keep the tracker's "
                            "joints")
            continue
        day.image_log_time_ns[people] = image.log_time_ns
        image_of.extend([len(rgbs)] * len(people))
        messages.extend(people)
        rgbs.append(rgb)
        cameras.append(camera)
    if not messages:
        return BatchOutcome(0, problems)
    image_index, message_index = np.array(image_of), np.array(messages)
    frame_of = np.array([c.frame_id for c in cameras], object)[image_index]
    height, width = model.input_size
    crops = 0
    for frame in sorted(set(frame_of.tolist())):
        camera = cameras[int(image_index[np.flatnonzero(frame_of == frame)[0]])]
        pick = frame_of == frame
        mine, where = message_index[pick], image_index[pick]
        xyz = day.xyz[mine]
        moved = day.framed[mine]
        if moved.any():  # into the camera's frame, where the image's depth is measured
            xyz = xyz.copy()
            xyz[moved] = _rigid(day.to_image[mine][moved]).apply(xyz[moved])
        uv = project(xyz, camera.k)
        boxes = person_boxes(uv, day.tracked[mine] & np.isfinite(uv).all(axis=-1),
                             aspect=width / height, padding=padding)
        ok = np.isfinite(boxes).all(axis=1)  # a person with no tracked joint has no box
        if not ok.any():
            continue
        mine, where, boxes, xyz, moved = mine[ok], where[ok], boxes[ok], xyz[ok], moved[ok]
        cut, to_image = crop_people(rgbs, where, boxes, (height, width))
        xy, score = model.predict(normalise(cut, model.mean, model.std))
        xy, score = map_to_awh(xy, score, model.joint_set)
        in_image = crop_to_image(xy, to_image)
        ideal = in_image
        if np.any(camera.d):
            ideal = undistort_points(in_image, camera.k, camera.d,
                                     camera.distortion_model or "plumb_bob")
        day.model_uv[mine] = in_image
        tracker_uv = np.where(day.tracked[mine][..., None], uv[ok], np.nan)
        depth = same_joint_depths(xyz[..., 2], mirrored_people(ideal, tracker_uv))
        back = backproject(ideal, depth, camera.k)
        if moved.any():  # and back into the skeleton's frame
            back[moved] = _rigid(day.to_image[mine][moved]).inverse().apply(back[moved])
        day.model_xyz[mine] = back
        day.score[mine] = score
        day.has_image[mine] = True
        crops += len(mine)
    return BatchOutcome(crops, problems)
