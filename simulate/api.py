"""The simulator's entry point: ``simulate(SimulationParams(...)) -> SimulationSummary``.

Output layout under ``params.out``, ``--layout daily`` (the default)::

    <out>/<robot>/<YYYY-MM-DD>/<robot>_<YYYY-MM-DD>.mcap     --format mcap (default)
    <out>/<robot>/<YYYY-MM-DD>/<robot>_<YYYY-MM-DD>/          --format rosbag2 (metadata.yaml, .db3)
    <out>/<robot>/<YYYY-MM-DD>/<robot>_<YYYY-MM-DD>.bag       --format rosbag1
    <out>/<robot>/<YYYY-MM-DD>/<YYYY-MM-DD>_<HH:MM:SS>_<uuid>/   --format leeds (DESIGN §5)

``--format cad120`` writes no robot logs but a CAD-120-shaped dataset, in that dataset's layout
(:mod:`simulate.writers.cad120`; its ground truth in ``<out>/ground_truth/`` differs)::

    <out>/Subject<N>_annotations/<activity>/..., <out>/Subject<N>_rgbd_images/<activity>/<id>/

``--layout deployment`` writes split recordings named after their local start time
(:mod:`simulate.layouts`)::

    <out>/<robot>/<robot>_<YYYY-MM-DD-HH-MM-SS>_<i>.mcap | .bag
    <out>/<robot>/<robot>_<YYYY-MM-DD-HH-MM-SS>/metadata.yaml, ..._<i>.db3      --format rosbag2

and in both layouts::

    <out>/ground_truth/annotations.csv, observations.csv, recordings.csv, frames.parquet,
                       key_objects.yaml, summary.json
                       joints_2d.parquet          with ``images`` only

Robots are named ``robot_1`` ... ``robot_N``. Dates and times of day are local to
``params.time_zone`` (:mod:`simulate.clock`). The same parameters give the same bytes.
"""

from __future__ import annotations

import datetime as dt
import logging
import math
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from simulate.activities import LABELS
from simulate.camera_images import render_recording
from simulate.clock import day_seconds, zone
from simulate.day import DayResult, simulate_day
from simulate.difficulty import Difficulty
from simulate.errors import OutputExistsError, SimulationParamsError
from simulate.layouts import DailyLayout, DeploymentLayout
from simulate.recorder import SplitRule
from simulate.schedule import DAILY, deployment_span
from simulate.tracker_streams import TRACKERS
from simulate.world import default_world
from simulate.writers import WRITERS
from simulate.writers.cad120 import Cad120Options, write_cad120
from simulate.writers.frames import FramesWriter
from simulate.writers.ground_truth import GroundTruthWriter
from simulate.writers.joints_2d import Joints2DWriter

logger = logging.getLogger(__name__)

#: Visitors per day of the default deployment (about 41 of them observed, as in the paper).
DEFAULT_PEOPLE_PER_DAY = 95
#: Formats of robot-day logs (:data:`simulate.writers.WRITERS`) and ``cad120``, a CAD-120-shaped
#: dataset (:mod:`simulate.writers.cad120`).
FORMATS = (*WRITERS, "cad120")
LAYOUTS = ("daily", "deployment")


def _positive_or_none(value: float | None) -> bool:
    return value is None or (isinstance(value, int | float) and math.isfinite(value)
                             and value > 0)


