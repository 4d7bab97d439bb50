"""MCAP files, ros2 profile, CDR messages, ``ros2msg`` schemas (what ``ros2 bag record`` writes).

Writer options are fixed (zstd chunks of 4 MiB, CRCs, full indexes) and no wall-clock time goes
into the file, so the same day gives the same bytes.
"""

from __future__ import annotations

from pathlib import Path

from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import CompressionType, Writer

from ingest.msgs.definitions import ros2_schema_text
from simulate.day import DayResult, RobotRecording
from simulate.streams import TF_STATIC_TOPIC, merged, robot_streams

LIBRARY = "awh-simulate"
CHUNK_SIZE = 4 * 1024 * 1024


def write_mcap(day_dir: Path, day: DayResult, rec: RobotRecording) -> list[Path]:
    """Write one robot-day as ``<day_dir>/<robot>_<date>.mcap``.

    Parameters
    ----------
    day_dir : Path
        Folder of the robot-day (created).
    day : DayResult
    rec : RobotRecording

    Returns
    -------
    list of Path
        The file written.
    """
    day_dir.mkdir(parents=True, exist_ok=True)
    path = day_dir / f"{rec.day.name}_{day.date.isoformat()}.mcap"
    streams = robot_streams(day, rec, cdr=True)
    with path.open("wb") as f:
        writer = Writer(f, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD)
        writer.start(profile="ros2", library=LIBRARY)
        schemas: dict[str, int] = {}
        channels = []
        for s in streams:
            if s.msgtype not in schemas:
                schemas[s.msgtype] = writer.register_schema(
                    s.msgtype, SchemaEncoding.ROS2, ros2_schema_text(s.msgtype).encode())
            # Latched like a real /tf_static publisher, so players re-send it.
            qos = ("- history: 1\n  depth: 1\n  reliability: 1\n  durability: 1\n"
                   if s.topic == TF_STATIC_TOPIC else "")
            meta = {"offered_qos_profiles": qos} if qos else {}
            channels.append(writer.register_channel(s.topic, MessageEncoding.CDR,
                                                    schemas[s.msgtype], meta))
        for seq, (i, ns, data) in enumerate(merged(streams)):
            writer.add_message(channels[i], log_time=ns, data=data, publish_time=ns,
                               sequence=seq & 0xFFFFFFFF)
        writer.add_metadata("awh_simulation", {"robot": rec.day.name, "date": day.date.isoformat()})
        writer.finish()
    return [path]
