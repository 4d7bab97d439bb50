"""Building a visit's plan: knots to walk along, headings, hand events, episodes.

A plan is *knots*: times and floor positions that the body follows by linear interpolation
(walking between them, standing where two knots share a position), heading knots, and hand
events towards targets in the map frame. :class:`Planner` appends to one plan step by step;
:mod:`simulate.behaviour` decides the steps.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from simulate import difficulty as knobs
from simulate.activities import SHARED, ActivityClass, Phase
from simulate.difficulty import Difficulty
from simulate.world import World


@dataclass(frozen=True)
class HandEvent:
    """One hand moving to a target and back.

    Parameters
    ----------
    t0, t1 : float
        Start and end, seconds after midnight; the hand ramps in and out inside the interval.
    hand : int
        0 left, 1 right.
    p0, p1 : ndarray of shape (3,)
        Target at the start and end (linear drift). Map frame, metres; with ``body`` they are
        chest-relative (forward, left, up) metres.
    amplitude : ndarray of shape (3,)
        Oscillation amplitude (map frame; body frame with ``body``), metres.
    frequency : float
        Oscillation frequency, Hz.
    body : bool
        Targets are chest-relative.
    """

    t0: float
    t1: float
    hand: int
    p0: np.ndarray
    p1: np.ndarray
    amplitude: np.ndarray
    frequency: float
    body: bool


@dataclass(frozen=True)
class Episode:
    """An activity done during a visit (labelled or not)."""

    name: str
    label: str | None
    target: str
    t0: float
    t1: float


@dataclass
class Plan:
    """A person's whole visit.

    Attributes
    ----------
    person_id : int
        Unique within the day.
    height : float
        Body height, metres.
    knot_t, knot_xy : ndarray of shape (k,), (k, 2)
        Position knots (seconds after midnight; metres).
    head_t, head_a : ndarray of shape (h,)
        Heading knots (seconds; radians, unwrapped).
    events : list of HandEvent
    episodes : list of Episode
    """

    person_id: int
    height: float
    knot_t: list[float] = field(default_factory=list)
    knot_xy: list[tuple[float, float]] = field(default_factory=list)
    head_t: list[float] = field(default_factory=list)
    head_a: list[float] = field(default_factory=list)
    events: list[HandEvent] = field(default_factory=list)
    episodes: list[Episode] = field(default_factory=list)

    @property
    def t_start(self) -> float:
        """Arrival, seconds after midnight."""
        return self.knot_t[0]

    @property
    def t_end(self) -> float:
        """Departure, seconds after midnight."""
        return self.knot_t[-1]


class Planner:
    """Builds one plan step by step: walk, face, stand, act.

    ``rng`` draws the visit; ``difficulty`` says whether activities use their neighbours'
    objects and get interrupted, drawn from ``extra`` (its own stream, so that turning them
    off leaves the rest of the day as it is).
    """

    def __init__(self, plan: Plan, rng: np.random.Generator, world: World, t: float,
                 start: tuple[float, float], difficulty: Difficulty | None = None,
                 extra: np.random.Generator | None = None) -> None:
        self.plan, self.rng, self.world = plan, rng, world
        self.difficulty = difficulty or Difficulty.none()
        self.extra = extra or np.random.default_rng(0)
        self.t = t
        self.xy = np.asarray(start, dtype=float)
        self.heading = 0.0
        self.speed = float(np.clip(rng.normal(1.15, 0.15), 0.7, 1.6))
        self.active = 1 if rng.random() < 0.85 else 0  # right-handed mostly
        self._knot(self.t, self.xy)

    def _knot(self, t: float, xy: np.ndarray) -> None:
        self.plan.knot_t.append(t)
        self.plan.knot_xy.append((float(xy[0]), float(xy[1])))

    def _face(self, t: float, angle: float) -> None:
        # Unwrap against the previous heading so interpolation turns the short way.
        if self.plan.head_a:
            prev = self.plan.head_a[-1]
            angle = prev + (angle - prev + np.pi) % (2 * np.pi) - np.pi
        self.plan.head_t.append(t)
        self.plan.head_a.append(angle)
        self.heading = angle

    def walk_to(self, goal: tuple[float, float]) -> None:
        """Walk along the world's path graph to a floor point."""
        path = self.world.path((self.xy[0], self.xy[1]), goal)
        for corner in path[1:]:
            d = corner - self.xy
            dist = float(np.hypot(*d))
            if dist < 1e-3:
                continue
            dt = dist / self.speed
            self._face(self.t + min(0.3, dt / 2), float(np.arctan2(d[1], d[0])))
            self.t += dt
            self.xy = corner.astype(float)
            self._knot(self.t, self.xy)
            self._face(self.t, self.heading)

    def stand(self, seconds: float, facing: float | None = None) -> None:
        """Stand still (turning to ``facing`` in the first 0.6 s)."""
        if facing is not None:
            self._face(self.t + min(0.6, seconds / 2), facing)
        self.t += seconds
        self._knot(self.t, self.xy)
        self._face(self.t, self.heading)

    def stand_of(self, cls: ActivityClass) -> tuple[str, np.ndarray, np.ndarray]:
        """Where ``cls`` happens from here: its target, interaction point (3,), floor spot (2,)."""
        world = self.world
        target = cls.target
        if target == "waste_bin":
            bins = ("waste_bin_1", "waste_bin_2")
            target = min(bins, key=lambda b: np.hypot(*(np.array(world.key_objects[b].stand)
                                                        - self.xy)))
        if target in world.key_objects:
            obj = world.key_objects[target]
            return target, np.array(obj.interaction), np.array(obj.stand, dtype=float)
        if target == "here":
            point = np.r_[self.xy + 0.5 * np.array([np.cos(self.heading), np.sin(self.heading)]),
                          1.0]
            return target, point, self.xy.copy()
        point = np.array(world.places[target])
        return target, point, _stand_for(point)

    def act(self, cls: ActivityClass, nested: ActivityClass | None = None) -> None:
        """Walk to where ``cls`` happens, face it, do its hand motions.

        With ``nested``, that activity is done in the middle of this one (both are annotated,
        this one's clip spanning the other's); with ``interruptions`` on, an activity may be
        paused half-way instead.
        """
        rng, extra, on = self.rng, self.extra, self.difficulty
        target, point, stand = self.stand_of(cls)
        second = SHARED.get(cls.name) if on.shared_objects else None
        if second is not None:
            obj = self.world.key_objects[second[0]]
            stand = stand + knobs.SHARED_STAND_TOWARDS * (np.array(obj.stand) - stand)
        # People do not stand on the same spot twice: a few centimetres of jitter.
        stand = stand + rng.normal(0.0, 0.06, 2)
        if on.shared_objects:
            stand = stand + extra.normal(0.0, knobs.SHARED_STAND_SIGMA_M, 2)
        if np.hypot(*(stand - self.xy)) > 0.05:
            self.walk_to((float(stand[0]), float(stand[1])))
        duration = float(cls.median_s * np.exp(rng.normal(0.0, cls.sigma)))
        if on.interruptions and cls.label is not None:
            duration *= knobs.OWN_DURATION_SHARE
        # People mostly use their dominant hand, but not always.
        active = self.active if rng.random() > 0.2 else 1 - self.active
        facing = _facing(stand, point)
        turn = min(0.6, duration / 3)
        self._face(self.t + turn, facing)
        t0 = self.t + turn
        events = _phase_events(cls.phases, point, stand, active, rng)
        if second is not None:
            other = np.array(self.world.key_objects[second[0]].interaction)
            events += _phase_events(second[1], other, stand, active, rng)
        split = None
        if nested is not None or (on.interruptions and extra.random() < knobs.INTERRUPT_PROB):
            split = float(extra.uniform(0.3, 0.7))
        if split is None:
            self._emit(events, t0, duration, 0.0, 1.0, 0.0)
            pause = 0.0
        else:
            self._emit(events, t0, duration, 0.0, split, 0.0)
            self.t = t0 + split * duration
            self._knot(self.t, self.xy)
            self._face(self.t, self.heading)
            began = self.t
            if nested is not None:
                self.act(nested)
                self.walk_to((float(stand[0]), float(stand[1])))
            else:
                self._pause(float(knobs.INTERRUPT_S * np.exp(extra.normal(0.0, 0.6))))
            self._face(self.t + 0.6, facing)
            pause = self.t + 0.6 - began
            self._emit(events, t0, duration, split, 1.0, pause)
        self.plan.episodes.append(Episode(cls.name, cls.label, target, t0,
                                          t0 + duration + pause))
        self.t = t0 + duration + pause
        self._knot(self.t, self.xy)
        self._face(self.t, self.heading)

    def _pause(self, seconds: float) -> None:
        """A look at the phone, turned half away from what one was doing."""
        turn = float(self.extra.choice([-1.0, 1.0]) * self.extra.uniform(0.6, 1.6))
        self._face(self.t + 0.6, self.heading + turn)
        self.plan.events.append(HandEvent(
            self.t + 0.5, self.t + seconds - 0.3, self.active, np.array(_PHONE),
            np.array(_PHONE), np.zeros(3), 0.0, True))
        self.stand(seconds)

    def _emit(self, events: list[_PhaseEvent], t0: float, duration: float, lo: float,
              hi: float, shift: float) -> None:
        """The part ``[lo, hi)`` (fractions of the duration) of each phase, ``shift`` s later."""
        for ev in events:
            a, b = max(ev.start, lo), min(ev.end, hi)
            if b <= a:
                continue
            span = max(ev.end - ev.start, 1e-9)
            p_a = ev.p0 + (ev.p1 - ev.p0) * (a - ev.start) / span
            p_b = ev.p0 + (ev.p1 - ev.p0) * (b - ev.start) / span
            self.plan.events.append(HandEvent(
                t0 + a * duration + shift, t0 + b * duration + shift, ev.hand, p_a, p_b,
                ev.amplitude, ev.frequency, ev.body))


