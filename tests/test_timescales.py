"""Leap seconds and GPS week/tow against independently known values."""

import numpy as np
import pytest

from boresight.geometry import timescales as ts


def dt(s):
    return np.datetime64(s, "ns")


def test_leap_seconds_known_values():
    # GPS-UTC: 18 s since 2017-01-01, 17 s from 2015-07-01, 16 s from 2012-07-01, 0 at the GPS epoch
    utc = np.array(["2020-06-01T12:00:00", "2016-06-15T00:00:00", "2012-07-01T00:00:00",
                    "2012-06-30T23:59:59", "1980-01-06T00:00:00", "1981-07-01T00:00:00"], "datetime64[ns]")
    gps = ts.utc_to_gpst(utc)
    np.testing.assert_array_equal((gps - utc) / np.timedelta64(1, "s"), [18, 17, 16, 15, 0, 1])
    np.testing.assert_array_equal(ts.gpst_to_utc(gps), utc)


def test_gpst_to_utc_around_2017_leap_second():
    # 2016-12-31T23:59:59 UTC = 2017-01-01T00:00:16 GPST; 2017-01-01T00:00:00 UTC = 00:00:18 GPST
    assert ts.gpst_to_utc(dt("2017-01-01T00:00:16")) == dt("2016-12-31T23:59:59")
    assert ts.gpst_to_utc(dt("2017-01-01T00:00:18")) == dt("2017-01-01T00:00:00")
    assert ts.utc_to_gpst(dt("2017-01-01T00:00:00")) == dt("2017-01-01T00:00:18")


def test_nat_passes_through():
    out = ts.utc_to_gpst(np.array(["NaT", "2020-01-01"], "datetime64[ns]"))
    assert np.isnat(out[0]) and out[1] == dt("2020-01-01T00:00:18")


def test_week_tow():
    # demo5 header: "2020/12/24 21:28:42.0 GPST (week2137 422922.0s)"
    assert ts.gps_week_tow_to_datetime64(2137, 422922.0) == dt("2020-12-24T21:28:42")
    assert ts.gps_week_tow_to_datetime64(0, 0.0) == dt("1980-01-06")
    # 2137 weeks * 7 days after 1980-01-06 is a Sunday: 2020-12-20
    assert ts.gps_week_tow_to_datetime64(2137, 0) == dt("2020-12-20")
    t = ts.gps_week_tow_to_datetime64([2137, 2300], [422922.125, 1.5])
    w, s = ts.datetime64_to_gps_week_tow(t)
    np.testing.assert_array_equal(w, [2137, 2300])
    np.testing.assert_allclose(s, [422922.125, 1.5])


def test_jst():
    assert ts.to_gpst(dt("2020-01-01T09:00:00"), "JST") == dt("2020-01-01T00:00:18")
    assert ts.from_gpst(dt("2020-01-01T00:00:18"), "JST") == dt("2020-01-01T09:00:00")


# ------------------------------------------------------------------ calendar fields, leap second included
#
# Independent facts: IERS Bulletin C 52 announced a positive leap second at the end of 2016-12-31, so
# UTC ran 23:59:59, 23:59:60, 2017-01-01 00:00:00, and GPS-UTC went from 17 s to 18 s. Bulletin C 49
# did the same at the end of 2015-06-30 (16 s -> 17 s). GPS week 1930 began on Sunday 2017-01-01 00:00
# GPST: from 1980-01-06 to 2017-01-01 there are 37 * 365 + 10 leap days - 5 = 13510 days = 1930 weeks.


def week_tow(t):
    w, s = ts.datetime64_to_gps_week_tow(t)
    return int(w), float(s)


def test_days_to_gps_week_1930_by_hand():
    days = 37 * 365 + 10 - 5  # 1980-01-01 -> 2017-01-01, minus 1980-01-01 -> 1980-01-06
    assert days % 7 == 0 and days // 7 == 1930
    assert week_tow(dt("2017-01-01T00:00:00")) == (1930, 0.0)


