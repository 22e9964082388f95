"""The observations of a planned layout: what the planner (:mod:`boresight.planning.single`,
:mod:`boresight.planning.pod`) hands to :mod:`boresight.estimate.predict` (weighted as the solve weights,
propagated through the session's error model).

* :func:`site_observations`: error-free :class:`~boresight.estimate.observations.CameraObservations` of targets
  at body-frame positions, the aircraft parked at the planner's site (level, heading north, mid-latitude:
  they barely matter to first order);
* :func:`with_errors`: the planner's error sizes put into them (RTK horizontal/vertical, camera survey,
  pixel, AHRS bias and window noise, declination).

Positions in metres, angles in radians inside, degrees in the error-size keywords (as named).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..estimate.observations import CameraObservations
from ..formats.session_spec import ErrorSpec
from ..geometry.attitude import M321
from ..geometry.camera import Intrinsics, pixel_to_cam
from ..geometry.geodesy import M_ned_ecef, enu_cov_to_ecef, geodetic_to_ecef

__all__ = ["SITE", "ERROR_KEYWORDS", "hv_pair", "three", "planned_intrinsics", "site_observations", "with_errors"]

#: the site (lat, lon rad; h m) and parked attitude of a planned layout (they barely matter: level, mid-latitude)
SITE = (np.radians(45.0), 0.0, 100.0)
_ATTITUDE_RAD = np.zeros(3)


def hv_pair(x) -> tuple[float, float]:
    """(horizontal, vertical) of a scalar or a pair."""
    a = np.atleast_1d(np.asarray(x, float))
    return (float(a[0]), float(a[-1]))


def three(x) -> np.ndarray:
    """(heading/yaw, pitch, roll) of a scalar or a triple."""
    return np.broadcast_to(np.asarray(x, float), (3,))


def _cov_enu_to_ecef(sigma_hv, lat, lon) -> np.ndarray:
    h, v = hv_pair(sigma_hv)
    return enu_cov_to_ecef(np.diag([h * h, h * h, v * v]), lat, lon)


def planned_intrinsics(hfov_deg, vfov_deg, ifov_deg) -> Intrinsics:
    """Pinhole intrinsics of a planned camera: focal length 1 / IFOV_rad px, the image 2 f tan(FOV/2) px."""
    f = 1.0 / np.radians(ifov_deg)
    w, h = 2 * f * np.tan(np.radians(hfov_deg) / 2), 2 * f * np.tan(np.radians(vfov_deg) / 2)
    return Intrinsics(int(np.ceil(w)), int(np.ceil(h)), np.array([[f, 0, (w - 1) / 2], [0, f, (h - 1) / 2], [0, 0, 1]]),
                      np.zeros(5))


def site_observations(camera_id, acquisition_ids, uv_px, intr, target_body_m, *, camera_body_m=(0.0, 0.0, 0.0),
                      attitude_rad=None) -> CameraObservations:
    """Error-free observations of targets at body-frame positions ``target_body_m`` (N, 3), m, seen by a camera
    at ``camera_body_m`` whose measured (distorted) pixels are ``uv_px`` (N, 2), with the aircraft parked at the
    planner's site (level, heading north unless ``attitude_rad`` = (heading, pitch, roll)). Every error size is
    zero: :func:`with_errors` sets them."""
    lat, lon, hgt = SITE
    origin = geodetic_to_ecef(lat, lon, hgt)
    ypr = _ATTITUDE_RAD if attitude_rad is None else np.asarray(attitude_rad, float)
    M_ecef_body = (M321(*ypr) @ M_ned_ecef(lat, lon)).T
    cam = origin + M_ecef_body @ np.asarray(camera_body_m, float)
    target = origin + np.asarray(target_body_m, float) @ M_ecef_body.T
    n = len(target)
    return CameraObservations(
        camera_id=camera_id, acquisition_ids=tuple(acquisition_ids), uv_px=np.asarray(uv_px, float),
        b_cam=pixel_to_cam(uv_px, intr), target_ecef_m=target, target_cov_ecef_m2=np.zeros((n, 3, 3)),
        camera_ecef_m=cam, camera_cov_ecef_m2=np.zeros((3, 3)), ypr_body_ned_rad=np.tile(ypr, (n, 1)),
        ypr_noise_sigma_rad=np.zeros((n, 3)), lat_rad=lat, lon_rad=lon, intrinsics=intr, M_ecef_body=M_ecef_body)


#: the error sizes :func:`with_errors` puts into a planned layout's observations (its keywords)
ERROR_KEYWORDS = ("target_sigma_m", "camera_sigma_m", "pixel_sigma_px", "ahrs_bias_sigma_deg", "ahrs_noise_sigma_deg",
                  "declination_sigma_deg")


def with_errors(obs: CameraObservations, *, target_sigma_m, camera_sigma_m=None,
                pixel_sigma_px=ErrorSpec.pixel_sigma_px, ahrs_bias_sigma_deg=ErrorSpec.ahrs_bias_sigma_deg,
                ahrs_noise_sigma_deg=(0.0, 0.0, 0.0),
                declination_sigma_deg=0.0) -> CameraObservations:
    """``obs`` with the planner's error sizes: ``target_sigma_m`` and ``camera_sigma_m`` a scalar or (horizontal,
    vertical) 1-sigma per axis (m; ``camera_sigma_m`` None = ``target_sigma_m``), ``ahrs_bias_sigma_deg`` (the AHRS
    bias) and ``ahrs_noise_sigma_deg`` (the window-mean noise) a scalar or (heading, pitch, roll), deg."""
    n = obs.n
    cam = target_sigma_m if camera_sigma_m is None else camera_sigma_m
    return replace(obs, target_cov_ecef_m2=np.broadcast_to(_cov_enu_to_ecef(target_sigma_m, obs.lat_rad, obs.lon_rad),
                                                           (n, 3, 3)),
                   camera_cov_ecef_m2=_cov_enu_to_ecef(cam, obs.lat_rad, obs.lon_rad),
                   ypr_noise_sigma_rad=np.tile(np.radians(three(ahrs_noise_sigma_deg)), (n, 1)),
                   ahrs_bias_sigma_deg=tuple(three(ahrs_bias_sigma_deg).tolist()),
                   declination_sigma_deg=float(declination_sigma_deg), pixel_sigma_px=float(pixel_sigma_px))
