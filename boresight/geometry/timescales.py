"""Time scales: GPS week/time-of-week <-> datetime, UTC <-> GPST with the GPS-UTC leap-second table.

All functions are vectorized on ``numpy.datetime64[ns]`` arrays (NaT stays NaT). GPST has no leap
seconds: GPST = UTC + (GPS-UTC), where GPS-UTC was 0 at the GPS epoch 1980-01-06 00:00:00 UTC and is
18 s since 2017-01-01. numpy datetimes cannot represent the leap second itself (23:59:60 UTC); the two
GPST instants around it map to the same UTC second (as in RTKLIB's ``gpst2utc``).

Calendar fields *written* in UTC (or JST) can name the leap second: ``fields_to_gpst`` (and its UTC
shorthand ``utc_fields_to_gpst``) turn year, month, day, hour, minute, second -- second 60 included --
into GPST. ``2016-12-31 23:59:60.5`` UTC is the leap second itself, 0.5 s after ``23:59:60``, which is
1 s after ``23:59:59`` = 2017-01-01 00:00:16 GPST: it is 2017-01-01 00:00:17.5 GPST (GPS week 1930, time
of week 17.5 s), and 2017-01-01 00:00:00 UTC follows at 00:00:18 GPST. Second 60 on a minute that is not
followed by a leap second (or in GPST, which has none) is an error. (No negative leap second has ever
been inserted; the table holds only positive ones.)

Update ``LEAP_SECONDS`` when the IERS announces a new leap second (Bulletin C). JST = UTC + 9 h.
"""

from __future__ import annotations

import numpy as np

__all__ = ["GPS_EPOCH", "SECONDS_PER_WEEK", "LEAP_SECONDS", "LEAP_STEPS_UTC", "LEAP_STEPS_GPST", "JST_MINUS_UTC",
           "TimeFieldError",
           "gps_minus_utc_s", "utc_to_gpst", "gpst_to_utc", "jst_to_gpst", "gpst_to_jst", "to_gpst",
           "from_gpst", "fields_to_gpst", "utc_fields_to_gpst", "gps_week_tow_to_datetime64",
           "datetime64_to_gps_week_tow"]

GPS_EPOCH = np.datetime64("1980-01-06T00:00:00", "ns")
SECONDS_PER_WEEK = 604800
_NS = 1_000_000_000

# (UTC date from which it applies, GPS-UTC in seconds)
LEAP_SECONDS: tuple[tuple[str, int], ...] = (
    ("1981-07-01", 1), ("1982-07-01", 2), ("1983-07-01", 3), ("1985-07-01", 4),
    ("1988-01-01", 5), ("1990-01-01", 6), ("1991-01-01", 7), ("1992-07-01", 8),
    ("1993-07-01", 9), ("1994-07-01", 10), ("1996-01-01", 11), ("1997-07-01", 12),
    ("1999-01-01", 13), ("2006-01-01", 14), ("2009-01-01", 15), ("2012-07-01", 16),
    ("2015-07-01", 17), ("2017-01-01", 18),
)

_UTC_STEPS = np.array([np.datetime64(d, "ns") for d, _ in LEAP_SECONDS])
_LEAPS_S = np.array([0] + [n for _, n in LEAP_SECONDS], dtype=np.int64)
LEAP_STEPS_UTC = _UTC_STEPS  # public: the UTC instants (midnights) at which GPS-UTC steps up
# the same steps expressed in GPST: the first GPST instant that has the new offset
_GPST_STEPS = _UTC_STEPS + _LEAPS_S[1:] * np.timedelta64(_NS, "ns")
LEAP_STEPS_GPST = _GPST_STEPS  # public: the same steps in GPST (a leap second is the GPST second before)

JST_MINUS_UTC = np.timedelta64(9 * 3600 * _NS, "ns")


def _as_ns(t) -> np.ndarray:
    return np.asarray(t, dtype="datetime64[ns]")


