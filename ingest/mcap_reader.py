"""MCAP files read as a stream, so that a truncated or corrupt file gives up what it holds.

The summary section (and with it the index) is at the end of the file, which is exactly what a
robot that lost power never wrote. So the file is read front to back. The walk over records is
our own rather than the mcap library's ``StreamReader``: that reader builds a Python object for
every record, message indexes included, which made it 3 to 4 times slower than the rest of
ingest together. Here only the framing (opcode, length) is read for each record; Header, Schema,
Channel and Chunk bodies are parsed with the mcap library's own record classes; message records
become (log time, payload) pairs; index and summary records are skipped unread.

A chunk whose decompression or CRC check fails is skipped with a warning and the chunks after it
are still read. Damage to the framing itself (a length past the end of the file, a truncated
record) ends the read with :class:`DamagedSourceError`.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterator
from io import BytesIO
from pathlib import Path

import lz4.frame
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Header, Schema

from ingest.errors import DamagedSourceError
from ingest.reader import Connection, MessageBatch
from ingest.roles import normalise_msgtype

MAGIC = b"\x89MCAP0\r\n"
_RECORD_HEADER = struct.Struct("<BQ")
_MESSAGE_HEADER = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time
_ENCODINGS = {"cdr": "cdr", "ros1": "ros1", "json": "json"}


class McapReader:
    """Messages of one MCAP file (profiles ros2/cdr, ros1 and JSON with jsonschema)."""

    format = "mcap"

    def __init__(self, path: Path) -> None:
        self.path = path
        self.profile = ""
        self._warnings: list[str] = []
        self._schemas: dict[int, Schema] = {}
        self._connections: dict[int, Connection] = {}

    def warnings(self) -> list[str]:
        return list(self._warnings)

    def batches(self) -> Iterator[MessageBatch]:
        size = self.path.stat().st_size
        with open(self.path, "rb") as stream:
            if stream.read(len(MAGIC)) != MAGIC:
                raise DamagedSourceError(self.path, "no MCAP magic at the start")
            while True:
                offset = stream.tell()
                head = stream.read(_RECORD_HEADER.size)
                if not head:
                    raise DamagedSourceError(self.path, f"ends at byte {offset} without a footer")
                if len(head) < _RECORD_HEADER.size:
                    raise DamagedSourceError(self.path, f"truncated record at byte {offset}")
                opcode, length = _RECORD_HEADER.unpack(head)
                if length > size - stream.tell():
                    raise DamagedSourceError(
                        self.path, f"record at byte {offset} claims {length} bytes, past the end")
                if opcode == Opcode.FOOTER:
                    return
                if opcode not in (Opcode.CHUNK, Opcode.MESSAGE, Opcode.SCHEMA, Opcode.CHANNEL,
                                  Opcode.HEADER):
                    stream.seek(length, 1)  # indexes, statistics, attachments: not needed
                    continue
                body = stream.read(length)
                try:
                    yield from self._record(opcode, body)
                except _ChunkError as err:
                    self._warnings.append(f"skipped a corrupt chunk at byte {offset}: {err}")
                except (struct.error, ValueError, UnicodeDecodeError) as err:
                    raise DamagedSourceError(
                        self.path, f"bad record at byte {offset}: {err}") from err

    def _record(self, opcode: int, body: bytes) -> Iterator[MessageBatch]:
        if opcode == Opcode.CHUNK:
            chunk = Chunk.read(ReadDataStream(BytesIO(body)))
            yield from self._chunk_batches(_decompress(chunk))
        elif opcode == Opcode.MESSAGE:
            yield from self._chunk_batches(_RECORD_HEADER.pack(opcode, len(body)) + body)
        elif opcode == Opcode.SCHEMA:
            schema = Schema.read(ReadDataStream(BytesIO(body)))
            self._schemas[schema.id] = schema
        elif opcode == Opcode.CHANNEL:
            self._add_channel(Channel.read(ReadDataStream(BytesIO(body))))
        elif opcode == Opcode.HEADER:
            self.profile = Header.read(ReadDataStream(BytesIO(body))).profile

    def _add_channel(self, channel: Channel) -> None:
        schema = self._schemas.get(channel.schema_id)
        definition = schema.data.decode("utf-8", "replace") if schema is not None else ""
        name = schema.name if schema is not None else ""
        encoding = _ENCODINGS.get(channel.message_encoding, channel.message_encoding)
        self._connections[channel.id] = Connection(channel.id, channel.topic,
                                                   normalise_msgtype(name), encoding, definition)

    def _chunk_batches(self, records: bytes) -> Iterator[MessageBatch]:
        """The messages of a chunk's records, one batch per channel, in record order."""
        batches: dict[int, MessageBatch] = {}
        unpack_record, unpack_message = _RECORD_HEADER.unpack_from, _MESSAGE_HEADER.unpack_from
        pos, end = 0, len(records)
        while pos < end:
            if pos + _RECORD_HEADER.size > end:
                raise _ChunkError("a record header runs past the end of the chunk")
            opcode, length = unpack_record(records, pos)
            body = pos + _RECORD_HEADER.size
            pos = body + length
            if pos > end:
                raise _ChunkError("a record runs past the end of the chunk")
            if opcode == Opcode.MESSAGE:
                channel_id, _, log_time, _ = unpack_message(records, body)
                batch = batches.get(channel_id)
                if batch is None:
                    connection = self._connections.get(channel_id)
                    if connection is None:
                        continue  # a message before its channel: not decodable
                    batch = batches[channel_id] = MessageBatch(connection, [], [])
                batch.log_times.append(log_time)
                batch.payloads.append(records[body + _MESSAGE_HEADER.size : pos])
            elif opcode == Opcode.SCHEMA:
                schema = Schema.read(ReadDataStream(BytesIO(records[body:pos])))
                self._schemas[schema.id] = schema
            elif opcode == Opcode.CHANNEL:
                self._add_channel(Channel.read(ReadDataStream(BytesIO(records[body:pos]))))
        yield from batches.values()


class _ChunkError(Exception):
    """A chunk that cannot be used; the chunks after it still can."""


def _decompress(chunk: Chunk) -> bytes:
    try:
        if chunk.compression == "zstd":
            data = zstandard.ZstdDecompressor().decompress(
                chunk.data, max_output_size=chunk.uncompressed_size)
        elif chunk.compression == "lz4":
            data = lz4.frame.decompress(chunk.data)
        elif chunk.compression == "":
            data = chunk.data
        else:
            raise _ChunkError(f"unsupported compression {chunk.compression!r}")
    except (zstandard.ZstdError, RuntimeError, ValueError) as err:
        raise _ChunkError(f"{chunk.compression} decompression failed: {err}") from err
    if len(data) != chunk.uncompressed_size:
        raise _ChunkError(f"{len(data)} bytes where {chunk.uncompressed_size} were announced")
    if chunk.uncompressed_crc != 0 and zlib.crc32(data) != chunk.uncompressed_crc:
        raise _ChunkError("CRC mismatch")
    return data
