"""MCAP files read as a stream, so that a truncated or corrupt file gives up what it holds.

The summary section (and with it the index) is at the end of the file, which is exactly what a
robot that lost power never wrote. So the file is read front to back (memory-mapped, not read
into memory). The walk over records is our own rather than the mcap library's
``StreamReader``: that reader builds a Python object for every record, message indexes
included, which made it 3 to 4 times slower than the rest of ingest together. Here the
top-level records are framed one by one (a few per chunk); Header, Schema and Channel bodies
are parsed with the mcap library's own record classes; a chunk's records are walked with numpy
(:mod:`ingest.mcap_records`), using the MessageIndex records that follow the chunk as hints, and
its messages become batches that point into the decompressed chunk: nothing is copied or built
per message. Other index and summary records are skipped unread.

A chunk whose decompression or CRC check fails is skipped with a warning and the chunks after it
are still read. Damage to the framing itself (a length past the end of the file, a truncated
record) ends the read with :class:`DamagedSourceError`.

The file is read with ``pread`` a block at a time, never memory-mapped: a file that another
process truncates while it is read would fault a mapping (SIGBUS) and kill the process, where a
read just comes back short. The read covers the file's size when it starts (a file that grows
meanwhile is read up to that size); one that shrinks ends the read with a
:class:`DamagedSourceError` that says so, and keeps the messages before the cut. A file
replaced by a rename is read whole as it was when opened.
"""

from __future__ import annotations

import os
import struct
import zlib
from collections.abc import Iterator
from io import BytesIO
from pathlib import Path

import lz4.frame
import numpy as np
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Channel, Header, Schema

from ingest.errors import DamagedSourceError
from ingest.mcap_records import (
    MESSAGE_HEADS,
    MESSAGE_PREFIX,
    RECORD_HEADER,
    RECORD_HEADS,
    RecordsError,
    hint_offsets,
    message_offsets,
    same_size_run,
)
from ingest.reader import Connection, MessageBatch, window
from ingest.roles import normalise_msgtype

MAGIC = b"\x89MCAP0\r\n"
_CHUNK_HEAD = struct.Struct("<QQQI")  # start time, end time, uncompressed size, crc
_ENCODINGS = {"cdr": "cdr", "ros1": "ros1", "json": "json"}
_PARSED = (Opcode.SCHEMA, Opcode.CHANNEL, Opcode.HEADER)
_MESSAGE_FIELDS = MESSAGE_PREFIX - RECORD_HEADER.size  # bytes of a message body before the data
_INT64_MAX = 2**63 - 1  # the latest log time a table holds, nanoseconds
_BLOCK = 16 << 20  # bytes read at once; a longer record (a big chunk) is read whole


