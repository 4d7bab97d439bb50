"""MCAP files read as a stream, so that a truncated or corrupt file gives up what it holds.

The summary section (and with it the index) is at the end of the file, which is exactly what a
robot that lost power never wrote. So the file is read front to back with the mcap library's
``StreamReader``; chunks are decompressed and checked here, one at a time, so that a chunk whose
CRC fails is skipped with a warning while the chunks after it are still read. Damage to the
record framing itself ends the read with :class:`DamagedSourceError`.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

from mcap.records import Channel, Chunk, Header, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from ingest.errors import DamagedSourceError
from ingest.reader import Connection, RawMessage
from ingest.roles import normalise_msgtype

_ENCODINGS = {"cdr": "cdr", "ros1": "ros1", "json": "json"}


class McapReader:
    """Messages of one MCAP file (profiles ros2/cdr, ros1 and JSON with jsonschema)."""

    format = "mcap"

    def __init__(self, path: Path) -> None:
        self.path = path
        self.profile = ""
        self._warnings: list[str] = []

    def warnings(self) -> list[str]:
        return list(self._warnings)

    def messages(self) -> Iterator[RawMessage]:
        schemas: dict[int, Schema] = {}
        connections: dict[int, Connection] = {}
        size = self.path.stat().st_size
        with open(self.path, "rb") as stream:
            reader = StreamReader(stream, emit_chunks=True, validate_crcs=True,
                                  record_size_limit=size)
            records = reader.records
            while True:
                try:
                    record = next(records)
                except StopIteration:
                    return
                except Exception as err:  # whatever damaged bytes make the parser throw
                    raise DamagedSourceError(self.path, _describe(err, stream.tell())) from err
                if isinstance(record, Chunk):
                    try:
                        inner = breakup_chunk(record, validate_crc=True)
                    except Exception as err:  # any decompression error
                        self._warnings.append(
                            f"skipped a corrupt chunk of {record.message_start_time}.."
                            f"{record.message_end_time} ns: {_describe(err, None)}")
                        continue
                else:
                    inner = [record]
                for item in inner:
                    if isinstance(item, Message):
                        connection = connections.get(item.channel_id)
                        if connection is not None:
                            yield RawMessage(connection, item.log_time, item.data)
                    elif isinstance(item, Schema):
                        schemas[item.id] = item
                    elif isinstance(item, Channel):
                        connections[item.id] = _connection(item, schemas.get(item.schema_id))
                    elif isinstance(item, Header):
                        self.profile = item.profile


def _connection(channel: Channel, schema: Schema | None) -> Connection:
    definition = schema.data.decode("utf-8", "replace") if schema is not None else ""
    name = schema.name if schema is not None else ""
    encoding = _ENCODINGS.get(channel.message_encoding, channel.message_encoding)
    return Connection(channel.id, channel.topic, normalise_msgtype(name), encoding, definition)


def _describe(err: BaseException, offset: int | None) -> str:
    text = str(err).splitlines()[0] if str(err) else type(err).__name__
    where = f" near byte {offset}" if offset is not None else ""
    return f"{type(err).__name__}: {text}{where}"
