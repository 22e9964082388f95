"""The error model of a camera alignment: every error source declared once, and the chain it perturbs.

Each :class:`Source` says what it is (``name`` as in result.json ``error_budget_deg``, a ``label`` for
people), what it is common to (``scope``), how large it is (its parameters' covariance, read from the
:class:`~boresight.estimate.observations.CameraObservations`), how it perturbs the measurement chain and
its finite-difference step. The analytic covariance, the Monte Carlo, the residual test, the emcee
posterior's nuisances and the planner all iterate over :data:`SOURCES`; adding a source is one entry
here (and the field of the observations that gives its size).

==============  ==========================================================  ============================
source          model                                                       scope (one draw per ...)
==============  ==========================================================  ============================
``target_gps``  target position error of window i, ``N(0, C_t,i)``: the     acquisition
                RTK sd columns = error of the window's *mean* (time-
                correlated RTK errors, no 1/sqrt(n)), or ``target_sigma_m``
``camera_gps``  camera projection-centre survey error ``N(0, C_c)``          camera
``ahrs_bias``   AHRS constant error of heading, pitch, roll                  session
``ahrs_noise``  in-window AHRS noise of the window mean (std / sqrt(n))      acquisition
``declination`` declination error (stated sigma, or WMM's own); adds to      session
                the heading
``pixel``       target-centre error ``N(0, pixel_sigma_px^2 I)``             image
``intrinsics``  calibration error of fx, fy, cx, cy, k1, k2, p1, p2, k3,     camera
                linearised through d b_cam / d intrinsics
``antenna_      error of the body-frame offset from the surveyed antenna to    camera
offset``        the projection centre ([[cameras]] antenna_offset_sigma_m)
``phase_        error of the target antenna's phase-centre height above its    session
centre``        visual centre ([target] phase_centre_offset_sigma_m)
==============  ==========================================================  ============================

The chain ``inputs -> (b_cam, r_body) -> q-method -> M_cam_body -> (yaw, pitch, roll)`` is differentiated
numerically in :mod:`boresight.estimate.predict` (central differences, all perturbations solved in one
batched q-method call, :func:`solve_pose_perturbed`), so the analytic covariance follows the whole chain,
common-mode terms included -- unlike Shuster's Wahba covariance, which only sees the per-point scatter.
The Monte Carlo re-draws every source and re-solves, vectorised over trials. Angles in radians, positions in
metres, pixels in px.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from scipy.special import gammaincc

from ..geometry.attitude import euler321_from_matrix, wrap_pi
from ..geometry.camera import pixel_to_cam
from ..geometry.geodesy import M_ned_ecef
from ..progress import progress_bar
from .observations import CameraObservations, line_of_sight_body
from .qmethod import q_method, refine_gls

__all__ = ["Size", "Source", "SOURCES", "source_names", "COMMON_SCOPES", "INTRINSICS", "ChainInputs", "source",
           "common_sources", "per_point_sources", "body_rotations", "intrinsics_sigma", "zero_deltas", "perturb",
           "lines_of_sight", "solve_pose_perturbed", "solve_perturbed", "angle_errors", "source_covariances",
           "draw_errors", "monte_carlo", "tangent_basis", "point_covariances", "residual_vectors",
           "normalised_residuals", "chi_square"]

INTRINSICS = ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3")  # image.calibrate.SIGMA_NAMES order
#: scopes whose draw is shared by every point of a camera (or of the session): they do not average out
COMMON_SCOPES = ("camera", "session")


@dataclass(frozen=True)
class ChainInputs:
    """The measured inputs of a batch of B re-solves, each possibly perturbed.

    ``target_ecef_m`` (B, N, 3), ``camera_ecef_m`` (B, 3), ``ypr_body_ned_rad`` (B, N, 3); ``uv_px``
    (B, N, 2) or ``None`` (pixels unperturbed: the measured ``b_cam`` is used); ``d_intrinsics`` (B, 9) or
    ``None``."""

    target_ecef_m: np.ndarray
    camera_ecef_m: np.ndarray
    ypr_body_ned_rad: np.ndarray
    uv_px: np.ndarray | None = None
    d_intrinsics: np.ndarray | None = None


@dataclass(frozen=True)
class Size:
    """A source's size as a person reads it and changes it: ``words`` and ``unit`` (e.g. "camera survey
    1-sigma (rms per axis)", "mm"), ``show`` (the shown number = ``show`` x the size), ``of(obs)`` the
    observations' size as one number, and where it lives: the observations' ``field`` holding a 1-sigma
    (``power`` 1) or a covariance (``power`` 2)."""

    words: str
    unit: str
    show: float
    of: Callable[[CameraObservations], float]
    field: str
    power: int = 1


@dataclass(frozen=True)
class Source:
    """One error source. ``shape(obs)``: the shape of one draw of its parameters; ``covariance(obs)``: the
    (P, P) covariance of the flattened parameters; ``draw(obs, n, rng)``: n draws (n, *shape);
    ``perturb(obs, x, d)``: the chain inputs ``x`` with a batch of deltas ``d`` (B, *shape) added.
    Per-point sources (scope acquisition or image) also give ``point_covariance(obs)``: the (N, p, p)
    covariance of each point's own p parameters, as ``kind`` "full" (N, p, p), "diagonal" (N, p) sigmas or
    "isotropic" (a scalar sigma). ``rotates_body``: it rotates the body frame alike for every camera (cancels in
    relative rotations); ``colour``: its colour in the figures; ``size``: its :class:`Size`."""

    name: str
    label: str
    scope: str
    step: float
    shape: Callable[[CameraObservations], tuple]
    covariance: Callable[[CameraObservations], np.ndarray]
    draw: Callable[[CameraObservations, int, np.random.Generator], np.ndarray]
    perturb: Callable[[CameraObservations, ChainInputs, np.ndarray], ChainInputs]
    point_covariance: Callable[[CameraObservations], tuple[str, np.ndarray]] | None = None
    rotates_body: bool = False
    colour: str = "tab:olive"
    size: Size | None = None

    @property
    def common(self) -> bool:
        return self.scope in COMMON_SCOPES

    def scaled(self, obs: CameraObservations, k: float) -> CameraObservations:
        """``obs`` with this source's 1-sigma multiplied by ``k`` (its covariance by ``k^2``)."""
        value = getattr(obs, self.size.field)
        if isinstance(value, tuple):
            value = np.asarray(value, float)
        for _ in range(self.size.power):
            value = value * k
        return replace(obs, **{self.size.field: tuple(value) if isinstance(getattr(obs, self.size.field), tuple)
                               else value})