class McapReader:
    """Messages of one MCAP file (profiles ros2/cdr, ros1 and JSON with jsonschema)."""

    format = "mcap"

    def __init__(self, path: Path) -> None:
        self.path = path
        self.profile = ""
        self._warnings: list[str] = []
        self._schemas: dict[int, Schema] = {}
        self._connections: dict[int, Connection] = {}
        self._zstd = zstandard.ZstdDecompressor()

    def warnings(self) -> list[str]:
        return list(self._warnings)

    def batches(self) -> Iterator[MessageBatch]:
        with open(self.path, "rb") as handle:
            yield from self._walk(_FileBytes(self.path, handle.fileno()))

    def _walk(self, data: _FileBytes) -> Iterator[MessageBatch]:
        """The top-level records of the file, one by one (a chunk's messages at once)."""
        size = data.size
        if size < len(MAGIC) or bytes(data.span(0, len(MAGIC))) != MAGIC:
            raise DamagedSourceError(self.path, "no MCAP magic at the start")
        # The last chunk, held back until the MessageIndex records after it have been seen.
        pending: tuple[int, np.ndarray] | None = None
        hints: list[np.ndarray] = []
        pos = len(MAGIC)
        try:
            while True:
                offset = pos
                if pos == size:
                    raise DamagedSourceError(self.path, f"ends at byte {offset} without a footer")
                if pos + RECORD_HEADER.size > size:
                    raise DamagedSourceError(self.path, f"truncated record at byte {offset}")
                opcode, length = RECORD_HEADER.unpack_from(
                    data.span(pos, pos + RECORD_HEADER.size))
                body, pos = pos + RECORD_HEADER.size, pos + RECORD_HEADER.size + length
                if pos > size:
                    raise DamagedSourceError(
                        self.path, f"record at byte {offset} claims {length} bytes, past the end")
                if opcode == Opcode.MESSAGE_INDEX:
                    if pending is not None:
                        index = data.span(body, pos)
                        hints.append(hint_offsets(index, 0, len(index)))
                    continue
                if pending is not None:
                    chunk, pending = pending, None
                    yield from self._chunk_batches(*chunk, hints)
                    hints = []
                if opcode == Opcode.FOOTER:
                    return
                if opcode == Opcode.CHUNK:
                    pending = self._open_chunk(data.span(body, pos), offset)
                elif opcode == Opcode.MESSAGE:
                    if length + RECORD_HEADER.size < MESSAGE_PREFIX:
                        raise DamagedSourceError(self.path, f"bad record at byte {offset}: "
                                                 "a message shorter than its header")
                    # An unchunked file: the run of same-size messages from here, at once (as
                    # far as the block read holds; the walk goes on from where the run stops).
                    record = pos - offset
                    run = data.span_from(offset, record)
                    count = same_size_run(run, window(run, RECORD_HEADS), 0, record)
                    pos = offset + record * count
                    yield from self._batches(run, record * np.arange(count, dtype=np.int64))
                elif opcode in _PARSED:
                    self._parse(offset, opcode, data.span(body, pos))
                # Indexes, statistics, attachments: not needed.
        except DamagedSourceError:
            if pending is not None:  # a whole chunk before the damage: its messages count
                chunk, pending = pending, None
                yield from self._chunk_batches(*chunk, hints)
            raise

    def _open_chunk(self, body: np.ndarray, offset: int) -> tuple[int, np.ndarray] | None:
        """The decompressed records of the chunk at byte ``offset`` whose body is ``body``,
        or None (and a warning)."""
        try:
            return offset, self._decompress(body)
        except _ChunkError as err:
            self._warnings.append(f"skipped a corrupt chunk at byte {offset}: {err}")
            return None

    def _chunk_batches(self, offset: int, records: np.ndarray,
                       hints: list[np.ndarray]) -> Iterator[MessageBatch]:
        """The messages of one chunk's records, one batch per channel (first seen first)."""
        def other(opcode: int, body: int, stop: int) -> None:
            if opcode in _PARSED:
                self._parse(offset, opcode, records[body:stop])

        try:
            starts = message_offsets(
                records, np.concatenate(hints) if hints else np.zeros(0, np.int64), other)
        except RecordsError as err:
            self._warnings.append(f"skipped a corrupt chunk at byte {offset}: {err} of the chunk")
            return
        yield from self._batches(records, starts)

    def _batches(self, data: np.ndarray, starts: np.ndarray) -> Iterator[MessageBatch]:
        """Batches of the Message records at byte offsets ``starts`` (int64) of ``data``."""
        if not len(starts):
            return
        heads = window(data, MESSAGE_HEADS)[starts]
        late = heads["log_time"] > _INT64_MAX
        if late.any():
            # Times are uint64 in MCAP and int64 nanoseconds in every table: past 2**63 they
            # would wrap round to before 1970.
            self._warnings.append(f"skipped {int(late.sum())} messages whose log time is past "
                                  "the year 2262 (a damaged time)")
            heads, starts = heads[~late], starts[~late]
            if not len(starts):
                return
        channels = heads["channel_id"]
        if (channels == channels[0]).all():
            order: list[int] = [int(channels[0])]
        else:
            ids, first = np.unique(channels, return_index=True)
            order = ids[np.argsort(first)].tolist()
        for channel_id in order:
            connection = self._connections.get(channel_id)
            if connection is None:
                continue  # a message before its channel: not decodable
            mine = slice(None) if len(order) == 1 else channels == channel_id
            yield MessageBatch(connection, heads["log_time"][mine].astype(np.int64), data,
                               starts[mine] + MESSAGE_PREFIX,
                               heads["length"][mine].astype(np.int64) - _MESSAGE_FIELDS)

    def _parse(self, offset: int, opcode: int, body: np.ndarray) -> None:
        """Header, Schema or Channel record ``body``, parsed with the mcap library's classes."""
        stream = ReadDataStream(BytesIO(body.tobytes()))
        try:
            if opcode == Opcode.SCHEMA:
                schema = Schema.read(stream)
                self._schemas[schema.id] = schema
            elif opcode == Opcode.CHANNEL:
                self._add_channel(Channel.read(stream))
            else:
                self.profile = Header.read(stream).profile
        except (struct.error, ValueError, UnicodeDecodeError, McapError) as err:
            raise DamagedSourceError(self.path, f"bad record at byte {offset}: "
                                     f"{err or type(err).__name__}") from err

    def _add_channel(self, channel: Channel) -> None:
        schema = self._schemas.get(channel.schema_id)
        definition = schema.data.decode("utf-8", "replace") if schema is not None else ""
        name = schema.name if schema is not None else ""
        encoding = _ENCODINGS.get(channel.message_encoding, channel.message_encoding)
        self._connections[channel.id] = Connection(channel.id, channel.topic,
                                                   normalise_msgtype(name), encoding, definition)

    def _decompress(self, data: np.ndarray) -> np.ndarray:
        """The records of the Chunk record whose body is ``data`` (uint8), decompressed and
        CRC-checked, as uint8. The body is parsed here rather than with ``mcap.records.Chunk``,
        which would copy the compressed bytes twice."""
        stop = len(data)
        try:
            _, _, size, crc = _CHUNK_HEAD.unpack_from(data, 0)
            at = _CHUNK_HEAD.size
            (name_length,) = struct.unpack_from("<I", data, at)
            compression = bytes(data[at + 4 : at + 4 + name_length]).decode()
            at += 4 + name_length
            (records_length,) = struct.unpack_from("<Q", data, at)
        except (struct.error, UnicodeDecodeError) as err:
            raise _ChunkError(f"a chunk header that does not parse: {err}") from err
        at += 8
        if at + records_length > stop:
            raise _ChunkError("a chunk whose records run past its end")
        packed = memoryview(data[at : at + records_length])
        try:
            if compression == "zstd":
                out = self._zstd.decompress(packed, max_output_size=size)
            elif compression == "lz4":
                out = lz4.frame.decompress(packed)
            elif compression == "":
                out = packed
            else:
                raise _ChunkError(f"unsupported compression {compression!r}")
        except (zstandard.ZstdError, RuntimeError, ValueError) as err:
            raise _ChunkError(f"{compression} decompression failed: {err}") from err
        if len(out) != size:
            raise _ChunkError(f"{len(out)} bytes where {size} were announced")
        if crc != 0 and zlib.crc32(out) != crc:
            raise _ChunkError("CRC mismatch")
        return np.frombuffer(out, np.uint8)


