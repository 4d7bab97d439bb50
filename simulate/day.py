"""One simulated day: the visitors, and what each robot records of them (in memory).

The visitors of a day are shared by all robots (a fleet watches the same kitchen); each robot has
its own schedule, sensing noise and uuids. Random streams are seeded from (seed, date ordinal,
stream number) with numpy's SeedSequence, so a day does not depend on which other days are
simulated.
"""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass, field
from functools import cache
from typing import TYPE_CHECKING

import numpy as np

from simulate import difficulty as knobs
from simulate.activities import CLASSES, LABELS, routine_weights
from simulate.behaviour import arrival_times, plan_night_visit, plan_visit
from simulate.body import Dimensions, pose_sequence
from simulate.clock import midnight_ns as local_midnight_ns
from simulate.difficulty import Difficulty
from simulate.geometry import CameraModel, CameraPose, segment_hits_boxes
from simulate.planner import Episode, Plan
from simulate.robot import RobotDay, plan_robot_day
from simulate.schedule import DAILY, NIGHT_ARRIVAL_S, NIGHT_STAY_S, DaySpan, night_spot
from simulate.sensing import PersonFrames, Track, sense_session
from simulate.sweeps import Cloud, cast_view
from simulate.world import World

if TYPE_CHECKING:
    from simulate.camera_images import RecordingImages

_STREAM_PEOPLE, _STREAM_ROBOT, _STREAM_SENSING, _STREAM_SWEEP = 0, 1, 2, 3
STREAM_WRITER = 4  # for writers that add noise of their own (the Leeds CPM copies)
_STREAM_NIGHT = 5  # the deployment's night visitor (its own stream: the others stay as they are)
_STREAM_ANNOTATOR = 6  # the annotators' boundary errors
_STREAM_BEHAVIOUR = 7  # interruptions and nested activities
#: Person id of the night visitor (visitors count from 0, chat partners from 100000).
NIGHT_VISITOR_ID = 200000
OCCLUDER_KINDS = ("furniture", "key", "clutter")
_MODEL = CameraModel()


@dataclass(frozen=True)
class Annotation:
    """A labelled activity clip, as a volunteer annotator would mark it.

    Attributes
    ----------
    uuid : str
        The observation (track) it is in.
    label : str
    start_ns, end_ns : int
        Stamps of its first and last frame, nanoseconds since the epoch (inclusive).
    start_frame, end_frame : int
        Indices of those frames within the observation, from 0 (inclusive).
    person_id : int
    target : str
        The key object (or place) it happens at.
    """

    uuid: str
    label: str
    start_ns: int
    end_ns: int
    start_frame: int
    end_frame: int
    person_id: int
    target: str


@dataclass
class RobotRecording:
    """Everything one robot logged on one day.

    ``images`` holds the camera's rendered frames when they are asked for
    (:func:`simulate.camera_images.render_recording`), else None.
    """

    day: RobotDay
    tracks: list[Track]
    annotations: list[Annotation]
    clouds: list[Cloud]
    images: RecordingImages | None = None


@dataclass
class DayResult:
    """A simulated day.

    Attributes
    ----------
    date : datetime.date
    seed : int
        The simulation's seed (writers derive their own random streams from it).
    midnight_ns : int
        Nanoseconds since the epoch (UTC) at the day's local midnight in ``time_zone``; the
        day's "seconds after midnight" count from it (:mod:`simulate.clock`).
    log_period : float
        Seconds between logged skeleton frames.
    plans : list of Plan
        Every visitor.
    recordings : list of RobotRecording
        One per robot.
    time_zone : str
        IANA name of the deployment's time zone.
    people : list of PersonFrames
        Every visitor's true body at the logged frames of their visit (what the camera
        images draw).
    """

    date: dt.date
    seed: int
    midnight_ns: int
    log_period: float
    plans: list[Plan]
    recordings: list[RobotRecording]
    time_zone: str = "UTC"
    people: list[PersonFrames] = field(default_factory=list)

    def stamp_ns(self, frame: np.ndarray) -> np.ndarray:
        """Nanosecond stamps of logged frames."""
        return self.midnight_ns + np.round(np.asarray(frame) * self.log_period * 1e9).astype(
            np.int64)


