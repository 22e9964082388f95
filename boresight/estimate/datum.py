"""The aircraft's own axes: every camera and the AHRS in the body axes the reference marks define.

Frames (docs/architecture.md): ``body`` is the AHRS's axes (what every ``M_cam_body`` refers to), ``datum``
the airframe's body axes as the marks' ``body_m`` give them, ``ned`` the local NED. ``M_a_b`` maps vectors
of ``b`` into ``a``.

* The marks (:mod:`boresight.estimate.datum_fit`): their surveyed NED positions against their body
  coordinates give ``M_ned_datum``; a mark whose normalised residual exceeds ``[quality] outlier_sigma`` is
  rejected (worst first, refitted) with its reason, while two or more remain.
* The AHRS as it read: ``M_body_ned = M321(heading_true, pitch, roll)``, the mean over the windows the
  cameras used of what the AHRS logged (declination applied) -- the same readings the cameras' lines of
  sight were rotated by. ``M_ahrs_datum = M_body_ned @ M_ned_datum``: its mounting on the airframe plus this
  session's bias (one session cannot tell them apart).
* Each camera: ``M_cam_datum = M_cam_body @ M_ahrs_datum``. The AHRS's bias and the declination's error
  rotate ``M_cam_body`` one way and ``M_body_ned`` the other: they cancel in ``M_cam_datum``, which is why
  its yaw sigma is far below that of ``M_cam_body``.
* With the marks on one line (two marks) the rotation about it comes from the AHRS (the AHRS taken as
  aligned with the airframe about that line): ``roll_from = "ahrs"``, with a warning.

The covariance is one problem: the parameters are the pod's (:mod:`boresight.estimate.pod`: every error
source of every camera, the common ones once) plus the marks' (each survey's covariance, ``body_sigma_m``).
Small rotations ``phi`` about each frame's axes (``M = exp([phi x]) M_hat``) combine as
``phi_cam_datum = phi_cam_body + M_cam_body phi_body_ned + M_cam_ned phi_ned_datum``; the AHRS reading's
``phi_body_ned`` is linear in the AHRS bias, the declination and the windows' AHRS noise (the same
parameters the cameras' Jacobians use), ``phi_ned_datum`` in the marks' errors (and, on one line, in
``phi_body_ned``). ``datum.ahrs``'s sigma counts the AHRS noise, the declination and the marks, not the
AHRS bias: the bias is part of what it measures.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.attitude import M321, euler321_from_matrix
from ..geometry.geodesy import M_ned_ecef, ecef_to_geodetic
from .datum_fit import MarkFit, MarkInputs, mark_fit
from .pod import PodCamera, block_quadratic, euler_from_axes_jacobian, joint_parameters
from .reasons import Reason, reason
from .windows import mean_attitude_rad

__all__ = ["DatumAttitude", "MarkRow", "DatumResult", "mark_inputs", "fit_with_rejection",
           "solve_datum"]

ROLL_FROM_AHRS_WARNING = ("the marks lie on one line: the rotation about it (roll for marks along the nose-tail "
                          "line) comes from the AHRS, taken as aligned with the airframe about that line "
                          "(roll_from = \"ahrs\"); add a mark off the line to measure it")


@dataclass(frozen=True)
class DatumAttitude:
    """A frame in the body axes: ``M`` = M321(``ypr_deg``) maps datum vectors into it; ``covariance_deg2``
    (3, 3) of (yaw, pitch, roll)."""

    M: np.ndarray
    ypr_deg: tuple[float, float, float]
    covariance_deg2: np.ndarray

    @property
    def sigma_deg(self) -> tuple[float, float, float]:
        return tuple(float(s) for s in np.sqrt(np.diag(self.covariance_deg2)))


@dataclass(frozen=True)
class MarkRow:
    """One mark: used, its rejection ``reason`` (None when used), its residual (mm; None without a survey)."""

    id: str
    used: bool
    reason: Reason | None
    residual_mm: float | None


@dataclass(frozen=True)
class DatumResult:
    """The marks' table, the AHRS and each camera in the body axes (None when fewer than two marks were usable),
    ``roll_from`` ("marks" or "ahrs"), ``warnings``."""

    marks: tuple[MarkRow, ...]
    ahrs: DatumAttitude | None
    cameras: dict
    roll_from: str | None
    warnings: tuple[str, ...] = ()


def mark_inputs(session) -> tuple[MarkInputs, list[MarkRow]]:
    """The marks with a fixed RTK survey, in NED at their mean position (the antenna height removed along the
    local up), each survey's fixed epochs averaged (its covariance: the epochs' mean, as for the cameras: RTK
    errors are time-correlated); and the rows of the marks without one (rejected)."""
    xyz, cov, keep, rows = [], [], [], []
    for m in session.marks:
        survey = session.mark_positions[m.id]
        fixed = survey.epochs["Q"].to_numpy() == 1
        if not fixed.any():
            rows.append(MarkRow(m.id, False, reason("mark_no_fix", n_epochs=len(fixed), file=str(survey.path)), None))
            continue
        xyz.append(survey.epochs[["x_m", "y_m", "z_m"]].to_numpy()[fixed].mean(axis=0))
        cov.append(survey.cov_ecef_m2[fixed].mean(axis=0))
        keep.append(m)
    if not keep:
        return MarkInputs((), np.zeros((0, 3)), np.zeros((0, 3, 3)), np.zeros((0, 3)), np.zeros(0)), rows
    origin = np.mean(xyz, axis=0)
    lat, lon, _ = ecef_to_geodetic(origin)
    R = M_ned_ecef(float(lat), float(lon))
    ned = (np.asarray(xyz) - origin) @ R.T
    ned[:, 2] += [m.antenna_height_m for m in keep]          # the mark is below its antenna: down is positive
    return MarkInputs(tuple(m.id for m in keep), ned, np.einsum("ij,njk,lk->nil", R, np.asarray(cov), R),
                      np.array([m.body_m for m in keep], float), np.array([m.body_sigma_m for m in keep])), rows


def fit_with_rejection(inputs: MarkInputs, M_prior: np.ndarray, limit: float):
    """(fit of the used marks, used mask, {mark index: Reason}, each mark's residual (m, (N, 3)) from the final
    fit): the worst mark beyond ``limit`` normalised residual rejected and the rest refitted, while more than
    two remain (two marks test only their distance)."""
    used = np.ones(len(inputs.ids), bool)
    reasons = {}
    while True:
        sub = inputs.subset(used)
        fit = mark_fit(sub, M_prior)
        z = fit.normalised_residuals(sub)
        worst = int(np.argmax(z))
        if z[worst] <= limit or used.sum() <= 2:
            break
        k = int(np.flatnonzero(used)[worst])
        reasons[k] = float(z[worst])
        used[k] = False
    residual = inputs.ned_m - fit.t_ned_m - inputs.body_m @ fit.M_ned_datum.T
    # each rejected mark: how far from where the used marks put it (the final fit), and its z when rejected
    reasons = {k: reason("mark_residual", value_mm=1000 * float(np.linalg.norm(residual[k])), z=z_k, limit=float(limit))
               for k, z_k in reasons.items()}
    return fit, used, reasons, residual


def _attitude(M: np.ndarray, cov_axes_rad2: np.ndarray) -> DatumAttitude:
    D = euler_from_axes_jacobian(M)
    return DatumAttitude(M, tuple(float(np.degrees(a)) for a in euler321_from_matrix(M)),
                         np.degrees(np.degrees(D @ cov_axes_rad2 @ D.T)))


def _reading_jacobian(blocks: dict, size: int, acquisition_ids, bias: bool = True) -> np.ndarray:
    """(3, size): d(heading, pitch, roll) of the AHRS reading / d(the pod's parameters)."""
    J = np.zeros((3, size))
    if bias and ("ahrs_bias",) in blocks:
        J[:, blocks["ahrs_bias",][0]] += np.eye(3)
    if ("declination",) in blocks:
        J[0, blocks["declination",][0]] += 1.0
    for a in acquisition_ids:
        J[:, blocks["ahrs_noise", a][0]] += np.eye(3) / len(acquisition_ids)
    return J


def _joint(cams: list[PodCamera], inputs: MarkInputs, fit: MarkFit, M_body_ned: np.ndarray, acquisition_ids):
    """{camera id: DatumAttitude}, the AHRS's DatumAttitude: the covariance of the pod and the marks together."""
    blocks, size, Ga = joint_parameters(cams, "J_axes")
    A = np.linalg.inv(euler_from_axes_jacobian(M_body_ned))          # d phi_body_ned / d(heading, pitch, roll)
    C_marks = inputs.covariance()
    M_ned_datum = fit.M_ned_datum

    def cov(G_theta, G_marks):
        return block_quadratic(G_theta, blocks) + G_marks @ C_marks @ G_marks.T

    def datum_of(phi_reading):                     # phi_ned_datum's dependence on the pod's parameters
        return fit.J_prior @ (-M_body_ned.T @ phi_reading)

    phi_r = A @ _reading_jacobian(blocks, size, acquisition_ids)
    out = {}
    for k, cam in enumerate(cams):
        M_cam_ned = cam.M_cam_body @ M_body_ned
        G = Ga[3 * k:3 * k + 3] + cam.M_cam_body @ phi_r + M_cam_ned @ datum_of(phi_r)
        out[cam.camera_id] = _attitude(M_cam_ned @ M_ned_datum, cov(G, M_cam_ned @ fit.J_inputs))
    phi_rn = A @ _reading_jacobian(blocks, size, acquisition_ids, bias=False)
    ahrs = _attitude(M_body_ned @ M_ned_datum, cov(phi_rn + M_body_ned @ datum_of(phi_rn), M_body_ned @ fit.J_inputs))
    return out, ahrs


def solve_datum(session, acq, cams: list[PodCamera], outlier_sigma: float) -> DatumResult:
    """The session's marks -> :class:`DatumResult` (see the module docstring). ``cams``: the pod's cameras
    (their observations, estimates and Jacobians)."""
    inputs, rows = mark_inputs(session)
    if len(inputs.ids) < 2:
        rows += [MarkRow(mid, False, reason("mark_alone"), None) for mid in inputs.ids]
        warn = (f"{len(inputs.ids)} mark with a fixed RTK survey: the body axes need two or more; no camera is given "
                "in them")
        return DatumResult(_ordered(session, rows), None, {}, None, (warn,))
    ids = sorted({a for c in cams for a in c.observations.acquisition_ids})
    M_body_ned = M321(*mean_attitude_rad(acq[acq["id"].isin(ids)]))   # the AHRS's reading over the cameras' windows
    fit, used, reasons, residual = fit_with_rejection(inputs, M_body_ned.T, outlier_sigma)
    sub = inputs.subset(used)
    for i, mid in enumerate(inputs.ids):
        rows.append(MarkRow(mid, bool(used[i]), reasons.get(i), 1000 * float(np.linalg.norm(residual[i]))))
    cameras, ahrs = _joint(cams, sub, fit, M_body_ned, ids)
    line = fit.collinear                                    # the final fit's own: the same marks, the same weights
    warnings = tuple(f"mark {inputs.ids[i]} rejected: {r}" for i, r in sorted(reasons.items()))
    warnings += tuple(f"mark {r.id} rejected: {r.reason}" for r in rows if r.reason is not None
                      and r.reason.code == "mark_no_fix")
    if line:
        warnings += (ROLL_FROM_AHRS_WARNING,)
    return DatumResult(_ordered(session, rows), ahrs, cameras, "ahrs" if line else "marks", warnings)


def _ordered(session, rows) -> tuple[MarkRow, ...]:
    by_id = {r.id: r for r in rows}
    return tuple(by_id[m.id] for m in session.marks)
