"""Output layouts: how simulated days become files (``daily`` or ``deployment``).

``daily`` writes one file (or bag folder, or Leeds observation folders) per robot and day under
``<out>/<robot>/<YYYY-MM-DD>/``, named ``<robot>_<YYYY-MM-DD>``.

``deployment`` writes what a long-term deployment's recorder leaves: per robot, one recording
per day (from the morning sweep to about 01:00 the next day), or one recording for the whole
deployment (around the clock), split into numbered files (:mod:`simulate.recorder`)::

    <out>/<robot>/<robot>_<YYYY-MM-DD-HH-MM-SS>_<i>.mcap       --format mcap
    <out>/<robot>/<robot>_<YYYY-MM-DD-HH-MM-SS>_<i>.bag        --format rosbag1
    <out>/<robot>/<robot>_<YYYY-MM-DD-HH-MM-SS>/               --format rosbag2
        metadata.yaml, <robot>_<YYYY-MM-DD-HH-MM-SS>_<i>.db3

Both report, per day, which recording each track went to (for ``frames.parquet``) and every file
they finish to the ground truth's ``recordings.csv``.
"""

from __future__ import annotations

from pathlib import Path

from simulate.clock import launch_lead_ns, recording_name
from simulate.day import DayResult
from simulate.recorder import Recording, SplitRule
from simulate.streams import extent, robot_streams
from simulate.writers import WRITERS
from simulate.writers.frames import RecordingOf
from simulate.writers.ground_truth import GroundTruthWriter


class DailyLayout:
    """One file per robot and day (the simulator's original layout).

    Parameters
    ----------
    out : Path
    fmt : str
        ``mcap``, ``rosbag2``, ``rosbag1`` or ``leeds``.
    truth : GroundTruthWriter
        Gets a ``recordings.csv`` row per file.
    """

    def __init__(self, out: Path, fmt: str, truth: GroundTruthWriter,
                 tracker: str = "skeleton") -> None:
        self.out, self.fmt, self.truth, self.tracker = out, fmt, truth, tracker

    def write_day(self, day: DayResult) -> tuple[list[Path], RecordingOf]:
        """Write one day; returns the paths written and each track's recording."""
        written: list[Path] = []
        recording_of: RecordingOf = {}
        for rec in day.recordings:
            robot = rec.day.name
            folder = self.out / robot / day.date.isoformat()
            paths = (WRITERS[self.fmt](folder, day, rec) if self.fmt == "leeds" else
                     WRITERS[self.fmt](folder, day, rec, tracker=self.tracker))
            written += paths
            if self.fmt == "leeds":  # one folder per track, in track order
                for tr, folder in zip(rec.tracks, paths, strict=True):
                    recording_of[(robot, tr.uuid)] = folder.name
                    ns = day.stamp_ns(tr.frame[[0, -1]])
                    self._row(robot, folder.name, folder, int(ns[0]), int(ns[1]), len(tr.frame))
                continue
            (path,) = paths
            name = path.name if path.is_dir() else path.stem
            storage = path / f"{path.name}.db3" if path.is_dir() else path
            first, last, count = extent(day, rec)
            self._row(robot, name, storage, first, last, count)
            recording_of.update({(robot, tr.uuid): name for tr in rec.tracks})
        return written, recording_of

    def _row(self, robot: str, name: str, path: Path, first: int, last: int, count: int) -> None:
        self.truth.add_file(robot, name, str(path.relative_to(self.out)), 0, first, last, count)

    def finish(self) -> list[Path]:
        """Nothing stays open between days."""
        return []


class DeploymentLayout:
    """Recordings split into files, as a deployed robot's recorder writes them.

    Parameters
    ----------
    out : Path
    fmt : str
        ``mcap``, ``rosbag2`` or ``rosbag1``.
    rule : SplitRule
    around_the_clock : bool
        One recording per robot for the whole deployment, rather than one per day.
    time_zone : str
        Names the recordings by their local start time.
    truth : GroundTruthWriter
    """

    def __init__(self, out: Path, fmt: str, rule: SplitRule, around_the_clock: bool,
                 time_zone: str, truth: GroundTruthWriter, tracker: str = "skeleton") -> None:
        self.out, self.fmt, self.rule, self.tracker = out, fmt, rule, tracker
        self.around_the_clock, self.time_zone, self.truth = around_the_clock, time_zone, truth
        self._open: dict[str, Recording] = {}

    def write_day(self, day: DayResult) -> tuple[list[Path], RecordingOf]:
        """Stream one day into each robot's recording; returns the paths finished and each
        track's recording."""
        written: list[Path] = []
        recording_of: RecordingOf = {}
        for rec in day.recordings:
            robot = rec.day.name
            streams = robot_streams(day, rec, cdr=self.fmt != "rosbag1", tracker=self.tracker)
            recording = self._open.get(robot)
            if recording is None:
                start = min(int(s.log_ns[0]) for s in streams if len(s.log_ns))
                name = recording_name(robot, start, self.time_zone)
                recording = Recording(self.out / robot, name, self.fmt, self.rule,
                                      {"robot": robot, "recording": name},
                                      launched_ns=start - launch_lead_ns(name))
                self._open[robot] = recording
            recording.write(streams)
            del streams  # the day's serialised messages: free them before the next robot
            recording_of.update({(robot, tr.uuid): recording.name for tr in rec.tracks})
            if not self.around_the_clock:
                written += self._close(robot)
        return written, recording_of

    def _close(self, robot: str) -> list[Path]:
        recording = self._open.pop(robot)
        paths = recording.close()
        for f in recording.files:
            self.truth.add_file(robot, recording.name, str(f.path.relative_to(self.out)),
                                f.index, f.first_log_ns, f.last_log_ns, f.messages)
        return paths

    def finish(self) -> list[Path]:
        """Close the recordings still open (around the clock); returns the paths written."""
        written: list[Path] = []
        for robot in sorted(self._open):
            written += self._close(robot)
        return written
