"""Robot deployment simulator: realistic robot logs (MCAP, rosbag, Leeds) with ground truth.

Use::

    from simulate import SimulationParams, simulate

    summary = simulate(SimulationParams(out=Path("demo"), days=7, seed=0))
    print("\n".join(summary.lines()))

Modules, one job each: :mod:`~simulate.world` (the kitchen, its key objects, the waypoints),
:mod:`~simulate.activities` (activity classes, hand motions, routines),
:mod:`~simulate.behaviour` (people's visits), :mod:`~simulate.body` (15-joint kinematics),
:mod:`~simulate.robot` (a robot's day), :mod:`~simulate.sensing` (the skeleton tracker and its
failures), :mod:`~simulate.sweeps` (point clouds), :mod:`~simulate.day` (one day in memory),
:mod:`~simulate.encoding` and :mod:`~simulate.streams` (serialised topics),
:mod:`~simulate.writers` (MCAP, rosbag2, rosbag1, Leeds, ground truth) and :mod:`~simulate.api`
(the entry point and the output layout).
"""

from simulate.api import (
    DEFAULT_PEOPLE_PER_DAY,
    FORMATS,
    SimulationParams,
    SimulationSummary,
    simulate,
)
from simulate.errors import OutputExistsError, SimulateError, SimulationParamsError

__all__ = [
    "DEFAULT_PEOPLE_PER_DAY",
    "FORMATS",
    "OutputExistsError",
    "SimulateError",
    "SimulationParams",
    "SimulationParamsError",
    "SimulationSummary",
    "simulate",
]
