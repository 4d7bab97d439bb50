"""ROS 1 bags and rosbag2 folders (sqlite3 or mcap storage), read with rosbags' readers."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

from rosbags.rosbag1 import Reader as Rosbag1Reader
from rosbags.rosbag1 import ReaderError as Rosbag1ReaderError
from rosbags.rosbag2 import Reader as Rosbag2Reader
from rosbags.rosbag2 import ReaderError as Rosbag2ReaderError

from ingest.errors import DamagedSourceError, NotALogError
from ingest.reader import Connection, MessageBatch
from ingest.roles import normalise_msgtype

_BATCH = 4096
_READER_ERRORS = (Rosbag1ReaderError, Rosbag2ReaderError, OSError, ValueError, KeyError,
                  EOFError)


class RosbagReader:
    """Messages of a ROS 1 bag (``ros1`` = True) or a rosbag2 folder, in time order."""

    def __init__(self, path: Path, ros1: bool) -> None:
        self.path = path
        self.ros1 = ros1
        self.format = "rosbag1" if ros1 else "rosbag2"
        self.profile = "ros1" if ros1 else ""

    def warnings(self) -> list[str]:
        return []

    def batches(self) -> Iterator[MessageBatch]:
        try:
            reader = Rosbag1Reader(self.path) if self.ros1 else Rosbag2Reader(self.path)
            reader.open()
        except _READER_ERRORS as err:
            raise NotALogError(self.path, f"{self.format} reader refused it: "
                               f"{str(err).splitlines()[0] if str(err) else err!r}") from err
        try:
            connections = {}
            for conn in reader.connections:
                encoding = "ros1" if self.ros1 else _rosbag2_encoding(conn)
                definition = conn.msgdef.data if conn.msgdef is not None else ""
                connections[conn.id] = Connection(conn.id, conn.topic,
                                                  normalise_msgtype(conn.msgtype), encoding,
                                                  definition)
                if not self.ros1:
                    self.profile = "ros2"
            iterator = reader.messages()
            # The messages of the batch being filled: its connection id, times and payloads.
            current, times, payloads = -1, [], []
            while True:
                try:
                    conn, timestamp, data = next(iterator)
                except StopIteration:
                    break
                except _READER_ERRORS as err:
                    if times:
                        yield MessageBatch.of_bytes(connections[current], times, payloads)
                    raise DamagedSourceError(self.path, str(err).splitlines()[0]) from err
                if conn.id != current or len(times) >= _BATCH:
                    if times:
                        yield MessageBatch.of_bytes(connections[current], times, payloads)
                    current, times, payloads = conn.id, [], []
                times.append(timestamp)
                payloads.append(bytes(data))
            if times:
                yield MessageBatch.of_bytes(connections[current], times, payloads)
        finally:
            reader.close()


def _rosbag2_encoding(connection: object) -> str:
    serialization = getattr(getattr(connection, "ext", None), "serialization_format", "cdr")
    return "cdr" if serialization == "cdr" else str(serialization)