def intrinsics_sigma(intr) -> np.ndarray:
    """1-sigma of (fx, fy, cx, cy, k1, k2, p1, p2, k3) from the intrinsics file's ``intrinsics_sigma``
    (written by ``boresight calibrate-intrinsics``), zeros when the file does not give it."""
    sigma = intr.extra.get("intrinsics_sigma")
    names = str(intr.extra.get("intrinsics_sigma_names", " ".join(INTRINSICS))).split()
    if sigma is None or names != list(INTRINSICS):
        return np.zeros(len(INTRINSICS))
    sigma = np.asarray(sigma, float).ravel()
    return sigma if sigma.shape == (len(INTRINSICS),) and np.all(np.isfinite(sigma)) else np.zeros(len(INTRINSICS))


def _block_diagonal(blocks: np.ndarray) -> np.ndarray:
    n, p = blocks.shape[0], blocks.shape[1]
    out = np.zeros((n * p, n * p))
    for i in range(n):
        out[p * i:p * i + p, p * i:p * i + p] = blocks[i]
    return out


def _add_ypr(x: ChainInputs, d: np.ndarray) -> ChainInputs:
    return replace(x, ypr_body_ned_rad=x.ypr_body_ned_rad + d)


def _perturb_declination(obs, x, d):
    z = np.zeros_like(d)
    return _add_ypr(x, np.stack([d, z, z], -1)[:, None, :])


def _perturb_pixel(obs, x, d):
    if not np.any(d):                  # unperturbed: keep the measured unit vectors
        return x
    return replace(x, uv_px=obs.uv_px + d)


