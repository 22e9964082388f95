"""boresight.geometry.geodesy against pymap3d, vectorised: every output component (longitude included),
the NED rotation row by row, and the ENU -> ECEF covariance rotation with its off-diagonal terms."""

from __future__ import annotations

import numpy as np
import pymap3d

from boresight.geometry.geodesy import M_ned_ecef, ecef_to_geodetic, ecef_to_ned, enu_cov_to_ecef, geodetic_to_ecef

RNG = np.random.default_rng(12)
LAT = np.concatenate([RNG.uniform(-89.0, 89.0, 40), [0.0, 41.116, -33.9, 89.9]])
LON = np.concatenate([RNG.uniform(-180.0, 180.0, 40), [0.0, 14.178, 151.2, -120.0]])
H = np.concatenate([RNG.uniform(-400.0, 9000.0, 40), [0.0, 70.0, 5.0, 1000.0]])


def test_geodetic_to_ecef_and_back_vectorised():
    xyz = geodetic_to_ecef(np.radians(LAT), np.radians(LON), H)
    assert xyz.shape == (len(LAT), 3)
    np.testing.assert_allclose(xyz, np.stack(pymap3d.geodetic2ecef(LAT, LON, H), -1), atol=1e-6)
    lat, lon, h = ecef_to_geodetic(xyz.reshape(4, 11, 3))
    assert lat.shape == lon.shape == h.shape == (4, 11)
    ref = pymap3d.ecef2geodetic(xyz[:, 0], xyz[:, 1], xyz[:, 2])
    np.testing.assert_allclose(np.degrees(lat).ravel(), ref[0], atol=1e-9)
    np.testing.assert_allclose(np.degrees(lon).ravel(), ref[1], atol=1e-9)
    np.testing.assert_allclose(h.ravel(), ref[2], atol=1e-5)
    # broadcasting: one latitude and longitude, several heights
    np.testing.assert_allclose(geodetic_to_ecef(np.radians(LAT[0]), np.radians(LON[0]), H[:3]),
                               np.stack(pymap3d.geodetic2ecef(LAT[0], LON[0], H[:3]), -1), atol=1e-6)


def test_ned_rotation_rows_are_pymap3ds_north_east_down():
    M = M_ned_ecef(np.radians(LAT), np.radians(LON))
    assert M.shape == (len(LAT), 3, 3)
    for k, (e, n, u) in enumerate(((0, 1, 0), (1, 0, 0), (0, 0, -1))):  # rows N, E, D as ENU vectors
        ref = np.stack(pymap3d.enu2uvw(np.full_like(LAT, e), np.full_like(LAT, n), np.full_like(LAT, u), LAT, LON), -1)
        np.testing.assert_allclose(M[:, k], ref, atol=1e-14)
    v = RNG.normal(scale=7.0, size=(len(LAT), 3))
    np.testing.assert_allclose(ecef_to_ned(v, np.radians(LAT), np.radians(LON)),
                               np.stack(pymap3d.uvw2enu(v[:, 0], v[:, 1], v[:, 2], LAT, LON), -1)[:, [1, 0, 2]]
                               * [1, 1, -1], atol=1e-12)


def test_enu_covariance_to_ecef_is_the_rotated_covariance():
    A = RNG.standard_normal((len(LAT), 3, 3))
    C = A @ np.swapaxes(A, -1, -2)  # full covariances, off-diagonal terms included
    R = np.stack([np.stack(pymap3d.enu2uvw(*np.eye(3)[j], LAT, LON), -1) for j in range(3)], -1)  # ECEF <- ENU
    np.testing.assert_allclose(enu_cov_to_ecef(C, np.radians(LAT), np.radians(LON)),
                               R @ C @ np.swapaxes(R, -1, -2), atol=1e-12)
