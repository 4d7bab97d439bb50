"""A run of MCAP records (a chunk's decompressed records) walked in long strides with numpy.

Records must be walked in order: where a record starts is known only from the length of the one
before, and a Python step per record cost more than decoding the messages. Two things let the
walk stride over many records at once:

- The MessageIndex records that follow a chunk give the offset of each of its messages. They
  are taken as hints only. Where the walk stands on a hinted offset, the hinted records after it
  are checked all at once (each a Message record that fits in the chunk and ends exactly where
  the next hinted one starts) and the walk jumps to the end of the run that checks out. So
  whatever the hints say, wrong, partial or absent, the walk visits exactly the records a
  record-by-record walk visits.
- Without hints, a Message record met by hand is followed by a check, again all at once, for a
  run of Message records of the same size after it (a skeleton topic of fixed-length messages).

Records between strides (Schema and Channel records, a message of another size) are stepped over
one at a time.
"""

from __future__ import annotations

import struct
from bisect import bisect_left
from collections.abc import Callable

import numpy as np
from mcap.opcode import Opcode

from ingest.reader import window

RECORD_HEADER = struct.Struct("<BQ")  # opcode, body length (bytes)
MESSAGE_PREFIX = RECORD_HEADER.size + 22  # + channel id, sequence, log time, publish time
RECORD_HEADS = np.dtype({"names": ["opcode", "length"], "formats": ["u1", "<u8"],
                         "offsets": [0, 1], "itemsize": RECORD_HEADER.size})
MESSAGE_HEADS = np.dtype({"names": ["opcode", "length", "channel_id", "log_time"],
                          "formats": ["u1", "<u8", "<u2", "<u8"], "offsets": [0, 1, 9, 15],
                          "itemsize": MESSAGE_PREFIX})
_FIRST_RUN_CHECK = 16  # records checked at once at first; the check grows 4-fold while it holds


class RecordsError(Exception):
    """Records whose framing does not hold together (a record past the end, say)."""


def message_offsets(data: np.ndarray, hints: np.ndarray,
                    on_other: Callable[[int, int, int], None]) -> np.ndarray:
    """Byte offsets of the Message records among the consecutive records ``data`` holds.

    Parameters
    ----------
    data : ndarray of uint8, shape (n_bytes,)
        Whole records, one after another (a chunk's decompressed records).
    hints : ndarray of int64, shape (k,)
        Offsets where Message records are said to start, in any order; may be wrong or empty.
    on_other : callable (opcode, body_start, body_stop)
        Called, in record order, for every record that is not a Message (bytes ``data[start:
        stop]`` are its body).

    Returns
    -------
    ndarray of int64, shape (n_messages,)
        Ascending offsets of the records' starts (opcode byte).

    Raises
    ------
    RecordsError
        A record that runs past the end, or a Message record shorter than its fixed fields.
    """
    end = len(data)
    heads = window(data, RECORD_HEADS)
    hints = hints[(hints >= 0) & (hints <= end - MESSAGE_PREFIX)]
    if not bool(np.all(hints[1:] > hints[:-1])):  # one channel's index is sorted already
        hints = np.unique(hints)
    hinted = heads[hints]
    # A length past the end cannot fit anyway; clipping keeps the sum below from overflowing.
    after = hints + RECORD_HEADER.size + np.minimum(hinted["length"], end).astype(np.int64)
    fits = (hinted["opcode"] == Opcode.MESSAGE) & (after <= end) & (
        after - hints >= MESSAGE_PREFIX)
    linked = np.append(fits[:-1] & fits[1:] & (after[:-1] == hints[1:]), False)
    breaks = np.flatnonzero(~linked)
    # run_end[j]: the last hint of the run of linked hints that starts at hint j.
    run_end = breaks[np.searchsorted(breaks, np.arange(len(hints)))]
    hint_list = hints.tolist()
    found: list[np.ndarray] = []
    pos = 0
    while pos < end:
        j = bisect_left(hint_list, pos)
        if j < len(hint_list) and hint_list[j] == pos and fits[j]:
            last = int(run_end[j])
            found.append(hints[j : last + 1])
            pos = int(after[last])
            continue
        if pos + RECORD_HEADER.size > end:
            raise RecordsError("a record header runs past the end")
        opcode, length = RECORD_HEADER.unpack_from(data, pos)
        stop = pos + RECORD_HEADER.size + length
        if stop > end:
            raise RecordsError("a record runs past the end")
        if opcode != Opcode.MESSAGE:
            on_other(opcode, pos + RECORD_HEADER.size, stop)
            pos = stop
            continue
        if stop - pos < MESSAGE_PREFIX:
            raise RecordsError("a message record shorter than its header")
        count = same_size_run(data, heads, pos, stop - pos)
        found.append(pos + (stop - pos) * np.arange(count, dtype=np.int64))
        pos += (stop - pos) * count
    return np.concatenate(found) if found else np.zeros(0, np.int64)


def same_size_run(data: np.ndarray, heads: np.ndarray, pos: int, size: int) -> int:
    """How many Message records of ``size`` bytes (header included) follow each other from
    byte ``pos`` of ``data``, which holds one (so at least 1). ``heads`` is
    ``window(data, RECORD_HEADS)``. Checked in growing blocks, each block in one comparison."""
    end = len(data)
    nxt = pos + size
    # One record of another kind or size after it: not worth a vectorised check.
    if nxt + size > end or RECORD_HEADER.unpack_from(data, nxt) != (Opcode.MESSAGE,
                                                                     size - RECORD_HEADER.size):
        return 1
    count, block = 1, _FIRST_RUN_CHECK
    while True:
        first = pos + count * size
        block = min(block, (end - first) // size)
        if block <= 0:
            return count
        candidates = heads[first + size * np.arange(block, dtype=np.int64)]
        same = (candidates["opcode"] == Opcode.MESSAGE) & (
            candidates["length"] == size - RECORD_HEADER.size)
        held = block if same.all() else int(np.argmin(same))
        count += held
        if held < block:
            return count
        block *= 4


def hint_offsets(data: np.ndarray, body: int, stop: int) -> np.ndarray:
    """The message offsets (int64) of the MessageIndex record whose body is ``data[body:stop]``;
    empty when the body does not hold together (an index is only a hint)."""
    if stop - body < 6:
        return np.zeros(0, np.int64)
    _, size = struct.unpack_from("<HI", data, body)
    if size % 16 or body + 6 + size > stop:
        return np.zeros(0, np.int64)
    # (log time, offset) pairs; an offset past 2**63 wraps negative and is dropped as a hint.
    pairs = data[body + 6 : body + 6 + size].view("<u8")
    return pairs[1::2].astype(np.int64)
