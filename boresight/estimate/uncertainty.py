"""The uncertainty of one camera's alignment: the error budget of :mod:`~boresight.estimate.error_model`
propagated (analytic, optionally Monte Carlo), the residuals' chi-square test, the observability of each
axis, and the warnings a reviewer needs. Made whole, once, into a frozen :class:`CameraUncertainty`."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..geometry.attitude import ANGLES
from .error_model import chi_square, monte_carlo, source_covariances
from .observations import CameraObservations
from .predict import covariance, jacobians_with_axes, propagate
from .qmethod import q_method_eigenvalues

__all__ = ["GIMBAL_WARNING_DEG", "CameraUncertainty", "camera_uncertainty", "with_monte_carlo", "observability"]


@dataclass(frozen=True)
class CameraUncertainty:
    """1-sigma and covariance (deg, deg^2; yaw, pitch, roll) of one camera's mounting angles, the same for
    small rotations about the camera's own axes (``sigma_axes_deg`` {x, y, z}, x the optical axis:
    defined at any mounting), the contribution of each error source, the chi-square test, the
    observability and, when run, the Monte Carlo sigma (``mc_sigma_deg``, ``mc_trials``, the draws
    ``mc_draws_rad`` (trials, 3)). ``position``: with the camera position estimated (6-DoF), its offset from
    the survey and 1-sigma in the body frame (m) and each angle's 1-sigma without estimating it (surveyed
    position, the same points). ``J_euler``, ``J_axes``: the Jacobians ({source: (3, P)}) behind them."""

    sigma_deg: dict
    covariance_deg2: np.ndarray
    error_budget_deg: dict
    chi_square: dict
    observability: dict
    sigma_axes_deg: dict
    covariance_axes_deg2: np.ndarray
    mc_sigma_deg: dict | None = None
    mc_trials: int = 0
    mc_draws_rad: np.ndarray | None = None
    warnings: tuple[str, ...] = ()
    position: dict | None = None
    J_euler: dict = field(default_factory=dict, repr=False, compare=False)
    J_axes: dict = field(default_factory=dict, repr=False, compare=False)


def observability(obs: CameraObservations) -> dict:
    """Davenport K eigenvalues and the information about each camera axis (sum of 1 - (a.b)^2)."""
    lam = q_method_eigenvalues(obs.b_cam, obs.r_body())
    info = np.einsum("ni,nj->ij", obs.b_cam, obs.b_cam)
    F = obs.n * np.eye(3) - info  # Fisher information (per unit weight) about small rotations
    w, v = np.linalg.eigh(F)
    weak = v[:, 0] * np.sign(v[np.argmax(np.abs(v[:, 0])), 0])
    return {"K_eigenvalues": [float(x) for x in lam[::-1]], "eigenvalue_gap": float(lam[-1] - lam[-2]),
            "information_eigenvalues": [float(x) for x in w], "weakest_axis_cam": [float(x) for x in weak],
            "weakest_axis_to_optical_axis_deg": float(np.degrees(np.arccos(min(1.0, abs(weak[0])))))}


#: |pitch| (deg) beyond which the 3-2-1 angles are called ill-conditioned
GIMBAL_WARNING_DEG = 85.0


def _warnings(sigma: dict, chi: dict, pitch_deg: float) -> tuple[str, ...]:
    out = []
    if abs(pitch_deg) > GIMBAL_WARNING_DEG:
        out.append(f"the 3-2-1 angles are ill-conditioned at pitch {pitch_deg:.1f} deg (yaw and roll trade off near "
                   "+-90 deg): judge the mounting by sigma_axes_deg, the small rotations about the camera's own axes")
    if sigma["roll"] > 3 * max(sigma["yaw"], sigma["pitch"]):
        out.append(
            f"roll about the optical axis is weakly determined (1-sigma {sigma['roll']:.2f} deg vs yaw "
            f"{sigma['yaw']:.2f}, pitch {sigma['pitch']:.2f}): spread the target positions wider in the field of view")
    p = chi["p_value"]
    if p is not None and p < 0.01:
        out.append(
            f"residuals are larger than the error model explains (variance factor "
            f"{chi['variance_factor']:.2f}, p = {p:.3g}): the declared sigmas are optimistic or a point is bad")
    return tuple(out)


def _position(obs, M, J_pos, C) -> dict:
    """The 6-DoF position block: offset from the survey and its covariance in the body frame, and the angles'
    sigma of the rotation-only estimate from the surveyed position (for comparison)."""
    cov = covariance(J_pos, C)
    M_body_ecef = np.asarray(obs.M_ecef_body).T
    cov_body = M_body_ecef @ cov @ M_body_ecef.T
    offset = M_body_ecef @ (np.asarray(obs.camera_estimate_ecef_m) - np.asarray(obs.camera_ecef_m))
    fixed = replace(obs, estimate_position=False, camera_estimate_ecef_m=None)
    cov0 = np.degrees(np.degrees(covariance(jacobians_with_axes(fixed, M)[0], source_covariances(fixed))))
    return {"estimated": True, "offset_body_m": offset.tolist(), "sigma_body_m": np.sqrt(np.diag(cov_body)).tolist(),
            "covariance_body_m2": cov_body.tolist(),
            "sigma_deg_without_position": dict(zip(ANGLES, np.sqrt(np.diag(cov0)).tolist()))}


def _monte_carlo_fields(mc_draws_rad: np.ndarray) -> dict:
    return {"mc_draws_rad": mc_draws_rad, "mc_trials": len(mc_draws_rad),
            "mc_sigma_deg": dict(zip(ANGLES, np.degrees(mc_draws_rad.std(axis=0, ddof=1)).tolist()))}


def with_monte_carlo(u: CameraUncertainty, mc_draws_rad: np.ndarray) -> CameraUncertainty:
    """``u`` with the Monte Carlo draws ``mc_draws_rad`` (trials, 3; rad, yaw/pitch/roll errors, e.g. the
    pod's) and their 1-sigma added; nothing else is recomputed (the Jacobians stay ``u``'s)."""
    return replace(u, **_monte_carlo_fields(np.asarray(mc_draws_rad)))


def camera_uncertainty(obs: CameraObservations, M: np.ndarray, *, mc_trials: int = 0, seed: int = 0,
                       progress: bool = False) -> CameraUncertainty:
    """The whole uncertainty of the alignment ``M`` (= ``M_cam_body``) solved from ``obs``, with a Monte Carlo
    of ``mc_trials`` trials when asked for (draws made elsewhere are added by :func:`with_monte_carlo`)."""
    J, J_axes, J_pos = jacobians_with_axes(obs, M, position=True)
    C = source_covariances(obs)
    parts = propagate(J, C)
    cov = sum(parts.values())
    cov_axes_deg2 = np.degrees(np.degrees(covariance(J_axes, C)))
    cov_deg2 = np.degrees(np.degrees(cov))
    sigma = dict(zip(ANGLES, np.sqrt(np.diag(cov_deg2)).tolist()))
    chi = chi_square(obs, M)
    mc = _monte_carlo_fields(monte_carlo(obs, M, mc_trials, seed=seed, progress=progress)) if mc_trials else {}
    pitch = float(np.degrees(np.arcsin(np.clip(-M[0, 2], -1.0, 1.0))))
    return CameraUncertainty(
        position=None if J_pos is None else _position(obs, M, J_pos, C),
        sigma_deg=sigma, covariance_deg2=cov_deg2,
        error_budget_deg={k: dict(zip(ANGLES, np.degrees(np.sqrt(np.diag(parts[k]))).tolist())) for k in parts},
        chi_square=chi, observability=observability(obs),
        sigma_axes_deg=dict(zip("xyz", np.sqrt(np.diag(cov_axes_deg2)).tolist())), covariance_axes_deg2=cov_axes_deg2,
        warnings=_warnings(sigma, chi, pitch), J_euler=J, J_axes=J_axes, **mc)
