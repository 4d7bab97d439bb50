"""ROS 1 bags and rosbag2 folders (sqlite3 or mcap storage), read with rosbags' readers.

Any exception out of a rosbags call is damage to the source: a refusal when the reader opens
it, the end of the read part-way. The calls run rosbags' parsing of the file's bytes and
nothing of ours, and what that parsing raises on damage has no end: besides rosbags' own
errors, the fuzzer (``python -m benchmarks.fuzz``) found ``struct.error`` on a short read,
SQLite's errors on a damaged .db3, an ``AssertionError`` (a ROS 1 index record without its op
byte), ``RuntimeError`` from lz4 and ``backports.zstd.ZstdError`` on a corrupt block, and
``MemoryError`` or ``OverflowError`` where a corrupt 64-bit length reaches ``read`` or ``seek``.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

from rosbags.rosbag1 import Reader as Rosbag1Reader
from rosbags.rosbag2 import Reader as Rosbag2Reader

from ingest.errors import DamagedSourceError, NotALogError
from ingest.reader import Connection, MessageBatch
from ingest.roles import normalise_msgtype

_BATCH = 4096
_INT64_MAX = 2**63 - 1  # the latest log time a table holds, nanoseconds


class RosbagReader:
    """Messages of a ROS 1 bag (``ros1`` = True) or a rosbag2 folder, in time order."""

    def __init__(self, path: Path, ros1: bool) -> None:
        self.path = path
        self.ros1 = ros1
        self.format = "rosbag1" if ros1 else "rosbag2"
        self.profile = "ros1" if ros1 else ""
        # Messages skipped: no log time that int64 nanoseconds hold, or no bytes.
        self._damaged = 0

    def warnings(self) -> list[str]:
        if not self._damaged:
            return []
        return [f"skipped {self._damaged} message(s) without bytes or a log time a table "
                "holds (missing, or past the year 2262)"]

    def batches(self) -> Iterator[MessageBatch]:
        try:
            reader = Rosbag1Reader(self.path) if self.ros1 else Rosbag2Reader(self.path)
            reader.open()
        except Exception as err:  # whatever rosbags' parsing raises (module docstring)
            raise NotALogError(self.path, f"{self.format} reader refused it: "
                               f"{_first_line(err)}") from err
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
                except Exception as err:  # whatever rosbags' parsing raises
                    if times:
                        yield MessageBatch.of_bytes(connections[current], times, payloads)
                    raise DamagedSourceError(self.path, _first_line(err)) from err
                if (not isinstance(timestamp, int) or timestamp > _INT64_MAX
                        or not isinstance(data, bytes | bytearray | memoryview)):
                    # rosbag2's MCAP storage has uint64 times, and a damaged .db3 row may hold
                    # NULL or text: damage, that must neither stop the read nor wrap round to
                    # a time before 1970.
                    self._damaged += 1
                    continue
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


def _first_line(err: BaseException) -> str:
    """The first line of an error's message, or its type where the message is empty (a bare
    ``assert``, a MemoryError)."""
    lines = [line for line in str(err).splitlines() if line.strip()]
    return lines[0] if lines else type(err).__name__


def _rosbag2_encoding(connection: object) -> str:
    serialization = getattr(getattr(connection, "ext", None), "serialization_format", "cdr")
    return "cdr" if serialization == "cdr" else str(serialization)
