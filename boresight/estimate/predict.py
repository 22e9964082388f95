"""What sigma a layout gives: the covariance of a camera's mounting that a set of lines of sight yields under
the error model (:mod:`boresight.estimate.error_model`), for a solved camera or a planned one. The one place
where ``J C J^T`` is written.

* the Jacobians ``d(angles)/d(error parameters)`` of the estimate: :func:`jacobians_with_axes` re-solves every
  perturbation through the whole chain (a solved camera's uncertainty); :func:`linear_jacobians` differentiates
  the chain and linearises the estimator (equal to first order, much faster: the planner, verdict advice and
  watch's next placements);
* :func:`error_model_weighting`, :func:`weighted`: observations weighted as a session solved with
  ``[solve] weights`` is;
* :func:`propagate`: each source's contribution ``J_k C_k J_k^T``; :func:`analytic_covariance`,
  :func:`predicted_sigma_deg`: their sum for a solved and for a hypothetical set of observations;
* the points added to a layout: :func:`frame_pixels` and :func:`grid_pixels` (spread over :data:`FRAME_FILL`
  of the frame, the planner's default ``spread``), :func:`points_of` (error-free observations of target
  positions), :func:`joined` and :func:`with_frame_points`.

Angles in radians inside, degrees in the names that say so; positions in metres (ECEF).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..geometry.attitude import M321, rotvec_from_matrix
from ..geometry.camera import cam_to_pixel, pixel_to_cam
from ..geometry.geodesy import M_ned_ecef
from . import error_model as em
from .error_model import (
    angle_errors,
    lines_of_sight,
    perturb,
    point_covariances,
    solve_pose_perturbed,
    source_covariances,
    tangent_basis,
    zero_deltas,
)
from .observations import CameraObservations, line_of_sight_body
from .pod import euler_from_axes_jacobian

__all__ = ["WEIGHTS", "FRAME_FILL", "error_model_weighting", "jacobians_with_axes", "jacobians", "linear_jacobians",
           "weighted", "linearised", "weights_of", "propagate", "contributions", "covariance", "analytic_covariance",
           "predicted_sigma_deg", "frame_pixels", "grid_pixels", "points_of", "joined", "with_frame_points"]

#: the fraction of the frame (each way, from the centre) that planned and added points span: the planner's
#: default ``spread``, verdict advice's extra points and watch's candidate grid
FRAME_FILL = 0.8

#: the solve's weightings (``[solve] weights``): "equal" (the paper's) or "error-model" (1 / each line of sight's
#: modelled variance)
WEIGHTS = ("equal", "error-model")


def error_model_weighting(obs: CameraObservations, M: np.ndarray) -> CameraObservations:
    """``obs`` with the weighting the error model implies at ``M``: the per-point residual covariances
    ``C_i`` (per-point sources) give the information ``C_i^-1`` of the generalised least-squares estimate and
    the q-method weights ``1 / (tr C_i / 2)`` (mean 1) of its starting point. Fixed once computed: the error
    model's re-solves use the same weighting, so the uncertainty is that of this estimator."""
    C = point_covariances(obs, M)
    w = 2.0 / np.trace(C, axis1=-2, axis2=-1)
    return replace(obs, weights=w / w.mean(), information=np.linalg.inv(C))


# ------------------------------------------------------------------------------ the Jacobians

def _rotation_vectors(M: np.ndarray, M_ref: np.ndarray) -> np.ndarray:
    """(B, 3) rad: the small rotations phi about the cam frame's own axes with ``M = exp([phi x]) M_ref``
    (x = the optical axis); defined at any mounting, unlike the 3-2-1 angles near pitch +-90 deg."""
    return rotvec_from_matrix(M @ np.asarray(M_ref).T)


def _fd_batch(obs: CameraObservations):
    """The central-difference batch: ({source: deltas (2 P, *shape)}, {source: P}), +-step per parameter."""
    sizes = {s.name: int(np.prod(s.shape(obs), dtype=int)) for s in em.SOURCES}
    total = sum(sizes.values())
    d = zero_deltas(obs, 2 * total)
    col = 0
    for s in em.SOURCES:
        flat = d[s.name].reshape(2 * total, -1)
        for j in range(sizes[s.name]):
            flat[2 * (col + j), j] = s.step
            flat[2 * (col + j) + 1, j] = -s.step
        col += sizes[s.name]
    return d, sizes