def _known_zone(name: str) -> bool:
    try:
        zone(name)
    except (ValueError, TypeError):
        return False
    return True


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
        First day (a local date in ``time_zone``).
    seed : int
        Seed of every random stream.
    format : str
        ``mcap``, ``rosbag2``, ``rosbag1``, ``leeds`` or ``cad120`` (a CAD-120-shaped dataset:
        only ``seed`` and ``videos_per_activity`` apply to it).
    robots : int
        Robots observing the same kitchen (1 to 16: a fleet; robot k starts its round at
        waypoint k, so beyond the waypoints they double up).
    people_per_day : int
        Visitors per day (a chat brings one more).
    waypoints : int
        Observation waypoints per robot, 3 to 6.
    frame_rate_hz : float
        Camera frame rate.
    log_every : int
        The logger keeps every ``log_every``-th camera frame.
    state_period_s : float
        Seconds between the robot-state samples (/tf, robot pose, pan-tilt) while the robot
        stands still (1 s, as the deployed robots logged; while it moves, 0.2 s). Tests that
        need many days cheaply raise it: the state is most of a log's messages.
    sweeps : bool
        Record the morning point-cloud sweeps (not in Leeds folders, which have no place for
        them).
    time_zone : str
        IANA time zone of the deployment (``Europe/London``): the schedules are local times
        and dates are local dates.
    layout : str
        ``daily`` (one file per robot and day) or ``deployment`` (split recordings, as a
        deployed recorder writes them; not for ``leeds``).
    split_minutes : float or None
        Deployment: a file covers at most this much log time, minutes (None: no limit).
    split_mb : float or None
        Deployment: a file holds at most this much message payload, MB (None: no limit).
    around_the_clock : bool
        Deployment: one recording for the whole deployment, people and robots active through
        the night, rather than one recording per day ending at about 01:00.
    videos_per_activity : int
        ``cad120``: videos of each activity per subject (1 to 20; the dataset has about 3).
    tracker : str
        How the robot logs publish people: ``skeleton`` (the STRANDS skeleton message),
        ``openni`` (openni_tracker's tf frames) or ``azure`` (the Azure Kinect driver's
        markers); not for ``leeds`` or ``cad120`` (:mod:`simulate.tracker_streams`).
    images : bool
        Also log the camera's RGB frames (JPEG, one per logged skeleton frame, drawn from the
        true bodies) and their 2D ground truth (:mod:`simulate.camera_images`); robot logs
        only (mcap, rosbag2, rosbag1). Off by default: rendering costs far more than the
        rest of a day.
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
    state_period_s: float = 1.0
    sweeps: bool = True
    time_zone: str = "UTC"
    layout: str = "daily"
    split_minutes: float | None = 10.0
    split_mb: float | None = None
    around_the_clock: bool = False
    difficulty: Difficulty = field(default_factory=Difficulty)
    videos_per_activity: int = 3
    tracker: str = "skeleton"
    images: bool = False

    def __post_init__(self) -> None:
        checks = (
            ("days", 1 <= self.days <= 366, "between 1 and 366"),
            ("robots", 1 <= self.robots <= 16, "between 1 and 16"),
            ("people-per-day", 0 <= self.people_per_day <= 2000, "between 0 and 2000"),
            ("waypoints", 3 <= self.waypoints <= 6, "between 3 and 6"),
            ("frame-rate-hz", 0 < self.frame_rate_hz <= 120, "in (0, 120]"),
            ("log-every", 1 <= self.log_every <= 300, "between 1 and 300"),
            ("state-period-s", 0.2 <= self.state_period_s <= 60, "between 0.2 and 60"),
            ("format", self.format in FORMATS, f"one of {', '.join(FORMATS)}"),
            ("seed", 0 <= self.seed < 2**63, "a non-negative integer"),
            ("time-zone", _known_zone(self.time_zone),
             "an IANA time zone name such as 'Europe/London'"),
            ("layout", self.layout in LAYOUTS, f"one of {', '.join(LAYOUTS)}"),
            ("split-minutes", _positive_or_none(self.split_minutes), "a positive number or None"),
            ("split-mb", _positive_or_none(self.split_mb), "a positive number or None"),
            ("format", self.layout == "daily" or self.format != "leeds",
             "mcap, rosbag2 or rosbag1 with --layout deployment (Leeds folders are one per "
             "observation, not split recordings)"),
            ("around-the-clock", self.layout == "deployment" or not self.around_the_clock,
             "False with --layout daily (it needs --layout deployment)"),
            ("videos-per-activity", 1 <= self.videos_per_activity <= 20, "between 1 and 20"),
            ("tracker", self.tracker in TRACKERS, f"one of {', '.join(TRACKERS)}"),
            ("tracker", self.tracker == "skeleton" or self.format in ("mcap", "rosbag2",
                                                                      "rosbag1"),
             "skeleton with --format leeds or cad120 (their files hold skeletons only)"),
            ("images", not self.images or self.format in ("mcap", "rosbag2", "rosbag1"),
             "False with --format leeds or cad120 (only robot logs carry camera images)"),
            ("format", self.layout == "daily" or self.format != "cad120",
             "mcap, rosbag2 or rosbag1 with --layout deployment (a CAD-120 set is no robot "
             "recording)"),
        )
        for name, ok, bound in checks:
            if not ok:
                value = getattr(self, name.replace("-", "_"))
                raise SimulationParamsError(name, value, bound)

    @property
    def log_period(self) -> float:
        """Seconds between logged skeleton frames."""
        return self.log_every / self.frame_rate_hz

    @property
    def split_rule(self) -> SplitRule:
        """When a deployment recording starts its next file."""
        return SplitRule(self.split_minutes, self.split_mb)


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
    difficulty : str
        The sources of difficulty simulated (:meth:`simulate.difficulty.Difficulty.spec`).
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
    difficulty: str = "all"
    files: tuple[str, ...] = field(repr=False, default=())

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
            f"difficulty: {self.difficulty}",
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
        skeleton_messages=messages, cloud_points=points, difficulty=params.difficulty.spec(),
        files=tuple(files))