class _ChunkError(Exception):
    """A chunk that cannot be used; the chunks after it still can."""


class _FileBytes:
    """The bytes of an open file, read with ``pread`` a block at a time.

    ``span`` and ``span_from`` return uint8 arrays over the block that holds the range asked
    for, reading a new block (at least :data:`_BLOCK` bytes, or the whole range) when the one
    held does not. Arrays handed out keep their block alive, so batches may point into them.
    """

    def __init__(self, path: Path, fd: int) -> None:
        self.path = path
        self.size = os.fstat(fd).st_size
        self._fd = fd
        self._base = 0
        self._block = np.zeros(0, np.uint8)

    def span(self, start: int, stop: int) -> np.ndarray:
        """Bytes ``[start, stop)`` of the file; ``stop`` at most :attr:`size`."""
        return self.span_from(start, stop - start)[: stop - start]

    def span_from(self, start: int, length: int) -> np.ndarray:
        """Bytes from ``start`` to the end of the block that holds ``[start, start + length)``."""
        if start < self._base or start + length > self._base + len(self._block):
            self._read(start, max(length, min(_BLOCK, self.size - start)))
        return self._block[start - self._base :]

    def _read(self, start: int, length: int) -> None:
        block = bytearray(length)
        done = 0
        while done < length:
            got = os.preadv(self._fd, [memoryview(block)[done:]], start + done)
            if got == 0:
                now = os.fstat(self._fd).st_size
                raise DamagedSourceError(
                    self.path, f"the file shrank from {self.size} to {now} bytes while it was "
                    f"read (at byte {start + done}); another process truncated or is rewriting "
                    "it: copy logs in under a temporary name and rename them when complete")
            done += got
        self._base, self._block = start, np.frombuffer(block, np.uint8)
