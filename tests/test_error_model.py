"""The error model is one table of sources: a new source declared once reaches the analytic covariance, the
Monte Carlo, the posterior's nuisances and the planner. Here: a target phase-centre error (the visual
centre of the antenna sits an uncertain height below its phase centre: one vertical offset shared by
every point of the session), checked against its closed form."""

import dataclasses

import numpy as np
import pytest
from test_uncertainty import make_obs

from boresight.estimate import error_model
from boresight.estimate.error_model import Source, analytic_covariance, monte_carlo
from boresight.geometry.geodesy import M_ned_ecef
from boresight.planning import predict_sigma

SIGMA_M = 0.02   # 1-sigma of the phase-centre height (m)


def _phase_centre_source():
    def perturb(obs, x, d):                         # d (B, 1): metres along the local down axis (NED z)
        down_ecef = M_ned_ecef(obs.lat_rad, obs.lon_rad)[2]
        return dataclasses.replace(x, target_ecef_m=x.target_ecef_m + d[:, None, :1] * down_ecef)
    return Source("phase_centre", "target phase centre", "session", 1e-3,
                  shape=lambda o: (1,), covariance=lambda o: np.array([[SIGMA_M ** 2]]),
                  draw=lambda o, t, rng: SIGMA_M * rng.standard_normal((t, 1)), perturb=perturb)


@pytest.fixture
def with_phase_centre(monkeypatch):
    """The registry plus one source: the only change a new source needs in the estimation code."""
    monkeypatch.setattr(error_model, "SOURCES", error_model.SOURCES + (_phase_centre_source(),))


def test_a_new_source_reaches_the_analytic_covariance_monte_carlo_and_planner(with_phase_centre):
    # a forward camera on a level aircraft at 4 m: lowering every target by h turns every line of sight down
    # by ~ h cos(el) / rho: a pitch error of h / d (small angles, points near the optical axis)
    obs, M = make_obs(half_fov_deg=(2, 1.5), target_sigma_m=1e-4)
    cov, parts = analytic_covariance(obs, M)
    assert "phase_centre" in parts
    pitch = np.degrees(np.sqrt(parts["phase_centre"][1, 1]))
    assert pitch == pytest.approx(np.degrees(SIGMA_M / 4.0), rel=0.01)
    assert np.sqrt(parts["phase_centre"][0, 0]) < 1e-3 * np.sqrt(parts["phase_centre"][1, 1])   # no yaw
    draws = monte_carlo(obs, M, 20_000, seed=2)
    np.testing.assert_allclose(draws.std(axis=0), np.sqrt(np.diag(cov)), rtol=0.03)
    row = predict_sigma(hfov_deg=48.6, vfov_deg=37.6, ifov_deg=0.041, distances_m=[4.0], points=[15],
                        gps_sigma_m=3e-3)[0]
    assert row["sigma_by_source_deg"]["phase_centre"][1] > 0.1      # ~0.29 deg at 4 m: the planner sees it


def test_a_new_common_source_becomes_a_posterior_nuisance(with_phase_centre):
    from boresight.estimate.posterior import _Model

    obs, M = make_obs(target_sigma_m=0.01)
    names = [s.name for s, _ in _Model(obs, M).nuisances]
    assert "phase_centre" in names
