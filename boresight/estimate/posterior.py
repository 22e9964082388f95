"""Bayesian posterior of one camera's mounting angles, sampled with emcee (an ensemble of walkers).

Model (all angles in rad, positions in m, frames as in docs/architecture.md), built from the one error
model (:mod:`boresight.estimate.error_model`):

* parameters ``theta = (phi, z)``:

  - ``phi`` (3,): a small rotation vector of the mounting in the ``cam`` frame,
    ``M_cam_body(phi) = exp([phi x]) @ M_hat`` -- flat (improper) prior; the data determine it;
  - ``z`` (K,): the common-mode sources (scope camera or session: camera survey, AHRS bias, declination,
    intrinsics) in *whitened* units, standard normal prior, mapped to each source's parameters by
    ``S_s z_s`` with ``S_s S_s^T`` = the source's covariance (its non-zero eigen-directions only, so a
    source with zero variance is not sampled).

* likelihood: for every point i the residual (measured ``b_cam_i`` minus predicted
  ``M_cam_body(phi) @ r_body_i``, both through the error model's chain with the nuisances applied) in the
  point's azimuth/elevation tangent plane is ``N(0, C_i)``, ``C_i`` =
  :func:`~boresight.estimate.error_model.point_covariances` (the per-point sources; evaluated once at
  ``M_hat``). Points are independent.

The model is nearly linear around ``M_hat``, so the posterior of ``phi`` is close to Gaussian; its
covariance is that of the weighted least-squares estimate with the nuisances marginalised -- the same
as :func:`~boresight.estimate.error_model.analytic_covariance` when the per-point errors are about equal
and isotropic (the q-method weights every point alike). With unequal or anisotropic per-point errors (e.g.
RTK sd larger in height, targets at different ranges) the posterior is that of the *weighted* estimate: its
sigma can be smaller than the equal-weight q-method's analytic sigma and its mean can sit a fraction of a
sigma away from ``M_hat``. Walkers start from the Gauss-Newton (Laplace) approximation, and most steps
propose a fresh draw of it (slightly widened) to every walker, accepted by the Metropolis-Hastings ratio: the
chain's law is the exact posterior, and near a Gaussian target its autocorrelation time is under 2 steps
(emcee's default stretch move: about 60 steps here), so 50 autocorrelation times take a couple of hundred steps.
The samples returned are the Euler 3-2-1 angle deviations (yaw, pitch, roll) of ``M_cam_body(phi)``
from ``M_hat``'s angles, flattened step-major (sample k = step k // n_walkers, walker k % n_walkers).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from ..geometry.attitude import ANGLES, euler321_from_matrix, wrap_pi
from .error_model import common_sources, lines_of_sight, perturb, point_covariances, tangent_basis
from .observations import CameraObservations

__all__ = ["posterior_samples", "sample_until", "posterior_summary", "posterior_result"]


class _Model:
    """Vectorised log-posterior of ``theta`` (W, 3 + K) for one camera."""

    def __init__(self, obs: CameraObservations, M_hat: np.ndarray):
        self.obs, self.M_hat = obs, np.asarray(M_hat, float)
        C = point_covariances(obs, self.M_hat)                               # (N, 2, 2) rad^2
        try:
            L = np.linalg.cholesky(C)
        except np.linalg.LinAlgError:
            raise ValueError("per-point covariance is singular: the error model needs some per-point "
                             "noise (target GPS, AHRS in-window noise or pixel)") from None
        self.whiten = np.linalg.inv(L)                                        # w_i = L_i^-1 e_i
        self.E = tangent_basis(obs.b_cam)                                     # (N, 2, 3)
        self.nuisances = []                                                   # (source, S (P, k)) per source
        for s in common_sources():
            vals, vecs = np.linalg.eigh(np.atleast_2d(s.covariance(obs)))
            keep = (vals > 0) & (vals > 1e-12 * max(vals.max(), 0.0))
            if keep.any():
                self.nuisances.append((s, vecs[:, keep] * np.sqrt(vals[keep])))
        self.ndim = 3 + sum(S.shape[1] for _, S in self.nuisances)

    def deltas(self, z: np.ndarray) -> dict:
        """{source: (W, *shape)} of the whitened nuisances ``z`` (W, K)."""
        out, col = {}, 0
        for s, S in self.nuisances:
            k = S.shape[1]
            out[s.name] = (z[:, col:col + k] @ S.T).reshape((len(z),) + s.shape(self.obs))
            col += k
        return out

    def mounting(self, phi):
        """(..., 3, 3) ``exp([phi x]) @ M_hat`` for rotation vectors ``phi`` (..., 3)."""
        phi = np.asarray(phi, float)
        R = Rotation.from_rotvec(phi.reshape(-1, 3)).as_matrix().reshape(phi.shape[:-1] + (3, 3))
        return R @ self.M_hat

    def residuals(self, theta):
        """(W, 2N + K): whitened residuals and the whitened nuisances; log-posterior = -|.|^2 / 2."""
        theta = np.atleast_2d(theta)
        z = theta[:, 3:]
        b, r = lines_of_sight(self.obs, perturb(self.obs, self.deltas(z), len(theta)))
        p = np.einsum("wij,wnj->wni", self.mounting(theta[:, :3]), r)
        e = np.einsum("nai,wni->wna", self.E, b - p)
        w = np.einsum("nab,wnb->wna", self.whiten, e)
        return np.concatenate([w.reshape(len(theta), -1), z], axis=1)

    def log_prob(self, theta):
        return -0.5 * np.sum(self.residuals(theta) ** 2, axis=1)

    def laplace(self, iterations=2):
        """Gauss-Newton mode and covariance of ``theta`` (numerical Jacobian, all columns in one call)."""
        theta = np.zeros(self.ndim)
        h = np.r_[np.full(3, 1e-6), np.full(self.ndim - 3, 1e-3)]
        for _ in range(iterations):
            steps = np.concatenate([np.diag(h), -np.diag(h)]) + theta
            f = self.residuals(np.vstack([theta, steps]))
            J = ((f[1:1 + self.ndim] - f[1 + self.ndim:]) / (2 * h[:, None])).T   # (2N + K, ndim)
            H = J.T @ J
            theta = theta - np.linalg.solve(H, J.T @ f[0])
        return theta, np.linalg.inv(H)

    def angles(self, phi):
        """(n, 3) yaw, pitch, roll deviations (rad) of ``M_cam_body(phi)`` from ``M_hat``'s angles."""
        ref = np.array(euler321_from_matrix(self.M_hat))
        return wrap_pi(np.stack(euler321_from_matrix(self.mounting(phi)), -1) - ref)