def _simulate_cad120(params: SimulationParams, out: Path) -> SimulationSummary:
    """A CAD-120-shaped set, its counts in the summary's terms: a subject is a visitor, a
    video an observation and an annotated clip, a recording day a day."""
    written = write_cad120(out, params.seed,
                           Cad120Options(videos_per_activity=params.videos_per_activity))
    c = written.counts
    return SimulationSummary(
        days=c["days"], robots=0, people_visited=len(c["subjects"]),
        people_observed=len(c["subjects"]), observations=c["videos"],
        poses_per_observation_mean=c["frames_per_video_mean"],
        poses_per_observation_std=c["frames_per_video_std"], clips=c["videos"],
        poses_per_clip_mean=c["frames_per_video_mean"],
        poses_per_clip_std=c["frames_per_video_std"],
        label_counts=dict(c["videos_per_activity"]), no_activity_share=0.0,
        skeleton_messages=c["frames"], cloud_points=0, difficulty="cad120",
        files=tuple(written.files))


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
    if params.format == "cad120":
        return _simulate_cad120(params, out)
    world = default_world()
    truth = GroundTruthWriter(out / "ground_truth")
    frames = FramesWriter(out / "ground_truth" / "frames.parquet")
    joints_2d = Joints2DWriter(out / "ground_truth" / "joints_2d.parquet") if params.images \
        else None
    layout: DailyLayout | DeploymentLayout
    if params.layout == "daily":
        layout = DailyLayout(out, params.format, truth, params.tracker)
    else:
        layout = DeploymentLayout(out, params.format, params.split_rule, params.around_the_clock,
                                  params.time_zone, truth, params.tracker)
    files: list[str] = []
    kept: list[DayResult] = []
    visited = points = 0
    # Leeds folders have no place for point clouds (DESIGN §5): no sweeps to cast.
    sweeps = params.sweeps and params.format != "leeds"
    for d in range(params.days):
        date = params.start_date + dt.timedelta(days=d)
        span = DAILY if params.layout == "daily" else deployment_span(
            day_seconds(date, params.time_zone), params.around_the_clock)
        day = simulate_day(date, seed=params.seed, people=params.people_per_day,
                           robots=params.robots, n_waypoints=params.waypoints,
                           log_period=params.log_period, sweeps=sweeps, world=world,
                           time_zone=params.time_zone, span=span,
                           state_period_s=params.state_period_s,
                           difficulty=params.difficulty)
        visited += len(day.plans)
        if joints_2d is not None:
            for rec in day.recordings:
                rec.images = render_recording(day, rec, world)
        written, recording_of = layout.write_day(day)
        files += [str(p.relative_to(out)) for p in written]
        truth.add_day(day)
        frames.add_day(day, recording_of)
        if joints_2d is not None:
            joints_2d.add_day(day, recording_of)
        logger.info("simulated %s: %d visitors, %d observations", date.isoformat(),
                    len(day.plans), sum(len(r.tracks) for r in day.recordings))
        # Keep only what the statistics need, not the bodies, to bound memory over long runs.
        for rec in day.recordings:
            points += sum(len(c.xyz) for c in rec.clouds)
            rec.clouds = []
            rec.images = None
            for tr in rec.tracks:
                tr.cam = tr.truth = tr.conf = tr.snapped = tr.swapped = np.zeros(0)
        day.plans, day.people = [], []
        kept.append(day)
    files += [str(p.relative_to(out)) for p in layout.finish()]
    summary = _summarise(kept, params, files, visited, points)
    files += [str(p.relative_to(out)) for p in truth.finish(world, summary.to_dict())]
    files.append(str(frames.close().relative_to(out)))
    if joints_2d is not None:
        files.append(str(joints_2d.close().relative_to(out)))
    return SimulationSummary(**{**summary.__dict__, "files": tuple(files)})
