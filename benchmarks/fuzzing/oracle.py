"""What a reader may give for a mutated input, told by readers other than ours: the properties.

A reader must never give a message that is not in its input. "In the input" is decided without
our readers, by a *reference reading* of the mutated bytes:

- MCAP (a file, or a rosbag2 folder's storage): records are framed by their lengths and
  parsed with the mcap library's record classes; each chunk is decompressed and CRC-checked by
  the library's own function, then its records framed and parsed the same way. A record or
  chunk that fails is skipped; the walk stops at a record that runs past the end. A channel
  id that is bound to several topics anywhere in the file counts its messages to each of them
  (the reading must bound any fair interpretation, not one).
- rosbag2 with sqlite3 storage: the ``messages`` and ``topics`` tables queried with Python's
  sqlite3 (not rosbags), as far as SQLite reads, in table order and in time order (the
  timestamp index holds a second copy of each time).
- ROS 1 bag: rosbags' reader, to the first error (no second library reads ROS 1 bags).
- Leeds: each ``skl_*.txt`` is at most one message, each ``robot_*.txt`` one, and the only
  times there are those written on a skeleton file's ``time:<secs>.<nsecs>`` line.

A reference reading gives messages per topic, their total and the set of their log times. Since
a reader may recover more than the reference does (our MCAP reader reads on past a chunk that
the library gives up on), the bound is the larger of the reference reading of the mutated input
and that of the original seed: a reader that invents a message gives a log time in neither, and
one that reads a chunk twice gives more messages than either, so the properties below fail on
those bugs. A correct reader can pass the bound only where a mutation copies whole records to
a place no reference reading reaches (none was seen in 10,000 inputs); so each violation is
looked at before it is called a bug.

The properties of one read (:func:`violations`):

1. the status is ``ok``, ``partial`` or ``failed``; a source that is not ``ok`` says why in one
   line, and no traceback is printed (output captured by the caller);
2. messages in all, and per topic where the reader and the reference name the same topics, are
   at most the bound;
3. every log time in every table (and the source's first and last time) is a log time of the
   reference reading or of the original seed (a time of the input past 2**63 that came out as
   a negative int64 is named as such);
4. every ``date`` a bronze table partitions by is the (UTC) date of such a time;
5. no topic has rows at more distinct log times than it has messages.
"""

from __future__ import annotations

import sqlite3
import struct
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path

import pyarrow as pa
import pyarrow.compute as pc
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Message
from mcap.stream_reader import get_chunk_data_stream

from benchmarks.fuzzing.seeds import Seed

STATUSES = ("ok", "partial", "failed")
MCAP_MAGIC = b"\x89MCAP0\r\n"
_TIME_COLUMNS = ("log_time_ns", "start_ns", "end_ns")
_DAY_NS = 86_400 * 10**9


@dataclass
class Reading:
    """What a reference reader found in a source.

    Attributes
    ----------
    topics : Counter of str
        Messages per topic.
    total : int
        Messages in all (including any whose channel is unknown).
    times : set of int
        Every log time, nanoseconds since the epoch.
    """

    topics: Counter = field(default_factory=Counter)
    total: int = 0
    times: set = field(default_factory=set)


def _records(data: bytes, at: int) -> Iterable[tuple[int, bytes]]:
    """(opcode, body) of each record of ``data`` from byte ``at``, framed by its length as the
    MCAP spec says, up to the footer or the first record that runs past the end."""
    while at + 9 <= len(data):
        opcode, length = struct.unpack_from("<BQ", data, at)
        if at + 9 + length > len(data):
            return
        yield opcode, data[at + 9 : at + 9 + length]
        if opcode == Opcode.FOOTER:
            return
        at += 9 + length


def _parsed(opcode: int, body: bytes) -> list[object]:
    """The Chunk, Channel or Message record of ``body`` as the mcap library reads it; nothing
    for any other record, or for one the library cannot parse (the next one may be fine)."""
    stream = ReadDataStream(BytesIO(body))
    try:
        if opcode == Opcode.CHUNK:
            return [Chunk.read(stream)]
        if opcode == Opcode.CHANNEL:
            return [Channel.read(stream)]
        if opcode == Opcode.MESSAGE:
            return [Message.read(stream, len(body))]
    except Exception:  # whatever the library raises on a damaged record
        pass
    return []


def _chunk_records(chunk: Chunk) -> list[object]:
    """The Channel and Message records of ``chunk``: decompressed and CRC-checked by the mcap
    library (nothing if that fails), then framed and parsed one by one."""
    try:
        stream, length = get_chunk_data_stream(chunk, validate_crc=True)
        data = stream.read(length)
    except Exception:  # a chunk the library cannot open, as ours skips it
        return []
    return [record for opcode, body in _records(data, 0) if opcode != Opcode.CHUNK
            for record in _parsed(opcode, body)]


