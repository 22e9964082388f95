"""WGS-84 geodesy: geodetic <-> ECEF (via pyproj) and the local NED frame.

Plain functions on arrays; angles in radians, heights and coordinates in metres.
``M_ned_ecef(lat, lon)`` maps ECEF vectors into the NED frame at geodetic latitude/longitude:
``v_ned = M_ned_ecef @ v_ecef``. NED is defined by the ellipsoid normal (deflection of the vertical,
~0.03 deg, is neglected as in the paper).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pyproj

__all__ = ["geodetic_to_ecef", "ecef_to_geodetic", "M_ned_ecef", "ecef_to_ned", "enu_cov_to_ecef"]


@lru_cache(maxsize=None)
def _transformers():
    geodetic = pyproj.CRS.from_epsg(4979)  # WGS 84 geographic 3D (lat, lon, ellipsoidal h)
    ecef = pyproj.CRS.from_epsg(4978)      # WGS 84 geocentric
    to_ecef = pyproj.Transformer.from_crs(geodetic, ecef, always_xy=True)
    to_geodetic = pyproj.Transformer.from_crs(ecef, geodetic, always_xy=True)
    return to_ecef, to_geodetic


def geodetic_to_ecef(lat_rad, lon_rad, h_m) -> np.ndarray:
    """Geodetic latitude, longitude (rad) and ellipsoidal height (m) -> ECEF (..., 3) in metres."""
    to_ecef, _ = _transformers()
    lat, lon, h = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (lat_rad, lon_rad, h_m)))
    x, y, z = to_ecef.transform(np.degrees(lon), np.degrees(lat), h)
    return np.stack(np.broadcast_arrays(x, y, z), axis=-1)


def ecef_to_geodetic(xyz_m) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ECEF (..., 3) in metres -> (lat_rad, lon_rad, h_m)."""
    _, to_geodetic = _transformers()
    xyz = np.asarray(xyz_m, dtype=float)
    lon_deg, lat_deg, h = to_geodetic.transform(xyz[..., 0], xyz[..., 1], xyz[..., 2])
    return np.radians(lat_deg), np.radians(lon_deg), np.asarray(h, dtype=float)


def M_ned_ecef(lat_rad, lon_rad) -> np.ndarray:
    """Rotation (..., 3, 3) from ECEF to the local NED frame at (lat, lon)."""
    lat = np.asarray(lat_rad, dtype=float)
    lon = np.asarray(lon_rad, dtype=float)
    sl, cl = np.sin(lat), np.cos(lat)
    so, co = np.sin(lon), np.cos(lon)
    z = np.zeros_like(sl * so)
    north = np.stack([-sl * co, -sl * so, cl + z], axis=-1)
    east = np.stack([-so + z, co + z, z], axis=-1)
    down = np.stack([-cl * co, -cl * so, -sl + z], axis=-1)
    return np.stack([north, east, down], axis=-2)


def ecef_to_ned(delta_ecef_m, lat_rad, lon_rad) -> np.ndarray:
    """An ECEF difference vector (..., 3) expressed in the NED frame at (lat, lon)."""
    return np.einsum("...ij,...j->...i", M_ned_ecef(lat_rad, lon_rad), np.asarray(delta_ecef_m, float))


def enu_cov_to_ecef(cov_enu, lat_rad, lon_rad) -> np.ndarray:
    """Covariance (..., 3, 3) given in local East-North-Up axes -> ECEF axes."""
    M = M_ned_ecef(lat_rad, lon_rad)
    M_enu_ecef = M[..., [1, 0, 2], :] * np.array([1.0, 1.0, -1.0])[:, None]
    return np.einsum("...ki,...kl,...lj->...ij", M_enu_ecef, cov_enu, M_enu_ecef)