LAPLACE_SCALE = 1.10   # the independence proposal's widening of the Laplace covariance (heavier than the target)
LAPLACE_SHARE = 0.9    # its share of the steps; the rest are emcee's differential-evolution move (DEMove)


class _LaplaceProposal:
    """Independence proposal ``N(mode, LAPLACE_SCALE^2 cov)`` for emcee's ``MHMove``: every walker proposes a
    fresh draw of the Laplace approximation, accepted with the Metropolis-Hastings ratio (the proposal's density
    ratio as ``factors``), so the chain's stationary law is the exact posterior whatever the approximation's
    error; near a Gaussian target most draws are accepted and successive samples are almost independent."""

    def __init__(self, mode, cov):
        self.mode = np.asarray(mode, float)
        self.L = LAPLACE_SCALE * np.linalg.cholesky(cov)
        self.L_inv = np.linalg.inv(self.L)

    def __call__(self, x, random):
        z_new = random.standard_normal(x.shape)
        z_old = (x - self.mode) @ self.L_inv.T
        # ln q(x) - ln q(x'): q the proposal's density, independent of where the walker stands
        factors = 0.5 * (np.sum(z_new ** 2, axis=1) - np.sum(z_old ** 2, axis=1))
        return self.mode + z_new @ self.L.T, factors


