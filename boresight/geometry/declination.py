"""Magnetic declination from the World Magnetic Model (WMM2025, via pygeomag), with WMM's own 1-sigma.

Declination is east-positive, in degrees: true heading = magnetic heading + declination.
WMM2025 is valid from 2025.0 to 2030.0; outside that it refuses rather than extrapolates.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ..errors import InputError

__all__ = ["decimal_year", "wmm_declination_deg"]


@lru_cache(maxsize=1)
def _model():
    from pygeomag import GeoMag
    return GeoMag(coefficients_file="wmm/WMM_2025.COF")


def decimal_year(when) -> float:
    """Decimal year of a numpy datetime64 (or ISO string), e.g. 2025-07-02T12:00 -> 2025.5."""
    t = np.datetime64(when, "ns")
    year = t.astype("datetime64[Y]")
    start = year.astype("datetime64[ns]")
    length = (year + 1).astype("datetime64[ns]") - start
    return float(year.astype(int) + 1970 + (t - start) / length)


def wmm_declination_deg(lat_deg: float, lon_deg: float, h_m: float, year: float) -> tuple[float, float]:
    """(declination_deg, sigma_deg) from WMM2025 at geodetic lat/lon (deg), ellipsoidal height (m) and
    decimal year. The sigma is WMM2025's published error model, sqrt(0.26^2 + (5417 nT / H)^2) deg."""
    if not 2025.0 <= year <= 2030.0:
        raise InputError(f"the date {year:.2f} is outside WMM2025's validity (2025.0-2030.0); "
                         "give declination_deg as a number", field="ahrs.declination_deg")
    result = _model().calculate(glat=float(lat_deg), glon=float(lon_deg), alt=float(h_m) / 1000.0,
                                time=float(year), allow_date_outside_lifespan=False)
    return float(result.d), float(result.calculate_uncertainty().d)
