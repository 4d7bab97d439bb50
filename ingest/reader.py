"""The one record shape every log reader yields: a batch of one connection's raw messages.

Readers read bytes; decoding is chosen afterwards, once per connection (``ingest.decode``).
Messages come in batches (an MCAP chunk's messages of one channel, say) so that no Python object
is built per message on the way. A reader that meets damage part-way raises
:class:`ingest.errors.DamagedSourceError` after yielding everything before it.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Protocol


@dataclass(frozen=True)
class Connection:
    """A topic of one source with its type and serialisation.

    Attributes
    ----------
    id : int
        Unique within the source.
    topic : str
    msgtype : str
        Normalised ``pkg/msg/Name``.
    encoding : str
        ``cdr`` (ROS 2), ``ros1`` or ``json``.
    definition : str
        The message definition (ROS .msg text with dependencies) or the JSON schema; may be empty.
    """

    id: int
    topic: str
    msgtype: str
    encoding: str
    definition: str


@dataclass
class MessageBatch:
    """Messages of one connection in file order: log times (ns) and serialised payloads."""

    connection: Connection
    log_times: list[int]
    payloads: list[bytes]


class LogReader(Protocol):
    """What ``ingest.read_source`` needs of a reader."""

    format: str
    profile: str

    def batches(self) -> Iterator[MessageBatch]:
        """Every message in file order; DamagedSourceError after the last good one."""
        ...

    def warnings(self) -> list[str]:
        """Damage that was skipped over without stopping (e.g. one corrupt chunk)."""
        ...
