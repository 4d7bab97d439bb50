"""People's visits: when they come, where they walk, what they do, and when they leave.

A visit is planned as *knots*: times and floor positions that the body follows by linear
interpolation (walking between them, standing where two knots share a position), heading knots,
and hand events towards targets in the map frame. The body model (:mod:`simulate.body`) turns a
plan into joint positions at any frame times, all at once.

Visitors come through the working day with peaks at the morning coffee, lunch and afternoon tea.
About a quarter of them do no labelled activity: they walk past, wait, chat or make a phone call.
Rare one-off behaviours (cutting a birthday cake, watering the plant...) happen now and then.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from simulate.activities import CLASSES, NO_ACTIVITY_SHARE, ROUTINES, ActivityClass
from simulate.world import World

#: Working day, seconds after local midnight.
DAY_START_S = 8 * 3600.0
DAY_END_S = 18 * 3600.0

# Daily rhythm of arrivals: (centre hour, width h, weight), plus a flat base.
_PEAKS = ((10.5, 0.6, 1.0), (12.6, 0.7, 1.3), (15.5, 0.6, 0.8))
_BASE = 0.45
# Outside the working day: the base decays into the evening, rises before 08:00, and never
# falls below a small night rate.
_NIGHT_BASE, _EVENING_FALL_H, _MORNING_RISE_H = 0.06, 2.0, 0.75

_ONE_OFFS = ("cut_birthday_cake", "water_the_plant", "read_notice_board", "stretch",
             "pick_up_from_floor", "phone_call")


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


class _Planner:
    """Builds one plan step by step: walk, face, stand, act."""

    def __init__(self, plan: Plan, rng: np.random.Generator, world: World, t: float,
                 start: tuple[float, float]) -> None:
        self.plan, self.rng, self.world = plan, rng, world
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

    def act(self, cls: ActivityClass) -> None:
        """Walk to where ``cls`` happens, face it, do its hand motions."""
        rng, world = self.rng, self.world
        target = cls.target
        if target == "waste_bin":
            bins = ("waste_bin_1", "waste_bin_2")
            target = min(bins, key=lambda b: np.hypot(*(np.array(world.key_objects[b].stand)
                                                        - self.xy)))
        if target in world.key_objects:
            obj = world.key_objects[target]
            point, stand = np.array(obj.interaction), np.array(obj.stand)
        elif target == "here":
            point = np.r_[self.xy + 0.5 * np.array([np.cos(self.heading), np.sin(self.heading)]),
                          1.0]
            stand = self.xy.copy()
        else:
            point = np.array(world.places[target])
            stand = _stand_for(point)
        # People do not stand on the same spot twice: a few centimetres of jitter.
        stand = stand + rng.normal(0.0, 0.06, 2)
        if np.hypot(*(stand - self.xy)) > 0.05:
            self.walk_to((float(stand[0]), float(stand[1])))
        u = np.r_[stand - point[:2], 0.0]
        u /= max(np.linalg.norm(u), 1e-6)  # from the object towards the person
        left = np.array([u[1], -u[0], 0.0])  # the person's left when facing the object
        facing = float(np.arctan2(-u[1], -u[0]))
        duration = float(cls.median_s * np.exp(rng.normal(0.0, cls.sigma)))
        # People mostly use their dominant hand, but not always.
        active = self.active if rng.random() > 0.2 else 1 - self.active
        turn = min(0.6, duration / 3)
        self._face(self.t + turn, facing)
        t0 = self.t + turn
        for ph in cls.phases:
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
                    basis = np.stack([u, left, [0.0, 0.0, 1.0]], 1)
                    p0, p1 = point + basis @ off0, point + basis @ off1
                    amp = np.abs(basis) @ np.array(ph.amplitude)
                self.plan.events.append(HandEvent(
                    t0 + ph.start * duration, t0 + ph.end * duration, hand, p0, p1, amp,
                    ph.frequency * float(rng.uniform(0.8, 1.25)), ph.body))
        self.plan.episodes.append(Episode(cls.name, cls.label, target, t0, t0 + duration))
        self.t = t0 + duration
        self._knot(self.t, self.xy)
        self._face(self.t, self.heading)


def _stand_for(point: np.ndarray) -> np.ndarray:
    """A floor spot 0.55 m from a place, on the room's side of it."""
    centre = np.array([3.5, 2.5])
    d = centre - point[:2]
    return point[:2] + 0.55 * d / np.linalg.norm(d)