def gps_minus_utc_s(t_utc) -> np.ndarray:
    """GPS-UTC (integer seconds) in force at the UTC instants ``t_utc``."""
    return _LEAPS_S[np.searchsorted(_UTC_STEPS, _as_ns(t_utc), side="right")]


def utc_to_gpst(t_utc) -> np.ndarray:
    """UTC datetime64 -> GPST datetime64[ns]."""
    t = _as_ns(t_utc)
    return t + gps_minus_utc_s(t) * np.timedelta64(_NS, "ns")


def gpst_to_utc(t_gpst) -> np.ndarray:
    """GPST datetime64 -> UTC datetime64[ns]."""
    t = _as_ns(t_gpst)
    leap = _LEAPS_S[np.searchsorted(_GPST_STEPS, t, side="right")]
    return t - leap * np.timedelta64(_NS, "ns")


def jst_to_gpst(t_jst) -> np.ndarray:
    """Japan Standard Time (UTC + 9 h, RTKLIB's third scale) -> GPST."""
    return utc_to_gpst(_as_ns(t_jst) - JST_MINUS_UTC)


def gpst_to_jst(t_gpst) -> np.ndarray:
    """GPST -> Japan Standard Time (UTC + 9 h)."""
    return gpst_to_utc(t_gpst) + JST_MINUS_UTC


def to_gpst(t, scale: str) -> np.ndarray:
    """Convert times given in ``scale`` ("GPST", "UTC" or "JST") to GPST."""
    if scale == "GPST":
        return _as_ns(t)
    if scale == "UTC":
        return utc_to_gpst(t)
    if scale == "JST":
        return jst_to_gpst(t)
    raise ValueError(f"unknown time scale {scale!r} (GPST, UTC or JST)")


def from_gpst(t_gpst, scale: str) -> np.ndarray:
    """Convert GPST times to ``scale`` ("GPST", "UTC" or "JST")."""
    if scale == "GPST":
        return _as_ns(t_gpst)
    if scale == "UTC":
        return gpst_to_utc(t_gpst)
    if scale == "JST":
        return gpst_to_jst(t_gpst)
    raise ValueError(f"unknown time scale {scale!r} (GPST, UTC or JST)")


class TimeFieldError(ValueError):
    """A calendar time that does not exist: ``index`` is the first bad entry (flat index), ``reason`` why."""

    def __init__(self, index: int, reason: str):
        self.index = int(index)
        self.reason = reason
        super().__init__(f"entry {index}: {reason}")


_OFFSET_TO_UTC_S = {"GPST": 0, "UTC": 0, "JST": -9 * 3600}


