"""ISO times of a CSV column: the one-pass reading of a fixed-width column (a logger's) gives exactly the
times numpy's own ISO parser gives (GPST: no offset), like the per-value reading of a mixed column."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from boresight.errors import InputError
from boresight.formats.csvfile import parse_times

P = Path("ahrs.csv")


@pytest.mark.parametrize("values", [
    ["2026-06-15T08:30:00.000", "2026-06-15T08:30:00.050", "2026-12-31T23:59:59.999"],   # fixed width
    ["2026-06-15 08:30:00", "2024-02-29T00:00:01"],                                       # no fraction
    ["2026-06-15T08:30:00.123456789", "1999-01-01T00:00:00.000000001"],                   # ns
    ["2026-06-15T08:30:00.5", "2026-06-15T08:30:00.25", "2026-06-15T08:30:01"],           # mixed widths
])
def test_times_are_numpys(values):
    got = parse_times(values, list(range(2, 2 + len(values))), P, "time", "GPST")
    want = np.array([np.datetime64(v.replace(" ", "T"), "ns") for v in values])
    np.testing.assert_array_equal(got, want)


def test_utc_column_is_shifted_by_the_leap_seconds():
    got = parse_times(["2026-06-15T08:30:00.000", "2026-06-15T08:30:00.050"], [2, 3], P, "time", "UTC")
    want = np.array(["2026-06-15T08:30:18.000", "2026-06-15T08:30:18.050"], "datetime64[ns]")  # GPS - UTC = 18 s
    np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("bad, line, why", [
    ("2026-06-15T08:30:00+01", 3, "is not a naive ISO 8601"),
    ("2026-13-15T08:30:00.00", 3, "month outside"),
    ("2026-06-15T08:30:00 00", 3, "is not a naive ISO 8601"),         # same width, no point
])
def test_a_bad_value_is_named_with_its_line(bad, line, why):
    with pytest.raises(InputError, match=f"ahrs.csv:{line}: time: .*{why}"):
        parse_times(["2026-06-15T08:30:00.00", bad], [2, 3], P, "time", "GPST")


def test_numbers_are_pythons_floats_and_the_first_bad_one_is_named():
    from boresight.formats.csvfile import parse_numbers

    values = ["1", "-2.5", "+.5", "1e3", "7.", "-0"]
    np.testing.assert_array_equal(parse_numbers(values, list(range(2, 8)), P, "roll_deg", -10, 1e4),
                                  [float(v) for v in values])
    for bad in ("inf", "nan", "1_0", "0x1", "", "1e"):
        with pytest.raises(InputError, match=f"ahrs.csv:4: roll_deg: '{bad}' is not a number"):
            parse_numbers(["1", "2", bad, "3"], [2, 3, 4, 5], P, "roll_deg", -10, 10)
