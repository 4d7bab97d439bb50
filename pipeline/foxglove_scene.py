"""The Foxglove scene of a night, built from arrays: stick figures, activity texts, key objects.

Pure functions: they take arrays and small records and return Foxglove SDK message objects
(``foxglove.messages``), never open a file; :mod:`pipeline.export_foxglove` reads the warehouse
and writes them to an MCAP file. Everything is in the ``map`` frame, metres; times are int64
nanoseconds since the epoch, the log times of the source's skeleton messages
(``poses.log_time_ns``, not the header stamps), so that the scene plays in step with the
robot's own MCAP opened beside it.

What is drawn:

- ``PEOPLE_TOPIC``: one entity per observation (id = ``obs_id``) at each of its frames, a
  ``LINE_LIST`` of the skeleton's 14 bones (:data:`BONES`), a bone left out where one of its
  joints is missing. Each frame's entity lives until the observation's next frame, so a person
  leaves the scene when the tracker loses them.
- ``ACTIVITIES_TOPIC``: per document with an activity, a text above the person's head at each
  frame of the document (so it follows the head over the document's span), the topic's
  readable name and its share of the document (:func:`activity_text`).
- ``KEY_OBJECTS_TOPIC``: the key objects as labelled cubes, manual and learned in different
  colours, all of them in one scene message.
- ``TRANSFORM_TOPIC``: an identity transform from :data:`ROOT_FRAME` to ``map``, so that the
  scene has a transform tree with ``map`` in it even when opened without the robot's log.
"""

from __future__ import annotations

import heapq
import json
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
from foxglove.messages import (
    Color,
    CubePrimitive,
    Duration,
    FrameTransform,
    KeyValuePair,
    LinePrimitive,
    LinePrimitiveLineType,
    Point3,
    Pose,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    TextPrimitive,
    Timestamp,
    Vector3,
)
from numpy.typing import NDArray

from warehouse.tables import JOINT_NAMES

MAP_FRAME = "map"
ROOT_FRAME = "world"
PEOPLE_TOPIC = "/awh/people"
ACTIVITIES_TOPIC = "/awh/activities"
KEY_OBJECTS_TOPIC = "/awh/key_objects"
TRANSFORM_TOPIC = "/awh/tf"
SCENE_TOPICS = (KEY_OBJECTS_TOPIC, PEOPLE_TOPIC, ACTIVITIES_TOPIC)
"""The scene-update topics, in the order the layout lists them."""

BONES = (
    ("head", "neck"), ("neck", "torso"),
    ("neck", "left_shoulder"), ("left_shoulder", "left_elbow"), ("left_elbow", "left_hand"),
    ("neck", "right_shoulder"), ("right_shoulder", "right_elbow"), ("right_elbow", "right_hand"),
    ("torso", "left_hip"), ("left_hip", "left_knee"), ("left_knee", "left_foot"),
    ("torso", "right_hip"), ("right_hip", "right_knee"), ("right_knee", "right_foot"),
)  # fmt: skip
"""The 14 bones of the 15-joint skeleton (a tree: one bone fewer than joints)."""
BONE_JOINTS = np.array([[JOINT_NAMES.index(a), JOINT_NAMES.index(b)] for a, b in BONES])
"""Shape (14, 2): the indices into ``JOINT_NAMES`` of each bone's two ends."""

LAST_FRAME_LIFETIME_NS = 500_000_000
"""How long an observation's last frame stays on screen (it has no next frame to wait for)."""
TEXT_ABOVE_HEAD_M = {"whole": 0.35, "concat": 0.55, "clip": 0.75}
"""Height of a document's text above the head, by segmentation: the texts of an observation's
documents that overlap in time are stacked, not drawn over one another."""
DEFAULT_CUBE_M = 0.2
"""Edge of a key object's cube where its extent is unknown (zero)."""
SOURCE_COLORS = {"manual": (0.20, 0.55, 0.95, 0.55), "learned": (0.95, 0.55, 0.15, 0.55)}
"""RGBA of a key object's cube by ``key_objects.source``."""
PERSON_COLORS = ((0.90, 0.30, 0.30), (0.30, 0.80, 0.40), (0.95, 0.80, 0.20),
                 (0.70, 0.40, 0.90), (0.20, 0.80, 0.85), (0.95, 0.50, 0.75))