def _perturb_intrinsics(obs, x, d):
    if not np.any(d):
        return x
    return replace(x, d_intrinsics=d)


SOURCES: tuple[Source, ...] = (
    Source("target_gps", "target GPS", "acquisition", 1e-3,
           shape=lambda o: (o.n, 3),
           covariance=lambda o: _block_diagonal(o.target_cov_ecef_m2),
           draw=lambda o, t, rng: np.einsum("nij,tnj->tni",
                                            np.linalg.cholesky(o.target_cov_ecef_m2 + 1e-30 * np.eye(3)),
                                            rng.standard_normal((t, o.n, 3))),
           perturb=lambda o, x, d: replace(x, target_ecef_m=x.target_ecef_m + d),
           point_covariance=lambda o: ("full", o.target_cov_ecef_m2),
           colour="tab:blue",
           size=Size("target RTK 1-sigma (rms per axis)", "mm", 1e3,
                     lambda o: float(np.sqrt(np.mean(np.trace(o.target_cov_ecef_m2, axis1=1, axis2=2)) / 3)),
                     "target_cov_ecef_m2", 2)),
    Source("camera_gps", "camera survey", "camera", 1e-3,
           shape=lambda o: (3,),
           covariance=lambda o: np.asarray(o.camera_cov_ecef_m2, float),
           draw=lambda o, t, rng: rng.standard_normal((t, 3)) @ np.linalg.cholesky(
               np.asarray(o.camera_cov_ecef_m2, float) + 1e-30 * np.eye(3)).T,
           perturb=lambda o, x, d: replace(x, camera_ecef_m=x.camera_ecef_m + d),
           colour="tab:green",
           size=Size("camera survey 1-sigma (rms per axis)", "mm", 1e3,
                     lambda o: float(np.sqrt(np.trace(o.camera_cov_ecef_m2) / 3)), "camera_cov_ecef_m2", 2)),
    Source("ahrs_bias", "AHRS bias", "session", 1e-5,
           shape=lambda o: (3,),
           covariance=lambda o: np.diag(np.radians(np.asarray(o.ahrs_bias_sigma_deg, float)) ** 2),
           draw=lambda o, t, rng: rng.standard_normal((t, 3)) * np.radians(np.asarray(o.ahrs_bias_sigma_deg, float)),
           perturb=lambda o, x, d: _add_ypr(x, d[:, None, :]),
           rotates_body=True, colour="tab:red",
           size=Size("AHRS bias 1-sigma (largest of heading, pitch, roll)", "deg", 1.0,
                     lambda o: float(max(o.ahrs_bias_sigma_deg)), "ahrs_bias_sigma_deg")),
    Source("ahrs_noise", "AHRS in-window noise", "acquisition", 1e-5,
           shape=lambda o: (o.n, 3),
           covariance=lambda o: np.diag(o.ypr_noise_sigma_rad.ravel() ** 2),
           draw=lambda o, t, rng: rng.standard_normal((t, o.n, 3)) * o.ypr_noise_sigma_rad,
           perturb=lambda o, x, d: _add_ypr(x, d),
           point_covariance=lambda o: ("diagonal", o.ypr_noise_sigma_rad),
           colour="tab:brown",
           size=Size("AHRS window-mean noise (rms)", "deg", 1.0,
                     lambda o: float(np.degrees(np.sqrt(np.mean(o.ypr_noise_sigma_rad ** 2)))), "ypr_noise_sigma_rad")),
    Source("declination", "declination", "session", 1e-5,
           shape=lambda o: (),
           covariance=lambda o: np.array([[np.radians(o.declination_sigma_deg) ** 2]]),
           draw=lambda o, t, rng: rng.standard_normal(t) * np.radians(o.declination_sigma_deg),
           perturb=_perturb_declination,
           rotates_body=True, colour="tab:purple",
           size=Size("declination 1-sigma", "deg", 1.0, lambda o: float(o.declination_sigma_deg),
                     "declination_sigma_deg")),
    Source("pixel", "pixel extraction", "image", 1e-2,
           shape=lambda o: (o.n, 2),
           covariance=lambda o: np.eye(2 * o.n) * float(o.pixel_sigma_px) ** 2,
           draw=lambda o, t, rng: rng.standard_normal((t, o.n, 2)) * float(o.pixel_sigma_px),
           perturb=_perturb_pixel,
           point_covariance=lambda o: ("isotropic", float(o.pixel_sigma_px)),
           colour="tab:orange",
           size=Size("pixel extraction 1-sigma", "px", 1.0, lambda o: float(o.pixel_sigma_px), "pixel_sigma_px")),
    Source("intrinsics", "intrinsics", "camera", 1e-3,
           shape=lambda o: (len(INTRINSICS),),
           covariance=lambda o: np.diag(np.asarray(o.intrinsics_sigma, float) ** 2),
           draw=lambda o, t, rng: rng.standard_normal((t, len(INTRINSICS))) * np.asarray(o.intrinsics_sigma, float),
           perturb=_perturb_intrinsics,
           colour="tab:gray",
           size=Size("intrinsic calibration 1-sigma (fx)", "px", 1.0, lambda o: float(o.intrinsics_sigma[0]),
                     "intrinsics_sigma")),
    Source("antenna_offset", "camera antenna offset", "camera", 1e-3,
           shape=lambda o: (3,),
           covariance=lambda o: np.diag(np.asarray(o.antenna_offset_sigma_m, float) ** 2),
           draw=lambda o, t, rng: rng.standard_normal((t, 3)) * np.asarray(o.antenna_offset_sigma_m, float),
           perturb=lambda o, x, d: replace(x, camera_ecef_m=x.camera_ecef_m + d @ np.asarray(o.M_ecef_body).T),
           colour="tab:cyan",
           size=Size("camera antenna offset 1-sigma (largest axis)", "mm", 1e3,
                     lambda o: float(max(o.antenna_offset_sigma_m)), "antenna_offset_sigma_m")),
    Source("phase_centre", "target phase centre", "session", 1e-3,
           shape=lambda o: (1,),
           covariance=lambda o: np.array([[float(o.phase_centre_sigma_m) ** 2]]),
           draw=lambda o, t, rng: rng.standard_normal((t, 1)) * float(o.phase_centre_sigma_m),
           perturb=lambda o, x, d: replace(x, target_ecef_m=x.target_ecef_m
                                           + d[:, None, :1] * M_ned_ecef(o.lat_rad, o.lon_rad)[2]),
           colour="tab:pink",
           size=Size("target phase-centre 1-sigma", "mm", 1e3, lambda o: float(o.phase_centre_sigma_m),
                     "phase_centre_sigma_m")),
)


