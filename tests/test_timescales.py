"""Leap seconds and GPS week/tow against independently known values."""

import numpy as np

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
