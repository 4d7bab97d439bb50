"""The simulator's entry point: ``simulate(SimulationParams(...)) -> SimulationSummary``.

Output layout under ``params.out``::

    <out>/<robot>/<YYYY-MM-DD>/<robot>_<YYYY-MM-DD>.mcap     --format mcap (default)
    <out>/<robot>/<YYYY-MM-DD>/<robot>_<YYYY-MM-DD>/          --format rosbag2 (metadata.yaml, .db3)
    <out>/<robot>/<YYYY-MM-DD>/<robot>_<YYYY-MM-DD>.bag       --format rosbag1
    <out>/<robot>/<YYYY-MM-DD>/<YYYY-MM-DD>_<HH:MM:SS>_<uuid>/   --format leeds (DESIGN §5)
    <out>/ground_truth/annotations.csv, observations.csv, key_objects.yaml, summary.json

Robots are named ``robot_1`` ... ``robot_N``. The same parameters give the same bytes.
"""

from __future__ import annotations

import datetime as dt
import logging
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from simulate.activities import LABELS
from simulate.day import DayResult, simulate_day
from simulate.errors import OutputExistsError, SimulationParamsError
from simulate.world import default_world
from simulate.writers import WRITERS
from simulate.writers.ground_truth import GroundTruthWriter

logger = logging.getLogger(__name__)

#: Visitors per day of the default deployment (about 41 of them observed, as in the paper).
DEFAULT_PEOPLE_PER_DAY = 95
FORMATS = tuple(WRITERS)


@dataclass(frozen=True)
class SimulationParams:
    """What to simulate and where to write it.

    Parameters
    ----------
    out : Path
        Output folder; must not exist or be empty.
    days : int
        Number of consecutive days, from ``start_date``.
    start_date : datetime.date
        First day (times are UTC).
    seed : int
        Seed of every random stream.
    format : str
        ``mcap``, ``rosbag2``, ``rosbag1`` or ``leeds``.
    robots : int
        Robots observing the same kitchen.
    people_per_day : int
        Visitors per day (a chat brings one more).
    waypoints : int
        Observation waypoints per robot, 3 to 6.
    frame_rate_hz : float
        Camera frame rate.
    log_every : int
        The logger keeps every ``log_every``-th camera frame.
    sweeps : bool
        Record the morning point-cloud sweeps (not in Leeds folders, which have no place for
        them).
    """

    out: Path
    days: int = 7
    start_date: dt.date = dt.date(2026, 12, 7)
    seed: int = 0
    format: str = "mcap"
    robots: int = 1
    people_per_day: int = DEFAULT_PEOPLE_PER_DAY
    waypoints: int = 4
    frame_rate_hz: float = 30.0
    log_every: int = 8
    sweeps: bool = True

    def __post_init__(self) -> None:
        checks = (
            ("days", 1 <= self.days <= 366, "between 1 and 366"),
            ("robots", 1 <= self.robots <= 8, "between 1 and 8"),
            ("people-per-day", 0 <= self.people_per_day <= 2000, "between 0 and 2000"),
            ("waypoints", 3 <= self.waypoints <= 6, "between 3 and 6"),
            ("frame-rate-hz", 0 < self.frame_rate_hz <= 120, "in (0, 120]"),
            ("log-every", 1 <= self.log_every <= 300, "between 1 and 300"),
            ("format", self.format in FORMATS, f"one of {', '.join(FORMATS)}"),
            ("seed", 0 <= self.seed < 2**63, "a non-negative integer"),
        )
        for name, ok, bound in checks:
            if not ok:
                value = getattr(self, name.replace("-", "_"))
                raise SimulationParamsError(name, value, bound)

    @property
    def log_period(self) -> float:
        """Seconds between logged skeleton frames."""
        return self.log_every / self.frame_rate_hz


