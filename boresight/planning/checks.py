"""The planner's analytic 1-sigma checked by simulation: a Monte Carlo of the planned layout at a few values
of a sweep, and the emcee posterior width of one simulated session at a few distances.

**Monte Carlo** (:func:`monte_carlo_sweep`). At each value the layout's observations
(:func:`boresight.planning.layout_observations`, the estimator's weighting included) are re-solved
``n_trials`` times with every error source drawn (:func:`boresight.estimate.error_model.monte_carlo`: the
error model's chain, vectorised, no images), and the sample sd of each angle is compared with the
analytic 1-sigma. The spread of that sd is its standard error from the sample's own fourth moment (delta
method: ``se(s) = sqrt((m4 - s^4 (n - 3) / (n - 1)) / n) / (2 s)``, ``s / sqrt(2 n)`` for a normal
sample), so a heavy tail widens it honestly. The two *part* where ``|sd - analytic| > 3 se``: the
first-order propagation (the analytic curve) then misses a non-linearity the re-solves see.

**Posterior** (:func:`posterior_widths`). At each distance one session of the layout is simulated: every
error drawn once (``draw_errors``), the measurements made noisy (pixels, target and camera positions, AHRS
angles), the estimate solved and weighted as a solve does; its emcee posterior
(:func:`boresight.estimate.posterior.posterior_samples`, common-mode sources as nuisances) gives a 1-sigma
per angle, with a standard error ``sd / sqrt(2 ESS)`` from the chain's effective sample size.
Angles in degrees in the outputs.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..estimate.error_model import draw_errors, lines_of_sight, monte_carlo, perturb, tangent_basis
from ..estimate.predict import analytic_covariance, weighted
from ..estimate.qmethod import q_method, refine_gls
from ..geometry.attitude import ANGLES
from .single import layout_observations, varied

__all__ = ["PART_SD", "check_values", "sd_standard_error", "monte_carlo_sweep", "noisy_session",
           "posterior_widths", "parted"]

#: the Monte Carlo and the analytic curve *part* beyond this many standard errors of the Monte Carlo sd
PART_SD = 3.0


def check_values(values, chosen=None, n: int = 4) -> np.ndarray:
    """``n`` values spread over the range of a sweep's ``values`` (geometric spacing when all are positive)
    with ``chosen`` (the planned value) among them: where the Monte Carlo is run."""
    v = np.asarray(values, float)
    lo, hi = v.min(), v.max()
    grid = np.geomspace(lo, hi, n) if lo > 0 else np.linspace(lo, hi, n)
    if chosen is not None:
        grid[np.argmin(np.abs(np.log(grid / chosen) if lo > 0 else grid - chosen))] = float(chosen)
    return np.unique(grid)


def sd_standard_error(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(sample sd, its standard error) of each column of ``x`` (n, k), delta method with the sample's own
    fourth central moment (module docstring)."""
    x = np.asarray(x, float)
    n = len(x)
    d = x - x.mean(0)
    s2 = (d ** 2).sum(0) / (n - 1)
    m4 = (d ** 4).mean(0)
    var_s2 = np.clip(m4 - s2 ** 2 * (n - 3) / (n - 1), 0.0, None) / n
    s = np.sqrt(s2)
    return s, np.sqrt(var_s2) / (2 * np.where(s > 0, s, 1.0))


def _layout(model: dict, name: str, x, distance_m, points):
    m, d, n = varied(model, name, x, distance_m=distance_m, points=points)
    return layout_observations(**m, distance_m=d, points=n)


def monte_carlo_sweep(model: dict, name: str, values, *, distance_m: float, points: int, n_trials: int = 2000,
                      seed: int = 0) -> dict:
    """Monte Carlo check of a sweep (:func:`boresight.planning.sweep`'s ``name`` and ``model``) at
    ``values``: ``{"name", "values" (V,), "n_trials", "analytic_deg" (V, 3), "mc_sd_deg" (V, 3),
    "mc_sd_se_deg" (V, 3), "z" (V, 3) = (MC sd - analytic) / se, "parted" (V, 3) bool}``, columns yaw,
    pitch, roll; each value has its own seed (``seed + index``)."""
    values = np.atleast_1d(np.asarray(values, float))
    out = {k: np.zeros((len(values), 3)) for k in ("analytic_deg", "mc_sd_deg", "mc_sd_se_deg")}
    for i, x in enumerate(values):
        obs, M, _ = _layout(model, name, x, distance_m, points)
        cov, _ = analytic_covariance(obs, M)
        out["analytic_deg"][i] = np.degrees(np.sqrt(np.diag(cov)))
        sd, se = sd_standard_error(monte_carlo(obs, M, n_trials, seed=seed + i))
        out["mc_sd_deg"][i], out["mc_sd_se_deg"][i] = np.degrees(sd), np.degrees(se)
    z = (out["mc_sd_deg"] - out["analytic_deg"]) / np.where(out["mc_sd_se_deg"] > 0, out["mc_sd_se_deg"], np.inf)
    return {"name": name, "values": values, "n_trials": int(n_trials), **out, "z": z, "parted": np.abs(z) > PART_SD}


