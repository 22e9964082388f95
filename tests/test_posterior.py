"""emcee posterior of the mounting angles against the analytic (first-order) covariance and a closed form."""

import dataclasses

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from test_uncertainty import errors, make_obs  # noqa: E402

from boresight.estimate.posterior import posterior_samples, posterior_summary  # noqa: E402
from boresight.estimate.predict import analytic_covariance  # noqa: E402
from boresight.geometry.attitude import ANGLES  # noqa: E402
from boresight.reports.uncertainty_figures import plot_posterior  # noqa: E402

pytestmark = pytest.mark.slow  # end to end (docs/testing.md: make test-fast deselects it)


@pytest.fixture(scope="module")
def full_model():
    """Noise-free observations (exact b_cam) with every error source of the model switched on."""
    obs, M = make_obs(ypr_cam_deg=(-3.94, 0.06, -1.06), ypr_body_deg=(123.4, 0.8, -0.4), target_sigma_m=0.01,
                      camera_sigma_m=0.004, noise_deg=(0.01, 0.003, 0.003))
    obs = errors(dataclasses.replace(obs, declination_sigma_deg=0.05), bias=(0.1, 0.05, 0.05), pixel=0.2)
    samples = posterior_samples(obs, M, n_steps=1000, burn=250, seed=1)
    return obs, M, samples, posterior_summary(samples)


def test_posterior_sigma_matches_the_analytic_covariance(full_model):
    obs, M, samples, summary = full_model
    cov, _ = analytic_covariance(obs, M)
    analytic = np.degrees(np.sqrt(np.diag(cov)))
    posterior = np.array([summary["sigma_deg"][a] for a in ANGLES])
    # 32 x 750 samples, tau ~1.7 steps: the posterior sigma's own sd is ~0.5 %; dropping a nuisance (declination:
    # -8 % in yaw) fails, and so does a Metropolis-Hastings ratio without the proposal's density (-25 %)
    np.testing.assert_allclose(posterior, analytic, rtol=0.05)
    # the correlations too (the model is near-linear: the posterior is the analytic Gaussian)
    corr = lambda c: np.asarray(c) / np.sqrt(np.outer(np.diag(c), np.diag(c)))  # noqa: E731
    np.testing.assert_allclose(corr(summary["covariance_deg2"]), corr(cov), atol=0.1)


def test_posterior_mean_is_the_solution(full_model):
    # noise-free observations: the solution M_hat is the mode; the mean is within a few MC errors of it
    *_, summary = full_model
    for a in ANGLES:
        mc_error = summary["sigma_deg"][a] / np.sqrt(summary["ess"][a])
        # the chain's spread is ~1.5 x the ESS-based error (measured over 8 seeds): 6 errors is ~4 sigma
        assert abs(summary["mean_deg"][a]) < 6 * mc_error, (a, summary["mean_deg"][a], mc_error)


def test_sampler_diagnostics_and_corner_plot(full_model):
    obs, M, samples, summary = full_model
    assert samples.shape == (32 * 750, 3)
    # LAPLACE_SHARE of the steps propose N(mode, s^2 cov) to a target that is that Gaussian (the model is near
    # linear): in whitened units, x ~ N(0, I) and y ~ N(0, s^2 I) are accepted with min(1, exp(-(|y|^2 - |x|^2)
    # (1 - 1/s^2) / 2)), drawn here; the other steps (DEMove) move a share in [0, 1] of the walkers
    from boresight.estimate.posterior import LAPLACE_SCALE, LAPLACE_SHARE, _Model
    d, s2 = _Model(obs, M).ndim, LAPLACE_SCALE ** 2
    rng = np.random.default_rng(0)
    x2, y2 = rng.chisquare(d, 200_000), s2 * rng.chisquare(d, 200_000)
    accept = np.minimum(1.0, np.exp(-(y2 - x2) * (1 - 1 / s2) / 2)).mean()
    assert LAPLACE_SHARE * accept - 0.02 < summary["acceptance_fraction"] < LAPLACE_SHARE * accept + (1 - LAPLACE_SHARE)
    # nearly independent draws: emcee's stretch move needed ~60 steps per autocorrelation time on this model
    assert all(1 < summary["autocorr_steps"][a] < 3 for a in ANGLES)
    assert posterior_summary(samples, n_walkers=None)["acceptance_fraction"] is None
    fig = plot_posterior(samples[::10], truths=np.zeros(3))
    assert isinstance(fig, matplotlib.figure.Figure) and len(fig.axes) == 9