def arrival_rate(hours: np.ndarray) -> np.ndarray:
    """The daily rhythm of arrivals (relative rate) at local hours.

    Peaks at 10:30, 12:36 and 15:30 on a flat base through the working day; outside it the base
    falls off into the evening (about a fifth of it by midnight) and rises again before 08:00,
    with a small floor at night (a cleaner, a late worker).

    Parameters
    ----------
    hours : ndarray of shape (n,)
        Hours after local midnight; values past 24 are the next day's.

    Returns
    -------
    ndarray of shape (n,)
    """
    h = hours % 24.0
    start, end = DAY_START_S / 3600.0, DAY_END_S / 3600.0
    evening = _NIGHT_BASE + (_BASE - _NIGHT_BASE) * np.exp(-(h - end) / _EVENING_FALL_H)
    morning = _NIGHT_BASE + (_BASE - _NIGHT_BASE) * np.exp(-(start - h) / _MORNING_RISE_H)
    base = np.where(h > end, evening, np.where(h < start, morning, _BASE))
    return base + sum(w * np.exp(-0.5 * ((h - c) / s) ** 2) for c, s, w in _PEAKS)


def arrival_times(n: int, rng: np.random.Generator, start_s: float = DAY_START_S,
                  end_s: float = DAY_END_S) -> np.ndarray:
    """Arrival times of ``n`` visitors in ``[start_s, end_s)``, sorted, seconds after midnight.

    Drawn from :func:`arrival_rate` by inverting its cumulative distribution on a fine grid.
    The default window is the working day, 08:00 to 18:00; a deployment's longer windows run
    into the night.
    """
    hours = np.linspace(start_s, end_s, 2001) / 3600.0
    cdf = np.cumsum(arrival_rate(hours))
    cdf /= cdf[-1]
    # Arrivals stop 10 minutes before the window ends so nearly every visit ends inside it.
    times = np.interp(rng.random(n), cdf, hours * 3600.0)
    return np.sort(np.minimum(times, end_s - 600.0))


def plan_visit(person_id: int, t: float, rng: np.random.Generator, world: World,
               weights: np.ndarray) -> list[Plan]:
    """Plan one visitor's visit (two plans when they meet someone for a chat).

    Parameters
    ----------
    person_id : int
        Identifier of the visitor; a chat partner gets ``person_id + 100000``.
    t : float
        Arrival, seconds after midnight.
    rng : numpy Generator
    world : World
    weights : ndarray of shape (len(ROUTINES),)
        Routine probabilities (:func:`simulate.activities.routine_weights`).

    Returns
    -------
    list of Plan
    """
    entrances = list(world.entrances)
    entry = entrances[int(rng.integers(len(entrances)))]
    plan = Plan(person_id, float(np.clip(rng.normal(1.72, 0.09), 1.5, 2.0)))
    outside, inside = world.entrances[entry]
    p = _Planner(plan, rng, world, t, outside)
    p.walk_to(inside)
    plans = [plan]
    exit_ = entry if rng.random() < 0.7 else entrances[int(rng.integers(len(entrances)))]

    # Visitors who do nothing are seen less (many walk past), so slightly more of them.
    if rng.random() < NO_ACTIVITY_SHARE * 1.25:
        kind = rng.choice(["walk_past", "idle", "chat", "browse"], p=[0.3, 0.3, 0.2, 0.2])
        if kind == "walk_past":
            exit_ = next(e for e in entrances if e != entry)
        elif kind == "idle":
            spot = world.nav_nodes[int(rng.integers(len(world.nav_nodes)))]
            p.walk_to((float(spot[0]), float(spot[1])))
            p.stand(float(np.exp(rng.normal(np.log(100.0), 1.15))),
                    float(rng.uniform(-np.pi, np.pi)))
            if rng.random() < 0.3:
                p.act(CLASSES["phone_call"])
        elif kind == "chat":
            plans.append(_chat(p, person_id + 100000, rng, world))
        else:  # browse: look around the counter, touch nothing labelled
            p.walk_to((float(rng.uniform(1.3, 3.3)), 3.9))
            p.stand(float(np.exp(rng.normal(np.log(12.0), 0.8))), np.pi / 2)
    else:
        routine = ROUTINES[int(rng.choice(len(ROUTINES), p=weights))]
        for name in routine:
            if name == "opening_double_doors":
                exit_ = "double_door"
            if name in ("use_kettle", "take_tea_coffee") and rng.random() < 0.35:
                p.act(CLASSES["take_cup_from_shelves"])
            p.act(CLASSES[name])
            if name == "use_kettle" and rng.random() < 0.7:  # waiting for the water to boil
                p.stand(float(np.exp(rng.normal(np.log(100.0), 0.6))))
            elif rng.random() < 0.25:
                p.stand(float(np.exp(rng.normal(np.log(8.0), 1.0))))
    if rng.random() < 0.05:
        p.act(CLASSES[_ONE_OFFS[int(rng.integers(len(_ONE_OFFS)))]])
    if rng.random() < 0.4:  # lingers before leaving, chatting or eating
        p.stand(float(np.exp(rng.normal(np.log(50.0), 1.4))))
    outside, inside = world.entrances[exit_]
    p.walk_to(inside)
    p.walk_to(outside)
    return plans


