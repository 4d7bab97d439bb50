"""The reader of a message log: MCAP, ROS 1 bag or rosbag2 (its container, not its messages)."""

from __future__ import annotations

from ingest.errors import NotALogError
from ingest.mcap_reader import McapReader
from ingest.reader import LogReader
from ingest.sources import Source, SourceFormat


def open_log(source: Source) -> LogReader:
    """The :class:`ingest.reader.LogReader` of an MCAP file, a ROS 1 bag or a rosbag2 folder.

    Raises :class:`ingest.errors.NotALogError` for any other source.
    """
    from ingest.rosbag_reader import RosbagReader  # rosbags is slow to import: only for bags

    if source.format is SourceFormat.MCAP:
        return McapReader(source.path)
    if source.format in (SourceFormat.ROSBAG1, SourceFormat.ROSBAG2):
        return RosbagReader(source.path, ros1=source.format is SourceFormat.ROSBAG1)
    raise NotALogError(source.path, source.reason or f"no reader for {source.format}")
