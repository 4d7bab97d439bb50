"""A seeded byte mutator: one valid input in, a slightly broken one out, the same every time.

:func:`mutate` stacks one to four operators, each drawn from a numpy ``Generator``:

- ``flip``: flip one to eight single bits;
- ``interesting``: overwrite 1, 2, 4 or 8 bytes (little-endian) with a value that tends to break
  a parser: 0, all ones, sign bits, 2**31, 2**63, the input's own length;
- ``insert`` / ``delete``: a run of bytes (random, or one byte repeated: NUL, 0xff, newlines,
  commas, nines that make a number too long) put in or taken out;
- ``truncate``: cut the input short;
- ``duplicate``: copy a slice of the input somewhere else in it;
- ``splice``: the head of the input joined to the tail of a *donor* (another valid input of the
  same kind of file).

Where an operator acts is biased: half the time anywhere, else near one of the *hot* offsets
the caller knows about (record starts, line starts, page starts), or near either end, where
headers and summaries live. Every operator says what it did in one line, so that an input that
breaks a reader can be described and made again from its seed.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

OPERATORS = ("flip", "interesting", "insert", "delete", "truncate", "duplicate", "splice")
# How often each operator is drawn: the local ones more than those that rewrite half the input.
_WEIGHTS = np.array([4, 4, 2, 2, 1, 1, 1], np.float64) / 15
_VALUES = (0, 1, 0x7F, 0x80, 0xFF, 0x7FFF, 0x8000, 0xFFFF, 2**31 - 1, 2**31, 2**32 - 1,
           2**63 - 1, 2**63, 2**64 - 1)
_WIDTHS = (1, 2, 4, 8)
_EDGE = 256  # bytes at either end that count as "near the end"


def _offset(rng: np.random.Generator, size: int, hot: np.ndarray) -> int:
    """A byte offset in [0, size], biased towards ``hot`` offsets and the two ends."""
    if size == 0:
        return 0
    pick = rng.random()
    if pick < 0.5:
        at = int(rng.integers(0, size + 1))
    elif pick < 0.8 and len(hot):
        # A hot offset, or just after it: the length field behind an opcode, say.
        at = int(hot[rng.integers(0, len(hot))]) + int(rng.integers(0, 16))
    elif pick < 0.9:
        at = int(rng.integers(0, min(_EDGE, size) + 1))
    else:
        at = size - int(rng.integers(0, min(_EDGE, size) + 1))
    return min(max(at, 0), size)


def _run_length(rng: np.random.Generator, size: int) -> int:
    """A run of bytes to insert, delete or copy: mostly short, sometimes a good part."""
    if rng.random() < 0.8:
        return int(rng.integers(1, 65))
    return int(rng.integers(1, max(size // 4, 2) + 1))


def _apply(data: bytearray, operator: str, rng: np.random.Generator, hot: np.ndarray,
           donors: Sequence[bytes]) -> tuple[bytearray, str]:
    size = len(data)
    if operator == "flip" and size:
        flips = [(_offset(rng, size - 1, hot), int(rng.integers(0, 8)))
                 for _ in range(int(rng.integers(1, 9)))]
        for at, bit in flips:
            data[at] ^= 1 << bit
        return data, "flip bit(s) " + ", ".join(f"{bit} of byte {at}" for at, bit in flips)
    if operator == "interesting" and size:
        width = _WIDTHS[int(rng.integers(0, len(_WIDTHS)))]
        choices = (*_VALUES, size)
        value = choices[int(rng.integers(0, len(choices)))] & ((1 << 8 * width) - 1)
        at = _offset(rng, max(size - width, 0), hot)
        data[at : at + width] = value.to_bytes(width, "little")
        return data, f"write {value:#x} as {width} byte(s) at byte {at}"
    if operator == "insert":
        at, length = _offset(rng, size, hot), _run_length(rng, size)
        if rng.random() < 0.5:
            run = rng.integers(0, 256, length, np.uint8).tobytes()
            what = "random bytes"
        else:
            # NUL, sign bits, all ones; and for text: newlines, commas, a run of nines.
            byte = int(rng.choice([0x00, 0xFF, 0x7F, 0x80, 0x0A, 0x2C, 0x39]))
            run, what = bytes([byte]) * length, f"bytes {byte:#04x}"
        data[at:at] = run
        return data, f"insert {length} {what} at byte {at}"
    if operator == "delete" and size:
        at = _offset(rng, size - 1, hot)
        length = min(_run_length(rng, size), size - at)
        del data[at : at + length]
        return data, f"delete {length} bytes at byte {at}"
    if operator == "truncate" and size:
        at = _offset(rng, size - 1, hot)
        return data[:at], f"truncate to {at} bytes"
    if operator == "duplicate" and size:
        first = _offset(rng, size - 1, hot)
        piece = bytes(data[first : first + _run_length(rng, size)])
        at = _offset(rng, size, hot)
        data[at:at] = piece
        return data, f"copy bytes {first}..{first + len(piece)} to byte {at}"
    if operator == "splice" and donors:
        k = int(rng.integers(0, len(donors)))
        donor = donors[k]
        cut = _offset(rng, size, hot)
        # Mostly the same offset in the donor (files of one writer line up), else anywhere.
        from_at = min(cut, len(donor)) if rng.random() < 0.5 else int(
            rng.integers(0, len(donor) + 1))
        return (bytearray(data[:cut]) + donor[from_at:],
                f"splice bytes {from_at}.. of donor {k} at byte {cut}")
    # Nothing to act on (an empty input, no donor): flip a bit if there is one, else add one.
    if size:
        data[0] ^= 1
        return data, "flip bit 0 of byte 0"
    return bytearray(b"\x00"), "insert 1 bytes 0x00 at byte 0"


def mutate(data: bytes, rng: np.random.Generator, hot: Sequence[int] = (),
           donors: Sequence[bytes] = ()) -> tuple[bytes, list[str]]:
    """``data`` with one to four mutations stacked, and a line per mutation saying what it did.

    Parameters
    ----------
    data : bytes
        A valid input (a log file, a text file of a dataset).
    rng : numpy.random.Generator
        The only source of randomness: the same generator state gives the same output.
    hot : sequence of int
        Byte offsets where structure starts (record headers, lines, pages); may be empty.
    donors : sequence of bytes
        Other valid inputs of the same kind, for ``splice``; may be empty.

    Returns
    -------
    (bytes, list of str)
        The mutated input, and what was done to it, in order.
    """
    hot_offsets = np.asarray(hot, np.int64)
    out, done = bytearray(data), []
    rounds = min(int(rng.geometric(0.5)), 4)
    for _ in range(rounds):
        operator = OPERATORS[int(rng.choice(len(OPERATORS), p=_WEIGHTS))]
        out, what = _apply(out, operator, rng, hot_offsets, donors)
        done.append(what)
    return bytes(out), done