def _sampler(obs: CameraObservations, M_hat, n_walkers: int, seed: int):
    """(model, emcee sampler, walkers' start from the Laplace approximation). The moves suit the near-Gaussian
    target: :class:`_LaplaceProposal` (``LAPLACE_SHARE`` of the steps, one log-probability call over every walker
    per step) and emcee's ``DEMove`` (the rest: affine-invariant local moves that do not rely on the
    approximation). The log-probability is vectorised over the walkers (``vectorize=True``)."""
    import emcee

    model = _Model(obs, M_hat)
    if n_walkers < 2 * model.ndim:
        raise ValueError(f"n_walkers must be >= {2 * model.ndim} (2 x the {model.ndim} parameters)")
    mode, cov = model.laplace()
    rng = np.random.default_rng(seed)
    p0 = mode + rng.standard_normal((n_walkers, model.ndim)) @ np.linalg.cholesky(cov).T
    moves = [(emcee.moves.MHMove(_LaplaceProposal(mode, cov)), LAPLACE_SHARE),
             (emcee.moves.DEMove(), 1.0 - LAPLACE_SHARE)]
    sampler = emcee.EnsembleSampler(n_walkers, model.ndim, model.log_prob, vectorize=True, moves=moves)
    sampler.random_state = np.random.RandomState(seed).get_state()
    return model, sampler, p0


def posterior_samples(obs: CameraObservations, M_hat, *, n_walkers: int = 32, n_steps: int = 2000,
                      burn: int = 500, seed: int = 0, progress: bool = False) -> np.ndarray:
    """Posterior samples (n_walkers * (n_steps - burn), 3) of the (yaw, pitch, roll) deviations, rad, of
    one camera's mounting from ``M_hat``'s Euler 3-2-1 angles (see the module docstring for the model).

    Sampled with ``emcee.EnsembleSampler(vectorize=True)`` and the moves of :func:`_sampler`, walkers started
    from the Laplace approximation, the first ``burn`` steps discarded."""
    if not 0 <= burn < n_steps:
        raise ValueError("need 0 <= burn < n_steps")
    model, sampler, p0 = _sampler(obs, M_hat, n_walkers, seed)
    sampler.run_mcmc(p0, n_steps, progress=progress)
    chain = sampler.get_chain(discard=burn, flat=True)                        # step-major
    return model.angles(chain[:, :3])


