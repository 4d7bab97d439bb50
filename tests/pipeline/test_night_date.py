"""Which local day a scheduled run processes: the last one that had ended (DESIGN §11)."""

from __future__ import annotations

import datetime as dt
import zoneinfo

import pytest

from pipeline.errors import PipelineError
from pipeline.nightly import night_date

UTC = dt.UTC


@pytest.mark.parametrize(("interval_end", "time_zone", "expected"), [
    # A schedule at 02:00 in the warehouse's own zone: yesterday.
    (dt.datetime(2026, 12, 8, 2, tzinfo=UTC), "UTC", dt.date(2026, 12, 7)),
    (dt.datetime(2026, 12, 8, 2, tzinfo=zoneinfo.ZoneInfo("Asia/Tokyo")), "Asia/Tokyo",
     dt.date(2026, 12, 7)),
    # 02:00 UTC on the 8th is 11:00 on the 8th in Tokyo: Tokyo's 7th has ended.
    (dt.datetime(2026, 12, 8, 2, tzinfo=UTC), "Asia/Tokyo", dt.date(2026, 12, 7)),
    # ... and 21:00 on the 7th in New York: its 7th has not ended, the 6th has.
    (dt.datetime(2026, 12, 8, 2, tzinfo=UTC), "America/New_York", dt.date(2026, 12, 6)),
    # Just after local midnight: the day before has just ended.
    (dt.datetime(2026, 12, 8, 0, 0, 1, tzinfo=zoneinfo.ZoneInfo("Europe/London")),
     "Europe/London", dt.date(2026, 12, 7)),
])
def test_the_night_is_the_last_local_day_that_ended(interval_end, time_zone, expected) -> None:
    assert night_date(interval_end, time_zone) == expected
    # Never a day that has not ended at the end of the interval.
    local_end = interval_end.astimezone(zoneinfo.ZoneInfo(time_zone))
    day_end = dt.datetime.combine(expected + dt.timedelta(days=1), dt.time(),
                                  zoneinfo.ZoneInfo(time_zone))
    assert day_end <= local_end


def test_a_naive_interval_end_is_refused() -> None:
    with pytest.raises(PipelineError, match="no time zone"):
        night_date(dt.datetime(2026, 12, 8, 2), "UTC")
