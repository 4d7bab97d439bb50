"""Errors of the ``reports`` package."""

from __future__ import annotations

import datetime as dt

from warehouse.errors import AwhError


class ReportError(AwhError):
    """Root of the errors of the ``reports`` package."""


class NoNightError(ReportError):
    """A daily report asked for a date the warehouse holds nothing for."""

    def __init__(self, date: dt.date, nights: list[dt.date]) -> None:
        self.date = date
        self.nights = nights
        known = (f"the nights with data are {nights[0]} .. {nights[-1]}" if nights
                 else "the warehouse has no nights yet")
        super().__init__(f"no observations or documents for {date.isoformat()!r}; {known}; "
                         f"run `awh nightly --date {date}` first")
