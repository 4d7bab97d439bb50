"""Local time of a deployment: midnights, day lengths, local dates and recording names.

A simulated day's times (the visitors' arrivals, the robot's schedule, "seconds after midnight")
are local times in the deployment's IANA time zone, counted as *elapsed* seconds from the local
midnight on the UTC timeline: ``stamp_ns = midnight_ns(date) + t * 1e9``. On a day whose clocks
change (daylight saving time) the schedule keeps its elapsed-time shape, so after the change the
wall clock reads an hour more (spring) or less (autumn) than the nominal time: the 07:40 sweep
of a day whose clocks went back at 02:00 starts at 06:40 on the wall clock. Such a day is 23 or
25 hours long (:func:`day_seconds`); what a day simulates past its length falls on the next
local date, and every date written (file names, ground truth) is the local date of the stamp.
"""

from __future__ import annotations

import datetime as dt
import hashlib
from functools import cache
from zoneinfo import ZoneInfo, ZoneInfoNotFoundError

import numpy as np

NS = 1_000_000_000


@cache
def zone(name: str) -> ZoneInfo:
    """The zone named ``name`` (an IANA name such as ``Europe/London``).

    Raises
    ------
    ValueError
        The name is not a time zone known to the system's (or ``tzdata``'s) database.
    """
    try:
        return ZoneInfo(name)
    except (ZoneInfoNotFoundError, ValueError) as err:
        raise ValueError(f"unknown time zone {name!r}") from err


def midnight_ns(date: dt.date, tz: str) -> int:
    """Nanoseconds since the epoch (UTC) of the local midnight that starts ``date`` in ``tz``."""
    local = dt.datetime(date.year, date.month, date.day, tzinfo=zone(tz))
    return int(local.timestamp()) * NS


def day_seconds(date: dt.date, tz: str) -> float:
    """Length of the local day ``date`` in ``tz``, seconds (86400, or 82800/90000 on DST days)."""
    nxt = date + dt.timedelta(days=1)
    return (midnight_ns(nxt, tz) - midnight_ns(date, tz)) / NS


def local_datetime(ns: int, tz: str) -> dt.datetime:
    """The local wall-clock time of a stamp (nanoseconds since the epoch), second resolution."""
    return dt.datetime.fromtimestamp(int(ns) // NS, tz=zone(tz))


def local_dates(ns: np.ndarray, tz: str) -> np.ndarray:
    """Local dates of stamps, as ``datetime64[D]``.

    Parameters
    ----------
    ns : ndarray of int64, shape (n,)
        Nanoseconds since the epoch.
    tz : str

    Returns
    -------
    ndarray of datetime64[D], shape (n,)
    """
    ns = np.asarray(ns, dtype=np.int64)
    if len(ns) == 0:
        return np.zeros(0, dtype="datetime64[D]")
    # The UTC offset only changes at a few instants: look it up at the unique days' edges.
    days = ns // (86400 * NS)
    out = np.empty(len(ns), dtype="datetime64[D]")
    for d in np.unique(days):
        sel = days == d
        t = ns[sel]
        lo, hi = local_datetime(int(t.min()), tz), local_datetime(int(t.max()), tz)
        if lo.utcoffset() == hi.utcoffset():
            offset = int(lo.utcoffset().total_seconds()) * NS  # type: ignore[union-attr]
            out[sel] = ((t + offset) // (86400 * NS)).astype("datetime64[D]")
        else:  # a clock change within this UTC day: stamp by stamp
            out[sel] = np.array([local_datetime(int(v), tz).date() for v in t],
                                dtype="datetime64[D]")
    return out


def local_date(ns: int, tz: str) -> dt.date:
    """The local date of one stamp (nanoseconds since the epoch)."""
    return local_datetime(ns, tz).date()


def launch_lead_ns(name: str) -> int:
    """How long before its first message a recorder was started, ns (under a minute, to the
    nanosecond; fixed by the recording's name, so the same run gives the same files)."""
    digest = hashlib.blake2b(name.encode(), digest_size=8).digest()
    return int.from_bytes(digest, "little") % 60_000_000_000


def recording_name(robot: str, start_ns: int, tz: str) -> str:
    """``<robot>_<YYYY-MM-DD-HH-MM-SS>`` from a recording's local start time (as recorders name
    their bags)."""
    return f"{robot}_{local_datetime(start_ns, tz):%Y-%m-%d-%H-%M-%S}"