"""Colours of the stick figures, taken in turn, so that people side by side differ."""
WHITE = Color(r=1.0, g=1.0, b=1.0, a=1.0)
BONE_THICKNESS_M = 0.03


@dataclass(frozen=True)
class Track:
    """One observation's skeleton frames.

    Attributes
    ----------
    obs_id, uuid : str
    log_time_ns : ndarray of int64, shape (F,)
        Log time of each frame's skeleton message, increasing.
    xyz : ndarray of float64, shape (F, 15, 3)
        Joints in the map frame, metres, in ``JOINT_NAMES`` order; NaN where missing.
    """

    obs_id: str
    uuid: str
    log_time_ns: NDArray[np.int64]
    xyz: NDArray[np.float64]


@dataclass(frozen=True)
class ActivitySpan:
    """The learned activity of one document, over the document's frames.

    Attributes
    ----------
    doc_id, obs_id, segmentation : str
    frames : ndarray of int64, shape (n,)
        Positions of the document's frames in its observation's :class:`Track`.
    topic_id : int
    topic_name : str
        The topic's readable name (``activities.topic_name``).
    proportion : float
        The topic's share of the document, in [0, 1].
    """

    doc_id: str
    obs_id: str
    segmentation: str
    frames: NDArray[np.int64]
    topic_id: int
    topic_name: str
    proportion: float


@dataclass(frozen=True)
class KeyObjectMark:
    """A key object to draw: centre and extent (metres, map frame) and its source."""

    object_id: str
    name: str
    source: str
    xyz: tuple[float, float, float]
    extent: tuple[float, float, float]


Message = SceneUpdate | FrameTransform
TimedMessage = tuple[int, str, Message]
"""(log time ns, topic, message)."""


def timestamp(ns: int) -> Timestamp:
    """An int64 nanosecond time as a Foxglove timestamp."""
    sec, nsec = divmod(int(ns), 1_000_000_000)
    return Timestamp(sec=sec, nsec=nsec)


def duration(ns: int) -> Duration:
    """An int64 nanosecond span as a Foxglove duration."""
    sec, nsec = divmod(int(ns), 1_000_000_000)
    return Duration(sec=sec, nsec=nsec)


def _position(xyz: NDArray[np.float64] | tuple[float, float, float]) -> Pose:
    return Pose(position=Vector3(x=float(xyz[0]), y=float(xyz[1]), z=float(xyz[2])),
                orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0))


def _metadata(**values: object) -> list[KeyValuePair]:
    return [KeyValuePair(key=k, value=str(v)) for k, v in values.items()]


def bone_segments(xyz: NDArray[np.float64]) -> NDArray[np.float64]:
    """The bones of one frame whose two joints are both known.

    Parameters
    ----------
    xyz : ndarray of float64, shape (15, 3)
        Joints in ``JOINT_NAMES`` order, NaN where missing.

    Returns
    -------
    ndarray of float64, shape (n, 2, 3)
        Start and end of each of the n <= 14 bones drawn, in :data:`BONES` order.
    """
    ends = xyz[BONE_JOINTS]
    known = np.isfinite(ends).all(axis=(1, 2))
    return ends[known]


def text_anchor(xyz: NDArray[np.float64]) -> NDArray[np.float64] | None:
    """Where a frame's activity text hangs from: the head, else the highest known joint, else
    None (nothing known in the frame). ``xyz`` has shape (15, 3); returns shape (3,)."""
    head = xyz[JOINT_NAMES.index("head")]
    if np.isfinite(head).all():
        return head
    known = np.isfinite(xyz).all(axis=1)
    if not known.any():
        return None
    candidates = xyz[known]
    return candidates[int(np.argmax(candidates[:, 2]))]


