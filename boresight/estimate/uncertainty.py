"""Error model of a camera alignment: analytic first-order covariance, Monte Carlo, chi-square test.

Error sources (all zero-mean Gaussian; "common" means one draw shared by every point):

=================  =====================================================  ==========================
source             model                                                  correlation
=================  =====================================================  ==========================
``target_gps``     target position error of window i, ``N(0, C_t,i)``:    independent per window
                   the RTK sd columns = error of the window's *mean*
                   (RTK errors are time-correlated, no 1/sqrt(n)); or
                   ``[errors] target_sigma_m``
``camera_gps``     camera projection-centre survey error ``N(0, C_c)``     common to the camera
``ahrs_bias``      AHRS absolute (static) error of heading, pitch, roll,  common to the session
                   ``[errors] ahrs_bias_sigma_deg``
``ahrs_noise``     in-window AHRS noise of the window mean:               independent per window
                   sample std / sqrt(n samples)
``declination``    declination error (``declination_sigma_deg``, or       common to the session
                   WMM2025's own uncertainty for ``"wmm"``); adds to heading
``pixel``          target-centre error ``N(0, pixel_sigma_px^2 I)``         independent per point
``intrinsics``     calibration error of fx, fy, cx, cy, k1, k2, p1, p2,   common to the camera
                   k3 (``intrinsics_sigma`` written by
                   ``boresight calibrate-intrinsics``; 0 when unknown),
                   entering linearised through d b_cam / d intrinsics
=================  =====================================================  ==========================

The chain ``inputs -> r_body, b_cam -> q-method -> (yaw, pitch, roll)`` is differentiated numerically
(central differences, all perturbations solved in one batched q-method call), so the analytic covariance
follows the whole chain, common-mode terms included — unlike Shuster's Wahba covariance, which only
sees the per-point scatter. The Monte Carlo re-draws every source and re-solves, vectorised over trials.
"""

from __future__ import annotations

import numpy as np
from scipy import stats

from ..geometry.attitude import ANGLES, euler321_from_matrix, wrap_pi
from ..geometry.camera import pixel_to_cam
from .observations import CameraObservations, line_of_sight_body
from .qmethod import q_method, q_method_eigenvalues

SOURCES = ("target_gps", "camera_gps", "ahrs_bias", "ahrs_noise", "declination", "pixel", "intrinsics")
COMMON_SOURCES = ("camera_gps", "ahrs_bias", "declination", "intrinsics")
INTRINSICS = ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3")  # calibrate.SIGMA_NAMES order
_STEP = {"target_gps": 1e-3, "camera_gps": 1e-3, "ahrs_bias": 1e-5, "ahrs_noise": 1e-5,
         "declination": 1e-5, "pixel": 1e-2, "intrinsics": 1e-3}


def _zero(obs: CameraObservations, batch: int) -> dict:
    n = obs.n
    return {"target_gps": np.zeros((batch, n, 3)), "camera_gps": np.zeros((batch, 3)),
            "ahrs_bias": np.zeros((batch, 3)), "ahrs_noise": np.zeros((batch, n, 3)),
            "declination": np.zeros(batch), "pixel": np.zeros((batch, n, 2)),
            "intrinsics": np.zeros((batch, len(INTRINSICS)))}


def intrinsics_sigma(intr) -> np.ndarray:
    """1-sigma of (fx, fy, cx, cy, k1, k2, p1, p2, k3) from the intrinsics file's ``intrinsics_sigma``
    (written by ``boresight calibrate-intrinsics``), zeros when the file does not give it."""
    sigma = intr.extra.get("intrinsics_sigma")
    names = str(intr.extra.get("intrinsics_sigma_names", " ".join(INTRINSICS))).split()
    if sigma is None or names != list(INTRINSICS):
        return np.zeros(len(INTRINSICS))
    sigma = np.asarray(sigma, float).ravel()
    return sigma if sigma.shape == (len(INTRINSICS),) and np.all(np.isfinite(sigma)) else np.zeros(len(INTRINSICS))


def _intrinsics_jacobian(obs: CameraObservations) -> np.ndarray:
    """(N, 3, 9): d b_cam / d (fx, fy, cx, cy, k1, k2, p1, p2, k3) at the measured pixels (central
    differences of the OpenCV undistortion)."""
    from dataclasses import replace

    intr = obs.intrinsics
    cols = []
    for k in range(len(INTRINSICS)):
        h = 1e-3 * (intr.K[0, 0] if k < 4 else 1.0)
        b = []
        for sign in (1.0, -1.0):
            K, dist = intr.K.copy(), np.asarray(intr.dist, float).copy()
            if k < 4:
                K[(0, 1, 0, 1)[k], (0, 1, 2, 2)[k]] += sign * h
            else:
                dist[k - 4] += sign * h
            b.append(pixel_to_cam(obs.uv_px, replace(intr, K=K, dist=dist)))
        cols.append((b[0] - b[1]) / (2 * h))
    return np.stack(cols, -1)