def test_heading_bias_alone_gives_the_prior_sigma_in_yaw():
    # the data fix yaw + heading bias to ~1e-4 deg; the bias prior (0.1 deg) is all that is left in yaw:
    # closed form sigma_yaw = sqrt(0.1^2 + per-point part) = 0.1 deg. Pitch, roll: per-point part only.
    obs, M = make_obs(target_sigma_m=1e-4)
    obs = errors(obs, bias=(0.1, 0.0, 0.0))
    s = posterior_summary(posterior_samples(obs, M, seed=2))
    assert s["sigma_deg"]["yaw"] == pytest.approx(0.1, rel=0.06)
    cov, _ = analytic_covariance(obs, M)
    np.testing.assert_allclose([s["sigma_deg"]["pitch"], s["sigma_deg"]["roll"]],
                               np.degrees(np.sqrt(np.diag(cov)[1:])), rtol=0.06)   # measured <= 3.3 %
    assert s["sigma_deg"]["pitch"] < 1e-3


def test_needs_per_point_noise_and_enough_walkers():
    obs, M = make_obs()
    with pytest.raises(ValueError, match="singular"):
        posterior_samples(errors(obs, bias=(0.1, 0.1, 0.1)), M, n_steps=10, burn=0)
    obs, M = make_obs(target_sigma_m=0.01, camera_sigma_m=0.004)
    with pytest.raises(ValueError, match="n_walkers"):
        posterior_samples(errors(obs, bias=(0.1, 0.1, 0.1)), M, n_walkers=8, n_steps=10, burn=0)


def test_posterior_intervals_hold_the_truth_at_their_rate():
    # 20 sessions drawn from the error model itself (every source, common terms included), each sampled:
    # the 95 % intervals must miss the truth in ~5 % of the 60 (session, angle) cases: Binomial(60, 0.05),
    # 3 +- 1.7, at most 9 (false failure 7e-4). A count of 60 cannot tell 5 % from 10 %, nor intervals too
    # wide (0 misses has probability 5 %), so the half-widths carry the test: the 68 % ones against the
    # analytic sigma, the 95 % ones against 1.96 analytic sigma (the posterior is the Gaussian)
    from boresight.estimate.align import error_model_weighting
    from boresight.estimate.error_model import draw_errors, perturb, tangent_basis
    from boresight.estimate.posterior import posterior_result
    from boresight.estimate.qmethod import q_method, refine_gls
    from boresight.geometry.attitude import euler321_from_matrix
    from boresight.geometry.camera import pixel_to_cam

    obs0, M_true = make_obs(ypr_cam_deg=(-3.94, 0.06, -1.06), ypr_body_deg=(123.4, 0.8, -0.4), target_sigma_m=0.01,
                            camera_sigma_m=0.004, noise_deg=(0.01, 0.003, 0.003))
    obs0 = errors(dataclasses.replace(obs0, declination_sigma_deg=0.05), bias=(0.1, 0.05, 0.05), pixel=0.2)
    truth = np.degrees(np.array(euler321_from_matrix(M_true)))
    rng = np.random.default_rng(11)
    misses, ratios, ratios95 = 0, [], []
    for k in range(20):
        x = perturb(obs0, draw_errors(obs0, 1, rng), 1)
        uv = x.uv_px[0]
        noisy = dataclasses.replace(obs0, target_ecef_m=x.target_ecef_m[0], camera_ecef_m=x.camera_ecef_m[0],
                                    ypr_body_ned_rad=x.ypr_body_ned_rad[0], uv_px=uv,
                                    b_cam=pixel_to_cam(uv, obs0.intrinsics))
        w = error_model_weighting(noisy, q_method(noisy.b_cam, noisy.r_body()))
        M = refine_gls(q_method(w.b_cam, w.r_body(), w.weights), w.b_cam, w.r_body(), tangent_basis(w.b_cam),
                       w.information)
        post, _ = posterior_result(w, M, n_steps=800, seed=k)
        cov, _ = analytic_covariance(w, M)
        for j, a in enumerate(ANGLES):
            lo, hi = post[a]["ci95"]
            misses += not lo <= truth[j] <= hi
            ratios.append((post[a]["ci68"][1] - post[a]["ci68"][0]) / 2 / np.degrees(np.sqrt(cov[j, j])))
            ratios95.append((hi - lo) / 2 / (1.959964 * np.degrees(np.sqrt(cov[j, j]))))
    assert misses <= 9, misses
    assert np.mean(ratios95) == pytest.approx(1.0, abs=0.03), np.mean(ratios95)   # measured 1.001 (4 misses), sd 0.005
    assert np.mean(ratios) == pytest.approx(1.0, abs=0.02), np.mean(ratios)   # measured 1.000, sd of the mean 0.006


