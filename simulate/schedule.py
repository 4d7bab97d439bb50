"""Which hours of a local day are simulated, per output layout, and the night visitor's spot.

Times are seconds after local midnight, counted on the UTC timeline (:mod:`simulate.clock`);
``day_s`` is the day's length (86400 s, or 23 or 25 hours on a daylight-saving day), so
``day_s`` is the next local midnight.

- ``daily`` (one file per robot and day): visitors arrive 08:00 to 18:00, the robot sweeps at
  07:40 and observes until about 18:05.
- ``deployment``: the same morning, but visitors keep coming into the night (the evening tail of
  :func:`simulate.behaviour.arrival_rate`) until 00:45, and the robot observes until about
  01:00 the next day. One late visitor comes just before midnight and stands where the robot,
  held at its waypoint through midnight, watches: so an observation crosses local midnight
  nearly every day. The next day's recording starts at its 07:40 sweep: days do not overlap.
- ``deployment`` around the clock: a day is the window ``[07:40 D, 07:40 D+1)`` from one
  morning sweep to the next, local midnight inside it. Visitors arrive over the whole window
  (few at night), the robot observes through the night and drives back to the sweep pose in the
  window's last two minutes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from simulate.behaviour import DAY_END_S, DAY_START_S
from simulate.geometry import CameraModel, CameraPose, segment_hits_boxes
from simulate.robot import SWEEP_START_S
from simulate.world import World

#: Deployment recordings run until this long after the next local midnight.
TAIL_S = 3600.0
#: ... and visitors arrive until this long after it.
ARRIVALS_TAIL_S = 45 * 60.0
#: The night visitor arrives this many seconds before midnight, and stands until after it.
NIGHT_ARRIVAL_S = (150.0, 240.0)
NIGHT_STAY_S = (60.0, 150.0)
#: A standing person is seen well at these depths, metres.
_NIGHT_DEPTH = (1.2, 3.8)
_BODY_HEIGHTS = (0.85, 1.1, 1.65)  # hips, torso, head: the tracker needs the upper body


@dataclass(frozen=True)
class DaySpan:
    """The simulated part of one local day.

    Attributes
    ----------
    arrivals_s : tuple of (float, float)
        Visitors arrive in ``[start, stop)``, seconds after midnight.
    robot_end_s : float
        No robot session starts after this (see :func:`simulate.robot.plan_robot_day`).
    midnight_s : float or None
        The next local midnight, which the robots observe through and a night visitor
        straddles; None for the daily layout.
    home_s : float or None
        Robots are back at the sweep pose by then (around the clock), else None.
    """

    arrivals_s: tuple[float, float]
    robot_end_s: float
    midnight_s: float | None = None
    home_s: float | None = None


#: The daily layout's day (the working day, as the simulator always did).
DAILY = DaySpan((DAY_START_S, DAY_END_S), DAY_END_S)


def deployment_span(day_s: float, around_the_clock: bool) -> DaySpan:
    """The simulated part of a deployment's day of length ``day_s`` seconds."""
    if around_the_clock:
        stop = day_s + SWEEP_START_S
        return DaySpan((SWEEP_START_S, stop), stop, day_s, stop)
    return DaySpan((DAY_START_S, day_s + ARRIVALS_TAIL_S), day_s + TAIL_S, day_s)


def night_spot(world: World, camera: CameraPose, model: CameraModel,
               occluders: tuple[np.ndarray, np.ndarray]
               ) -> tuple[tuple[float, float], float] | None:
    """A floor spot where a standing person is in full view of ``camera``, and the way to face it.

    Candidates are the walking graph's nodes and the key objects' standing spots; a spot
    qualifies when hips, torso and head of a person standing there are in the frustum, at a
    depth the tracker works well at, and not hidden by furniture. The one nearest the middle of
    the image wins.

    Parameters
    ----------
    world : World
    camera : CameraPose
    model : CameraModel
    occluders : tuple of ndarray of shape (b, 3)
        Corners of the boxes that hide people.

    Returns
    -------
    tuple of ((x, y), facing) or None
        The spot (metres), the direction towards the camera (radians); None if no spot
        qualifies.
    """
    lo, hi = occluders
    spots = [tuple(map(float, xy)) for xy in world.nav_nodes]
    spots += [tuple(map(float, o.stand)) for o in world.key_objects.values()]
    best, best_cost = None, np.inf
    for x, y in spots:
        body = np.array([[x, y, z] for z in _BODY_HEIGHTS])
        cam = camera.to_camera(body)
        depth = cam[:, 2]
        if not model.in_view(cam).all() or depth.min() < _NIGHT_DEPTH[0] \
                or depth.max() > _NIGHT_DEPTH[1]:
            continue
        if segment_hits_boxes(camera.origin, body, lo, hi).any():
            continue
        cost = float(np.abs(cam[:, 0] / depth).max())  # off the image centre, tan of the angle
        if cost < best_cost:
            best, best_cost = (x, y), cost
    if best is None:
        return None
    facing = float(np.arctan2(camera.y - best[1], camera.x - best[0]))
    return best, facing