def source_names() -> tuple[str, ...]:
    """The names of :data:`SOURCES`, in order (the keys of result.json ``error_budget_deg``)."""
    return tuple(s.name for s in SOURCES)


def source(name: str) -> Source:
    """The source called ``name``."""
    for s in SOURCES:
        if s.name == name:
            return s
    raise KeyError(f"unknown error source {name!r} (known: {', '.join(source_names())})")


def body_rotations() -> tuple[Source, ...]:
    """The sources that rotate the body frame alike for every camera (``rotates_body``)."""
    return tuple(s for s in SOURCES if s.rotates_body)


def common_sources() -> tuple[Source, ...]:
    return tuple(s for s in SOURCES if s.common)


def per_point_sources() -> tuple[Source, ...]:
    return tuple(s for s in SOURCES if not s.common)


# ------------------------------------------------------------------------------------------- the chain

def zero_deltas(obs: CameraObservations, batch: int) -> dict:
    """{source name: zeros (batch, *shape)}."""
    return {s.name: np.zeros((batch,) + s.shape(obs)) for s in SOURCES}


def perturb(obs: CameraObservations, deltas: dict, batch: int) -> ChainInputs:
    """The chain inputs of ``batch`` re-solves with each source's deltas (batch, *shape) added; sources
    missing from ``deltas`` are unperturbed."""
    x = ChainInputs(np.broadcast_to(obs.target_ecef_m, (batch, obs.n, 3)),
                    np.broadcast_to(obs.camera_ecef_m, (batch, 3)),
                    np.broadcast_to(obs.ypr_body_ned_rad, (batch, obs.n, 3)))
    for s in SOURCES:
        if s.name in deltas:
            x = s.perturb(obs, x, deltas[s.name])
    return x


