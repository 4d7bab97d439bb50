"""A robot's day: a sweep at the start, then observation sessions at its waypoints.

The robot stands still while it observes (the source paper keeps only observations of a static
robot, because localisation is unreliable while moving) and drives between waypoints, its
pan-tilt head turning on the way. Its pose and pan-tilt state are sampled at 1 Hz while static
and at 5 Hz while moving; those samples are what the logs carry (/tf, robot pose, joint states).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from simulate.behaviour import DAY_END_S, DAY_START_S
from simulate.geometry import CameraPose
from simulate.world import Waypoint, World

DRIVE_SPEED = 0.4  # m/s
SETTLE_S = 15.0  # seconds to start and stop a drive and settle the pan-tilt head
SWEEP_POSE = (3.0, 3.3, 0.0)  # x, y, yaw of the morning sweep, the middle of the room
SWEEP_PANS = tuple(np.deg2rad(a) for a in range(-180, 180, 45))
SWEEP_TILTS = (0.5, 0.02)
SWEEP_VIEW_S = 4.0  # seconds per sweep view
SWEEP_START_S = DAY_START_S - 20 * 60.0  # 07:40
HOLD_BEFORE_S, HOLD_AFTER_S = 15 * 60.0, 10 * 60.0  # the session held through hold_s
HOME_S = 2 * 60.0  # the drive back to the sweep pose before the next day (around the clock)


@dataclass(frozen=True)
class Session:
    """The robot static at a waypoint, observing.

    Parameters
    ----------
    waypoint : Waypoint
    t0, t1 : float
        Seconds after midnight, half-open ``[t0, t1)``.
    """

    waypoint: Waypoint
    t0: float
    t1: float

    @property
    def camera(self) -> CameraPose:
        """The camera pose during the session."""
        w = self.waypoint
        return CameraPose(w.x, w.y, w.yaw, w.pan, w.tilt)


@dataclass(frozen=True)
class SweepView:
    """One view of the morning sweep: the robot static, the camera at one pan-tilt angle."""

    camera: CameraPose
    t: float


@dataclass(frozen=True)
class RobotDay:
    """What one robot does in one day.

    Attributes
    ----------
    name : str
        Robot name, e.g. ``robot_1``.
    sweep : tuple of SweepView
    sessions : tuple of Session
    state_t : ndarray of shape (k,)
        Sample times of the robot state, seconds after midnight.
    state : ndarray of shape (k, 5)
        x, y, yaw (metres, radians), pan, tilt (radians) at ``state_t``.
    """

    name: str
    sweep: tuple[SweepView, ...]
    sessions: tuple[Session, ...]
    state_t: np.ndarray
    state: np.ndarray


def plan_robot_day(name: str, index: int, world: World, n_waypoints: int,
                   rng: np.random.Generator, *, end_s: float = DAY_END_S,
                   hold_s: float | None = None, home_s: float | None = None,
                   state_period_s: float = 1.0) -> RobotDay:
    """Schedule a robot's day.

    Parameters
    ----------
    name : str
        Robot name.
    index : int
        Robot number from 0; robot k starts its round at waypoint k, so a fleet spreads out.
    world : World
    n_waypoints : int
        How many of the world's waypoints it uses (3 to 6).
    rng : numpy Generator
    end_s : float
        No session starts after this, seconds after midnight; the last one ends at most five
        minutes later (or by ``home_s - 2 min``).
    hold_s : float, optional
        An instant (seconds after midnight) the robot must be observing through: a session that
        would end less than 15 minutes before it, or before 10 minutes after it, is held at its
        waypoint until 10 minutes after it (deployments hold through local midnight).
    home_s : float, optional
        Drive back to the sweep pose and arrive there by this time (a deployment around the
        clock, whose next day starts with the sweep).
    state_period_s : float
        Seconds between state samples while static.

    Returns
    -------
    RobotDay
    """
    wps = world.waypoints[:n_waypoints]
    mean_share = float(np.mean([w.share for w in wps]))
    sx, sy, syaw = SWEEP_POSE
    views = []
    t = SWEEP_START_S
    for tilt in SWEEP_TILTS:
        for pan in SWEEP_PANS:
            views.append(SweepView(CameraPose(sx, sy, syaw, float(pan), float(tilt)), t + 2.0))
            t += SWEEP_VIEW_S
    # Knots of the state: (time, x, y, yaw, pan, tilt); static spans get two knots.
    knots = [(SWEEP_START_S, sx, sy, syaw, views[0].camera.pan, views[0].camera.tilt)]
    for v in views:
        c = v.camera
        knots += [(v.t - 1.0, sx, sy, syaw, c.pan, c.tilt),
                  (v.t + 1.0, sx, sy, syaw, c.pan, c.tilt)]
    pos = np.array([sx, sy])
    t = max(t, DAY_START_S - 5 * 60.0)
    sessions = []
    k = index % len(wps)
    last = end_s + 5 * 60.0 if home_s is None else min(end_s + 5 * 60.0, home_s - HOME_S)
    while t < end_s:
        wp = wps[k]
        drive = float(np.hypot(wp.x - pos[0], wp.y - pos[1])) / DRIVE_SPEED + SETTLE_S
        t0 = t + drive
        t1 = min(t0 + 60.0 * 30.0 * wp.share / mean_share * float(rng.uniform(0.7, 1.3)),
                 last)
        if hold_s is not None and hold_s - HOLD_BEFORE_S <= t1 < hold_s + HOLD_AFTER_S:
            # Sessions are back to back (drives take well under 5 minutes), so the one that
            # would end around hold_s started over 10 minutes before it: hold it through.
            t1 = min(hold_s + HOLD_AFTER_S, last)
        if t0 >= t1:
            break
        sessions.append(Session(wp, t0, t1))
        knots += [(t0, wp.x, wp.y, wp.yaw, wp.pan, wp.tilt),
                  (t1, wp.x, wp.y, wp.yaw, wp.pan, wp.tilt)]
        pos = np.array([wp.x, wp.y])
        t = t1
        k = (k + 1) % len(wps)
    if home_s is not None:
        # Back to the sweep pose, the head as the sweep starts it, one second before home_s.
        knots.append((home_s - 1.0, sx, sy, syaw, views[0].camera.pan, views[0].camera.tilt))
    kn = np.array(knots)
    # Unwrap yaw so a drive turns the short way.
    kn[:, 3] = np.unwrap(kn[:, 3])
    state_t = _sample_times(kn[:, 0], sessions, views, state_period_s)
    state = np.stack([np.interp(state_t, kn[:, 0], kn[:, i]) for i in range(1, 6)], -1)
    state[:, 2] = (state[:, 2] + np.pi) % (2 * np.pi) - np.pi
    return RobotDay(name, tuple(views), tuple(sessions), state_t, state)


def _sample_times(knot_t: np.ndarray, sessions: list[Session],
                  views: list[SweepView], period_s: float = 1.0) -> np.ndarray:
    """Every ``period_s`` everywhere, 5 Hz outside static spans, and every knot itself."""
    t0, t1 = float(knot_t[0]), float(knot_t[-1])
    coarse = np.arange(np.ceil(t0 / period_s) * period_s, t1, period_s)
    fine = np.arange(np.ceil(t0 * 5) / 5, t1, 0.2)
    static = np.zeros(len(fine), dtype=bool)
    for s in sessions:
        static |= (fine > s.t0) & (fine < s.t1)
    for v in views:
        static |= (fine > v.t - 1.0) & (fine < v.t + 1.0)
    t = np.unique(np.round(np.r_[coarse, fine[~static], knot_t], 6))
    return t


def session_at(day: RobotDay, t: np.ndarray) -> np.ndarray:
    """Index of the session each time falls in, -1 where the robot is not observing.

    Parameters
    ----------
    day : RobotDay
    t : ndarray of shape (n,)
        Seconds after midnight.

    Returns
    -------
    ndarray of int, shape (n,)
    """
    out = np.full(len(t), -1)
    for i, s in enumerate(day.sessions):
        out[(t >= s.t0) & (t < s.t1)] = i
    return out
