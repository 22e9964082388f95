"""[solve] weights = "error-model": the generalised least-squares estimate (each point's 2x2 residual
covariance) is the one the error model implies. With anisotropic RTK errors (vertical 2x horizontal) it is
tighter than the paper's equal-weight q-method, its analytic 1-sigma matches its own Monte Carlo, and the
emcee posterior (which is this model's) agrees with it."""

import dataclasses

import numpy as np
import pytest
from test_uncertainty import LAT, LON, errors, make_obs

from boresight.estimate.align import error_model_weighting
from boresight.estimate.error_model import monte_carlo, tangent_basis
from boresight.estimate.predict import analytic_covariance
from boresight.estimate.qmethod import q_method, refine_gls
from boresight.geometry.attitude import M321
from boresight.geometry.geodesy import enu_cov_to_ecef


def anisotropic(obs):
    C = enu_cov_to_ecef(np.diag([0.01, 0.01, 0.02]) ** 2, LAT, LON)
    return dataclasses.replace(obs, target_cov_ecef_m2=np.broadcast_to(C, (obs.n, 3, 3)))


@pytest.fixture(scope="module")
def case():
    obs, M = make_obs(ypr_cam_deg=(-3.94, 0.06, -1.06), ypr_body_deg=(123.4, 0.8, -0.4), n_az=5, n_el=3)
    obs = errors(anisotropic(obs), pixel=0.1)
    return obs, M, error_model_weighting(obs, M)


def test_gls_recovers_an_exact_rotation_from_a_wrong_start(case):
    obs, M, w = case
    start = M321(*np.radians([0.5, -0.3, 0.4])) @ M
    M_gls = refine_gls(start, obs.b_cam, obs.r_body(), tangent_basis(obs.b_cam), w.information)
    np.testing.assert_allclose(M_gls, M, atol=1e-12)


@pytest.mark.slow
def test_gls_is_tighter_and_its_sigma_is_its_own_monte_carlo(case):
    obs, M, w = case
    cov_eq, _ = analytic_covariance(obs, M)
    cov_gls, _ = analytic_covariance(w, M)
    assert np.sqrt(cov_gls[2, 2]) < 0.9 * np.sqrt(cov_eq[2, 2])            # roll: the vertical error weighted down
    assert np.all(np.diag(cov_gls) <= np.diag(cov_eq) * (1 + 1e-6))       # never worse (Gauss-Markov)
    draws = monte_carlo(w, M, 20_000, seed=3)
    np.testing.assert_allclose(draws.std(axis=0), np.sqrt(np.diag(cov_gls)), rtol=0.03)


@pytest.mark.slow
def test_posterior_agrees_with_the_gls_sigma(case):
    from boresight.estimate.posterior import posterior_samples, posterior_summary

    obs, M, w = case
    cov_gls, _ = analytic_covariance(w, M)
    s = posterior_summary(posterior_samples(w, M, n_steps=2500, burn=500, seed=4))
    np.testing.assert_allclose([s["sigma_deg"][a] for a in ("yaw", "pitch", "roll")],
                               np.degrees(np.sqrt(np.diag(cov_gls))), rtol=0.05)   # ESS ~1800: sd 1.7 %


def test_influence_is_the_change_when_the_point_is_removed(case):
    # leave-one-out by zero weight and information must equal solving without the point
    from boresight.estimate.align import error_model_weighting, influence_deg
    from boresight.geometry.attitude import euler321_from_matrix

    obs, M, _ = case
    rng = np.random.default_rng(1)
    noisy = dataclasses.replace(obs, b_cam=obs.b_cam + 2e-4 * rng.standard_normal(obs.b_cam.shape))
    noisy = dataclasses.replace(noisy, b_cam=noisy.b_cam / np.linalg.norm(noisy.b_cam, axis=1, keepdims=True))
    w = error_model_weighting(noisy, M)
    M_hat = refine_gls(q_method(w.b_cam, w.r_body(), w.weights), w.b_cam, w.r_body(), tangent_basis(w.b_cam),
                       w.information)
    infl = influence_deg(w, M_hat)
    for i in (0, 7, w.n - 1):
        keep = np.arange(w.n) != i
        b, r, info = w.b_cam[keep], w.r_body()[keep], w.information[keep]
        M_i = refine_gls(q_method(b, r, w.weights[keep]), b, r, tangent_basis(b), info)
        expected = np.degrees(np.array(euler321_from_matrix(M_i)) - np.array(euler321_from_matrix(M_hat)))
        np.testing.assert_allclose(infl[i], expected, atol=1e-9)
    assert np.abs(infl).max() > 1e-4                                      # the noise moves the solution