def lines_of_sight(obs: CameraObservations, x: ChainInputs) -> tuple[np.ndarray, np.ndarray]:
    """(b_cam, r_body), each (B, N, 3), of the chain inputs ``x``."""
    r = line_of_sight_body(x.target_ecef_m, x.camera_ecef_m, x.ypr_body_ned_rad, obs.lat_rad, obs.lon_rad)
    b = np.broadcast_to(obs.b_cam, r.shape)
    if x.uv_px is not None:               # undistort only the re-solves whose pixels moved
        moved = np.any(x.uv_px != obs.uv_px, axis=(-2, -1))
        b = b.copy()
        b[moved] = pixel_to_cam(x.uv_px[moved], obs.intrinsics)
    if x.d_intrinsics is not None:
        b = b + np.einsum("nik,bk->bni", obs.b_cam_jacobian_intrinsics, x.d_intrinsics)
        b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    return b, r


def solve_pose_perturbed(obs: CameraObservations, deltas: dict) -> tuple[np.ndarray, np.ndarray | None]:
    """(rotation matrices (B, 3, 3), camera positions (B, 3) or None) re-solved with the same estimator (same
    weights; generalised least squares when ``obs.information``; the 6-DoF pose when
    ``obs.estimate_position``) from the observations plus a batch of input errors ``deltas``
    ({source: (B, *shape)})."""
    batch = len(next(iter(deltas.values())))
    x = perturb(obs, deltas, batch)
    b, r = lines_of_sight(obs, x)
    M = q_method(b, r, obs.weights)
    if obs.information is not None:
        M = refine_gls(M, b, r, tangent_basis(obs.b_cam), obs.information)
    if not obs.estimate_position:
        return M, None
    from .six_dof import refine_pose
    return refine_pose(M, x.camera_ecef_m, b, x.target_ecef_m, x.ypr_body_ned_rad, obs.lat_rad, obs.lon_rad,
                       tangent_basis(obs.b_cam), obs.information, np.linalg.inv(obs.camera_cov_ecef_m2))


def solve_perturbed(obs: CameraObservations, deltas: dict) -> np.ndarray:
    """Rotation matrices (B, 3, 3) re-solved (:func:`solve_pose_perturbed`)."""
    return solve_pose_perturbed(obs, deltas)[0]


def angle_errors(M: np.ndarray, M_ref: np.ndarray) -> np.ndarray:
    """Euler angle differences (B, 3) in rad of M with respect to M_ref."""
    ref = np.array(euler321_from_matrix(M_ref))
    return wrap_pi(np.stack(euler321_from_matrix(M), -1) - ref)


# ------------------------------------------------------------------------------ the sources' covariances

def source_covariances(obs: CameraObservations) -> dict:
    """{source: (P, P) covariance of its flattened parameters}."""
    return {s.name: s.covariance(obs) for s in SOURCES}


# -------------------------------------------------------------------------------------- Monte Carlo

def draw_errors(obs: CameraObservations, n_trials: int, rng: np.random.Generator) -> dict:
    """A batch of input errors {source: (n_trials, *shape)} drawn from the error model, source by source in
    the order of :data:`SOURCES` (the per-point sources point by point: their covariance is block
    diagonal)."""
    return {s.name: s.draw(obs, n_trials, rng) for s in SOURCES}


def monte_carlo(obs: CameraObservations, M_ref: np.ndarray, n_trials: int, *, seed: int = 0,
                chunk: int = 20_000, progress: bool = False) -> np.ndarray:
    """Euler-angle errors (n_trials, 3), rad, of the whole procedure re-solved with re-drawn inputs."""
    rng = np.random.default_rng(seed)
    out = np.full((n_trials, 3), np.nan)           # a trial not solved stays NaN, never uninitialised memory
    with progress_bar(progress, total=n_trials, desc=f"Monte Carlo {obs.camera_id}", unit="trial") as bar:
        for start in range(0, n_trials, chunk):
            m = min(chunk, n_trials - start)
            out[start:start + m] = angle_errors(solve_perturbed(obs, draw_errors(obs, m, rng)), M_ref)
            bar.update(m)
    return out