def sample_until(obs: CameraObservations, M_hat, *, max_steps: int = 20000, n_walkers: int = 32, seed: int = 0,
                 chunk: int = 200, n_tau: float = 50.0, progress=None) -> tuple[np.ndarray, int, bool]:
    """Run the sampler in chunks of ``chunk`` steps until the chain, its first quarter discarded, is ``n_tau``
    integrated autocorrelation times long (the longest of the three angles'), or ``max_steps`` are run.
    Returns (samples as :func:`posterior_samples`, steps run, converged). ``progress``: a bar
    (:func:`boresight.progress.progress_bar`) updated by the steps run."""
    import emcee

    from ..progress import NullProgress

    bar = progress if progress is not None else NullProgress()
    model, sampler, state = _sampler(obs, M_hat, n_walkers, seed)
    done, converged = 0, False
    while done < max_steps and not converged:
        m = min(chunk, max_steps - done)
        state = sampler.run_mcmc(state, m, progress=False)
        done += m
        bar.update(m)
        chain = sampler.get_chain(discard=done // 4)                           # (steps, walkers, ndim)
        if len(chain) < 2:
            continue
        x = model.angles(chain[..., :3].reshape(-1, 3)).reshape(chain.shape[:2] + (3,))
        tau = emcee.autocorr.integrated_time(x, tol=0)
        converged = bool(np.all(np.isfinite(tau)) and len(chain) >= n_tau * tau.max())
    chain = sampler.get_chain(discard=done // 4, flat=True)
    return model.angles(chain[:, :3]), done, converged


def posterior_summary(samples, n_walkers: int | None = 32) -> dict:
    """Mean and 1-sigma (deg) per angle, covariance (deg^2) and, when ``samples`` is an emcee chain from
    :func:`posterior_samples` drawn with ``n_walkers`` walkers (``None`` otherwise), the acceptance
    fraction (share of walker steps that moved), the integrated autocorrelation time per angle (steps),
    the effective sample size per angle (samples / tau) and ``autocorr_reliable`` (chain longer than
    50 tau, emcee's rule of thumb; tau is rougher, not meaningless, below that)."""
    import emcee

    x = np.degrees(np.asarray(samples, float))
    out = {"n_samples": len(x),
           "mean_deg": dict(zip(ANGLES, x.mean(0).tolist())),
           "sigma_deg": dict(zip(ANGLES, x.std(0, ddof=1).tolist())),
           "covariance_deg2": np.cov(x.T).tolist(),
           "acceptance_fraction": None, "autocorr_steps": None, "ess": None, "autocorr_reliable": None}
    if n_walkers and len(x) % n_walkers == 0 and len(x) // n_walkers > 1:
        chain = x.reshape(-1, n_walkers, 3)                                     # (steps, walkers, 3)
        out["acceptance_fraction"] = float(np.any(chain[1:] != chain[:-1], axis=-1).mean())
        tau = emcee.autocorr.integrated_time(chain, tol=0)                       # no length check
        if np.all(np.isfinite(tau)) and np.all(tau > 0):
            out["autocorr_steps"] = dict(zip(ANGLES, tau.tolist()))
            out["ess"] = dict(zip(ANGLES, (len(x) / tau).tolist()))
            # emcee's rule of thumb: the estimate of tau itself is reliable for chains longer than ~50 tau
            out["autocorr_reliable"] = bool(len(chain) >= 50 * tau.max())
    return out


def posterior_result(obs: CameraObservations, M_hat, *, n_steps: int = 20000, n_walkers: int = 32,
                     seed: int = 0, chunk: int = 200, progress=None) -> tuple[dict, str | None]:
    """result.json's ``posterior`` of one camera and a warning (or None): per angle the posterior ``mean``
    and the central ``ci68`` / ``ci95`` intervals (deg, the angle itself, not the deviation),
    ``autocorr_time`` per angle (steps), ``n_steps`` (the steps run), ``n_walkers``, ``acceptance_fraction``,
    ``converged``. The sampler runs in chunks until the chain (its first quarter discarded) is 50
    autocorrelation times long, at most ``n_steps`` steps (:func:`sample_until`); it warns only when that cap
    stopped it first. ``progress``: a bar updated by the steps run.

    One sampler per camera: the terms shared by the cameras are rotations (AHRS bias, declination) that
    each camera's free mounting absorbs, so the other cameras' data do not inform them and the per-camera
    sampler gives the exact marginal of each mounting. The cameras' joint (relative) uncertainty comes from
    the analytic propagation and the Monte Carlo of :mod:`boresight.estimate.pod`."""
    samples, done, converged = sample_until(obs, M_hat, max_steps=n_steps, n_walkers=n_walkers, seed=seed,
                                            chunk=chunk, progress=progress)
    s = posterior_summary(samples, n_walkers)
    ref = np.degrees(np.array(euler321_from_matrix(np.asarray(M_hat, float))))
    x = np.degrees(samples) + ref
    out = {}
    for k, a in enumerate(ANGLES):
        q = np.percentile(x[:, k], [2.5, 15.865, 84.135, 97.5])
        out[a] = {"mean": float(x[:, k].mean()), "ci68": [float(q[1]), float(q[2])], "ci95": [float(q[0]), float(q[3])]}
    tau = s["autocorr_steps"]
    out.update(autocorr_time=tau, n_steps=int(done), n_walkers=int(n_walkers),
               acceptance_fraction=s["acceptance_fraction"], converged=converged)
    warning = None
    if not converged:
        kept = done - done // 4
        longest = "unknown" if tau is None else f"{max(tau.values()):.0f}"
        warning = (f"posterior chain stopped at the cap of {done} steps ({kept} kept), shorter than 50 "
                   f"autocorrelation times (tau {longest} steps): its intervals are rough; give more "
                   "--posterior-steps")
    return out, warning
