"""The robot camera's RGB frames of a robot-day, and the 2D ground truth of the skeletons in them.

As the people logger of the deployments did, the robot keeps a camera frame with every logged
skeleton frame: one image per logged frame in which the tracker reports at least one person,
stamped like those skeleton messages. Each image draws the *true* bodies of everyone in the
room at that moment (tracked or not; :mod:`simulate.rgb_render`), while the skeleton topic
carries what the tracker made of them, its failures included (:mod:`simulate.sensing`): a hand
snapped onto the object it touches, left and right swapped while a person faces away.

The 2D ground truth has one entry per skeleton message and joint: where the true joint projects
(u, v, pixels), whether the image shows it, where the reported joint projects, and whether that
joint was snapped or its frame swapped (:mod:`simulate.writers.joints_2d` writes it).
"""

from __future__ import annotations

import datetime as dt
import logging
import time
from dataclasses import dataclass

import numpy as np

from simulate.body import J
from simulate.day import DayResult, RobotRecording
from simulate.geometry import CameraModel
from simulate.rgb_render import (
    HEAD,
    LEFT_ARM,
    LEFT_HAND,
    LEFT_LEG,
    RIGHT_ARM,
    RIGHT_HAND,
    RIGHT_LEG,
    TORSO,
    Frame,
    encode_jpeg,
    light_gain,
    person_palette,
    render_frame,
    room_view,
)
from simulate.sensing import PersonFrames
from simulate.world import World

logger = logging.getLogger(__name__)

JPEG_QUALITY = 85
#: The body parts whose pixels show each joint (a hand hidden by its own torso is not seen).
JOINT_PARTS: dict[str, tuple[int, ...]] = {
    "head": (HEAD,), "neck": (HEAD, TORSO), "torso": (TORSO,),
    "left_shoulder": (TORSO, LEFT_ARM), "left_elbow": (LEFT_ARM,), "left_hand": (LEFT_HAND,),
    "right_shoulder": (TORSO, RIGHT_ARM), "right_elbow": (RIGHT_ARM,),
    "right_hand": (RIGHT_HAND,), "left_hip": (TORSO, LEFT_LEG), "left_knee": (LEFT_LEG,),
    "left_foot": (LEFT_LEG,), "right_hip": (TORSO, RIGHT_LEG), "right_knee": (RIGHT_LEG,),
    "right_foot": (RIGHT_LEG,),
}
#: Lookup of shape (15, 9): does a pixel of part p (:mod:`simulate.rgb_render`) show joint j.
SHOWS = np.zeros((len(J), 9), dtype=bool)
for _name, _parts in JOINT_PARTS.items():
    SHOWS[J[_name], list(_parts)] = True


@dataclass
class Joints2D:
    """2D ground truth of a robot-day's skeleton messages, in the skeleton topic's order.

    Attributes
    ----------
    uuid : list of str, length n
    person_id : ndarray of int64, shape (n,)
    stamp_ns : ndarray of int64, shape (n,)
    uv : ndarray of float64, shape (n, 15, 2)
        Pixel coordinates of the true joints, the centre of pixel (0, 0) at (0, 0) as in ROS
        and OpenCV: the CameraInfo's K applied to the joint (NaN behind the camera).
    depth : ndarray of float64, shape (n, 15)
        Optical-frame depth of the true joints, metres.
    visible : ndarray of bool, shape (n, 15)
        The joint's pixel is in the image and shows that person's part it belongs to.
    reported_uv : ndarray of float64, shape (n, 15, 2)
        Pixel coordinates of the reported joints (NaN where reported with confidence 0).
    snapped : ndarray of bool, shape (n, 15)
    swapped : ndarray of bool, shape (n,)
    """

    uuid: list[str]
    person_id: np.ndarray
    stamp_ns: np.ndarray
    uv: np.ndarray
    depth: np.ndarray
    visible: np.ndarray
    reported_uv: np.ndarray
    snapped: np.ndarray
    swapped: np.ndarray


@dataclass
class RecordingImages:
    """A robot-day's camera frames.

    Attributes
    ----------
    log_ns : ndarray of int64, shape (m,)
        Stamps, nanoseconds since the epoch, increasing.
    jpegs : list of bytes, length m
    joints_2d : Joints2D
    model : CameraModel
        The camera they were drawn with (its intrinsics go into each image's CameraInfo).
    seconds : float
        Wall-clock time spent rendering and encoding, seconds.
    """

    log_ns: np.ndarray
    jpegs: list[bytes]
    joints_2d: Joints2D
    model: CameraModel
    seconds: float = 0.0