def noisy_session(obs, M: np.ndarray, rng: np.random.Generator, weights: str = "error-model"):
    """(observations of one simulated session, its estimate M_hat): every error of ``obs``'s error model
    drawn once and added to the measurements (pixels, target and camera positions, AHRS angles), the
    estimate solved as a session's (q-method, then the estimator's weighting at it and its refinement)."""
    deltas = draw_errors(obs, 1, rng)
    x = perturb(obs, deltas, 1)
    noisy = replace(obs, target_ecef_m=np.array(x.target_ecef_m[0]), camera_ecef_m=np.array(x.camera_ecef_m[0]),
                    ypr_body_ned_rad=np.array(x.ypr_body_ned_rad[0]), weights=None, information=None)
    if x.uv_px is not None:
        noisy = replace(noisy, uv_px=np.array(x.uv_px[0]))
    b, _ = lines_of_sight(obs, x)
    noisy = replace(noisy, b_cam=np.array(b[0]))
    b, r = noisy.b_cam, noisy.r_body()
    M_hat = q_method(b, r)
    noisy = weighted(noisy, M_hat, weights)
    if noisy.information is not None:
        M_hat = refine_gls(q_method(b, r, noisy.weights), b, r, tangent_basis(b), noisy.information)
    return noisy, M_hat


def posterior_widths(model: dict, distances_m, *, points: int, n_steps: int = 1000, n_walkers: int = 32,
                     seed: int = 0) -> dict:
    """emcee posterior 1-sigma of one simulated session of the layout at each distance (module docstring):
    ``{"values" (D,), "n_steps", "analytic_deg" (D, 3), "posterior_sd_deg" (D, 3), "posterior_sd_se_deg"
    (D, 3), "z" (D, 3), "parted" (D, 3)}``, columns yaw, pitch, roll."""
    from ..estimate.posterior import posterior_samples, posterior_summary

    dist = np.atleast_1d(np.asarray(distances_m, float))
    out = {k: np.zeros((len(dist), 3)) for k in ("analytic_deg", "posterior_sd_deg", "posterior_sd_se_deg")}
    for i, d in enumerate(dist):
        obs, M, _ = layout_observations(**model, distance_m=d, points=points)
        cov, _ = analytic_covariance(obs, M)
        out["analytic_deg"][i] = np.degrees(np.sqrt(np.diag(cov)))
        noisy, M_hat = noisy_session(obs, M, np.random.default_rng(seed + i), model.get("weights", "error-model"))
        samples = posterior_samples(noisy, M_hat, n_walkers=n_walkers, n_steps=n_steps, burn=n_steps // 4,
                                    seed=seed + i)
        s = posterior_summary(samples, n_walkers)
        sd = np.array([s["sigma_deg"][a] for a in ANGLES])
        ess = np.array([s["ess"][a] for a in ANGLES]) if s["ess"] else np.full(3, len(samples) / 50.0)
        out["posterior_sd_deg"][i], out["posterior_sd_se_deg"][i] = sd, sd / np.sqrt(2 * ess)
    z = (out["posterior_sd_deg"] - out["analytic_deg"]) / out["posterior_sd_se_deg"]
    return {"values": dist, "n_steps": int(n_steps), **out, "z": z, "parted": np.abs(z) > PART_SD}


def parted(check: dict, *, label: str, unit: str = "", scale: float = 1.0) -> list[str]:
    """Where a check parts from the analytic curve: one phrase per (value, angle), e.g.
    ``"roll at 50 mm: Monte Carlo 0.412 +- 0.006 deg vs analytic 0.380 deg (z = 5.3)"``."""
    key = "mc_sd_deg" if "mc_sd_deg" in check else "posterior_sd_deg"
    out = []
    for i, j in zip(*np.nonzero(check["parted"])):
        out.append(f"{ANGLES[j]} at {label} {check['values'][i] * scale:.3g}{(' ' + unit) if unit else ''}: "
                   f"{check[key][i, j]:.4f} +- {check[key.replace('_deg', '_se_deg')][i, j]:.4f} deg vs analytic "
                   f"{check['analytic_deg'][i, j]:.4f} deg (z = {check['z'][i, j]:+.1f})")
    return out
