"""What one camera's alignment is computed from, and the pure function that turns GPS/AHRS into r_body.

``CameraObservations`` holds, for the N used points of one camera, the measured quantities after
averaging over each acquisition window, plus what the error model needs. The pipeline builds it;
``solve``, ``uncertainty`` (analytic and Monte Carlo) and the reports consume it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.attitude import M321
from ..geometry.camera import Intrinsics
from ..geometry.geodesy import M_ned_ecef


@dataclass(frozen=True)
class CameraObservations:
    """Inputs of one camera's solve (N used points).

    ``uv_px`` (N, 2): target pixel (distorted, OpenCV convention); ``b_cam`` (N, 3) its unit vector.
    ``target_ecef_m`` (N, 3): mean of the fixed RTK epochs in each window; ``target_cov_ecef_m2``
    (N, 3, 3): covariance of the *error of that mean* (the sd columns as reported, not divided by the
    number of epochs: RTK errors are time-correlated), or the ``[errors] target_sigma_m`` override.
    ``camera_ecef_m`` (3,), ``camera_cov_ecef_m2`` (3, 3): the camera's surveyed projection centre and the
    error of that survey (common to every point of this camera).
    ``ypr_rad`` (N, 3): heading (true, declination applied), pitch, roll averaged in each window.
    ``ypr_noise_sigma_rad`` (N, 3): in-window noise of those means (sample std / sqrt(n)).
    ``lat_rad``, ``lon_rad``: geodetic position of the camera (origin of its NED frame).
    ``declination_sigma_deg``: 1-sigma of the declination applied (0 when heading is true).
    """

    camera_id: str
    acquisition_ids: tuple[str, ...]
    uv_px: np.ndarray
    b_cam: np.ndarray
    target_ecef_m: np.ndarray
    target_cov_ecef_m2: np.ndarray
    camera_ecef_m: np.ndarray
    camera_cov_ecef_m2: np.ndarray
    ypr_rad: np.ndarray
    ypr_noise_sigma_rad: np.ndarray
    lat_rad: float
    lon_rad: float
    intrinsics: Intrinsics
    declination_sigma_deg: float = 0.0

    @property
    def n(self) -> int:
        return len(self.acquisition_ids)


def line_of_sight_body(target_ecef_m, camera_ecef_m, ypr_rad, lat_rad, lon_rad) -> np.ndarray:
    """Unit vectors (..., N, 3) from the camera to the target in the body frame (paper Eq. 1-2).

    ``target_ecef_m`` (..., N, 3), ``camera_ecef_m`` (..., 3), ``ypr_rad`` (..., N, 3) =
    (true heading, pitch, roll); the NED frame is the one at (lat, lon) of the camera.
    """
    d_ecef = np.asarray(target_ecef_m, float) - np.asarray(camera_ecef_m, float)[..., None, :]
    d_ned = np.einsum("ij,...nj->...ni", M_ned_ecef(lat_rad, lon_rad), d_ecef)
    ypr = np.asarray(ypr_rad, float)
    M_body_ned = M321(ypr[..., 0], ypr[..., 1], ypr[..., 2])
    r_body = np.einsum("...nij,...nj->...ni", M_body_ned, d_ned)
    return r_body / np.linalg.norm(r_body, axis=-1, keepdims=True)
