"""Alignment of one camera: the q-method on its used points, an iterated outlier test against the error
model, the geometry and plausibility checks, and the residuals of every point (paper Figures 9-13).

Outliers go one at a time, worst first, so a gross point that drags the fit cannot make good points look
bad; if the test would have to go below ``[quality] min_points`` the camera is refused (no silent "best
effort"). The result is a frozen :class:`Alignment`, made whole when it is made.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import InputError
from ..geometry.attitude import euler321_from_matrix, rotation_angle, wrap_pi
from ..geometry.camera import pixel_to_cam
from .error_model import intrinsics_sigma, normalised_residuals, tangent_basis
from .identify import CameraGeometry
from .observations import CameraObservations, line_of_sight_body
from .predict import WEIGHTS, error_model_weighting
from .qmethod import q_method, refine_gls, residuals
from .reasons import reason, refusal, text, too_few_points
from .six_dof import MIN_RANGE_RATIO, range_ratio, refine_pose

__all__ = ["WEIGHTS", "error_model_weighting", "influence_deg", "AlignContext", "Alignment", "align", "point_vectors",
           "point_observations",
           "point_spread_deg", "heading_radians_hint"]


@dataclass(frozen=True)
class AlignContext:
    """Everything one camera's alignment depends on besides its points: the session (quality gates,
    error-model inputs), the camera's geometry and nominal mounting, and the acquisition table."""

    session: object
    geometry: CameraGeometry
    acquisitions: pd.DataFrame
    nominal_ypr_deg: tuple[float, float, float] | None
    weights: str = "error-model"
    antenna_offset_sigma_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    estimate_position: bool | str = False      # True, False or "auto" (targets at two or more distances)


def _estimate(obs: CameraObservations, b: np.ndarray, r: np.ndarray) -> np.ndarray:
    M = q_method(b, r, obs.weights)
    if obs.information is not None:
        M = refine_gls(M, b, r, tangent_basis(obs.b_cam), obs.information)
    return M


@dataclass(frozen=True)
class Alignment:
    """One camera's rotation with respect to the body frame. ``points``: the identification's points table
    (``boresight.estimate.identify.POINT_COLUMNS``) plus ``residual_deg``, ``d_azimuth_deg``,
    ``d_elevation_deg`` (measured minus predicted) and ``normalised_residual`` (used points); ``used`` and
    ``reasons`` final (outliers included). ``observations``: the used points as the error model sees them."""

    camera_id: str
    M_cam_body: np.ndarray
    ypr_deg: tuple[float, float, float]
    rms_deg: float
    points: pd.DataFrame
    observations: CameraObservations

    @property
    def n_used(self) -> int:
        return int(self.points["used"].sum()) if len(self.points) else 0


def point_vectors(points: pd.DataFrame, intr) -> tuple[np.ndarray, np.ndarray]:
    """(b_cam, r_body), each (N, 3), of a camera's points table: the unit vector of each target pixel in
    the cam frame (NaN where the point has no pixel) and the GPS/AHRS line of sight in the body frame."""
    uv = points[["u_px", "v_px"]].to_numpy(float)
    b = np.full((len(points), 3), np.nan)
    ok = np.all(np.isfinite(uv), axis=1)
    if ok.any():
        b[ok] = pixel_to_cam(uv[ok], intr)
    r = np.stack(points["r_body"].to_numpy()) if len(points) else np.zeros((0, 3))
    return b, r


def point_observations(ctx: AlignContext, points: pd.DataFrame, mask: np.ndarray, b_all: np.ndarray
                       ) -> CameraObservations:
    """The :class:`CameraObservations` of the points ``mask`` selects (their unit vectors ``b_all``, the
    windows of ``points["acquisition"]``) with every error size the session states: the one place a source's
    size is read from a session (the solve and the planner's as-recorded prediction use it)."""
    g, errors = ctx.geometry, ctx.session.errors
    ids = points["acquisition"][mask].tolist()
    sub = ctx.acquisitions.loc[ids]
    n_ahrs = sub["n_ahrs"].to_numpy(float)
    noise = np.radians(sub[["heading_std_deg", "pitch_std_deg", "roll_std_deg"]].to_numpy(float))
    return CameraObservations(
        camera_id=g.camera_id, acquisition_ids=tuple(ids), uv_px=points[["u_px", "v_px"]].to_numpy(float)[mask],
        b_cam=b_all[mask], target_ecef_m=sub[["target_x_m", "target_y_m", "target_z_m"]].to_numpy(float),
        target_cov_ecef_m2=np.stack(sub["target_cov_ecef_m2"].to_numpy()),
        camera_ecef_m=g.camera_ecef_m, camera_cov_ecef_m2=g.camera_cov_ecef_m2,
        ypr_body_ned_rad=np.radians(sub[["heading_true_deg", "pitch_deg", "roll_deg"]].to_numpy(float)),
        ypr_noise_sigma_rad=noise / np.sqrt(n_ahrs)[:, None], lat_rad=g.lat_rad, lon_rad=g.lon_rad,
        intrinsics=g.intrinsics, declination_sigma_deg=ctx.session.declination.sigma_deg,
        ahrs_bias_sigma_deg=tuple(errors.ahrs_bias_sigma_deg), pixel_sigma_px=float(errors.pixel_sigma_px),
        intrinsics_sigma=intrinsics_sigma(g.intrinsics), antenna_offset_sigma_m=ctx.antenna_offset_sigma_m,
        phase_centre_sigma_m=float(ctx.session.phase_centre.sigma_m), M_ecef_body=g.M_ecef_body)


