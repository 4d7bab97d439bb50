"""Ground truth beside the logs: annotations, observations, the manual key-object file, a summary.

Files (under ``<out>/ground_truth/``):

- ``annotations.csv``: ``robot,date,uuid,label,start_ns,end_ns,start_frame,end_frame,person_id,
  target``; start and end are the stamps of the clip's first and last frame (inclusive), frames
  index the observation's logged frames from 0;
- ``observations.csv``: ``robot,date,uuid,person_id,waypoint,start_ns,end_ns,frames``;
- ``key_objects.yaml``: a list of ``{name, x, y, z, extent: [dx, dy, dz], interaction: {x, y,
  z}}`` in metres, map frame (the 12 manual key objects);
- ``summary.json``: the statistics :func:`simulate.api.simulate` returns.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import yaml

from simulate.day import DayResult
from simulate.world import World

ANNOTATION_COLUMNS = ("robot", "date", "uuid", "label", "start_ns", "end_ns", "start_frame",
                      "end_frame", "person_id", "target")
OBSERVATION_COLUMNS = ("robot", "date", "uuid", "person_id", "waypoint", "start_ns", "end_ns",
                       "frames")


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
        self._ann_csv.writerow(ANNOTATION_COLUMNS)
        self._obs_csv.writerow(OBSERVATION_COLUMNS)

    def add_day(self, day: DayResult) -> None:
        """Append the annotations and observations of one day (every robot)."""
        date = day.date.isoformat()
        for rec in day.recordings:
            for a in rec.annotations:
                self._ann_csv.writerow((rec.day.name, date, a.uuid, a.label, a.start_ns, a.end_ns,
                                        a.start_frame, a.end_frame, a.person_id, a.target))
            for tr in rec.tracks:
                ns = day.stamp_ns(tr.frame[[0, -1]])
                self._obs_csv.writerow((rec.day.name, date, tr.uuid, tr.person_id,
                                        rec.day.sessions[tr.session].waypoint.name, int(ns[0]),
                                        int(ns[1]), len(tr.frame)))

    def finish(self, world: World, summary: dict) -> list[Path]:
        """Write the key-object file and the summary; close the CSV files."""
        self._ann.close()
        self._obs.close()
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
        names = ("annotations.csv", "observations.csv", "key_objects.yaml", "summary.json")
        return [self.folder / n for n in names]
