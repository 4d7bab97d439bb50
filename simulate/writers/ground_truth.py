"""Ground truth beside the logs: annotations, observations, the manual key-object file, a summary.

Files (under ``<out>/ground_truth/``):

- ``annotations.csv``: ``robot,date,uuid,label,start_ns,end_ns,start_frame,end_frame,person_id,
  target``; start and end are the stamps of the clip's first and last frame (inclusive), frames
  index the observation's logged frames from 0;
- ``observations.csv``: ``robot,date,uuid,person_id,waypoint,start_ns,end_ns,frames``; one row
  per track, also for a track that crosses local midnight; ``date`` is the local date of its
  first frame (annotations take their observation's date);
- ``recordings.csv``: ``robot,recording,file,index,first_log_ns,last_log_ns,messages``, one row
  per file written (``file`` relative to ``<out>``; a rosbag2 bag's storage file);
- ``frames.parquet``: one row per logged skeleton message and joint
  (:mod:`simulate.writers.frames`);
- ``joints_2d.parquet`` (with ``--images`` only): per skeleton message and joint, where the true
  joint is in that frame's camera image and whether the tracker got it wrong
  (:mod:`simulate.writers.joints_2d`);
- ``key_objects.yaml``: a list of ``{name, x, y, z, extent: [dx, dy, dz], interaction: {x, y,
  z}}`` in metres, map frame (the 12 manual key objects);
- ``summary.json``: the statistics :func:`simulate.api.simulate` returns.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import yaml

from simulate.clock import local_date
from simulate.day import DayResult
from simulate.world import World

ANNOTATION_COLUMNS = ("robot", "date", "uuid", "label", "start_ns", "end_ns", "start_frame",
                      "end_frame", "person_id", "target")
OBSERVATION_COLUMNS = ("robot", "date", "uuid", "person_id", "waypoint", "start_ns", "end_ns",
                       "frames")
RECORDING_COLUMNS = ("robot", "recording", "file", "index", "first_log_ns", "last_log_ns",
                     "messages")


class GroundTruthWriter:
    """Appends each simulated day's ground truth to the CSV files; writes the rest at the end.

    Parameters
    ----------
    folder : Path
        ``<out>/ground_truth``, created.
    """

    def __init__(self, folder: Path) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        self.folder = folder
        self._ann = (folder / "annotations.csv").open("w", newline="", encoding="utf-8")
        self._obs = (folder / "observations.csv").open("w", newline="", encoding="utf-8")
        self._ann_csv = csv.writer(self._ann, lineterminator="\n")
        self._obs_csv = csv.writer(self._obs, lineterminator="\n")
        self._rec = (folder / "recordings.csv").open("w", newline="", encoding="utf-8")
        self._rec_csv = csv.writer(self._rec, lineterminator="\n")
        self._ann_csv.writerow(ANNOTATION_COLUMNS)
        self._obs_csv.writerow(OBSERVATION_COLUMNS)
        self._rec_csv.writerow(RECORDING_COLUMNS)

    def add_day(self, day: DayResult) -> None:
        """Append the annotations and observations of one day (every robot)."""
        for rec in day.recordings:
            dates = {tr.uuid: local_date(int(day.stamp_ns(tr.frame[:1])[0]), day.time_zone)
                     .isoformat() for tr in rec.tracks}
            for a in rec.annotations:
                self._ann_csv.writerow((rec.day.name, dates[a.uuid], a.uuid, a.label, a.start_ns,
                                        a.end_ns, a.start_frame, a.end_frame, a.person_id,
                                        a.target))
            for tr in rec.tracks:
                ns = day.stamp_ns(tr.frame[[0, -1]])
                self._obs_csv.writerow((rec.day.name, dates[tr.uuid], tr.uuid, tr.person_id,
                                        rec.day.sessions[tr.session].waypoint.name, int(ns[0]),
                                        int(ns[1]), len(tr.frame)))

    def add_file(self, robot: str, recording: str, file: str, index: int, first_log_ns: int,
                 last_log_ns: int, messages: int) -> None:
        """Append a row of ``recordings.csv`` (``file`` relative to the output folder)."""
        self._rec_csv.writerow((robot, recording, file, index, first_log_ns, last_log_ns,
                                messages))

    def finish(self, world: World, summary: dict) -> list[Path]:
        """Write the key-object file and the summary; close the CSV files."""
        self._ann.close()
        self._obs.close()
        self._rec.close()
        objects = [
            {
                "name": o.name,
                "x": o.location[0],
                "y": o.location[1],
                "z": o.location[2],
                "extent": list(o.extent),
                "interaction": dict(zip("xyz", o.interaction, strict=True)),
            }
            for o in world.key_objects.values()
        ]
        key_path = self.folder / "key_objects.yaml"
        key_path.write_text(yaml.safe_dump(objects, sort_keys=False), encoding="utf-8")
        summary_path = self.folder / "summary.json"
        summary_path.write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n",
                                encoding="utf-8")
        names = ("annotations.csv", "observations.csv", "recordings.csv", "key_objects.yaml",
                 "summary.json")
        return [self.folder / n for n in names]