def solve_perturbed(obs: CameraObservations, d: dict) -> np.ndarray:
    """Rotation matrices (B, 3, 3) solved from the observations plus a batch of input errors ``d``
    (arrays shaped like :func:`_zero`; angles in rad, positions in m, pixels in px)."""
    ypr = (obs.ypr_rad + d["ahrs_noise"] + d["ahrs_bias"][:, None, :]
           + np.stack([d["declination"], np.zeros_like(d["declination"]), np.zeros_like(d["declination"])],
                      -1)[:, None, :])
    r = line_of_sight_body(obs.target_ecef_m + d["target_gps"], obs.camera_ecef_m + d["camera_gps"], ypr,
                           obs.lat_rad, obs.lon_rad)
    if np.any(d["pixel"]):
        b = pixel_to_cam(obs.uv_px + d["pixel"], obs.intrinsics)
    else:
        b = np.broadcast_to(obs.b_cam, r.shape)
    if np.any(d["intrinsics"]):
        b = b + np.einsum("nik,bk->bni", _intrinsics_jacobian(obs), d["intrinsics"])
        b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    return q_method(b, r)


def _angles(M: np.ndarray, M_ref: np.ndarray) -> np.ndarray:
    """Euler angle differences (B, 3) in rad of M with respect to M_ref."""
    ref = np.array(euler321_from_matrix(M_ref))
    return wrap_pi(np.stack(euler321_from_matrix(M), -1) - ref)


def source_covariances(obs: CameraObservations, errors) -> dict:
    """Covariance of each source's parameters, flattened in the order of :func:`_zero`'s arrays."""
    n = obs.n
    cov = {}
    blocks = np.zeros((3 * n, 3 * n))
    for i in range(n):
        blocks[3 * i:3 * i + 3, 3 * i:3 * i + 3] = obs.target_cov_ecef_m2[i]
    cov["target_gps"] = blocks
    cov["camera_gps"] = np.asarray(obs.camera_cov_ecef_m2, float)
    cov["ahrs_bias"] = np.diag(np.radians(np.asarray(errors.ahrs_bias_sigma_deg, float)) ** 2)
    cov["ahrs_noise"] = np.diag(obs.ypr_noise_sigma_rad.ravel() ** 2)
    cov["declination"] = np.array([[np.radians(obs.declination_sigma_deg) ** 2]])
    cov["pixel"] = np.eye(2 * n) * float(errors.pixel_sigma_px) ** 2
    cov["intrinsics"] = np.diag(intrinsics_sigma(obs.intrinsics) ** 2)
    return cov


def jacobians(obs: CameraObservations, M_ref: np.ndarray) -> dict:
    """d(yaw, pitch, roll)/d(parameters) per source, each (3, P_source), by central differences."""
    zero = _zero(obs, 1)
    sizes = {k: v[0].size for k, v in zero.items()}
    total = sum(sizes.values())
    d = _zero(obs, 2 * total)
    col = 0
    for k in SOURCES:
        h = _STEP[k]
        flat = d[k].reshape(2 * total, -1)
        for j in range(sizes[k]):
            flat[2 * (col + j), j] = h
            flat[2 * (col + j) + 1, j] = -h
        col += sizes[k]
    f = _angles(solve_perturbed(obs, d), M_ref)
    diff = (f[0::2] - f[1::2]).T  # (3, total)
    out, col = {}, 0
    for k in SOURCES:
        out[k] = diff[:, col:col + sizes[k]] / (2 * _STEP[k])
        col += sizes[k]
    return out


def analytic_covariance(obs: CameraObservations, M_ref: np.ndarray, errors) -> tuple[np.ndarray, dict]:
    """(covariance (3, 3) rad^2 of yaw, pitch, roll; per-source covariance contributions)."""
    J = jacobians(obs, M_ref)
    C = source_covariances(obs, errors)
    parts = {k: J[k] @ C[k] @ J[k].T for k in SOURCES}
    return sum(parts.values()), parts