# ------------------------------------------------------------------- residuals against the error model

def tangent_basis(v: np.ndarray) -> np.ndarray:
    """(N, 2, 3): unit vectors of increasing azimuth and elevation at each cam-frame direction."""
    az = np.arctan2(v[:, 1], v[:, 0])
    el = np.arctan2(-v[:, 2], np.hypot(v[:, 0], v[:, 1]))
    e_az = np.stack([-np.sin(az), np.cos(az), np.zeros_like(az)], -1)
    e_el = np.stack([-np.sin(el) * np.cos(az), -np.sin(el) * np.sin(az), -np.cos(el)], -1)
    return np.stack([e_az, e_el], 1)


def _point_jacobian(obs: CameraObservations, M: np.ndarray, s: Source, E: np.ndarray) -> np.ndarray:
    """(N, 2, p): d(tangent-plane residual of each point)/d(that point's own p parameters of ``s``)."""
    n = obs.n
    p = s.shape(obs)[1]
    cols = []
    for k in range(p):
        h = np.zeros((2, n, p))
        h[0, :, k], h[1, :, k] = s.step, -s.step
        b, r = lines_of_sight(obs, perturb(obs, {s.name: h}, 2))
        pred = np.einsum("ij,...nj->...ni", M, r)
        d = (b[0] - b[1]) - (pred[0] - pred[1])
        cols.append(np.einsum("nai,ni->na", E, d / (2 * s.step)))
    return np.stack(cols, -1)


def point_covariances(obs: CameraObservations, M: np.ndarray) -> np.ndarray:
    """(N, 2, 2) covariance (rad^2) of each point's residual in its azimuth/elevation tangent plane, from
    the per-point sources (scope acquisition or image: target GPS, AHRS in-window noise, pixel)."""
    E = tangent_basis(obs.b_cam)
    cov = np.zeros((obs.n, 2, 2))
    for s in per_point_sources():
        kind, c = s.point_covariance(obs)
        J = _point_jacobian(obs, M, s, E)
        if kind == "full":
            cov += np.einsum("nak,nkl,nbl->nab", J, c, J)
        elif kind == "diagonal":
            cov += np.einsum("nak,nk,nbk->nab", J, c ** 2, J)
        else:
            for k in range(J.shape[-1]):
                cov += np.einsum("na,nb->nab", J[..., k], J[..., k]) * c ** 2
    return cov


def residual_vectors(obs: CameraObservations, M: np.ndarray) -> np.ndarray:
    """(N, 2) residual (rad) measured minus predicted, in each point's azimuth/elevation tangent plane."""
    p = obs.r_body() @ M.T
    return np.einsum("nai,ni->na", tangent_basis(obs.b_cam), obs.b_cam - p)


def normalised_residuals(obs: CameraObservations, M: np.ndarray) -> np.ndarray:
    """Per point ``sqrt(e^T C^-1 e)``: the residual in units of its expected 1-sigma under the error
    model (per-point sources). About 1.25 on average for a 2-D residual that fits the model."""
    e = residual_vectors(obs, M)
    C = point_covariances(obs, M)
    return np.sqrt(np.einsum("na,nab,nb->n", e, np.linalg.inv(C), e))


def chi_square(obs: CameraObservations, M: np.ndarray) -> dict:
    """Chi-square test of the residuals against the per-point error model (2N - 3 degrees of freedom)."""
    z = normalised_residuals(obs, M)
    chi2 = float(np.sum(z ** 2))
    dof = 2 * obs.n - 3
    return {"chi2": chi2, "dof": dof, "variance_factor": chi2 / dof if dof > 0 else None,
            "p_value": float(gammaincc(dof / 2, chi2 / 2)) if dof > 0 else None}  # chi2 survival
