"""What one camera's alignment is computed from, and the pure function that turns GPS/AHRS into r_body.

``CameraObservations`` holds, for the N used points of one camera, the measured quantities after
averaging over each acquisition window and the sizes of every error source (the error model,
:mod:`boresight.estimate.error_model`, reads them from here and nowhere else). The alignment builds it;
the q-method, the error model (analytic, Monte Carlo, posterior), the planner and the reports consume it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..geometry.attitude import M321
from ..geometry.camera import Intrinsics, pixel_to_cam_jacobian_intrinsics
from ..geometry.geodesy import M_ned_ecef

__all__ = ["CameraObservations", "line_of_sight_body"]


@dataclass(frozen=True)
class CameraObservations:
    """Inputs of one camera's solve (N used points) and the sizes of their errors.

    ``uv_px`` (N, 2): target pixel (distorted, OpenCV convention); ``b_cam`` (N, 3) its unit vector.
    ``target_ecef_m`` (N, 3): mean of the fixed RTK epochs in each window; ``target_cov_ecef_m2``
    (N, 3, 3): covariance of the *error of that mean* (the sd columns as reported, not divided by the
    number of epochs: RTK errors are time-correlated), or the ``[errors] target_sigma_m`` override.
    ``camera_ecef_m`` (3,), ``camera_cov_ecef_m2`` (3, 3): the camera's surveyed projection centre and the
    error of that survey (common to every point of this camera).
    ``ypr_body_ned_rad`` (N, 3): the aircraft's attitude in each window, ``M_body_ned = M321(heading_true,
    pitch, roll)`` (declination applied), averaged over the window's AHRS samples.
    ``ypr_noise_sigma_rad`` (N, 3): in-window noise of those means (sample std / sqrt(n)).
    ``lat_rad``, ``lon_rad``: geodetic position of the camera (origin of its NED frame).
    ``declination_sigma_deg``: 1-sigma of the declination applied (0 when heading is true).
    ``ahrs_bias_sigma_deg`` (3,): 1-sigma of the AHRS's constant error of heading, pitch, roll.
    ``pixel_sigma_px``: 1-sigma of the target centre in the image, per axis.
    ``intrinsics_sigma`` (9,): 1-sigma of fx, fy, cx, cy, k1, k2, p1, p2, k3 (zeros: exact intrinsics).
    ``weights`` (N,) or ``None``: the q-method weights (``None``: equal weights, the paper's choice);
    ``antenna_offset_sigma_m`` (3,): 1-sigma of the body-frame offset from the surveyed antenna to the
    projection centre, per body axis; ``M_ecef_body`` (3, 3) the mean attitude that maps it into ECEF.
    ``phase_centre_sigma_m``: 1-sigma of the target antenna's phase-centre height above its visual centre.
    ``estimate_position``: the camera position is estimated with the rotation (6-DoF,
    :mod:`boresight.estimate.six_dof`; ``camera_ecef_m`` is then the survey, the prior, and
    ``camera_estimate_ecef_m`` the estimate the residuals are computed from).
    ``information`` (N, 2, 2) or ``None``: with it, the estimate is the generalised least-squares one (the
    q-method's refined to minimise ``sum e_i^T information_i e_i``, ``e_i`` the residual in point i's
    azimuth/elevation tangent plane): the estimator the error model implies.
    """

    camera_id: str
    acquisition_ids: tuple[str, ...]
    uv_px: np.ndarray
    b_cam: np.ndarray
    target_ecef_m: np.ndarray
    target_cov_ecef_m2: np.ndarray
    camera_ecef_m: np.ndarray
    camera_cov_ecef_m2: np.ndarray
    ypr_body_ned_rad: np.ndarray
    ypr_noise_sigma_rad: np.ndarray
    lat_rad: float
    lon_rad: float
    intrinsics: Intrinsics
    declination_sigma_deg: float = 0.0
    ahrs_bias_sigma_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    pixel_sigma_px: float = 0.0
    intrinsics_sigma: np.ndarray = field(default_factory=lambda: np.zeros(9))
    weights: np.ndarray | None = None
    information: np.ndarray | None = None
    antenna_offset_sigma_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    phase_centre_sigma_m: float = 0.0
    M_ecef_body: np.ndarray = field(default_factory=lambda: np.eye(3))
    estimate_position: bool = False
    camera_estimate_ecef_m: np.ndarray | None = None

    @property
    def n(self) -> int:
        return len(self.acquisition_ids)

    @cached_property
    def b_cam_jacobian_intrinsics(self) -> np.ndarray:
        """(N, 3, 9): d b_cam / d(fx, fy, cx, cy, k1, k2, p1, p2, k3) at the measured pixels (cached)."""
        return pixel_to_cam_jacobian_intrinsics(self.uv_px, self.intrinsics)

    def r_body(self) -> np.ndarray:
        """(N, 3) the GPS/AHRS lines of sight in the body frame (from the estimated camera position in 6-DoF)."""
        camera = self.camera_ecef_m if self.camera_estimate_ecef_m is None else self.camera_estimate_ecef_m
        return line_of_sight_body(self.target_ecef_m, camera, self.ypr_body_ned_rad, self.lat_rad, self.lon_rad)


def line_of_sight_body(target_ecef_m, camera_ecef_m, ypr_body_ned_rad, lat_rad, lon_rad) -> np.ndarray:
    """Unit vectors (..., N, 3) from the camera to the target in the body frame (paper Eq. 1-2).

    ``target_ecef_m`` (..., N, 3), ``camera_ecef_m`` (..., 3), ``ypr_body_ned_rad`` (..., N, 3) =
    (true heading, pitch, roll); the NED frame is the one at (lat, lon) of the camera.
    """
    d_ecef = np.asarray(target_ecef_m, float) - np.asarray(camera_ecef_m, float)[..., None, :]
    d_ned = np.einsum("ij,...nj->...ni", M_ned_ecef(lat_rad, lon_rad), d_ecef)
    ypr = np.asarray(ypr_body_ned_rad, float)
    M_body_ned = M321(ypr[..., 0], ypr[..., 1], ypr[..., 2])
    r_body = np.einsum("...nij,...nj->...ni", M_body_ned, d_ned)
    return r_body / np.linalg.norm(r_body, axis=-1, keepdims=True)