def draw_errors(obs: CameraObservations, errors, n_trials: int, rng: np.random.Generator) -> dict:
    """A batch of input errors drawn from the error model (the covariances of :func:`source_covariances`;
    the per-point sources are drawn point by point, their covariance being block diagonal)."""
    n = obs.n
    d = _zero(obs, n_trials)
    L_t = np.linalg.cholesky(obs.target_cov_ecef_m2 + 1e-30 * np.eye(3))             # (n, 3, 3)
    d["target_gps"] = np.einsum("nij,tnj->tni", L_t, rng.standard_normal((n_trials, n, 3)))
    d["camera_gps"] = rng.standard_normal((n_trials, 3)) @ np.linalg.cholesky(
        np.asarray(obs.camera_cov_ecef_m2, float) + 1e-30 * np.eye(3)).T
    d["ahrs_bias"] = rng.standard_normal((n_trials, 3)) * np.radians(np.asarray(errors.ahrs_bias_sigma_deg, float))
    d["ahrs_noise"] = rng.standard_normal((n_trials, n, 3)) * obs.ypr_noise_sigma_rad
    d["declination"] = rng.standard_normal(n_trials) * np.radians(obs.declination_sigma_deg)
    d["pixel"] = rng.standard_normal((n_trials, n, 2)) * float(errors.pixel_sigma_px)
    d["intrinsics"] = rng.standard_normal((n_trials, len(INTRINSICS))) * intrinsics_sigma(obs.intrinsics)
    return d


def monte_carlo(obs: CameraObservations, M_ref: np.ndarray, errors, n_trials: int, *, seed: int = 0,
                chunk: int = 20_000, progress: bool = False) -> np.ndarray:
    """Euler-angle errors (n_trials, 3), rad, of the whole procedure re-solved with re-drawn inputs."""
    rng = np.random.default_rng(seed)
    out = np.empty((n_trials, 3))
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=n_trials, desc=f"Monte Carlo {obs.camera_id}", unit="trial", leave=False)
    for start in range(0, n_trials, chunk):
        m = min(chunk, n_trials - start)
        out[start:start + m] = _angles(solve_perturbed(obs, draw_errors(obs, errors, m, rng)), M_ref)
        if bar is not None:
            bar.update(m)
    if bar is not None:
        bar.close()
    return out


# ----------------------------------------------------------------------------------------------
# residuals against the error model


def _tangent_basis(v: np.ndarray) -> np.ndarray:
    """(N, 2, 3): unit vectors of increasing azimuth and elevation at each cam-frame direction."""
    az = np.arctan2(v[:, 1], v[:, 0])
    el = np.arctan2(-v[:, 2], np.hypot(v[:, 0], v[:, 1]))
    e_az = np.stack([-np.sin(az), np.cos(az), np.zeros_like(az)], -1)
    e_el = np.stack([-np.sin(el) * np.cos(az), -np.sin(el) * np.sin(az), -np.cos(el)], -1)
    return np.stack([e_az, e_el], 1)


def point_covariances(obs: CameraObservations, M: np.ndarray, errors) -> np.ndarray:
    """(N, 2, 2) covariance (rad^2) of each point's residual in its azimuth/elevation tangent plane,
    from the per-point sources only (target GPS, AHRS in-window noise, pixel)."""
    n = obs.n
    E = _tangent_basis(obs.b_cam)

    def predicted(target, ypr):
        r = line_of_sight_body(target, obs.camera_ecef_m, ypr, obs.lat_rad, obs.lon_rad)
        return np.einsum("ij,...nj->...ni", M, r)

    def jac(base, step, which):
        """(N, 2, 3): d(tangent-plane prediction)/d(per-point input), central differences."""
        cols = []
        for k in range(3):
            h = np.zeros((2, n, 3))
            h[0, :, k], h[1, :, k] = step, -step
            args = [np.broadcast_to(obs.target_ecef_m, (2, n, 3)), np.broadcast_to(obs.ypr_rad, (2, n, 3))]
            args[which] = base + h
            p = predicted(*args)
            cols.append(np.einsum("nai,ni->na", E, (p[0] - p[1]) / (2 * step)))
        return np.stack(cols, -1)

    J_t = jac(obs.target_ecef_m, 1e-3, 0)
    J_a = jac(obs.ypr_rad, 1e-5, 1)
    cov = np.einsum("nak,nkl,nbl->nab", J_t, obs.target_cov_ecef_m2, J_t)
    cov += np.einsum("nak,nk,nbk->nab", J_a, obs.ypr_noise_sigma_rad ** 2, J_a)
    h = np.zeros((n, 2))
    for k in range(2):  # pixel
        h[:] = 0.0
        h[:, k] = 1e-2
        db = (pixel_to_cam(obs.uv_px + h, obs.intrinsics) - pixel_to_cam(obs.uv_px - h, obs.intrinsics)) / 2e-2
        Jk = np.einsum("nai,ni->na", E, db)
        cov += np.einsum("na,nb->nab", Jk, Jk) * float(errors.pixel_sigma_px) ** 2
    return cov


