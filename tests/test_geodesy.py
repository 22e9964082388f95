"""Geodesy against pymap3d (an independent implementation) and closed forms."""

import numpy as np
import pymap3d
import pytest

from boresight.geometry.geodesy import (
    M_ned_ecef,
    ecef_to_geodetic,
    ecef_to_ned,
    enu_cov_to_ecef,
    geodetic_to_ecef,
)

SITES = [(41.116, 14.178, 70.0), (-33.9, 151.2, 5.0), (89.9, -120.0, 1000.0), (0.0, 0.0, 0.0),
         (40.097, -105.147, 1578.8)]


@pytest.mark.parametrize("lat,lon,h", SITES)
def test_geodetic_to_ecef_matches_pymap3d(lat, lon, h):
    xyz = geodetic_to_ecef(np.radians(lat), np.radians(lon), h)
    np.testing.assert_allclose(xyz, pymap3d.geodetic2ecef(lat, lon, h), atol=1e-6)
    lat2, lon2, h2 = ecef_to_geodetic(xyz)
    assert np.degrees(lat2) == pytest.approx(lat, abs=1e-10)
    assert h2 == pytest.approx(h, abs=1e-6)


@pytest.mark.parametrize("lat,lon,h", SITES)
def test_ecef_to_ned_matches_pymap3d(lat, lon, h):
    rng = np.random.default_rng(0)
    origin = np.array(pymap3d.geodetic2ecef(lat, lon, h))
    target = origin + rng.normal(scale=5.0, size=3)
    ned = ecef_to_ned(target - origin, np.radians(lat), np.radians(lon))
    np.testing.assert_allclose(ned, pymap3d.ecef2ned(*target, lat, lon, h), atol=1e-7)


def test_ned_closed_form_at_equator_greenwich():
    # at (0, 0): north = +z_ecef, east = +y_ecef, down = -x_ecef
    np.testing.assert_allclose(M_ned_ecef(0.0, 0.0), [[0, 0, 1], [0, 1, 0], [-1, 0, 0]], atol=1e-15)


def test_enu_covariance_rotation_preserves_variance_along_up():
    lat, lon = np.radians(41.0), np.radians(14.0)
    cov_enu = np.diag([1e-4, 4e-4, 9e-4])
    cov_ecef = enu_cov_to_ecef(cov_enu, lat, lon)
    up = -M_ned_ecef(lat, lon)[2]
    east = M_ned_ecef(lat, lon)[1]
    assert up @ cov_ecef @ up == pytest.approx(9e-4)
    assert east @ cov_ecef @ east == pytest.approx(1e-4)
    assert np.trace(cov_ecef) == pytest.approx(14e-4)
