"""The observations of a planned layout and their Jacobians: what the planner (:mod:`boresight.planning`,
:mod:`boresight.planning.pod`) propagates through the session's error model.

* :func:`site_observations`: error-free :class:`~boresight.estimate.observations.CameraObservations` of targets
  at body-frame positions, the aircraft parked at the planner's site (level, heading north, mid-latitude:
  they barely matter to first order);
* :func:`with_errors`: the planner's error sizes put into them (RTK horizontal/vertical, camera survey,
  pixel, AHRS bias and window noise, declination);
* :func:`weighted`: weighted as a session solved with ``[solve] weights`` is (the error-model weighting, a
  solve's default, or equal weights);
* :func:`linear_jacobians`: d(angles)/d(error parameters) of that estimator, the chain differentiated
  numerically and the estimator linearised (equal to the error model's re-solving
  :func:`~boresight.estimate.error_model.jacobians_with_axes` to first order, much faster).

Positions in metres, angles in radians inside, degrees in the error-size keywords (as named).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..estimate.align import WEIGHTS, error_model_weighting
from ..estimate.observations import CameraObservations
from ..formats.session_spec import ErrorSpec
from ..geometry.attitude import M321
from ..geometry.camera import Intrinsics, pixel_to_cam
from ..geometry.geodesy import M_ned_ecef, enu_cov_to_ecef, geodetic_to_ecef

__all__ = ["SITE", "hv_pair", "three", "planned_intrinsics", "site_observations", "with_errors", "weighted",
           "linear_jacobians"]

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


def weighted(obs: CameraObservations, M: np.ndarray, weights: str = "error-model") -> CameraObservations:
    """``obs`` weighted as a session solved with ``[solve] weights`` = ``weights`` is: ``"error-model"`` (the
    default of a solve: :func:`~boresight.estimate.align.error_model_weighting`) or ``"equal"`` (the paper's
    q-method). Without any per-point error the two estimators coincide and equal weights are kept."""
    if weights not in WEIGHTS:
        raise ValueError(f"weights must be one of {WEIGHTS}, got {weights!r}")
    obs = replace(obs, weights=None, information=None)
    if weights == "equal":
        return obs
    per_point = (np.any(obs.target_cov_ecef_m2) or np.any(obs.ypr_noise_sigma_rad) or obs.pixel_sigma_px > 0)
    return error_model_weighting(obs, M) if per_point else obs


def linear_jacobians(obs: CameraObservations, M: np.ndarray) -> tuple[dict, dict]:
    """({source: d(yaw, pitch, roll)/d(parameters)}, {source: d(phi_x, phi_y, phi_z)/d(parameters)}), each (3, P),
    of the estimate of error-free observations ``obs`` at their solution ``M``: the error model's chain
    differentiated numerically (each source's own perturbation and step, central differences, one batched
    :func:`~boresight.estimate.error_model.lines_of_sight`; a per-point source's k-th parameter is perturbed at
    every point at once, as a point's residual depends on its own parameters only), the estimator linearised.
    It minimises ``sum e_i^T W_i e_i`` over the tangent-plane residuals ``e_i``, ``W_i`` = ``obs.information``
    (the error-model weighting's GLS) or ``w_i I`` (the q-method with ``obs.weights``, to first order), so a
    small rotation ``M' = exp([phi x]) M`` answers a change ``de`` of the residuals with ``phi = -H^-1 sum
    G_i^T W_i de_i``, ``G_i = E_i [M r_i x]``, ``H = sum G_i^T W_i G_i``. Equal to
    :func:`~boresight.estimate.error_model.jacobians_with_axes` (which re-solves every perturbation) to first
    order (tests/test_planning.py), at a small fraction of its cost."""
    from ..estimate.error_model import SOURCES, lines_of_sight, perturb, tangent_basis, zero_deltas
    from ..estimate.pod import euler_from_axes_jacobian

    n = obs.n
    # columns perturbed: a common source's parameters one by one, a per-point source's k-th parameter at all points
    cols = [(s, j) for s in SOURCES for j in range(s.shape(obs)[1] if s.point_covariance else
                                                   int(np.prod(s.shape(obs), dtype=int)))]
    d = zero_deltas(obs, 2 * len(cols))
    for c, (s, j) in enumerate(cols):
        view = d[s.name].reshape((2 * len(cols), n, -1) if s.point_covariance else (2 * len(cols), -1))
        view[2 * c, ..., j], view[2 * c + 1, ..., j] = s.step, -s.step
    b, r = lines_of_sight(obs, perturb(obs, d, 2 * len(cols)))
    E = tangent_basis(obs.b_cam)                                                  # (N, 2, 3)
    e = np.einsum("nai,tni->tna", E, b - r @ M.T)
    de = (e[0::2] - e[1::2]) / (2 * np.array([s.step for s, _ in cols]))[:, None, None]   # (columns, N, 2)
    p = obs.r_body() @ M.T
    px = np.zeros(p.shape + (3,))
    px[:, 0, 1], px[:, 0, 2], px[:, 1, 2] = -p[:, 2], p[:, 1], -p[:, 0]
    G = np.einsum("nai,nij->naj", E, px - np.swapaxes(px, -1, -2))                # de/dphi (N, 2, 3)
    if obs.information is not None:
        W = obs.information
    else:
        W = (np.ones(n) if obs.weights is None else np.asarray(obs.weights, float))[:, None, None] * np.eye(2)
    H_inv = np.linalg.inv(np.einsum("nak,nab,nbl->kl", G, W, G))
    per_point = -np.einsum("kl,nal,nab,cnb->kcn", H_inv, G, W, de)                # (3, columns, N)
    D = euler_from_axes_jacobian(M)
    J_euler, J_axes = {}, {}
    for s in SOURCES:
        idx = [c for c, (t, _) in enumerate(cols) if t is s]
        if s.point_covariance:                                                    # parameters (N, p), row-major
            J = np.swapaxes(per_point[:, idx, :], 1, 2).reshape(3, -1)
        else:
            J = per_point[:, idx, :].sum(-1)
        J_axes[s.name], J_euler[s.name] = J, D @ J
    return J_euler, J_axes