def _chat(p: _Planner, partner_id: int, rng: np.random.Generator, world: World) -> Plan:
    """Two people meet in the room and talk, facing each other; returns the partner's plan."""
    spot = world.nav_nodes[int(rng.integers(len(world.nav_nodes)))]
    p.walk_to((float(spot[0]), float(spot[1])))
    angle = float(rng.uniform(-np.pi, np.pi))
    other_xy = spot + 1.0 * np.array([np.cos(angle), np.sin(angle)])
    duration = float(np.exp(rng.normal(np.log(180.0), 0.9)))
    # The partner arrives at the same time at their spot (from the other door).
    partner = Plan(partner_id, float(np.clip(rng.normal(1.72, 0.09), 1.5, 2.0)))
    entry = list(world.entrances)[int(rng.integers(len(world.entrances)))]
    outside, inside = world.entrances[entry]
    q = _Planner(partner, rng, world, p.t - 20.0 * float(rng.random()), outside)
    q.walk_to(inside)
    q.walk_to((float(other_xy[0]), float(other_xy[1])))
    start = max(p.t, q.t)
    p.stand(start - p.t + 0.01)
    q.stand(start - q.t + 0.01)
    p.stand(duration, angle)
    q.stand(duration, angle + np.pi)
    for planner in (p, q):  # gestures while talking
        for _ in range(int(duration / 15)):
            t0 = start + float(rng.uniform(0, duration - 3))
            planner.plan.events.append(HandEvent(
                t0, t0 + float(rng.uniform(1.0, 3.0)), planner.active,
                np.array([0.3, -0.1, -0.2]), np.array([0.35, 0.05, -0.15]),
                np.array([0.05, 0.05, 0.05]), 1.5, True))
    q.walk_to(inside)
    q.walk_to(outside)
    return partner


def plan_night_visit(person_id: int, t: float, spot: tuple[float, float], until: float,
                     facing: float, rng: np.random.Generator, world: World) -> Plan:
    """A late visitor who comes in, stands at ``spot`` (on the phone, waiting) and leaves.

    Deployment layouts add one each night so that some observation crosses local midnight
    (:mod:`simulate.schedule` picks a spot the robot watches at that time).

    Parameters
    ----------
    person_id : int
    t : float
        Arrival, seconds after midnight.
    spot : tuple of 2 float
        Where they stand, map (x, y), metres.
    until : float
        When they stop standing there, seconds after midnight.
    facing : float
        The direction they face while standing, radians.
    rng : numpy Generator
    world : World

    Returns
    -------
    Plan
    """
    entrances = list(world.entrances)
    entry = entrances[int(rng.integers(len(entrances)))]
    plan = Plan(person_id, float(np.clip(rng.normal(1.72, 0.09), 1.5, 2.0)))
    outside, inside = world.entrances[entry]
    p = _Planner(plan, rng, world, t, outside)
    p.walk_to(inside)
    p.walk_to(spot)
    p.stand(max(until - p.t, 1.0), facing)
    p.walk_to(inside)
    p.walk_to(outside)
    return plan