def align(ctx: AlignContext, points: pd.DataFrame) -> Alignment:
    """Align one camera from its points table (see the module docstring). Raises ``SolveError`` when the
    camera has too few usable points, a degenerate geometry or an implausible mounting."""
    q = ctx.session.quality
    points = points.copy()
    b_all, r_all = point_vectors(points, ctx.geometry.intrinsics)
    ok_px = np.all(np.isfinite(b_all), axis=1)
    used = points["used"].to_numpy(bool) & ok_px
    reasons = list(points["reasons"])
    while True:
        if used.sum() < q.min_points:
            points["used"] = used
            points["reasons"] = reasons
            raise too_few_points(ctx.geometry.camera_id, int(used.sum()), q.min_points, points,
                                 time_scale=ctx.session.time_scale, radians_hint=heading_radians_hint(ctx.session))
        try:
            M, obs, z = _fit(ctx, points, used, b_all, r_all)
        except np.linalg.LinAlgError:               # the points' lines of sight do not fix the rotation
            _check_geometry(ctx, b_all[used])         # bunched or collinear, when [quality] checks it
            raise refusal("singular", camera=ctx.geometry.camera_id, n=int(used.sum())) from None
        worst = int(np.argmax(z))
        if z[worst] <= q.outlier_sigma:
            break
        k = np.flatnonzero(used)[worst]
        used[k] = False
        reasons[k] = (reason("outlier", value=z[worst], limit=q.outlier_sigma),)
    points["used"] = used
    points["reasons"] = reasons
    points["reason"] = [text(r) for r in reasons]
    _check_geometry(ctx, b_all[used])
    if obs.camera_estimate_ecef_m is not None:      # 6-DoF: every point's line of sight from the estimated centre
        r_all = _lines_of_sight(ctx, points, obs.camera_estimate_ecef_m)
    angle, d_az, d_el = residuals(b_all, np.nan_to_num(r_all), M)
    ok = ok_px & np.all(np.isfinite(r_all), axis=1)
    points["residual_deg"] = np.where(ok, np.degrees(angle), np.nan)
    points["d_azimuth_deg"] = np.where(ok, np.degrees(d_az), np.nan)
    points["d_elevation_deg"] = np.where(ok, np.degrees(d_el), np.nan)
    points["normalised_residual"] = np.nan
    points.loc[points.index[used], "normalised_residual"] = z
    infl = np.full((len(points), 3), np.nan)
    if obs.n > 3:
        infl[used] = influence_deg(obs, M)
    points["influence_deg"] = list(infl)
    ypr_deg = tuple(float(np.degrees(a)) for a in euler321_from_matrix(M))
    rms = float(np.sqrt(np.mean(points["residual_deg"][used] ** 2)))
    result = Alignment(ctx.geometry.camera_id, M, ypr_deg, rms, points, obs)
    _check_plausible(ctx, result)
    return result


def _fit(ctx: AlignContext, points: pd.DataFrame, used: np.ndarray, b_all: np.ndarray, r_all: np.ndarray):
    """(M, observations, normalised residuals) of the used points: the q-method, then the error-model GLS
    and the 6-DoF pose when asked for. ``np.linalg.LinAlgError`` when their geometry is degenerate."""
    M = q_method(b_all[used], r_all[used])
    obs = point_observations(ctx, points, used, b_all)
    if ctx.weights == "error-model" or _wants_position(ctx, obs):
        obs = error_model_weighting(obs, M)
        M = _estimate(obs, b_all[used], r_all[used])
    if _wants_position(ctx, obs):
        obs, M = _estimate_pose(obs, M)
    return M, obs, normalised_residuals(obs, M)


def influence_deg(obs: CameraObservations, M: np.ndarray) -> np.ndarray:
    """(N, 3) deg: how much yaw, pitch, roll move when each used point is left out (the same estimator, the
    point's weight and information set to zero), i.e. the leave-one-out change of the solution."""
    n = obs.n
    keep = 1.0 - np.eye(n)
    b = np.broadcast_to(obs.b_cam, (n, n, 3))
    r = np.broadcast_to(obs.r_body(), (n, n, 3))
    w = keep * (1.0 if obs.weights is None else obs.weights)
    M_i = q_method(b, r, w)
    if obs.information is not None:
        M_i = refine_gls(M_i, b, r, tangent_basis(obs.b_cam), keep[:, :, None, None] * obs.information)
    ref = np.array(euler321_from_matrix(M))
    return np.degrees(wrap_pi(np.stack(euler321_from_matrix(M_i), -1) - ref))


