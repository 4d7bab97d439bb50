"""The one record shape every log reader yields: a batch of one connection's raw messages.

Readers read bytes; decoding is chosen afterwards, once per connection (``ingest.decode``).
Messages come in batches (an MCAP chunk's messages of one channel, say) so that no Python object
is built per message on the way: a batch is the buffer the messages were read into (a chunk's
decompressed records) and the offset and length of each message in it, so the message bytes are
never copied one by one. A reader that meets damage part-way raises
:class:`ingest.errors.DamagedSourceError` after yielding everything before it.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np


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
    """Messages of one connection in file order, as slices of one byte buffer.

    Attributes
    ----------
    connection : Connection
    log_times : ndarray of int64, shape (n,)
        Log time of each message, nanoseconds since the epoch.
    data : ndarray of uint8, shape (n_bytes,)
        The buffer that holds the payloads (read-only; shared with other batches).
    starts, lengths : ndarray of int64, shape (n,)
        Where each serialised payload starts in ``data``, and its size, in bytes.
    """

    connection: Connection
    log_times: np.ndarray
    data: np.ndarray
    starts: np.ndarray
    lengths: np.ndarray

    @classmethod
    def of_bytes(cls, connection: Connection, log_times: Sequence[int],
                 payloads: Sequence[bytes]) -> MessageBatch:
        """A batch of payloads that arrived one by one (joined into one buffer)."""
        return cls(connection, np.asarray(log_times, np.int64), *_joined(payloads))


class Payloads:
    """The serialised messages of one connection: slices of the buffers of its batches.

    Parameters
    ----------
    parts : sequence of (data, starts, lengths)
        ``data`` an ndarray of uint8; ``starts`` and ``lengths`` ndarrays of int64, shape (k,):
        byte offset and size of each message of the part. Messages are numbered across the
        parts, in order.

    Attributes
    ----------
    lengths : ndarray of int64, shape (n,)
        Size of every message, bytes.
    """

    def __init__(self, parts: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray]]) -> None:
        self._parts = [(data, np.asarray(starts, np.int64), np.asarray(lengths, np.int64))
                       for data, starts, lengths in parts]
        self._bounds = np.zeros(len(self._parts) + 1, np.int64)
        np.cumsum([len(starts) for _, starts, _ in self._parts], out=self._bounds[1:])
        self.lengths = (np.concatenate([lengths for _, _, lengths in self._parts])
                        if self._parts else np.zeros(0, np.int64))

    @classmethod
    def of_bytes(cls, messages: Sequence[bytes]) -> Payloads:
        return cls([_joined(messages)])

    @classmethod
    def of_batches(cls, batches: Sequence[MessageBatch]) -> Payloads:
        return cls([(b.data, b.starts, b.lengths) for b in batches])

    def __len__(self) -> int:
        return len(self.lengths)

    def __getitem__(self, i: int) -> bytes:
        """The bytes of message ``i`` (a copy: for the few messages decoded one at a time)."""
        part = int(np.searchsorted(self._bounds, i, side="right")) - 1
        data, starts, lengths = self._parts[part]
        k = i - int(self._bounds[part])
        return data[starts[k] : starts[k] + lengths[k]].tobytes()

    def parts(self, index: np.ndarray) -> Iterator[tuple[np.ndarray, np.ndarray, slice]]:
        """For ascending message numbers ``index`` (int64, shape (m,)): each buffer that holds
        some of them, their start offsets in it (bytes) and the slice of ``index`` they are."""
        cut = np.searchsorted(index, self._bounds)
        for part, (data, starts, _) in enumerate(self._parts):
            first, stop = int(cut[part]), int(cut[part + 1])
            if first < stop:
                yield data, starts[index[first:stop] - self._bounds[part]], slice(first, stop)


def _joined(payloads: Sequence[bytes]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``payloads`` joined into one buffer (uint8), with the start and length of each (int64,
    shape (n,), bytes)."""
    lengths = np.fromiter(map(len, payloads), np.int64, len(payloads))
    starts = np.zeros(len(payloads), np.int64)
    np.cumsum(lengths[:-1], out=starts[1:])
    return np.frombuffer(b"".join(payloads), np.uint8), starts, lengths


def window(data: np.ndarray, dtype: np.dtype) -> np.ndarray:
    """``data`` (uint8, shape (n_bytes,)) seen as one ``dtype`` item starting at every byte.

    ``window(data, dtype)[offsets]`` reads the items at any byte offsets in one vectorised
    gather; the view itself copies nothing. Shape (max(n_bytes - dtype.itemsize + 1, 0),).
    """
    count = len(data) - dtype.itemsize + 1
    if count <= 0:
        return np.zeros(0, dtype)
    return np.ndarray((count,), dtype, buffer=data, strides=(1,))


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