def test_utc_fields_across_the_2016_leap_second():
    # UTC second by second around the leap second -> GPS week / time of week
    cases = [((2016, 12, 31, 23, 59, 42.0), (1929, 604799.0)),   # 17 s before the week starts (GPS-UTC 17)
             ((2016, 12, 31, 23, 59, 59.0), (1930, 16.0)),
             ((2016, 12, 31, 23, 59, 59.5), (1930, 16.5)),
             ((2016, 12, 31, 23, 59, 60.0), (1930, 17.0)),        # the leap second itself
             ((2016, 12, 31, 23, 59, 60.5), (1930, 17.5)),
             ((2016, 12, 31, 23, 59, 60.999), (1930, 17.999)),
             ((2017, 1, 1, 0, 0, 0.0), (1930, 18.0)),             # GPS-UTC 18 from here
             ((2017, 1, 1, 0, 0, 1.0), (1930, 19.0))]
    for fields, expected in cases:
        got = week_tow(ts.utc_fields_to_gpst(*fields))
        assert got[0] == expected[0] and got[1] == pytest.approx(expected[1], abs=1e-9), fields
    # vectorised, strictly increasing, 1 s apart across the leap second
    t = np.append(ts.utc_fields_to_gpst(2016, 12, 31, 23, 59, [58, 59, 60]), ts.utc_fields_to_gpst(2017, 1, 1, 0, 0, 0))
    assert np.all(np.diff(t) == np.timedelta64(1, "s"))


def test_2015_leap_second_and_jst():
    assert ts.utc_fields_to_gpst(2015, 6, 30, 23, 59, 60) == dt("2015-07-01T00:00:16")  # 23:59:59 + 16 s + 1 s
    assert ts.utc_fields_to_gpst(2015, 7, 1, 0, 0, 0) == dt("2015-07-01T00:00:17")
    # JST = UTC + 9 h: the leap second is 2017-01-01 08:59:60 JST
    assert ts.fields_to_gpst(2017, 1, 1, 8, 59, 60.5, "JST") == dt("2017-01-01T00:00:17.5")
    with pytest.raises(ts.TimeFieldError, match="not followed by a leap second"):
        ts.fields_to_gpst(2016, 12, 31, 23, 59, 60, "JST")


@pytest.mark.parametrize("fields,scale,words", [
    ((2016, 12, 30, 23, 59, 60), "UTC", "not followed by a leap second"),
    ((2016, 12, 31, 23, 58, 60), "UTC", "not followed by a leap second"),
    ((2017, 6, 30, 23, 59, 60), "UTC", "not followed by a leap second"),   # a June with no leap second
    ((2016, 12, 31, 23, 59, 60), "GPST", "GPST has no leap seconds"),
    ((2016, 12, 31, 23, 59, 61), "UTC", "[0, 61)"),
    ((2017, 2, 29, 0, 0, 0), "UTC", "day outside the month"),
    ((2016, 4, 31, 0, 0, 0), "UTC", "day outside the month"),
    ((2016, 13, 1, 0, 0, 0), "UTC", "month"),
    ((2016, 1, 1, 24, 0, 0), "UTC", "hour"),
    ((2016, 1, 1, 0, 60, 0), "UTC", "minute"),
    ((1899, 1, 1, 0, 0, 0), "UTC", "year"),
])
def test_times_that_do_not_exist(fields, scale, words):
    with pytest.raises(ts.TimeFieldError) as e:
        ts.fields_to_gpst(*fields, scale)
    assert words in e.value.reason and e.value.index == 0


def test_first_bad_entry_is_named_and_leap_days_exist():
    assert ts.utc_fields_to_gpst(2016, 2, 29, 12, 0, 0) == dt("2016-02-29T12:00:17")
    assert ts.utc_fields_to_gpst(2000, 2, 29, 0, 0, 0) == dt("2000-02-29T00:00:13")
    with pytest.raises(ts.TimeFieldError) as e:
        ts.utc_fields_to_gpst([2016, 2016, 2100], [1, 12, 2], [1, 30, 29], 0, 0, 0)  # 2100 is no leap year
    assert e.value.index == 2


def test_fields_agree_with_utc_to_gpst_away_from_leap_seconds():
    rng = np.random.default_rng(5)
    t = (np.datetime64("1981-01-01", "ns") + rng.integers(0, 120 * 365 * 86400, 500).astype("timedelta64[s]")
         + rng.integers(0, 10**9, 500).astype("timedelta64[ns]"))
    s = np.datetime_as_string(t, unit="ns")
    y, mo, d = (np.array([int(x[a:b]) for x in s]) for a, b in ((0, 4), (5, 7), (8, 10)))
    hh, mi, ss = (np.array([int(x[a:b]) for x in s]) for a, b in ((11, 13), (14, 16), (17, 19)))
    ns = np.array([int(x[20:29]) for x in s])
    np.testing.assert_array_equal(ts.utc_fields_to_gpst(y, mo, d, hh, mi, ss, ns=ns), ts.utc_to_gpst(t))
    np.testing.assert_array_equal(ts.fields_to_gpst(y, mo, d, hh, mi, ss, "GPST", ns=ns), t)
    np.testing.assert_array_equal(ts.fields_to_gpst(y, mo, d, hh, mi, ss + ns / 1e9, "JST"),
                                  ts.jst_to_gpst(t))