def mcap_reading(path: Path, reading: Reading | None = None) -> Reading:
    """The messages the mcap library's record classes find in the file at ``path`` (added to
    ``reading``). Records, top-level and in chunks, are framed by their lengths here: the
    library's ``StreamReader`` trusts the lengths of the fields inside a record instead, so one
    bad string length in the header throws it off the rest of the file, and its
    ``breakup_chunk`` gives up a chunk's records after the first bad one, where a reader that
    skips records by their length (ours, rosbags') reads on."""
    reading = reading if reading is not None else Reading()
    bound: dict[int, set[str]] = {}
    per_channel: Counter = Counter()

    def take(records: Iterable[object]) -> None:
        for record in records:
            if isinstance(record, Channel):
                bound.setdefault(record.id, set()).add(record.topic)
            elif isinstance(record, Message):
                per_channel[record.channel_id] += 1
                reading.times.add(record.log_time)
                reading.total += 1

    for opcode, body in _records(path.read_bytes(), len(MCAP_MAGIC)):
        for record in _parsed(opcode, body):
            take(_chunk_records(record) if isinstance(record, Chunk) else [record])
    for channel_id, count in per_channel.items():
        for topic in bound.get(channel_id, ()):
            reading.topics[topic] += count
    return reading


def _sqlite_rows(path: Path, query: str) -> Iterable[tuple[int, int]]:
    """(topic id, timestamp) rows of ``query`` on the database at ``path``, read only, as far
    as SQLite reads."""
    try:
        with sqlite3.connect(f"{path.absolute().as_uri()}?mode=ro&immutable=1", uri=True) as db:
            yield from db.execute(query)
    except (sqlite3.Error, OverflowError, ValueError):
        return


def sqlite_reading(folder: Path) -> Reading:
    """The messages of a rosbag2 folder's sqlite3 storage, as SQLite itself reads them.

    A message's timestamp is stored twice, in its row and in the timestamp index; a reader
    that orders by time reads the index, so both are read here (the table in its own order,
    then in time order), and a topic's count is the larger of the two.
    """
    reading = Reading()
    for path in sorted(folder.glob("*.db3")):
        names = dict(_sqlite_rows(path, "SELECT id, name FROM topics"))
        scans = []
        for query in ("SELECT topic_id, timestamp FROM messages",
                      "SELECT topic_id, timestamp FROM messages ORDER BY timestamp"):
            counts: Counter = Counter()
            for topic_id, timestamp in _sqlite_rows(path, query):
                counts[names.get(topic_id)] += 1
                if isinstance(timestamp, int):  # a damaged row may hold NULL or text
                    reading.times.add(timestamp)
            scans.append(counts)
        reading.total += max(sum(counts.values()) for counts in scans)
        for topic in set(scans[0]) | set(scans[1]):
            if topic is not None:
                reading.topics[topic] += max(counts[topic] for counts in scans)
    return reading


def rosbag1_reading(path: Path) -> Reading:
    """The messages rosbags' ROS 1 reader gives before its first error."""
    from rosbags.rosbag1 import Reader

    reading = Reading()
    try:
        with Reader(path) as reader:
            for connection, timestamp, _ in reader.messages():
                reading.topics[connection.topic] += 1
                reading.total += 1
                reading.times.add(timestamp)
    except Exception:  # the reading ends at the first error, whatever it is
        pass
    return reading


def leeds_time(text: str) -> int | None:
    """The time on the ``time:<secs>.<nsecs>`` line of a skeleton file's text, nanoseconds."""
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    if not lines or not lines[0].startswith("time:"):
        return None
    secs, _, nsecs = lines[0][5:].strip().partition(".")
    try:
        return int(secs) * 1_000_000_000 + (int(nsecs) if nsecs else 0)
    except ValueError:
        return None


def leeds_reading(folder: Path) -> Reading:
    """At most a message per skeleton and per robot file, at the skeleton files' times."""
    reading = Reading()
    skeletons = sorted((folder / "skeleton").glob("skl_*.txt"))
    robots = sorted((folder / "robot").glob("robot_*.txt"))
    reading.topics.update({"leeds/skeleton": len(skeletons), "leeds/robot": len(robots)})
    reading.total = len(skeletons) + len(robots)
    for path in skeletons:
        time_ns = leeds_time(path.read_bytes().decode("utf-8", "replace"))
        if time_ns is not None:
            reading.times.add(time_ns)
    return reading