def residual_vectors(obs: CameraObservations, M: np.ndarray) -> np.ndarray:
    """(N, 2) residual (rad) measured minus predicted, in each point's azimuth/elevation tangent plane."""
    r = line_of_sight_body(obs.target_ecef_m, obs.camera_ecef_m, obs.ypr_rad, obs.lat_rad, obs.lon_rad)
    p = r @ M.T
    return np.einsum("nai,ni->na", _tangent_basis(obs.b_cam), obs.b_cam - p)


def normalised_residuals(obs: CameraObservations, M: np.ndarray, errors) -> np.ndarray:
    """Per point ``sqrt(e^T C^-1 e)``: the residual in units of its expected 1-sigma under the error
    model (per-point sources). About 1.25 on average for a 2-D residual that fits the model."""
    e = residual_vectors(obs, M)
    C = point_covariances(obs, M, errors)
    return np.sqrt(np.einsum("na,nab,nb->n", e, np.linalg.inv(C), e))


def chi_square(obs: CameraObservations, M: np.ndarray, errors) -> dict:
    """Chi-square test of the residuals against the per-point error model (2N - 3 degrees of freedom)."""
    z = normalised_residuals(obs, M, errors)
    chi2 = float(np.sum(z ** 2))
    dof = 2 * obs.n - 3
    return {"chi2": chi2, "dof": dof, "variance_factor": chi2 / dof if dof > 0 else None,
            "p_value": float(stats.chi2.sf(chi2, dof)) if dof > 0 else None}


def observability(obs: CameraObservations) -> dict:
    """Davenport K eigenvalues and the information about each camera axis (sum of 1 - (a.b)^2)."""
    r = line_of_sight_body(obs.target_ecef_m, obs.camera_ecef_m, obs.ypr_rad, obs.lat_rad, obs.lon_rad)
    lam = q_method_eigenvalues(obs.b_cam, r)
    info = np.einsum("ni,nj->ij", obs.b_cam, obs.b_cam)
    F = obs.n * np.eye(3) - info  # Fisher information (per unit weight) about small rotations
    w, v = np.linalg.eigh(F)
    weak = v[:, 0] * np.sign(v[np.argmax(np.abs(v[:, 0])), 0])
    return {"K_eigenvalues": [float(x) for x in lam[::-1]], "eigenvalue_gap": float(lam[-1] - lam[-2]),
            "information_eigenvalues": [float(x) for x in w], "weakest_axis_cam": [float(x) for x in weak],
            "weakest_axis_to_optical_axis_deg": float(np.degrees(np.arccos(min(1.0, abs(weak[0])))))}


def attach_uncertainty(solution, *, mc_trials: int = 0, seed: int = 0, progress: bool = False) -> None:
    """Fill ``CameraSolution.uncertainty`` (and warnings) for every camera of a pipeline Solution."""
    errors = solution.session.errors
    for cam in solution.cameras.values():
        obs, M = cam.observations, cam.M_cam_body
        cov, parts = analytic_covariance(obs, M, errors)
        cov_deg2 = np.degrees(np.degrees(cov))
        sigma = np.sqrt(np.diag(cov_deg2))
        u = {"sigma_deg": dict(zip(ANGLES, sigma.tolist())),
             "covariance_deg2": cov_deg2.tolist(),
             "error_budget_deg": {k: dict(zip(ANGLES, np.degrees(np.sqrt(np.diag(parts[k]))).tolist()))
                                  for k in SOURCES},
             "chi_square": chi_square(obs, M, errors),
             "observability": observability(obs)}
        if mc_trials:
            draws = monte_carlo(obs, M, errors, mc_trials, seed=seed, progress=progress)
            cam.mc_draws_rad = draws
            u["mc_sigma_deg"] = dict(zip(ANGLES, np.degrees(draws.std(axis=0, ddof=1)).tolist()))
            u["mc_trials"] = int(mc_trials)
        cam.uncertainty = u
        s = u["sigma_deg"]
        if s["roll"] > 3 * max(s["yaw"], s["pitch"]):
            cam.warnings.append(
                f"roll about the optical axis is weakly determined (1-sigma {s['roll']:.2f} deg vs yaw "
                f"{s['yaw']:.2f}, pitch {s['pitch']:.2f}): spread the target positions wider in the field of view")
        p = u["chi_square"]["p_value"]
        if p is not None and p < 0.01:
            cam.warnings.append(
                f"residuals are larger than the error model explains (variance factor "
                f"{u['chi_square']['variance_factor']:.2f}, p = {p:.3g}): the declared sigmas are optimistic "
                "or a point is bad")