def _present(people: list[PersonFrames], frames: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Who is in the room at each frame: mask (p, m) and row into each person's arrays (p, m)."""
    rows = np.zeros((len(people), len(frames)), dtype=np.int64)
    here = np.zeros((len(people), len(frames)), dtype=bool)
    for i, p in enumerate(people):
        pos = np.minimum(np.searchsorted(p.frame, frames), len(p.frame) - 1)
        rows[i] = pos
        here[i] = p.frame[pos] == frames
    return here, rows


def palettes(seed: int, date: dt.date, person_ids: list[int]) -> dict[int, np.ndarray]:
    """Visitors' colours (:func:`simulate.rgb_render.person_palette`), by person id.

    Drawn from a stream of their own (seed, date, person), so that the images change no other
    random draw of the simulation.
    """
    return {i: person_palette(np.random.default_rng([seed, date.toordinal(), i]))
            for i in person_ids}


def _true_pixels(image: Frame, cam: np.ndarray, slot: int, model: CameraModel
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pixels (15, 2), depths (15,) and visibility (15,) of one person's true joints ``cam``
    (optical frame, metres), drawn as person ``slot`` of ``image``."""
    front = cam[:, 2] > 0.05
    p = model.project(cam) - 0.5  # ROS's and OpenCV's pixel convention: centres at integers
    px = np.floor(p + 0.5).astype(np.int64)
    inside = front & (px[:, 0] >= 0) & (px[:, 0] < model.width) & (px[:, 1] >= 0) \
        & (px[:, 1] < model.height)
    u, v = px[inside, 0], px[inside, 1]
    seen = np.zeros(len(J), dtype=bool)
    seen[inside] = (image.owner[v, u] == slot) & SHOWS[np.flatnonzero(inside), image.part[v, u]]
    return np.where(front[:, None], p, np.nan), cam[:, 2], seen


def render_recording(day: DayResult, rec: RobotRecording, world: World,
                     model: CameraModel | None = None) -> RecordingImages:
    """Render the camera frames of one robot-day and their 2D ground truth.

    Parameters
    ----------
    day : DayResult
        With ``people`` (the true bodies) in memory.
    rec : RobotRecording
        With its tracks' reported joints in memory.
    world : World
    model : CameraModel, optional
        Intrinsics and image size (the simulator's camera by default).

    Returns
    -------
    RecordingImages
    """
    model = model or CameraModel()
    started = time.perf_counter()
    tracks = rec.tracks
    frame_of = np.concatenate([tr.frame for tr in tracks]) if tracks else np.zeros(0, np.int64)
    track_of = np.concatenate([np.full(len(tr.frame), k) for k, tr in enumerate(tracks)]) \
        if tracks else np.zeros(0, np.int64)
    row_of = np.concatenate([np.arange(len(tr.frame)) for tr in tracks]) \
        if tracks else np.zeros(0, np.int64)
    # The skeleton topic's order (simulate.streams.skeleton_stream): by stamp, then track.
    order = np.argsort(frame_of, kind="stable")
    frame_of, track_of, row_of = frame_of[order], track_of[order], row_of[order]
    frames, first = np.unique(frame_of, return_index=True)
    here, rows = _present(day.people, frames)
    colours = palettes(day.seed, day.date, [p.person_id for p in day.people])
    n = len(frame_of)
    uv = np.full((n, len(J), 2), np.nan)
    depth = np.full((n, len(J)), np.nan)
    visible = np.zeros((n, len(J)), dtype=bool)
    jpegs: list[bytes] = []
    bounds = np.r_[first, n]
    for k, f in enumerate(frames.tolist()):
        camera = rec.day.sessions[tracks[track_of[first[k]]].session].camera
        slots = np.flatnonzero(here[:, k])
        bodies = np.stack([day.people[i].joints[rows[i, k]] for i in slots]) if len(slots) \
            else np.zeros((0, len(J), 3))
        pal = np.stack([colours[day.people[i].person_id] for i in slots]) if len(slots) \
            else np.zeros((0, 5, 3), np.float32)
        image = render_frame(room_view(world, camera, model), camera, model, bodies, pal,
                             float(light_gain(f * day.log_period)))
        jpegs.append(encode_jpeg(image.rgb, JPEG_QUALITY))
        ids = [day.people[i].person_id for i in slots]
        for m in range(bounds[k], bounds[k + 1]):
            slot = ids.index(tracks[track_of[m]].person_id)
            uv[m], depth[m], visible[m] = _true_pixels(image, camera.to_camera(bodies[slot]),
                                                       slot, model)
    reported = np.stack([tracks[t].cam[r] for t, r in zip(track_of, row_of, strict=True)]) \
        if n else np.zeros((0, len(J), 3))
    conf = np.stack([tracks[t].conf[r] for t, r in zip(track_of, row_of, strict=True)]) \
        if n else np.zeros((0, len(J)))
    rep = model.project(reported) - 0.5
    rep[(conf == 0) | (reported[..., 2] <= 0.05)] = np.nan
    joints_2d = Joints2D(
        uuid=[tracks[t].uuid for t in track_of],
        person_id=np.array([tracks[t].person_id for t in track_of], dtype=np.int64),
        stamp_ns=day.stamp_ns(frame_of), uv=uv, depth=depth, visible=visible, reported_uv=rep,
        snapped=np.stack([tracks[t].snapped[r] for t, r in zip(track_of, row_of, strict=True)])
        if n else np.zeros((0, len(J)), dtype=bool),
        swapped=np.array([bool(tracks[t].swapped[r]) for t, r in zip(track_of, row_of,
                                                                     strict=True)], dtype=bool))
    seconds = time.perf_counter() - started
    logger.info("%s %s: %d camera frames in %.1f s (%.0f frames/s)", rec.day.name,
                day.date.isoformat(), len(jpegs), seconds, len(jpegs) / max(seconds, 1e-9))
    return RecordingImages(day.stamp_ns(frames), jpegs, joints_2d, model, seconds)