def reference_reading(seed: Seed, source: Path) -> Reading:
    """The reference reading of ``source``, a copy (mutated or not) of ``seed``."""
    if seed.reference == "mcap":
        return mcap_reading(source)
    if seed.reference == "rosbag2_mcap":
        reading = Reading()
        for path in sorted(source.glob("*.mcap")):
            mcap_reading(path, reading)
        return reading
    if seed.reference == "sqlite":
        return sqlite_reading(source)
    if seed.reference == "rosbag1":
        return rosbag1_reading(source)
    return leeds_reading(source)


def _times(table: pa.Table) -> Iterable[tuple[str, set[int]]]:
    """(column, distinct non-null times) of every time column of ``table``."""
    for column in _TIME_COLUMNS:
        if column in table.column_names:
            values = pc.unique(table[column].drop_null()).to_pylist()
            yield column, set(values)


def _rows_per_topic(table: pa.Table) -> dict[str, int]:
    """Distinct log times of ``table``'s rows, per topic."""
    if "topic" not in table.column_names or "log_time_ns" not in table.column_names:
        return {}
    pairs = table.select(["topic", "log_time_ns"]).cast(
        pa.schema([("topic", pa.string()), ("log_time_ns", pa.int64())]))
    grouped = pairs.group_by("topic").aggregate([("log_time_ns", "count_distinct")])
    return dict(zip(grouped["topic"].to_pylist(),
                    grouped["log_time_ns_count_distinct"].to_pylist(), strict=True))


def _bad_dates(tables: dict[str, pa.Table], allowed: set[int]) -> list[str]:
    """A line per table with a ``date`` that is the UTC date of no time in ``allowed`` (a time
    past 2**63 counts with the negative int64 it wraps to: property 3 names that once)."""
    days = {(t if t < 2**63 else t - 2**64) // _DAY_NS for t in allowed}
    found = []
    for name, table in tables.items():
        if name == "raw_files" or "date" not in table.column_names:
            continue  # a failed source's raw_files row is dated by the day it was read
        dated = set(pc.unique(table["date"].cast(pa.int32()).drop_null()).to_pylist())
        if dated - days:
            first = pa.scalar(min(dated - days), pa.int32()).cast(pa.date32()).as_py()
            found.append(f"{name}.date: {len(dated - days)} date(s) of no time in the input, "
                         f"e.g. {first}")
    return found


def violations(result: object, mutated: Reading, original: Reading, output: str) -> list[str]:
    """Every property (module docstring) that ``result``, an ``ingest.results.SourceResult`` read
    with the default options (UTC dates), breaks, one line each; ``output`` is what was printed
    while it was read."""
    found = []
    if result.status not in STATUSES:
        found.append(f"status {result.status!r}")
    error = result.error
    if result.status != "ok" and (not isinstance(error, str) or not error.strip()):
        found.append(f"status {result.status} without an error")
    if isinstance(error, str) and ("\n" in error or "\r" in error):
        found.append(f"an error of {len(error.splitlines())} lines: {error[:200]!r}")
    if "Traceback" in output or (isinstance(error, str) and "Traceback" in error):
        found.append(f"a traceback was printed: {output[-300:]!r}")
    ours: Counter = Counter()
    for count in result.topics.values():
        ours[count.topic] += count.messages
    total = sum(ours.values())
    if total > max(mutated.total, original.total):
        found.append(f"{total} messages, more than the input holds "
                     f"({mutated.total} read by the reference, {original.total} in the seed)")
    if set(ours) == set(mutated.topics):
        for topic, count in ours.items():
            bound = max(mutated.topics[topic], original.topics[topic])
            if count > bound:
                found.append(f"{count} messages on {topic}, more than the input holds ({bound})")
    allowed = mutated.times | original.times
    for name, table in result.tables.items():
        for column, times in _times(table):
            invented = times - allowed
            wrapped = {t for t in invented if t < 0 and t + 2**64 in allowed}
            if wrapped:
                found.append(f"{name}.{column}: {len(wrapped)} time(s) of the input past "
                             f"2**63 wrapped round to before 1970, e.g. {min(wrapped)} "
                             f"(in the input: {min(wrapped) + 2**64})")
            if invented - wrapped:
                found.append(f"{name}.{column}: {len(invented - wrapped)} time(s) not in the "
                             f"input, e.g. {min(invented - wrapped)}")
        if name == "raw_files":
            continue
        per_topic = _rows_per_topic(table)
        for topic, distinct in per_topic.items():
            if distinct > ours[topic]:
                found.append(f"{name}: rows at {distinct} log times on {topic}, which has "
                             f"{ours[topic]} messages")
    found += _bad_dates(result.tables, allowed)
    for when in (result.first_time_ns, result.last_time_ns):
        if when is not None and when not in allowed:
            wrapped = when < 0 and when + 2**64 in allowed
            found.append(f"first/last time {when} " + (
                "is a time of the input past 2**63 wrapped round to before 1970" if wrapped
                else "not in the input"))
    return found