@dataclass(frozen=True)
class SimulationSummary:
    """The statistics of a simulated deployment (all robots together).

    Attributes
    ----------
    days, robots : int
    people_visited : int
        Visitors (chat partners included).
    people_observed : int
        Visitors with at least one logged observation.
    observations : int
        Tracks (uuids).
    poses_per_observation_mean, poses_per_observation_std : float
    clips : int
        Annotated activity clips.
    poses_per_clip_mean, poses_per_clip_std : float
    label_counts : dict of str to int
    no_activity_share : float
        Share of observed people with no annotated clip.
    skeleton_messages : int
    cloud_points : int
    files : tuple of str
        Paths written, relative to ``out``.
    """

    days: int
    robots: int
    people_visited: int
    people_observed: int
    observations: int
    poses_per_observation_mean: float
    poses_per_observation_std: float
    clips: int
    poses_per_clip_mean: float
    poses_per_clip_std: float
    label_counts: dict[str, int]
    no_activity_share: float
    skeleton_messages: int
    cloud_points: int
    files: tuple[str, ...] = field(repr=False)

    def to_dict(self) -> dict:
        """A JSON-ready dict (without the file list)."""
        d = asdict(self)
        d.pop("files")
        return d

    def lines(self) -> list[str]:
        """The summary as lines for a terminal."""
        out = [
            f"simulated {self.days} day(s), {self.robots} robot(s): "
            f"{self.people_visited} visitors, {self.people_observed} observed people",
            f"observations: {self.observations}, poses per observation "
            f"mean {self.poses_per_observation_mean:.0f} sd {self.poses_per_observation_std:.0f}"
            " (paper: 287 people, mean 513 sd 588)",
            f"annotated clips: {self.clips}, poses per clip mean {self.poses_per_clip_mean:.0f} "
            f"sd {self.poses_per_clip_std:.0f} (paper: 493 clips, mean 137 sd 190)",
            f"observed people with no labelled activity: {100 * self.no_activity_share:.0f}% "
            "(paper: 27%)",
            "clips per label: " + ", ".join(f"{k} {v}" for k, v in self.label_counts.items()),
            f"skeleton messages: {self.skeleton_messages}, sweep points: {self.cloud_points}, "
            f"files: {len(self.files)}",
        ]
        return out


def _mean_std(values: list[int]) -> tuple[float, float]:
    if not values:
        return 0.0, 0.0
    a = np.asarray(values, dtype=float)
    return float(a.mean()), float(a.std())


def _summarise(days: list[DayResult], params: SimulationParams, files: list[str],
               visited: int, points: int) -> SimulationSummary:
    obs_len, clip_len, labels = [], [], Counter()
    observed, labelled = set(), set()
    messages = 0
    for day in days:
        for rec in day.recordings:
            for tr in rec.tracks:
                obs_len.append(len(tr.frame))
                observed.add((day.date, tr.person_id))
            for a in rec.annotations:
                clip_len.append(a.end_frame - a.start_frame + 1)
                labels[a.label] += 1
                labelled.add((day.date, a.person_id))
            messages += sum(len(tr.frame) for tr in rec.tracks)
    om, osd = _mean_std(obs_len)
    cm, csd = _mean_std(clip_len)
    return SimulationSummary(
        days=params.days, robots=params.robots, people_visited=visited,
        people_observed=len(observed), observations=len(obs_len),
        poses_per_observation_mean=round(om, 3), poses_per_observation_std=round(osd, 3),
        clips=len(clip_len), poses_per_clip_mean=round(cm, 3), poses_per_clip_std=round(csd, 3),
        label_counts={lb: labels.get(lb, 0) for lb in LABELS},
        no_activity_share=round(1 - len(labelled & observed) / max(len(observed), 1), 4),
        skeleton_messages=messages, cloud_points=points, files=tuple(files))


def simulate(params: SimulationParams) -> SimulationSummary:
    """Simulate a deployment and write its logs and ground truth.

    Parameters
    ----------
    params : SimulationParams

    Returns
    -------
    SimulationSummary
        The statistics ``awh simulate`` prints (also written to ``ground_truth/summary.json``).

    Raises
    ------
    OutputExistsError
        ``params.out`` exists and is not empty.
    """
    out = Path(params.out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise OutputExistsError(str(out))
    out.mkdir(parents=True, exist_ok=True)
    world = default_world()
    writer = WRITERS[params.format]
    truth = GroundTruthWriter(out / "ground_truth")
    files: list[str] = []
    kept: list[DayResult] = []
    visited = points = 0
    # Leeds folders have no place for point clouds (DESIGN §5): no sweeps to cast.
    sweeps = params.sweeps and params.format != "leeds"
    for d in range(params.days):
        date = params.start_date + dt.timedelta(days=d)
        day = simulate_day(date, seed=params.seed, people=params.people_per_day,
                           robots=params.robots, n_waypoints=params.waypoints,
                           log_period=params.log_period, sweeps=sweeps, world=world)
        visited += len(day.plans)
        for rec in day.recordings:
            day_dir = out / rec.day.name / date.isoformat()
            files += [str(p.relative_to(out)) for p in writer(day_dir, day, rec)]
        truth.add_day(day)
        # Keep only what the statistics need, not the bodies, to bound memory over long runs.
        for rec in day.recordings:
            points += sum(len(c.xyz) for c in rec.clouds)
            rec.clouds = []
            for tr in rec.tracks:
                tr.cam = tr.truth = tr.conf = np.zeros(0)
        day.plans = []
        kept.append(day)
        logger.info("simulated %s: %d visitors, %d observations", date.isoformat(),
                    len(day.plans), sum(len(r.tracks) for r in day.recordings))
    summary = _summarise(kept, params, files, visited, points)
    files += [str(p.relative_to(out)) for p in truth.finish(world, summary.to_dict())]
    return SimulationSummary(**{**summary.__dict__, "files": tuple(files)})

