"""`solve --posterior` without self-warnings: the sampler runs in chunks until its chain (first quarter discarded)
is 50 autocorrelation times long, stops there, warns only when the cap stopped it; solve's table prints the 68 %
and 95 % intervals; --help states the default as it is."""

from __future__ import annotations

import dataclasses

import pytest
from test_uncertainty import errors, make_obs

from boresight.estimate.posterior import posterior_result
from boresight.progress import NullProgress


@pytest.fixture(scope="module")
def obs_M():
    obs, M = make_obs(ypr_cam_deg=(0.85, 0.29, -1.27), ypr_body_deg=(123.4, 0.8, -0.4), target_sigma_m=0.01,
                      camera_sigma_m=0.004, noise_deg=(0.01, 0.003, 0.003))
    return errors(dataclasses.replace(obs, declination_sigma_deg=0.05), bias=(0.1, 0.05, 0.05), pixel=0.2), M


class Counter(NullProgress):
    def __init__(self):
        self.n = 0

    def update(self, n=1):
        self.n += n


@pytest.mark.slow
def test_runs_until_50_autocorrelation_times_and_warns_only_at_the_cap(obs_M):
    obs, M = obs_M
    bar = Counter()
    post, warning = posterior_result(obs, M, n_steps=40000, chunk=500, progress=bar)
    assert warning is None and post["converged"] is True
    done = post["n_steps"]
    assert bar.n == done and done % 500 == 0 and done < 40000
    # emcee's integrated autocorrelation time on the kept chain (posterior_summary): at least 50 of them
    assert done - done // 4 >= 50 * max(post["autocorr_time"].values())
    # 40 steps, 30 kept: fewer than 50 autocorrelation times whatever tau (>= 1 step)
    post, warning = posterior_result(obs, M, n_steps=40, chunk=20)
    assert post["converged"] is False and post["n_steps"] == 40
    assert "cap of 40 steps" in warning and "--posterior-steps" in warning


def test_table_prints_the_intervals_and_help_states_the_default(capsys):
    from boresight.cli import main
    from boresight.cli.table import posterior_lines

    post = {a: {"mean": 1.0, "ci68": [0.9, 1.1], "ci95": [0.8, 1.2]} for a in ("yaw", "pitch", "roll")}
    post.update(autocorr_time={"yaw": 40.0, "pitch": 30.0, "roll": 45.0}, n_steps=3000, n_walkers=32)
    lines = posterior_lines(post)
    assert lines[0] == "  posterior 68 %: yaw [0.900, 1.100]   pitch [0.900, 1.100]   roll [0.900, 1.100]"
    assert lines[1].startswith("  posterior 95 %: yaw [0.800, 1.200]")
    with pytest.raises(SystemExit):
        main(["solve", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "default 20000" in text and "50 autocorrelation times" in text and "about 50" not in text


def test_fifty_autocorrelation_times_in_a_few_hundred_steps_with_the_analytic_intervals(obs_M):
    # the Laplace independence move: tau ~1.7 steps (emcee's stretch move: ~60), so the first check (200 steps,
    # 150 kept) is already 50 tau long; the effective sample size, 32 x 150 / tau ~ 2800 per angle, is at least
    # what the report's 1500 stretch steps gave (~600) and what solve --posterior's 4000 gave (~1600). The
    # intervals are the analytic Gaussian's (equal isotropic per-point errors: the posterior is that Gaussian)
    # within their noise: a sigma from ESS samples has a relative sd of 1 / sqrt(2 ESS), ~1.3 %; 4 of them
    import numpy as np

    from boresight.estimate.posterior import posterior_summary, sample_until
    from boresight.estimate.predict import analytic_covariance
    from boresight.geometry.attitude import ANGLES
    obs, M = obs_M
    analytic = np.degrees(np.sqrt(np.diag(analytic_covariance(obs, M)[0])))
    ratios = []
    for seed in (3, 4):
        samples, done, converged = sample_until(obs, M, max_steps=2000, seed=seed)
        assert converged and done <= 400, done
        s = posterior_summary(samples)
        assert done - done // 4 >= 50 * max(s["autocorr_steps"].values())
        ess = min(s["ess"].values())
        assert ess > 1500, s["ess"]
        sigma = np.array([s["sigma_deg"][a] for a in ANGLES])
        np.testing.assert_allclose(sigma, analytic, rtol=4 / np.sqrt(2 * ess))
        x = np.degrees(samples)
        half68 = np.diff(np.percentile(x, [15.865, 84.135], axis=0), axis=0)[0] / 2
        half95 = np.diff(np.percentile(x, [2.5, 97.5], axis=0), axis=0)[0] / 2
        ratios += [half68 / analytic, half95 / (1.959964 * analytic)]
    # the interval half-widths over both seeds, both levels and the three angles: their mean is 1 to ~0.6 %
    assert np.mean(ratios) == pytest.approx(1.0, abs=0.025), np.round(ratios, 3)