@dataclass(frozen=True)
class _PhaseEvent:
    """A hand event of an activity before it is placed in time (fractions of its duration)."""

    start: float
    end: float
    hand: int
    p0: np.ndarray
    p1: np.ndarray
    amplitude: np.ndarray
    frequency: float
    body: bool


_PHONE = (0.35, -0.05, -0.05)  # chest-relative: a phone held before the chest


def _facing(stand: np.ndarray, point: np.ndarray) -> float:
    d = point[:2] - stand
    return float(np.arctan2(d[1], d[0]))


def _phase_events(phases: tuple[Phase, ...], point: np.ndarray, stand: np.ndarray,
                  active: int, rng: np.random.Generator) -> list[_PhaseEvent]:
    """The hand events of ``phases`` at an object's interaction ``point``, done from ``stand``."""
    u = np.r_[stand - point[:2], 0.0]
    u /= max(np.linalg.norm(u), 1e-6)  # from the object towards the person
    left = np.array([u[1], -u[0], 0.0])  # the person's left when facing the object
    basis = np.stack([u, left, [0.0, 0.0, 1.0]], 1)
    out = []
    for ph in phases:
        hands = (0, 1) if ph.hand == "both" else (
            active if ph.hand == "active" else 1 - active,)
        for hand in hands:
            side = 1.0 if hand == 0 else -1.0
            # 'both' puts the hands side by side, 8 cm apart.
            spread = 0.04 * side if ph.hand == "both" else 0.0
            shift = np.array([0.0, spread, 0.0])
            off0 = np.array(ph.offset0) + shift
            off1 = np.array(ph.offset1 if ph.offset1 is not None else ph.offset0) + shift
            if ph.body:
                p0, p1, amp = off0, off1, np.array(ph.amplitude)
            else:
                p0, p1 = point + basis @ off0, point + basis @ off1
                amp = np.abs(basis) @ np.array(ph.amplitude)
            out.append(_PhaseEvent(ph.start, ph.end, hand, p0, p1, amp,
                                   ph.frequency * float(rng.uniform(0.8, 1.25)), ph.body))
    return out


def _stand_for(point: np.ndarray) -> np.ndarray:
    """A floor spot 0.55 m from a place, on the room's side of it."""
    centre = np.array([3.5, 2.5])
    d = centre - point[:2]
    return point[:2] + 0.55 * d / np.linalg.norm(d)


