"""Time scales: GPS week/time-of-week <-> datetime, UTC <-> GPST with the GPS-UTC leap-second table.

All functions are vectorized on ``numpy.datetime64[ns]`` arrays (NaT stays NaT). GPST has no leap
seconds: GPST = UTC + (GPS-UTC), where GPS-UTC was 0 at the GPS epoch 1980-01-06 00:00:00 UTC and is
18 s since 2017-01-01. numpy datetimes cannot represent the leap second itself (23:59:60 UTC); the two
GPST instants around it map to the same UTC second (as in RTKLIB's ``gpst2utc``).

Update ``LEAP_SECONDS`` when the IERS announces a new leap second (Bulletin C). JST = UTC + 9 h.
"""

from __future__ import annotations

import numpy as np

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
# the same steps expressed in GPST: the first GPST instant that has the new offset
_GPST_STEPS = _UTC_STEPS + _LEAPS_S[1:] * np.timedelta64(_NS, "ns")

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
