"""Serialised ROS messages read field by field, all messages of a channel at once.

A :class:`Cursors` holds one read position per message in a shared byte buffer. Each read
(a scalar, a run of doubles, a string) gathers the value at every message's cursor in one numpy
operation and advances the cursors past it, so a decoder's loop runs over the fields of a
message type, never over messages. A sequence of structs is read by looping over the element
index with a mask of the messages that still have an element there.

Both serialisations are handled: ROS 2 CDR (little-endian, XCDR1: every primitive aligned to
its size, relative to the end of the 4-byte encapsulation header; strings carry a trailing NUL)
and ROS 1 (no alignment, strings without NUL). A message whose bytes disagree with the layout
(a length that runs past its end, big-endian CDR, bytes left over) is flagged in ``ok`` so that
its caller can hand it to a generic decoder instead.
"""

from __future__ import annotations

import numpy as np
import pyarrow as pa

from ingest.reader import window

CDR_LE = (0, 1)  # encapsulation header bytes 0-1 of little-endian plain CDR
MAX_STRING = 1 << 16
MAX_SEQUENCE = 1 << 20
# A CDR serialiser may pad a message to a multiple of its largest alignment.
_CDR_SLACK = 7


class Cursors:
    """A read position per message in ``data``.

    Parameters
    ----------
    data : ndarray of uint8, shape (n_bytes,)
        The buffer the messages lie in.
    starts, lengths : ndarray of int64, shape (n,)
        Byte offset and size of each message in ``data``.
    ros1 : bool
        ROS 1 serialisation; otherwise little-endian ROS 2 CDR with its encapsulation header.

    Attributes
    ----------
    ok : ndarray of bool, shape (n,)
        False for the messages whose bytes did not fit a read so far.
    """

    def __init__(self, data: np.ndarray, starts: np.ndarray, lengths: np.ndarray,
                 ros1: bool) -> None:
        self.data = data
        self.start = np.asarray(starts, np.int64)
        self.end = self.start + np.asarray(lengths, np.int64)
        self.ros1 = ros1
        self.origin = self.start if ros1 else self.start + 4
        self.cursor = self.origin.copy()
        self.ok = self.end >= self.origin
        if not ros1 and len(data):
            first = np.minimum(self.start, len(data) - 2)
            self.ok &= (data[first] == CDR_LE[0]) & (data[first + 1] == CDR_LE[1])

    @classmethod
    def of_bytes(cls, messages: list[bytes], ros1: bool) -> Cursors:
        lengths = np.fromiter(map(len, messages), np.int64, len(messages))
        starts = np.zeros(len(messages), np.int64)
        np.cumsum(lengths[:-1], out=starts[1:])
        return cls(np.frombuffer(b"".join(messages), np.uint8), starts, lengths, ros1)

    def __len__(self) -> int:
        return len(self.start)

    def _live(self, live: np.ndarray | None) -> np.ndarray:
        return self.ok.copy() if live is None else self.ok & live

    def _align(self, size: int, live: np.ndarray) -> None:
        if not self.ros1 and size > 1:
            rel = self.cursor - self.origin
            self.cursor = np.where(live, self.origin + (rel + size - 1) // size * size,
                                   self.cursor)

    def _take(self, size: int, alignment: int, live: np.ndarray | None) -> np.ndarray:
        """The offsets of a ``size``-byte read at every live cursor (aligned to
        ``alignment``); cursors that run past their message are flagged, and every offset
        returned is safe to read at."""
        live = self._live(live)
        self._align(alignment, live)
        fits = self.cursor + size <= self.end
        self.ok &= fits | ~live
        live &= fits
        at = np.where(live, self.cursor, 0)
        self.cursor = np.where(live, self.cursor + size, self.cursor)
        return at

    def scalar(self, dtype: str, live: np.ndarray | None = None) -> np.ndarray:
        """One value of little-endian ``dtype`` per message (0 where not live or not ok)."""
        kind = np.dtype(dtype)
        at = self._take(kind.itemsize, kind.itemsize, live)
        if len(self.data) < kind.itemsize:
            return np.zeros(len(at), kind)
        return window(self.data, kind)[at]

    def doubles(self, count: int, live: np.ndarray | None = None) -> np.ndarray:
        """``count`` float64 per message, shape (n, count)."""
        at = self._take(8 * count, 8, live)
        if len(self.data) < 8 * count:
            # No message fits in so short a buffer (all were flagged), and the offset 0 given
            # for the others would read past its end.
            return np.zeros((len(at), count))
        return window(self.data, np.dtype("<f8"))[at[:, None] + 8 * np.arange(count)]

    def count(self, live: np.ndarray | None = None, min_size: int = 1) -> np.ndarray:
        """A sequence length (uint32) per message, as int64; implausible ones are flagged: past
        :data:`MAX_SEQUENCE`, or more elements of at least ``min_size`` bytes than the bytes
        left hold (a corrupt count must not drive a decoder's loop over the elements)."""
        live = self._live(live)
        # Where a cursor is not live the gather read some other bytes: no length there.
        n = np.where(live, self.scalar("<u4", live).astype(np.int64), 0)
        self.ok &= (n <= MAX_SEQUENCE) & (n * min_size <= self.end - self.cursor)
        return np.where(self.ok, n, 0)

    def string(self, live: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Start offsets and lengths (bytes, without NUL) of a string field per message."""
        live = self._live(live)
        length = self.scalar("<u4", live).astype(np.int64)
        self.ok &= (length <= MAX_STRING) | ~live
        if not self.ros1:
            self.ok &= (length >= 1) | ~live  # CDR strings include their NUL
        live &= self.ok
        length = np.where(live, length, 0)
        offsets = self.cursor.copy()
        self.cursor = self.cursor + length
        self.ok &= self.cursor <= self.end
        text_length = length if self.ros1 else np.maximum(length - 1, 0)
        return offsets, text_length

    def doubles_sequence(self, live: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """A ``float64[]`` field: the offset of its first value and its length per message."""
        n = self.count(live)
        # An empty sequence has no first value to align.
        at = self._take(0, 8, self._live(live) & (n > 0))
        size = 8 * n
        self.ok &= self.cursor + size <= self.end
        n = np.where(self.ok, n, 0)
        self.cursor = self.cursor + 8 * n
        return at, n

    def skip_sequence(self, element_size: int, alignment: int,
                      live: np.ndarray | None = None) -> np.ndarray:
        """Step over a sequence of fixed-size elements (``element_size`` bytes each, aligned
        to ``alignment`` in CDR); returns its length per message."""
        n = self.count(live, min_size=element_size)
        self._take(0, alignment, self._live(live) & (n > 0))
        size = element_size * n
        self.ok &= self.cursor + size <= self.end
        n = np.where(self.ok, n, 0)
        self.cursor = self.cursor + element_size * n
        return n

    def finished(self) -> None:
        """Flag messages with bytes left over after their last field (beyond CDR padding)."""
        slack = self.end - self.cursor
        self.ok &= (slack >= 0) & (slack <= (0 if self.ros1 else _CDR_SLACK))

    def header_stamp(self, live: np.ndarray | None = None) -> np.ndarray:
        """A ``std_msgs/Header``'s stamp (int64 ns); its frame id is read next."""
        if self.ros1:
            self.scalar("<u4", live)  # seq
            sec = self.scalar("<u4", live).astype(np.int64)
        else:
            sec = self.scalar("<i4", live).astype(np.int64)
        return sec * 1_000_000_000 + self.scalar("<u4", live).astype(np.int64)

    def float64_at(self, offsets: np.ndarray) -> np.ndarray:
        """The float64 at each byte offset (offsets must be valid)."""
        if len(self.data) < 8:
            return np.zeros(len(offsets))
        return window(self.data, np.dtype("<f8"))[offsets]


def string_array(data: np.ndarray, offsets: np.ndarray, lengths: np.ndarray) -> pa.Array:
    """A pyarrow string array of the given slices of ``data``, built without a Python loop."""
    total = int(lengths.sum())
    value_offsets = np.zeros(len(lengths) + 1, np.int64)
    np.cumsum(lengths, out=value_offsets[1:])
    if total:
        position = np.repeat(offsets - value_offsets[:-1], lengths) + np.arange(total)
        values = data[position]
    else:
        values = np.zeros(0, np.uint8)
    array = pa.LargeStringArray.from_buffers(
        len(lengths), pa.py_buffer(value_offsets), pa.py_buffer(values.tobytes())
    )
    return array.cast(pa.string())