def test_walkers_start_from_the_mode_and_the_analytic_covariance():
    # exact observations of M_true and a solution off by a small rotation: M_cam_body(phi) = exp([phi x]) M_hat
    # is M_true at phi = rotvec(M_true M_hat^T) = -delta, the nuisances at their prior mean 0; the Laplace
    # covariance of phi is the analytic one (equal isotropic per-point errors; yaw, pitch, roll ~ -phi_z, -phi_y,
    # -phi_x at this mounting): measured within 0.2 % in sigma, 1e-4 in the correlations
    from scipy.spatial.transform import Rotation

    from boresight.estimate.posterior import _Model
    obs, M_true = make_obs(target_sigma_m=0.01, camera_sigma_m=0.004)
    obs = errors(obs, bias=(0.1, 0.05, 0.05))
    delta = np.array([1e-3, -2e-3, 1.5e-3])
    model = _Model(obs, Rotation.from_rotvec(delta).as_matrix() @ M_true)
    assert model.ndim == 9                                  # 3 angles, the camera survey (3), the AHRS bias (3)
    mode, cov = model.laplace()
    np.testing.assert_allclose(mode[:3], -delta, rtol=0, atol=1e-9)
    np.testing.assert_allclose(mode[3:], 0.0, atol=1e-7)
    analytic, _ = analytic_covariance(obs, M_true)
    c = cov[:3, :3][::-1, ::-1]
    s, sa = np.sqrt(np.diag(c)), np.sqrt(np.diag(analytic))
    np.testing.assert_allclose(s, sa, rtol=0.01)
    np.testing.assert_allclose(c / np.outer(s, s), analytic / np.outer(sa, sa), atol=0.01)


def test_walkers_must_be_twice_the_parameters_and_the_errors_say_why():
    obs, M = make_obs(target_sigma_m=0.01, camera_sigma_m=0.004)
    obs = errors(obs, bias=(0.1, 0.1, 0.1))                  # 9 parameters: at least 18 walkers
    with pytest.raises(ValueError) as err:
        posterior_samples(obs, M, n_walkers=17, n_steps=2, burn=0)
    assert str(err.value) == "n_walkers must be >= 18 (2 x the 9 parameters)"
    assert posterior_samples(obs, M, n_walkers=18, n_steps=3, burn=1).shape == (18 * 2, 3)
    obs, M = make_obs()
    with pytest.raises(ValueError) as err:
        posterior_samples(errors(obs, bias=(0.1, 0.1, 0.1)), M, n_steps=10, burn=0)
    assert str(err.value) == ("per-point covariance is singular: the error model needs some per-point noise (target "
                              "GPS, AHRS in-window noise or pixel)")


def test_sample_until_stops_at_the_cap_and_keeps_three_quarters():
    # chunks of 15, 15 and 10 steps up to the cap of 40; the first quarter (10 steps) discarded; 30 kept steps
    # cannot be 50 autocorrelation times (tau >= 1): not converged, warned. Intervals: the quantiles of the
    # standard normal's +-1.96 and +-1 (scipy), of the kept samples (same seed) plus M_hat's angles
    from scipy.stats import norm

    from boresight.estimate.posterior import posterior_result, sample_until
    from boresight.geometry.attitude import euler321_from_matrix
    obs, M = make_obs(target_sigma_m=0.01, camera_sigma_m=0.004)
    obs = errors(obs, bias=(0.1, 0.1, 0.1))
    samples, done, converged = sample_until(obs, M, max_steps=40, chunk=15, n_walkers=18)
    assert (done, converged, samples.shape) == (40, False, (18 * 30, 3))
    with pytest.raises(ValueError) as err:
        posterior_samples(obs, M, n_walkers=18, n_steps=3, burn=3)
    assert str(err.value) == "need 0 <= burn < n_steps"
    post, warning = posterior_result(obs, M, n_steps=40, chunk=15, n_walkers=18)
    assert (post["n_steps"], post["n_walkers"], post["converged"]) == (40, 18, False)
    assert warning.startswith("posterior chain stopped at the cap of 40 steps (30 kept), shorter than 50 "
                              "autocorrelation times (tau ")
    assert warning.endswith(" steps): its intervals are rough; give more --posterior-steps")
    x = np.degrees(samples) + np.degrees(np.array(euler321_from_matrix(M)))
    levels = norm.cdf([-1.959964, -1.0, 1.0, 1.959964])      # 2.5, 15.87, 84.13, 97.5 %
    for k, a in enumerate(ANGLES):
        got = [*post[a]["ci95"][:1], *post[a]["ci68"], *post[a]["ci95"][1:]]
        # each end is the quantile at its level to 1e-4 in probability
        assert np.all(np.quantile(x[:, k], levels - 1e-4) <= got) and np.all(got <= np.quantile(x[:, k], levels + 1e-4))
        assert post[a]["mean"] == pytest.approx(x[:, k].mean(), abs=1e-12)
