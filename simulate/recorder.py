"""A deployment's recorder: one recording per robot, split into files by log time or size.

What a long-term deployment's ``ros2 bag record`` / ``rosbag record --split`` writes:

- a recording is named ``<robot>_<YYYY-MM-DD-HH-MM-SS>`` after the local time of its first
  message (:func:`simulate.clock.recording_name`);
- its files are numbered from 0: ``<robot>/<recording>_<i>.mcap`` (MCAP),
  ``<robot>/<recording>_<i>.bag`` (ROS 1), ``<robot>/<recording>/<recording>_<i>.db3`` with one
  ``metadata.yaml`` (rosbag2, sqlite3 storage);
- a file is closed and the next one started before the first message that would make it cover
  ``split_minutes`` of log time since its first message (a message at exactly that age starts
  the new file), or make its message payload exceed ``split_mb`` MB (10^6 bytes; a file always
  takes at least one message). Both rules look at each message alone, so a split can fall
  between two messages with the same stamp (within a burst of /tf, /robot_pose and /ptu/state);
- messages go to whichever file is open at their log time, in log-time order (ties in a fixed
  topic order), none lost or repeated at a split;
- a latched topic (/tf_static) is written once per recording, its first message, so only the
  recording's first file carries it.

Days are streamed in one at a time (:meth:`Recording.write`); only the open file's writer holds
anything between days, so memory does not grow with the deployment's length.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from simulate.errors import SimulateError
from simulate.streams import TF_STATIC_TOPIC, Stream, merged
from simulate.writers.mcap import McapFile
from simulate.writers.rosbag import Bag1File
from simulate.writers.rosbag2_split import Rosbag2File, write_metadata

NS_PER_MINUTE = 60 * 1_000_000_000
LATCHED_TOPICS = frozenset({TF_STATIC_TOPIC})


class FileWriter(Protocol):
    """One file of a recording, in one container format."""

    suffix: str
    path: Path

    def channel(self, topic: str, msgtype: str) -> object:
        """Declare a topic in this file; returns the handle :meth:`write` takes."""
        ...

    def write(self, channel: object, log_ns: int, sequence: int, data: bytes) -> None:
        """Write one serialised message."""
        ...

    def close(self) -> None:
        """Finish the file."""
        ...


@dataclass(frozen=True)
class FileFormat:
    """How a container format stores a recording.

    Attributes
    ----------
    open : callable
        ``open(path, metadata) -> FileWriter``.
    suffix : str
        The files' suffix.
    own_folder : bool
        The recording is a folder of its own (rosbag2) rather than loose files.
    """

    open: Callable[[Path, dict[str, str]], FileWriter]
    suffix: str
    own_folder: bool


#: Format name -> how it stores a recording.
FILE_FORMATS: dict[str, FileFormat] = {
    "mcap": FileFormat(McapFile, McapFile.suffix, False),
    "rosbag1": FileFormat(Bag1File, Bag1File.suffix, False),
    "rosbag2": FileFormat(Rosbag2File, Rosbag2File.suffix, True),
}


@dataclass(frozen=True)
class SplitRule:
    """When a recording starts its next file.

    Parameters
    ----------
    minutes : float or None
        Log time a file may cover, minutes; None for no limit.
    mb : float or None
        Message payload a file may hold, MB (10^6 bytes); None for no limit.
    """

    minutes: float | None = 10.0
    mb: float | None = None

    def due(self, first_ns: int, payload: int, log_ns: int, size: int) -> bool:
        """Whether a message (``log_ns``, ``size`` bytes) belongs in a new file.

        Parameters
        ----------
        first_ns : int
            When the open file started, ns: its first message's log time (for a recording's
            first file, when the recorder was launched).
        payload : int
            Bytes of payload the open file holds (it holds at least one message).
        log_ns, size : int
            The message's log time (ns) and payload size (bytes).
        """
        if self.minutes is not None and log_ns - first_ns >= round(self.minutes * NS_PER_MINUTE):
            return True
        return self.mb is not None and payload + size > self.mb * 1e6


@dataclass(frozen=True)
class FileRecord:
    """A finished file of a recording (a row of ``ground_truth/recordings.csv``).

    Attributes
    ----------
    path : Path
    index : int
        From 0.
    first_log_ns, last_log_ns : int
        Log times of its first and last message, ns.
    messages : int
    """

    path: Path
    index: int
    first_log_ns: int
    last_log_ns: int
    messages: int


class Recording:
    """A robot's recording, written file after file as days are streamed in.

    Parameters
    ----------
    robot_dir : Path
        ``<out>/<robot>``.
    name : str
        The recording's name (``<robot>_<YYYY-MM-DD-HH-MM-SS>``).
    fmt : str
        ``mcap``, ``rosbag1`` or ``rosbag2``.
    rule : SplitRule
    metadata : dict of str to str
        Stored in every file where the format has a place for it.
    launched_ns : int, optional
        When the recorder was started, ns (at or before the first message): the first file's
        duration counts from then, so the splits fall at instants that line up with no
        message, as a recorder started by hand splits.
    """

    def __init__(self, robot_dir: Path, name: str, fmt: str, rule: SplitRule,
                 metadata: dict[str, str], launched_ns: int | None = None) -> None:
        self.name = name
        self.rule = rule
        self._format = FILE_FORMATS[fmt]
        self.folder = robot_dir / name if self._format.own_folder else robot_dir
        self.folder.mkdir(parents=True, exist_ok=True)
        self._metadata = metadata
        self._open: FileWriter | None = None
        self._channels: dict[str, object] = {}
        self._first = self._last = self._age_from = self._payload = self._count = 0
        self._sequence = 0
        self._latched: set[str] = set()
        self.files: list[FileRecord] = []
        self._rosbag2_meta: list[dict] = []  # what each closed rosbag2 file's metadata says
        self._launched_ns = launched_ns

    def write(self, streams: list[Stream]) -> None:
        """Append streams (one robot-day) in log-time order.

        Raises
        ------
        SimulateError
            The streams start before what the recording holds already (days out of order).
        """
        for i, log_ns, data in merged(streams):
            s = streams[i]
            if s.topic in LATCHED_TOPICS:
                if s.topic in self._latched:
                    continue  # latched: once per recording
                self._latched.add(s.topic)
            if self._open is not None and log_ns < self._last:
                raise SimulateError(f"simulate: recording {self.name!r} got a message at "
                                    f"{log_ns} ns after one at {self._last} ns")
            writer = self._open
            if writer is None or self.rule.due(self._age_from, self._payload, log_ns, len(data)):
                writer = self._next_file(log_ns)
            if s.topic not in self._channels:
                self._channels[s.topic] = writer.channel(s.topic, s.msgtype)
            writer.write(self._channels[s.topic], log_ns, self._sequence, data)
            self._sequence += 1
            self._last = log_ns
            self._payload += len(data)
            self._count += 1

    def _next_file(self, log_ns: int) -> FileWriter:
        self._close_file()
        path = self.folder / f"{self.name}_{len(self.files)}{self._format.suffix}"
        self._open = self._format.open(path, self._metadata)
        self._channels = {}
        self._first = self._last = self._age_from = log_ns
        if not self.files and self._launched_ns is not None:
            self._age_from = min(self._launched_ns, log_ns)
        self._payload = self._count = 0
        return self._open

    def _close_file(self) -> None:
        if self._open is None:
            return
        self._open.close()
        self.files.append(FileRecord(self._open.path, len(self.files), self._first, self._last,
                                     self._count))
        if isinstance(self._open, Rosbag2File) and self._open.metadata is not None:
            self._rosbag2_meta.append(self._open.metadata)
        self._open = None

    def close(self) -> list[Path]:
        """Close the open file (and write the rosbag2 metadata); returns the paths written."""
        self._close_file()
        if self._format.own_folder:
            if self._rosbag2_meta:
                write_metadata(self.folder, self._rosbag2_meta)
            return [self.folder]
        return [f.path for f in self.files]