def fields_to_gpst(year, month, day, hour, minute, second, scale: str = "UTC", *, ns=0,
                   year_range: tuple[int, int] = (1900, 2200)) -> np.ndarray:
    """Calendar fields in ``scale`` ("GPST", "UTC" or "JST") -> datetime64[ns] GPST, vectorised.

    ``second`` is a number in [0, 61) (float seconds, rounded to the nanosecond) plus ``ns`` integer
    nanoseconds (for exact decimal parsing); [60, 61) is accepted only for the leap second, i.e. in UTC
    at 23:59 of a day followed by a step of the leap-second table (in JST at 08:59 of the next day).
    Dates are Gregorian with ``year`` in ``year_range``. Raises ``TimeFieldError`` naming the first entry
    that is not a valid time (month, day, hour, minute, second out of range, or a second 60 that is no
    leap second).
    """
    if scale not in _OFFSET_TO_UTC_S:
        raise ValueError(f"unknown time scale {scale!r} (GPST, UTC or JST)")
    y, mo, d, hh, mi = (np.asarray(a, dtype=np.int64) for a in (year, month, day, hour, minute))
    sec = np.asarray(second, dtype=float)
    shape = np.broadcast_shapes(y.shape, mo.shape, d.shape, hh.shape, mi.shape, sec.shape, np.shape(ns))
    y, mo, d, hh, mi, sec = (np.broadcast_to(a, shape).ravel() for a in (y, mo, d, hh, mi, sec))
    extra_ns = np.broadcast_to(np.asarray(ns, dtype=np.int64), shape).ravel()

    def first_bad(ok, reason):
        bad = np.flatnonzero(~ok)
        if bad.size:
            raise TimeFieldError(int(bad[0]), reason)

    first_bad((y >= year_range[0]) & (y <= year_range[1]), f"year outside {year_range[0]}..{year_range[1]}")
    first_bad((mo >= 1) & (mo <= 12), "month outside 1..12")
    month_start = ((y - 1970) * 12 + (mo - 1)).astype("datetime64[M]")
    days_in_month = ((month_start + 1).astype("datetime64[D]") - month_start.astype("datetime64[D]")).astype(int)
    first_bad((d >= 1) & (d <= days_in_month), "day outside the month")
    first_bad((hh >= 0) & (hh <= 23), "hour outside 0..23")
    first_bad((mi >= 0) & (mi <= 59), "minute outside 0..59")
    first_bad(np.isfinite(sec) & (extra_ns >= 0) & (extra_ns < _NS), "second is not a finite number")
    sec_ns = np.round(np.where(np.isfinite(sec), sec, 0.0) * _NS).astype(np.int64) + extra_ns
    first_bad((sec_ns >= 0) & (sec_ns < 61 * _NS), "second outside [0, 61)")
    minute_start = (month_start.astype("datetime64[D]").astype("datetime64[ns]")
                    + ((d - 1) * 86400 + hh * 3600 + mi * 60).astype("timedelta64[s]"))
    # the minute's start in UTC (for GPST: in GPST, no leap-second lookup follows)
    minute_utc = minute_start + np.timedelta64(_OFFSET_TO_UTC_S[scale], "s")
    leap_minute = np.isin(minute_utc + np.timedelta64(60, "s"), _UTC_STEPS)
    if scale == "GPST":
        first_bad(sec_ns < 60 * _NS, "second 60: GPST has no leap seconds")
    else:
        first_bad((sec_ns < 60 * _NS) | leap_minute,
                  "second 60 on a minute that is not followed by a leap second (see timescales.LEAP_SECONDS)")
    # GPS-UTC in force at the start of the minute holds for all of it, the leap second included
    offset_s = 0 if scale == "GPST" else gps_minus_utc_s(minute_utc)
    t = minute_utc + (offset_s * _NS + sec_ns).astype("timedelta64[ns]")
    return t.reshape(shape)


def utc_fields_to_gpst(year, month, day, hour, minute, second, *, ns=0) -> np.ndarray:
    """UTC calendar fields (second 60 = the leap second) -> datetime64[ns] GPST; see ``fields_to_gpst``."""
    return fields_to_gpst(year, month, day, hour, minute, second, "UTC", ns=ns)


def gps_week_tow_to_datetime64(week, tow_s) -> np.ndarray:
    """GPS week number (full, not modulo 1024) and time of week (s) -> datetime64[ns] (same scale).

    The time of week is rounded to the nanosecond.
    """
    week = np.asarray(week, dtype=np.int64)
    tow_ns = np.round(np.asarray(tow_s, dtype=float) * _NS).astype(np.int64)
    return GPS_EPOCH + (week * SECONDS_PER_WEEK * _NS + tow_ns).astype("timedelta64[ns]")


def datetime64_to_gps_week_tow(t) -> tuple[np.ndarray, np.ndarray]:
    """datetime64 -> (GPS week (int64), time of week in seconds (float)); inverse of the above."""
    ns = (_as_ns(t) - GPS_EPOCH).astype(np.int64)
    week, rem = np.divmod(ns, SECONDS_PER_WEEK * _NS)
    return week, rem / _NS