def activity_text(topic_name: str, proportion: float) -> str:
    """The text shown for a document: the topic's readable name and its share, in percent."""
    return f"{topic_name} ({proportion:.0%})"


def frame_order(log_time_ns: NDArray[np.int64]) -> NDArray[np.int64]:
    """The frames of a track in log-time order (stable). A track's frames are in stamp order,
    and a log time can come out of step with its stamp. Shape (F,) in, shape (F,) out."""
    return np.argsort(log_time_ns, kind="stable")


def frame_lifetimes(log_time_ns: NDArray[np.int64]) -> NDArray[np.int64]:
    """How long each frame stays shown, nanoseconds: until the track's next frame in log
    time, and ``LAST_FRAME_LIFETIME_NS`` for the last; at least 1 ns, since a lifetime of 0
    means "forever" to Foxglove. Shape (F,) in, shape (F,) out, in the frames' own order."""
    order = frame_order(log_time_ns)
    following = np.full(len(order), LAST_FRAME_LIFETIME_NS, np.int64)
    following[:-1] = np.diff(log_time_ns[order])
    lifetimes = np.empty(len(order), np.int64)
    lifetimes[order] = np.maximum(following, 1)
    return lifetimes


def skeleton_entity(track: Track, frame: int, lifetime_ns: int,
                    color: tuple[float, float, float]) -> SceneEntity:
    """Frame ``frame`` of ``track`` as a stick figure: one ``LINE_LIST``, two points a bone."""
    segments = bone_segments(track.xyz[frame]).reshape(-1, 3)
    points = [Point3(x=float(x), y=float(y), z=float(z)) for x, y, z in segments]
    line = LinePrimitive(type=LinePrimitiveLineType.LineList, pose=_position((0.0, 0.0, 0.0)),
                         thickness=BONE_THICKNESS_M, scale_invariant=False, points=points,
                         color=Color(r=color[0], g=color[1], b=color[2], a=1.0))
    return SceneEntity(timestamp=timestamp(track.log_time_ns[frame]), frame_id=MAP_FRAME,
                       id=track.obs_id, lifetime=duration(lifetime_ns), lines=[line],
                       metadata=_metadata(obs_id=track.obs_id, uuid=track.uuid, frame=frame))


def activity_entity(span: ActivitySpan, frame: int, anchor: NDArray[np.float64], time_ns: int,
                    lifetime_ns: int) -> SceneEntity:
    """The text of ``span`` at ``frame`` of its observation, above ``anchor`` (shape (3,),
    metres)."""
    above = anchor + np.array([0.0, 0.0, TEXT_ABOVE_HEAD_M.get(span.segmentation, 0.35)])
    text = TextPrimitive(pose=_position(above), billboard=True, font_size=14.0,
                         scale_invariant=True, color=WHITE,
                         text=activity_text(span.topic_name, span.proportion))
    return SceneEntity(timestamp=timestamp(time_ns), frame_id=MAP_FRAME, id=span.doc_id,
                       lifetime=duration(lifetime_ns), texts=[text],
                       metadata=_metadata(doc_id=span.doc_id, obs_id=span.obs_id, frame=frame,
                                          topic_id=span.topic_id, topic_name=span.topic_name,
                                          proportion=repr(span.proportion)))


def key_object_entity(mark: KeyObjectMark, time_ns: int) -> SceneEntity:
    """A key object as a cube of its extent (``DEFAULT_CUBE_M`` where unknown) coloured by its
    source, with its name above it; it stays until replaced (no lifetime)."""
    size = [e if e > 0 else DEFAULT_CUBE_M for e in mark.extent]
    r, g, b, a = SOURCE_COLORS.get(mark.source, (0.6, 0.6, 0.6, 0.55))
    cube = CubePrimitive(pose=_position(mark.xyz),
                         size=Vector3(x=size[0], y=size[1], z=size[2]),
                         color=Color(r=r, g=g, b=b, a=a))
    label_at = (mark.xyz[0], mark.xyz[1], mark.xyz[2] + size[2] / 2 + 0.15)
    label = TextPrimitive(pose=_position(label_at), billboard=True, font_size=12.0,
                          scale_invariant=True, color=WHITE,
                          text=f"{mark.name} ({mark.source})")
    return SceneEntity(timestamp=timestamp(time_ns), frame_id=MAP_FRAME,
                       id=f"{mark.source}:{mark.name}", cubes=[cube], texts=[label],
                       metadata=_metadata(object_id=mark.object_id, name=mark.name,
                                          source=mark.source))


