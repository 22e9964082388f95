"""Declination against NOAA's published WMM2025 test values (tests/data/wmm2025-test-values.csv)."""

import csv
from pathlib import Path

import pytest

from boresight.errors import InputError
from boresight.geometry.declination import decimal_year, wmm_declination_deg

ROWS = list(csv.DictReader(open(Path(__file__).parent / "data" / "wmm2025-test-values.csv")))


@pytest.mark.parametrize("row", ROWS,
                         ids=lambda r: f"{r['decimal_year']}-{r['height_km']}km-{r['lat_deg']},{r['lon_deg']}")
def test_wmm2025_against_noaa_test_values(row):
    decl, sigma = wmm_declination_deg(float(row["lat_deg"]), float(row["lon_deg"]),
                                      1000.0 * float(row["height_km"]), float(row["decimal_year"]))
    # NOAA prints two decimals
    assert decl == pytest.approx(float(row["declination_deg"]), abs=0.005 + 1e-9)
    assert 0.26 <= sigma < 10


def test_decimal_year():
    assert decimal_year("2025-01-01T00:00:00") == 2025.0
    assert decimal_year("2024-07-02T00:00:00") == pytest.approx(2024 + 183 / 366)


def test_outside_model_lifespan_is_an_input_error():
    with pytest.raises(InputError, match="WMM2025"):
        wmm_declination_deg(41.0, 14.0, 0.0, 2031.0)
