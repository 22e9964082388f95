"""The error model is one table of sources: a new source declared once reaches the analytic covariance, the
Monte Carlo, the posterior's nuisances and the planner. Here: a leaning target mast (every target shifted
east by one unknown amount for the whole session), checked against its closed form."""

import dataclasses

import numpy as np
import pytest
from test_uncertainty import make_obs

from boresight.estimate import error_model
from boresight.estimate.error_model import Source, analytic_covariance, monte_carlo
from boresight.geometry.geodesy import M_ned_ecef
from boresight.planning import predict_sigma

SIGMA_M = 0.02   # 1-sigma of the mast's lean at the antenna (m)


def _mast_source():
    def perturb(obs, x, d):                         # d (B, 1): metres along the local east axis (NED y)
        east_ecef = M_ned_ecef(obs.lat_rad, obs.lon_rad)[1]
        return dataclasses.replace(x, target_ecef_m=x.target_ecef_m + d[:, None, :1] * east_ecef)
    return Source("mast_lean", "target mast lean", "session", 1e-3,
                  shape=lambda o: (1,), covariance=lambda o: np.array([[SIGMA_M ** 2]]),
                  draw=lambda o, t, rng: SIGMA_M * rng.standard_normal((t, 1)), perturb=perturb)


@pytest.fixture
def with_mast(monkeypatch):
    """The registry plus one source: the only change a new source needs in the estimation code."""
    monkeypatch.setattr(error_model, "SOURCES", error_model.SOURCES + (_mast_source(),))


def test_a_new_source_reaches_the_analytic_covariance_monte_carlo_and_planner(with_mast):
    # a forward camera on a level aircraft facing north at 4 m: shifting every target east by h turns every
    # line of sight right by ~ h / rho: a yaw error of h / d (small angles, points near the optical axis)
    obs, M = make_obs(half_fov_deg=(2, 1.5), target_sigma_m=1e-4)
    cov, parts = analytic_covariance(obs, M)
    assert "mast_lean" in parts
    yaw = np.degrees(np.sqrt(parts["mast_lean"][0, 0]))
    assert yaw == pytest.approx(np.degrees(SIGMA_M / 4.0), rel=0.01)
    assert np.sqrt(parts["mast_lean"][1, 1]) < 1e-3 * np.sqrt(parts["mast_lean"][0, 0])   # no pitch
    draws = monte_carlo(obs, M, 20_000, seed=2)
    np.testing.assert_allclose(draws.std(axis=0), np.sqrt(np.diag(cov)), rtol=0.03)
    row = predict_sigma(hfov_deg=48.6, vfov_deg=37.6, ifov_deg=0.041, distances_m=[4.0], points=[15],
                        gps_sigma_m=3e-3)[0]
    assert row["sigma_by_source_deg"]["mast_lean"][0] > 0.1      # ~0.29 deg at 4 m: the planner sees it


def test_a_new_common_source_becomes_a_posterior_nuisance(with_mast):
    from boresight.estimate.posterior import _Model

    obs, M = make_obs(target_sigma_m=0.01)
    names = [s.name for s, _ in _Model(obs, M).nuisances]
    assert "mast_lean" in names