def rng_for(seed: int, date: dt.date, stream: int, robot: int = 0) -> np.random.Generator:
    """The random stream ``stream`` of a day (and robot)."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(date.toordinal(),
                                                                        stream, robot)))


@cache
def label_visibility(world: World, n_waypoints: int, model: CameraModel = _MODEL
                     ) -> tuple[tuple[str, float], ...]:
    """Per label, the share of observing time in which the robot sees where it happens.

    A target counts as seen from a waypoint when a user's torso at its standing spot and the
    interaction point are in view and not hidden by furniture. Bins count half each.
    """
    lo, hi = world.box_arrays(OCCLUDER_KINDS)
    wps = world.waypoints[:n_waypoints]
    shares = np.array([w.share for w in wps])
    out = []
    for label in LABELS:
        target = CLASSES[label].target
        names = ("waste_bin_1", "waste_bin_2") if target == "waste_bin" else (target,)
        seen = np.zeros(len(wps))
        for name in names:
            if name in world.key_objects:
                obj = world.key_objects[name]
                pts = np.array([[*obj.stand, 1.1], obj.interaction])
            else:
                pts = np.array([world.places[name]])
            for k, w in enumerate(wps):
                cam = CameraPose(w.x, w.y, w.yaw, w.pan, w.tilt)
                ok = model.in_view(cam.to_camera(pts)).all()
                ok &= not segment_hits_boxes(cam.origin, pts[:1], lo, hi).any()
                seen[k] += ok / len(names)
        out.append((label, float(np.sum(seen * shares) / shares.sum())))
    return tuple(out)


def simulate_day(date: dt.date, *, seed: int, people: int, robots: int, n_waypoints: int,
                 log_period: float, sweeps: bool, world: World,
                 model: CameraModel = _MODEL, time_zone: str = "UTC",
                 span: DaySpan = DAILY, state_period_s: float = 1.0,
                 difficulty: Difficulty | None = None) -> DayResult:
    """Simulate one day in memory.

    Parameters
    ----------
    date : datetime.date
    seed : int
    people : int
        Visitors (each chat brings a partner on top).
    robots : int
    n_waypoints : int
    log_period : float
        Seconds between logged frames.
    sweeps : bool
        Cast the morning point-cloud sweeps.
    world : World
    model : CameraModel
    time_zone : str
        IANA time zone: the day's schedule is in local time.
    span : DaySpan
        Which hours are simulated (:mod:`simulate.schedule`); the daily layout's by default.
    state_period_s : float
        Seconds between robot-state samples while the robot stands still.
    difficulty : Difficulty, optional
        Which sources of difficulty to simulate (default: all).

    Returns
    -------
    DayResult
    """
    difficulty = difficulty or Difficulty()
    midnight_ns = local_midnight_ns(date, time_zone)
    rng = rng_for(seed, date, _STREAM_PEOPLE)
    weights = routine_weights(label_visibility(world, n_waypoints, model))
    plans: list[Plan] = []
    brng = rng_for(seed, date, _STREAM_BEHAVIOUR)
    for i, t in enumerate(arrival_times(people, rng, *span.arrivals_s)):
        plans.extend(plan_visit(i, float(t), rng, world, weights, difficulty, brng))
    occluders = world.box_arrays(OCCLUDER_KINDS)
    key_boxes = world.box_arrays(("key",))
    # Robots have their own random streams: planning them first changes none of the draws.
    rdays = [plan_robot_day(f"robot_{r + 1}", r, world, n_waypoints,
                            rng_for(seed, date, _STREAM_ROBOT, r), end_s=span.robot_end_s,
                            hold_s=span.midnight_s, home_s=span.home_s,
                            state_period_s=state_period_s)
             for r in range(robots)]
    if span.midnight_s is not None:
        night = _night_visitor(rdays[0], span.midnight_s, world, model, occluders,
                               rng_for(seed, date, _STREAM_NIGHT))
        plans += [night] if night is not None else []
    frames = []
    for plan in plans:
        f = np.arange(int(np.ceil(plan.t_start / log_period)),
                      int(np.floor(plan.t_end / log_period)) + 1)
        if len(f) == 0:  # a visit shorter than one logged frame
            continue
        joints, heading = pose_sequence(plan, Dimensions.draw(plan.height, rng), f * log_period,
                                        float(rng.uniform(0, 2 * np.pi)))
        frames.append(PersonFrames(plan.person_id, f, joints, heading))
    recordings = []
    for r, rday in enumerate(rdays):
        srng = rng_for(seed, date, _STREAM_SENSING, r)
        tracks: list[Track] = []
        for k, s in enumerate(rday.sessions):
            span = (int(np.ceil(s.t0 / log_period)), int(np.ceil(s.t1 / log_period)))
            tracks += sense_session(frames, s.camera, span, model, occluders, log_period, k,
                                    srng, len(tracks), difficulty, key_boxes)
        tracks.sort(key=lambda tr: (int(tr.frame[0]), tr.uuid))
        anns = annotate(plans, tracks, midnight_ns, log_period, difficulty,
                        rng_for(seed, date, _STREAM_ANNOTATOR, r))
        clouds = []
        if sweeps:
            wrng = rng_for(seed, date, _STREAM_SWEEP, r)
            clouds = [cast_view(world, v.camera, v.t, model, wrng) for v in rday.sweep]
        recordings.append(RobotRecording(rday, tracks, anns, clouds))
    return DayResult(date, seed, midnight_ns, log_period, plans, recordings, time_zone, frames)


def _night_visitor(rday: RobotDay, midnight_s: float, world: World, model: CameraModel,
                   occluders: tuple[np.ndarray, np.ndarray], rng: np.random.Generator
                   ) -> Plan | None:
    """The late visitor who stands in view of ``rday``'s robot across local midnight.

    None when no session covers midnight or nothing is in full view from its waypoint.
    """
    session = next((s for s in rday.sessions if s.t0 <= midnight_s < s.t1), None)
    if session is None:
        return None
    found = night_spot(world, session.camera, model, occluders)
    if found is None:
        return None
    spot, facing = found
    arrive = midnight_s - float(rng.uniform(*NIGHT_ARRIVAL_S))
    until = midnight_s + float(rng.uniform(*NIGHT_STAY_S))
    return plan_night_visit(NIGHT_VISITOR_ID, arrive, spot, until,
                            facing + float(rng.normal(0.0, 0.4)), rng, world)


def annotate(plans: list[Plan], tracks: list[Track], midnight_ns: int, log_period: float,
             difficulty: Difficulty | None = None, rng: np.random.Generator | None = None
             ) -> list[Annotation]:
    """Label the clips an annotator watching the recordings would label.

    A labelled episode is annotated in the track of that person that covers most of it, when
    that track holds at least half of the episode's frames (a quarter with ``partial_views``:
    an activity seen only in passing goes unlabelled, as in the paper's data). With
    ``boundary_noise`` each boundary is off by a normal error (``rng``), as a volunteer marks it.
    """
    difficulty = difficulty or Difficulty()
    share = knobs.ANNOTATED_SHARE[difficulty.partial_views]
    noise = (knobs.BOUNDARY_SIGMA_S / log_period, knobs.BOUNDARY_MAX_S / log_period) \
        if difficulty.boundary_noise else None
    rng = rng or np.random.default_rng(0)
    by_person: dict[int, list[Track]] = {}
    for tr in tracks:
        by_person.setdefault(tr.person_id, []).append(tr)
    out = []
    for plan in plans:
        for ep in plan.episodes:
            if ep.label is None or plan.person_id not in by_person:
                continue
            ann = _annotate_episode(ep, plan.person_id, by_person[plan.person_id], midnight_ns,
                                    log_period, share, noise, rng)
            if ann is not None:
                out.append(ann)
    out.sort(key=lambda a: (a.start_ns, a.uuid))
    return out


def _annotate_episode(ep: Episode, person_id: int, tracks: list[Track], midnight_ns: int,
                      log_period: float, share: float, noise: tuple[float, float] | None,
                      rng: np.random.Generator) -> Annotation | None:
    f0, f1 = int(np.ceil(ep.t0 / log_period)), int(np.floor(ep.t1 / log_period))
    needed = max(f1 - f0 + 1, 1)
    best, best_idx = None, np.array([], dtype=int)
    for tr in tracks:
        idx = np.flatnonzero((tr.frame >= f0) & (tr.frame <= f1))
        if len(idx) > len(best_idx):
            best, best_idx = tr, idx
    if best is None or len(best_idx) < max(2, needed * share):
        return None
    a, b = int(best_idx[0]), int(best_idx[-1])
    if noise is not None:
        sigma, most = noise
        da, db = np.round(np.clip(rng.normal(0.0, sigma, 2), -most, most)).astype(int)
        a = min(max(a + int(da), 0), len(best.frame) - 2)
        b = max(min(b + int(db), len(best.frame) - 1), a + 1)
    stamp = midnight_ns + np.round(best.frame[[a, b]] * log_period * 1e9).astype(np.int64)
    return Annotation(best.uuid, ep.label or "", int(stamp[0]), int(stamp[1]), a, b, person_id,
                      ep.target)