def _fd_split(f: np.ndarray, sizes: dict) -> dict:
    """{source: (k, P)} central differences of the batch values ``f`` (2 P, k)."""
    diff = (f[0::2] - f[1::2]).T
    J, col = {}, 0
    for s in em.SOURCES:
        J[s.name] = diff[:, col:col + sizes[s.name]] / (2 * s.step)
        col += sizes[s.name]
    return J


def jacobians_with_axes(obs: CameraObservations, M_ref: np.ndarray, *, position: bool = False):
    """({source: d(yaw, pitch, roll)/d(parameters)}, {source: d(phi_x, phi_y, phi_z)/d(parameters)}), each
    (3, P), by central differences of the whole chain (all 2 P perturbations re-solved in one batch);
    ``phi`` are the small rotations about the camera's own axes (:func:`_rotation_vectors`). With
    ``position`` (6-DoF observations) also {source: d(camera ECEF)/d(parameters)}."""
    d, sizes = _fd_batch(obs)
    M, c = solve_pose_perturbed(obs, d)
    out = (_fd_split(angle_errors(M, M_ref), sizes), _fd_split(_rotation_vectors(M, M_ref), sizes))
    if position:
        return out + (_fd_split(c, sizes) if c is not None else None,)
    return out


def jacobians(obs: CameraObservations, M_ref: np.ndarray) -> dict:
    """{source: d(yaw, pitch, roll)/d(parameters), (3, P)} (see :func:`jacobians_with_axes`)."""
    return jacobians_with_axes(obs, M_ref)[0]