def map_root_transform(time_ns: int) -> FrameTransform:
    """The identity from ``ROOT_FRAME`` to ``map``: the map is the scene's fixed frame."""
    return FrameTransform(timestamp=timestamp(time_ns), parent_frame_id=ROOT_FRAME,
                          child_frame_id=MAP_FRAME, translation=Vector3(x=0.0, y=0.0, z=0.0),
                          rotation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0))


def track_messages(track: Track, spans: list[ActivitySpan], color: tuple[float, float, float]
                   ) -> Iterator[TimedMessage]:
    """The people and activity messages of one observation, in log-time order: one of each
    per frame, the activity message only at the frames some span covers."""
    lifetimes = frame_lifetimes(track.log_time_ns)
    covering: dict[int, list[ActivitySpan]] = {}
    for span in spans:
        for frame in span.frames.tolist():
            covering.setdefault(frame, []).append(span)
    for frame in frame_order(track.log_time_ns).tolist():
        time_ns = int(track.log_time_ns[frame])
        lifetime = int(lifetimes[frame])
        entity = skeleton_entity(track, frame, lifetime, color)
        yield time_ns, PEOPLE_TOPIC, SceneUpdate(entities=[entity])
        anchor = text_anchor(track.xyz[frame])
        if anchor is None or frame not in covering:
            continue
        texts = [activity_entity(s, frame, anchor, time_ns, lifetime) for s in covering[frame]]
        yield time_ns, ACTIVITIES_TOPIC, SceneUpdate(entities=texts)


def scene_messages(tracks: list[Track], spans: list[ActivitySpan],
                   objects: list[KeyObjectMark], start_ns: int) -> Iterator[TimedMessage]:
    """Every message of the export, in log-time order, built as they are written (a night's
    messages need not all be held at once). The map's transform and the key objects come
    first, once, at ``start_ns`` (the start of the source logs), so they are there wherever
    playback starts; at equal times a frame's figure comes before its text."""
    by_obs: dict[str, list[ActivitySpan]] = {}
    for span in spans:
        by_obs.setdefault(span.obs_id, []).append(span)
    static: list[TimedMessage] = [(start_ns, TRANSFORM_TOPIC, map_root_transform(start_ns))]
    if objects:
        scene = SceneUpdate(entities=[key_object_entity(m, start_ns) for m in objects])
        static.append((start_ns, KEY_OBJECTS_TOPIC, scene))
    people = [track_messages(track, by_obs.get(track.obs_id, []),
                             PERSON_COLORS[k % len(PERSON_COLORS)])
              for k, track in enumerate(tracks)]
    # heapq.merge takes equal times from the earlier iterables first.
    return heapq.merge(static, *people, key=lambda message: message[0])


def layout(panel_id: str = "3D!awh") -> dict[str, Any]:
    """A Foxglove layout (the app's import format): one 3D panel that follows the map frame
    with the scene topics shown. The panel's settings are the SDK's typed 3D-panel config."""
    import foxglove.layouts as fl

    config = fl.ThreeDeeConfig(
        follow_tf=MAP_FRAME,
        topics={t: fl.BaseRendererSceneUpdateTopicSettings(visible=True) for t in SCENE_TOPICS},
        layers={"grid": fl.BaseRendererGridLayerSettings()},
    )
    return {"configById": {panel_id: json.loads(config.to_json())}, "globalVariables": {},
            "userNodes": {}, "playbackConfig": {"speed": 1.0}, "layout": panel_id}
