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
#: The offered QoS of a latched topic (history keep-last 1, reliable, transient local), as
#: ``ros2 bag record`` stores it in the channel metadata.
LATCHED_QOS = "- history: 1\n  depth: 1\n  reliability: 1\n  durability: 1\n"


def _register_channel(writer: Writer, schemas: dict[str, int], topic: str, msgtype: str) -> int:
    """Register a topic's channel (and its schema, once per file); returns the channel id."""
    if msgtype not in schemas:
        schemas[msgtype] = writer.register_schema(msgtype, SchemaEncoding.ROS2,
                                                  ros2_schema_text(msgtype).encode())
    # Latched like a real /tf_static publisher, so players re-send it.
    qos = LATCHED_QOS if topic == TF_STATIC_TOPIC else ""
    meta = {"offered_qos_profiles": qos} if qos else {}
    return writer.register_channel(topic, MessageEncoding.CDR, schemas[msgtype], meta)


def write_mcap(day_dir: Path, day: DayResult, rec: RobotRecording, tracker: str = "skeleton"
               ) -> list[Path]:
    """Write one robot-day as ``<day_dir>/<robot>_<date>.mcap``.

    Parameters
    ----------
    day_dir : Path
        Folder of the robot-day (created).
    day : DayResult
    rec : RobotRecording
    tracker : str
        How people are published (:func:`simulate.streams.robot_streams`).

    Returns
    -------
    list of Path
        The file written.
    """
    day_dir.mkdir(parents=True, exist_ok=True)
    path = day_dir / f"{rec.day.name}_{day.date.isoformat()}.mcap"
    streams = robot_streams(day, rec, cdr=True, tracker=tracker)
    with path.open("wb") as f:
        writer = Writer(f, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD)
        writer.start(profile="ros2", library=LIBRARY)
        schemas: dict[str, int] = {}
        channels = [_register_channel(writer, schemas, s.topic, s.msgtype) for s in streams]
        for seq, (i, ns, data) in enumerate(merged(streams)):
            writer.add_message(channels[i], log_time=ns, data=data, publish_time=ns,
                               sequence=seq & 0xFFFFFFFF)
        writer.add_metadata("awh_simulation", {"robot": rec.day.name, "date": day.date.isoformat()})
        writer.finish()
    return [path]


class McapFile:
    """One MCAP file of a split recording (:class:`simulate.recorder.Recording`).

    Channels are registered as their topic's first message in the file comes, so a file only
    declares the topics it carries (a later file of a recording has no /tf_static).

    Parameters
    ----------
    path : Path
        The file to create.
    metadata : dict of str to str
        Written as the file's ``awh_simulation`` metadata record.
    """

    suffix = ".mcap"

    def __init__(self, path: Path, metadata: dict[str, str]) -> None:
        self.path = path
        self._file = path.open("wb")
        self._writer = Writer(self._file, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD)
        self._writer.start(profile="ros2", library=LIBRARY)
        self._schemas: dict[str, int] = {}
        self._metadata = metadata

    def channel(self, topic: str, msgtype: str) -> int:
        """Register a topic; returns its channel handle."""
        return _register_channel(self._writer, self._schemas, topic, msgtype)

    def write(self, channel: int, log_ns: int, sequence: int, data: bytes) -> None:
        """Write one message (log and publish time ``log_ns``)."""
        self._writer.add_message(channel, log_time=log_ns, data=data, publish_time=log_ns,
                                 sequence=sequence & 0xFFFFFFFF)

    def close(self) -> None:
        """Write the metadata, the summary and the footer; close the file."""
        self._writer.add_metadata("awh_simulation", self._metadata)
        self._writer.finish()
        self._file.close()