def linear_jacobians(obs: CameraObservations, M: np.ndarray) -> tuple[dict, dict]:
    """({source: d(yaw, pitch, roll)/d(parameters)}, {source: d(phi_x, phi_y, phi_z)/d(parameters)}), each (3, P),
    of the estimate of error-free observations ``obs`` at their solution ``M``: the error model's chain
    differentiated numerically (each source's own perturbation and step, central differences, one batched
    :func:`~boresight.estimate.error_model.lines_of_sight`; a per-point source's k-th parameter is perturbed at
    every point at once, as a point's residual depends on its own parameters only), the estimator linearised.
    It minimises ``sum e_i^T W_i e_i`` over the tangent-plane residuals ``e_i``, ``W_i`` = ``obs.information``
    (the error-model weighting's GLS) or ``w_i I`` (the q-method with ``obs.weights``, to first order), so a
    small rotation ``M' = exp([phi x]) M`` answers a change ``de`` of the residuals with ``phi = -H^-1 sum
    G_i^T W_i de_i``, ``G_i = E_i [M r_i x]``, ``H = sum G_i^T W_i G_i``. Equal to :func:`jacobians_with_axes`
    (which re-solves every perturbation) to first order (tests/test_planning.py), at a small fraction of its
    cost."""
    n = obs.n
    # columns perturbed: a common source's parameters one by one, a per-point source's k-th parameter at all points
    cols = [(s, j) for s in em.SOURCES for j in range(s.shape(obs)[1] if s.point_covariance else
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
    for s in em.SOURCES:
        idx = [c for c, (t, _) in enumerate(cols) if t is s]
        if s.point_covariance:                                                    # parameters (N, p), row-major
            J = np.swapaxes(per_point[:, idx, :], 1, 2).reshape(3, -1)
        else:
            J = per_point[:, idx, :].sum(-1)
        J_axes[s.name], J_euler[s.name] = J, D @ J
    return J_euler, J_axes


def weighted(obs: CameraObservations, M: np.ndarray, weights: str = "error-model") -> CameraObservations:
    """``obs`` weighted as a session solved with ``[solve] weights`` = ``weights`` is: ``"error-model"`` (the
    default of a solve: :func:`error_model_weighting`) or ``"equal"`` (the paper's
    q-method). Without any per-point error the two estimators coincide and equal weights are kept."""
    if weights not in WEIGHTS:
        raise ValueError(f"weights must be one of {WEIGHTS}, got {weights!r}")
    obs = replace(obs, weights=None, information=None)
    if weights == "equal":
        return obs
    per_point = (np.any(obs.target_cov_ecef_m2) or np.any(obs.ypr_noise_sigma_rad) or obs.pixel_sigma_px > 0)
    return error_model_weighting(obs, M) if per_point else obs


def linearised(obs: CameraObservations, M: np.ndarray, weights: str = "error-model"):
    """(``obs`` :func:`weighted` as ``weights``, {source: d(yaw, pitch, roll)/d(parameters)}, {source:
    d(phi)/d(parameters)}) of error-free observations at their solution ``M``: a planned layout's estimator,
    linearised (:func:`linear_jacobians`)."""
    obs = weighted(obs, M, weights)
    return (obs,) + linear_jacobians(obs, M)


def contributions(obs: CameraObservations, J: dict) -> dict:
    """{source: its (3, 3) contribution} of the Jacobians ``J`` with the error sizes of ``obs``."""
    return propagate(J, source_covariances(obs))


def weights_of(obs: CameraObservations) -> str:
    """The solve's estimator of ``obs``: ``"error-model"`` (it carries the GLS information) or ``"equal"``."""
    return "equal" if obs.information is None else "error-model"


# ------------------------------------------------------------------------------ J C J^T

def propagate(J: dict, C: dict) -> dict:
    """{source: ``J[source] @ C[source] @ J[source].T``}: each source's contribution to the covariance of what
    ``J`` ({source: (k, P)}) differentiates, ``C`` ({source: (P, P)}) the sources' parameter covariances."""
    return {k: J[k] @ C[k] @ J[k].T for k in J}


def covariance(J: dict, C: dict) -> np.ndarray:
    """The sum of :func:`propagate`'s contributions, (k, k)."""
    return sum(propagate(J, C).values())


def analytic_covariance(obs: CameraObservations, M_ref: np.ndarray) -> tuple[np.ndarray, dict]:
    """(covariance (3, 3) rad^2 of yaw, pitch, roll; {source: its contribution (3, 3)}) of the camera solved
    from ``obs`` (the re-solving Jacobians)."""
    parts = propagate(jacobians(obs, M_ref), source_covariances(obs))
    return sum(parts.values()), parts


def predicted_sigma_deg(obs: CameraObservations, M: np.ndarray, weights: str | None = None) -> np.ndarray:
    """(yaw, pitch, roll) 1-sigma (deg) of observations ``obs`` at their solution ``M``: the estimator of the
    solve's ``weights`` (:func:`weighted`; None: ``obs`` is weighted already) linearised
    (:func:`linear_jacobians`) and every source of the error model."""
    if weights is not None:
        obs = weighted(obs, M, weights)
    J, _ = linear_jacobians(obs, M)
    return np.degrees(np.sqrt(np.diag(covariance(J, source_covariances(obs)))))


# ------------------------------------------------------------------------------ points added

def frame_pixels(intr, n: int, fill: float = FRAME_FILL) -> np.ndarray:
    """(n, 2) pixels spread over ``fill`` of the frame: the four corners, the four edge midpoints, the centre,
    repeated."""
    cx, cy = (intr.width - 1) / 2, (intr.height - 1) / 2
    hx, hy = fill * intr.width / 2, fill * intr.height / 2
    ring = [(-1, -1), (1, 1), (1, -1), (-1, 1), (0, -1), (0, 1), (-1, 0), (1, 0), (0, 0)]
    return np.array([(cx + a * hx, cy + b * hy) for a, b in (ring * (n // len(ring) + 1))[:n]], float)


def grid_pixels(intr, shape: tuple[int, int], fill: float = FRAME_FILL) -> np.ndarray:
    """(nx * ny, 2) pixels of a regular nx x ny grid spanning ``fill`` of the frame, rows of the image first."""
    nx, ny = shape
    u, v = np.meshgrid((intr.width - 1) / 2 + np.linspace(-1, 1, nx) * fill * intr.width / 2,
                       (intr.height - 1) / 2 + np.linspace(-1, 1, ny) * fill * intr.height / 2)
    return np.stack([u.ravel(), v.ravel()], -1)


def points_of(obs: CameraObservations, M: np.ndarray, targets_ecef_m, *, ypr_rad, target_cov_ecef_m2,
              ypr_noise_sigma_rad, ids=None) -> CameraObservations:
    """Error-free observations of target positions ``targets_ecef_m`` (K, 3) by the camera of ``obs`` at ``M``
    (its position, site and intrinsics; the pixels the rotation predicts), each with the attitude ``ypr_rad``,
    the target covariance ``target_cov_ecef_m2`` (3, 3) and the window noise ``ypr_noise_sigma_rad`` (3,);
    unweighted. ``ids``: their acquisition ids (default ``next0``, ``next1``, ...)."""
    k = len(targets_ecef_m)
    yprs = np.tile(ypr_rad, (k, 1))
    b = line_of_sight_body(targets_ecef_m, obs.camera_ecef_m, yprs, obs.lat_rad, obs.lon_rad) @ M.T
    uv = cam_to_pixel(b, obs.intrinsics)
    return replace(obs, acquisition_ids=tuple(ids) if ids is not None else tuple(f"next{i}" for i in range(k)),
                   uv_px=uv, b_cam=pixel_to_cam(uv, obs.intrinsics), target_ecef_m=np.asarray(targets_ecef_m, float),
                   target_cov_ecef_m2=np.tile(target_cov_ecef_m2, (k, 1, 1)), ypr_body_ned_rad=yprs,
                   ypr_noise_sigma_rad=np.tile(ypr_noise_sigma_rad, (k, 1)), weights=None, information=None)


def joined(obs: CameraObservations, new: CameraObservations, idx=None) -> CameraObservations:
    """``obs`` with the points ``idx`` (default all) of ``new`` appended, both weighted alike (or both not):
    the q-method weights renormalised to mean 1, the GLS information of each point kept."""
    idx = np.arange(new.n) if idx is None else idx
    cat = np.concatenate
    fields = ("uv_px", "b_cam", "target_ecef_m", "target_cov_ecef_m2", "ypr_body_ned_rad", "ypr_noise_sigma_rad",
              "information")
    if obs.information is None:                                  # equal weights
        fields = fields[:-1]
    out = {f: cat([getattr(obs, f), getattr(new, f)[idx]]) for f in fields}
    if obs.weights is not None:
        w = cat([obs.weights, new.weights[idx]])
        out["weights"] = w / w.mean()
    out = replace(obs, acquisition_ids=obs.acquisition_ids + tuple(new.acquisition_ids[i] for i in idx), **out)
    # d b / d intrinsics is per point: the two parts' (cached on each) joined, not recomputed for every candidate
    out.__dict__["b_cam_jacobian_intrinsics"] = cat([obs.b_cam_jacobian_intrinsics,
                                                     new.b_cam_jacobian_intrinsics[idx]])
    return out


def with_frame_points(obs: CameraObservations, M: np.ndarray, n: int, fill: float = FRAME_FILL):
    """``obs`` (unweighted) with ``n`` more points (:func:`frame_pixels`) at the median target distance, each
    with the session's mean target covariance, attitude and window noise (:func:`points_of`)."""
    obs = replace(obs, weights=None, information=None)
    if n <= 0:
        return obs
    b = pixel_to_cam(frame_pixels(obs.intrinsics, n, fill), obs.intrinsics)
    ypr = np.mean(obs.ypr_body_ned_rad, axis=0)
    M_body_ecef = M321(*ypr) @ M_ned_ecef(obs.lat_rad, obs.lon_rad)
    distance = float(np.median(np.linalg.norm(obs.target_ecef_m - obs.camera_ecef_m, axis=-1)))
    targets = obs.camera_ecef_m + ((b @ M) * distance) @ M_body_ecef      # M^T b: the cam frame into the body
    new = points_of(obs, M, targets, ypr_rad=ypr, target_cov_ecef_m2=obs.target_cov_ecef_m2.mean(0),
                    ypr_noise_sigma_rad=obs.ypr_noise_sigma_rad.mean(0), ids=[f"+{k + 1}" for k in range(n)])
    return joined(obs, new)
