"""Ingest speed per body tracker: the same simulated day with people as each tracker logs them.

For ``awh simulate --tracker skeleton|openni|azure`` (one robot-day, MCAP, no sweeps): the bare
iteration of the file with the mcap reader (nothing decoded), ``awh ingest`` on one core
(read, decode, Parquet written), its messages per second and its ratio to the bare read; and
for the trackers whose topic the generic decoder would otherwise read, rosbags' deserializer
over that topic alone, for scale. Run by ``python -m benchmarks.ingest`` (``--tracker-days``).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from mcap.reader import make_reader

TRACKERS = ("skeleton", "openni", "azure")
_PEOPLE_TOPICS = {"skeleton": "/skeleton_data/incremental", "openni": "/tf",
                  "azure": "/body_tracking_data"}


def tracker_log(workdir: Path, tracker: str, days: int) -> Path:
    """The simulated robot-days of one tracker, as one folder of MCAP files."""
    from simulate.api import SimulationParams, simulate

    out = workdir / tracker
    simulate(SimulationParams(out=out, days=days, seed=3, sweeps=False, tracker=tracker))
    return out / "robot_1"


def rosbags_topic(folder: Path, topic: str) -> int:
    """rosbags' deserializer over one topic's messages (one at a time)."""
    from ingest.msgs.definitions import ros2_typestore
    from ingest.roles import normalise_msgtype

    store = ros2_typestore()
    count = 0
    for path in sorted(folder.rglob("*.mcap")):
        with open(path, "rb") as stream:
            for schema, _, message in make_reader(stream).iter_messages(topics=[topic]):
                store.deserialize_cdr(message.data, normalise_msgtype(schema.name))
                count += 1
    return count


def per_tracker(days: int, repeats: int) -> None:
    """Print the table (module docstring)."""
    from benchmarks.ingest import _table, bare_iteration_of, timed, timed_stage

    with tempfile.TemporaryDirectory() as tmp:
        workdir = Path(tmp)
        print(f"\n{days} simulated day(s) per tracker, MCAP, no sweeps, median of {repeats} "
              "(rosbags: 1 run)")
        for tracker in TRACKERS:
            folder = tracker_log(workdir, tracker, days)
            logs = sorted(folder.rglob("*.mcap"))
            bare, n = timed(bare_iteration_of, logs, repeats=repeats)
            rows = [(f"{tracker}: mcap reader, bare", bare, n)]
            rows.append((f"{tracker}: rosbags, {_PEOPLE_TOPICS[tracker]} only",
                         *timed(rosbags_topic, folder, _PEOPLE_TOPICS[tracker], repeats=1)))
            rows.append((f"{tracker}: awh ingest (1 worker)",
                         *timed_stage(folder, workdir, repeats=repeats)))
            _table(rows, bare)