def _wants_position(ctx: AlignContext, obs: CameraObservations) -> bool:
    if ctx.estimate_position == "auto":
        return range_ratio(obs.target_ecef_m, obs.camera_ecef_m) >= MIN_RANGE_RATIO
    return bool(ctx.estimate_position)


def _estimate_pose(obs: CameraObservations, M: np.ndarray):
    """(observations marked 6-DoF with the estimated camera position, M) -- the survey is the prior."""
    if np.linalg.matrix_rank(obs.camera_cov_ecef_m2) < 3:
        raise InputError("estimating the camera position needs the survey's covariance (its RTK sd columns or "
                         "[errors] camera_sigma_m > 0): it is the prior of the position", field="estimate_position")
    obs = replace(obs, estimate_position=True)
    M, c = refine_pose(M, obs.camera_ecef_m, obs.b_cam, obs.target_ecef_m, obs.ypr_body_ned_rad, obs.lat_rad,
                       obs.lon_rad, tangent_basis(obs.b_cam), obs.information, np.linalg.inv(obs.camera_cov_ecef_m2))
    return replace(obs, camera_estimate_ecef_m=c), M


def _lines_of_sight(ctx: AlignContext, points: pd.DataFrame, camera_ecef_m: np.ndarray) -> np.ndarray:
    """(N, 3) each point's GPS/AHRS line of sight in the body frame from ``camera_ecef_m`` (NaN without one)."""
    g = ctx.geometry
    acq = ctx.acquisitions.loc[points["acquisition"]]
    target = acq[["target_x_m", "target_y_m", "target_z_m"]].to_numpy(float)
    ypr = np.radians(acq[["heading_true_deg", "pitch_deg", "roll_deg"]].to_numpy(float))
    ok = np.all(np.isfinite(target), axis=1)
    r = np.full((len(points), 3), np.nan)
    if ok.any():
        r[ok] = line_of_sight_body(target[ok], camera_ecef_m, ypr[ok], g.lat_rad, g.lon_rad)
    return r


def point_spread_deg(b_cam: np.ndarray) -> tuple[float, float]:
    """RMS angular spread (deg) of unit vectors about their mean direction along the two principal axes of
    their gnomonic projection on the plane normal to it: ``(along, across)`` the best-fit line."""
    b = np.asarray(b_cam, float)
    m = b.sum(axis=0)
    m /= np.linalg.norm(m)
    e1 = np.cross(m, [0.0, 0.0, 1.0] if abs(m[2]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(m, e1)
    p = np.stack([b @ e1, b @ e2], -1) / (b @ m)[:, None]
    p -= p.mean(axis=0)
    s = np.linalg.svd(p, compute_uv=False) / np.sqrt(len(b))
    return float(np.degrees(np.arctan(s[0]))), float(np.degrees(np.arctan(s[1])))


def _check_geometry(ctx: AlignContext, b_used: np.ndarray) -> None:
    """Refuse a camera whose used points are bunched in one spot or lie nearly on one line in the image."""
    q = ctx.session.quality
    along, across = point_spread_deg(b_used)
    n, cam = len(b_used), ctx.geometry.camera_id
    if along < q.min_point_spread_deg:
        raise refusal("bunched", camera=cam, n=n, along=along, limit=q.min_point_spread_deg)
    ratio = across / along if along > 0 else 0.0
    if ratio < q.min_spread_ratio:
        raise refusal("collinear", camera=cam, n=n, across=across, percent=100 * ratio, along=along,
                      limit=q.min_spread_ratio)


def heading_radians_hint(session) -> str | None:
    """A hint when the AHRS headings look like radians: all within [-2 pi, 2 pi] (deg columns)."""
    h = session.ahrs["heading_deg"].to_numpy()
    if len(h) and np.all(np.abs(h) <= 2 * np.pi + 1e-6):
        name = Path(session.ahrs_file).name if getattr(session, "ahrs_file", None) else "ahrs.csv"
        return (f"{name} heading_deg values all lie in {h.min():.2f} .. {h.max():.2f}: heading given in "
                "radians instead of degrees?")
    return None


def _check_plausible(ctx: AlignContext, a: Alignment) -> None:
    if ctx.geometry.M_nominal is None:          # no nominal stated: nothing to compare with (warned)
        return
    deviation = float(np.degrees(rotation_angle(a.M_cam_body @ ctx.geometry.M_nominal.T)))
    limit = ctx.session.quality.max_nominal_deviation_deg
    if deviation > limit:
        raise refusal("implausible", camera=a.camera_id, yaw=a.ypr_deg[0], pitch=a.ypr_deg[1], roll=a.ypr_deg[2],
                      deviation=deviation, nominal=list(ctx.nominal_ypr_deg), limit=limit,
                      radians_hint=heading_radians_hint(ctx.session))
