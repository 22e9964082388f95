"""The camera's position estimated, not only surveyed (6 degrees of freedom).

With targets at one distance a shift of the projection centre looks almost like a rotation; with targets
at two or more distances it does not (parallax), and the images tell where the camera is. The pose is then
estimated together: the rotation (small rotation ``phi`` about the camera's axes) and the ECEF position
``c``, minimising ``sum_i e_i^T W_i e_i + (c - c_survey)^T P (c - c_survey)`` with ``e_i`` the residual of
point i in its tangent plane, ``W_i`` its information (the per-point sources) and ``P`` the survey's
information (the RTK survey becomes a prior). Gauss-Newton from the q-method's rotation and the survey,
vectorised over a batch of re-solves, so the error model (analytic, Monte Carlo) follows this estimator.
"""

from __future__ import annotations

import numpy as np

from ..geometry.attitude import M321, matrix_from_rotvec
from ..geometry.geodesy import M_ned_ecef

__all__ = ["refine_pose", "range_ratio", "MIN_RANGE_RATIO"]

#: ``[solve] estimate_position = "auto"`` estimates the position when the farthest used target is at least
#: this many times as far as the nearest (two distances: the projection centre is observable)
MIN_RANGE_RATIO = 1.5


def range_ratio(target_ecef_m, camera_ecef_m) -> float:
    """Farthest / nearest target range from the camera."""
    rho = np.linalg.norm(np.asarray(target_ecef_m) - np.asarray(camera_ecef_m), axis=-1)
    return float(rho.max() / rho.min())


def _cross(v):
    out = np.zeros(v.shape + (3,))
    out[..., 0, 1], out[..., 0, 2], out[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    return out - np.swapaxes(out, -1, -2)


def refine_pose(M, camera_prior_ecef_m, b_cam, target_ecef_m, ypr_body_ned_rad, lat_rad, lon_rad, E, W,
                prior_information, iterations: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """(M_cam_body (..., 3, 3), camera ECEF (..., 3)) minimising the 6-DoF cost of the module docstring.

    ``M`` (..., 3, 3) and ``camera_prior_ecef_m`` (..., 3): the start and the survey (prior mean);
    ``b_cam`` (..., N, 3); ``target_ecef_m`` (..., N, 3); ``ypr_body_ned_rad`` (..., N, 3); ``E`` (N, 2, 3)
    the tangent bases; ``W`` (N, 2, 2) the per-point information; ``prior_information`` (3, 3) the inverse of
    the survey covariance (m^-2). The NED frame is the one at (lat, lon)."""
    M = np.array(M, dtype=float)
    c0 = np.asarray(camera_prior_ecef_m, float)
    c = np.array(c0, dtype=float)
    b = np.asarray(b_cam, float)
    t = np.asarray(target_ecef_m, float)
    ypr = np.asarray(ypr_body_ned_rad, float)
    A = np.einsum("...nij,jk->...nik", M321(ypr[..., 0], ypr[..., 1], ypr[..., 2]), M_ned_ecef(lat_rad, lon_rad))
    for _ in range(iterations):
        d = np.einsum("...nij,...nj->...ni", A, t - c[..., None, :])            # body-frame offsets
        rho = np.linalg.norm(d, axis=-1, keepdims=True)
        r = d / rho
        p = np.einsum("...ij,...nj->...ni", M, r)
        e = np.einsum("nai,...ni->...na", E, b - p)
        J_phi = np.einsum("nai,...nij->...naj", E, _cross(p))                 # de/dphi = E [p x]
        dr_dc = -(np.eye(3) - r[..., :, None] * r[..., None, :]) / rho[..., None] @ A   # (..., N, 3, 3)
        J_c = -np.einsum("nai,...ij,...njk->...nak", E, M, dr_dc)            # de/dc = -E M dr/dc
        J = np.concatenate([J_phi, J_c], -1)                                   # (..., N, 2, 6)
        H = np.einsum("...nak,nab,...nbl->...kl", J, W, J)
        g = np.einsum("...nak,nab,...nb->...k", J, W, e)
        H[..., 3:, 3:] += prior_information
        g[..., 3:] += np.einsum("ij,...j->...i", prior_information, c - c0)
        step = -np.linalg.solve(H, g[..., None])[..., 0]
        M = matrix_from_rotvec(step[..., :3]) @ M
        c = c + step[..., 3:]
    return M, c
