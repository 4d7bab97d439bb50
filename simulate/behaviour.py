"""People's visits: when they come, where they walk, what they do, and when they leave.

A visit is planned as knots, headings and hand events (:mod:`simulate.planner`); the body model
(:mod:`simulate.body`) turns a plan into joint positions at any frame times, all at once.

Visitors come through the working day with peaks at the morning coffee, lunch and afternoon tea.
About a quarter of them do no labelled activity: they walk past, wait, chat or make a phone call.
Rare one-off behaviours (cutting a birthday cake, watering the plant...) happen now and then.
"""

from __future__ import annotations

import numpy as np

from simulate import difficulty as knobs
from simulate.activities import CLASSES, NO_ACTIVITY_SHARE, ROUTINES
from simulate.difficulty import Difficulty
from simulate.planner import Episode, HandEvent, Plan, Planner
from simulate.world import World

__all__ = ["Episode", "HandEvent", "Plan", "arrival_rate", "arrival_times", "plan_night_visit",
           "plan_visit"]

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


def _enter(person_id: int, t: float, rng: np.random.Generator, world: World,
           difficulty: Difficulty | None = None, extra: np.random.Generator | None = None
           ) -> tuple[Plan, Planner, str]:
    """A visitor coming in through a random entrance: the plan, its planner, the entrance."""
    entrances = list(world.entrances)
    entry = entrances[int(rng.integers(len(entrances)))]
    plan = Plan(person_id, float(np.clip(rng.normal(1.72, 0.09), 1.5, 2.0)))
    outside, inside = world.entrances[entry]
    p = Planner(plan, rng, world, t, outside, difficulty, extra)
    p.walk_to(inside)
    return plan, p, entry


def _nests(p: Planner, first: str, then: str) -> bool:
    """Whether the routine's next activity ``then`` is done in the middle of ``first``."""
    if not p.difficulty.interruptions:
        return False
    _, _, a = p.stand_of(CLASSES[first])
    _, _, b = p.stand_of(CLASSES[then])
    return bool(np.hypot(*(a - b)) < knobs.NEST_DISTANCE_M and p.extra.random() < knobs.NEST_PROB)


def plan_visit(person_id: int, t: float, rng: np.random.Generator, world: World,
               weights: np.ndarray, difficulty: Difficulty | None = None,
               extra: np.random.Generator | None = None) -> list[Plan]:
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
    difficulty : Difficulty, optional
        Whether activities share objects and get interrupted or nested (default: none).
    extra : numpy Generator, optional
        The stream those choices are drawn from.

    Returns
    -------
    list of Plan
    """
    plan, p, entry = _enter(person_id, t, rng, world, difficulty, extra)
    entrances = list(world.entrances)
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
        skip = False
        for k, name in enumerate(routine):
            if skip:
                skip = False
                continue
            if name == "opening_double_doors":
                exit_ = "double_door"
            if name in ("use_kettle", "take_tea_coffee") and rng.random() < 0.35:
                p.act(CLASSES["take_cup_from_shelves"])
            then = routine[k + 1] if k + 1 < len(routine) else None
            if then is not None and then != "opening_double_doors" and _nests(p, name, then):
                p.act(CLASSES[name], nested=CLASSES[then])
                skip = True
            else:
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


def _chat(p: Planner, partner_id: int, rng: np.random.Generator, world: World) -> Plan:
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
    q = Planner(partner, rng, world, p.t - 20.0 * float(rng.random()), outside)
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
    plan, p, entry = _enter(person_id, t, rng, world)
    outside, inside = world.entrances[entry]
    p.walk_to(spot)
    p.stand(max(until - p.t, 1.0), facing)
    p.walk_to(inside)
    p.walk_to(outside)
    return plan
