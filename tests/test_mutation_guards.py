"""Guards against one-line mutations that passed the whole suite (issue 24's audit, docs/testing.md): each test
checks a behaviour through the public functions against a value computed here independently (a closed form, a
Monte Carlo of the re-solve, a limit by hand), and fails on its mutation (each was applied by hand to check).

verdict ``>=`` at ``min_points``; planning's GPS rms of (H, V); the posterior's ci95; the pod's relative
covariance far from identity; the 6-DoF prior's gradient sign.
"""

import dataclasses
import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from test_uncertainty import errors, make_obs

from boresight.estimate.error_model import tangent_basis
from boresight.estimate.pod import PodCamera, monte_carlo_pod, pod_uncertainty
from boresight.estimate.predict import analytic_covariance, jacobians_with_axes
from boresight.estimate.six_dof import refine_pose
from boresight.estimate.verdict import camera_verdict
from boresight.formats.session_spec import RequirementsSpec
from boresight.geometry.attitude import ANGLES, M321

# ------------------------------------------------------------------------------------------------ verdict


@pytest.mark.parametrize("n_used, passes", [(5, False), (6, True), (7, True)])
def test_min_points_is_an_inclusive_limit(n_used, passes):
    # [requirements] min_points = 6: "fewest acceptable used points", so exactly 6 passes
    cam = {"id": "pan", "sigma_deg": {"yaw": 0.1, "pitch": 0.1, "roll": 0.1}, "rms_deg": 0.1, "n_used": n_used,
           "M_cam_body": np.eye(3).tolist()}
    v = camera_verdict(cam, RequirementsSpec(min_points=6), (0.0, 0.0, 0.0))
    assert v["pass"] is passes
    assert [c["name"] for c in v["checks"]] == ["n_used"] and v["checks"][0]["pass"] is passes


# ------------------------------------------------------------------------------------------------ planning


def test_plan_gps_sigma_is_the_rms_of_horizontal_and_vertical(tmp_path, capsys):
    from boresight.cli import main
    out = tmp_path / "plan.json"
    assert main(["plan", "--fov-deg", "48.6", "37.6", "--ifov-deg", "0.041", "--gps-sigma-mm", "3", "4.8",
                 "--json", str(out)]) == 0
    d = json.loads(out.read_text())
    rms_m = np.sqrt((3.0 ** 2 + 4.8 ** 2) / 2) * 1e-3                       # 4.0025 mm (the mean would be 3.9)
    assert d["target_sigma_m"] == pytest.approx(rms_m, rel=1e-12)
    assert d["target_sigma_hv_m"] == pytest.approx([3e-3, 4.8e-3], rel=1e-12)
    # the recommended distance: where the GPS rms equals one IFOV's length, sigma / IFOV (paper section 3)
    assert d["recommended_distance_m"] == pytest.approx(rms_m / np.radians(0.041), rel=1e-12)   # 5.593 m
    assert "GPS rms 4.00 mm" in capsys.readouterr().out


# ------------------------------------------------------------------------------------------------ posterior


@pytest.mark.slow
def test_posterior_intervals_are_the_gaussian_quantiles():
    # a near-linear model: the posterior is the analytic Gaussian, so the central 68 % and 95 % intervals are
    # +-1 and +-1.96 analytic sigma about the mean. 32 walkers x 750 kept steps, autocorrelation ~50 steps: the
    # half-width / (1.96 sigma) has an sd of ~3 % per angle (measured over 6 seeds: means 0.98-1.01), ~2 % for
    # the mean of the three; 5 % / 95 % quantiles would give 1.645 / 1.96 = 0.84
    from boresight.estimate.posterior import posterior_result
    obs, M = make_obs(ypr_cam_deg=(-3.94, 0.06, -1.06), ypr_body_deg=(123.4, 0.8, -0.4), target_sigma_m=0.01,
                      camera_sigma_m=0.004, noise_deg=(0.01, 0.003, 0.003))
    obs = errors(obs, bias=(0.05, 0.02, 0.02), pixel=0.2)
    post, _ = posterior_result(obs, M, n_steps=1000, seed=4)
    sigma = np.degrees(np.sqrt(np.diag(analytic_covariance(obs, M)[0])))
    r95 = np.array([(post[a]["ci95"][1] - post[a]["ci95"][0]) / 2 / (1.959964 * s) for a, s in zip(ANGLES, sigma)])
    r68 = np.array([(post[a]["ci68"][1] - post[a]["ci68"][0]) / 2 / s for a, s in zip(ANGLES, sigma)])
    assert np.all(np.abs(r95 - 1) < 0.14) and abs(r95.mean() - 1) < 0.07, r95
    assert np.all(np.abs(r68 - 1) < 0.14) and abs(r68.mean() - 1) < 0.07, r68
    for a, s in zip(ANGLES, sigma):   # central: the mean near the middle of both (a quantile's sd ~0.12 sigma)
        for ci in ("ci68", "ci95"):
            assert abs(np.mean(post[a][ci]) - post[a]["mean"]) < 0.4 * s, (a, ci)


# ------------------------------------------------------------------------------------------------ pod


def test_relative_covariance_far_from_identity_agrees_with_the_monte_carlo():
    # camera A looks forward, B is turned 90/-30/10 from the body: M_rel is far from identity, where the Euler
    # Jacobian at M_rel is far from a permutation (today's pairs are within a few degrees of each other)
    cams = []
    for cid, ypr in (("fwd", (0.0, 0.0, 0.0)), ("side", (90.0, -30.0, 10.0))):
        obs, M = make_obs(ypr_cam_deg=ypr, ypr_body_deg=(123.4, 0.8, -0.4), target_sigma_m=0.01, camera_sigma_m=0.004,
                          noise_deg=(0.01, 0.005, 0.005))
        obs = dataclasses.replace(errors(obs, bias=(0.1, 0.05, 0.05), pixel=0.3), camera_id=cid)
        J, Ja = jacobians_with_axes(obs, M)
        cams.append(PodCamera(cid, obs, M, J, Ja))
    rel = pod_uncertainty(cams).relative[0]
    _, draws = monte_carlo_pod(cams, 4000, seed=3)
    mc = np.degrees(np.degrees(np.cov(draws["fwd", "side"].T)))
    sd = np.sqrt(np.diag(rel.covariance_deg2))
    # 4000 trials: a sigma's own sd is 1.1 %, a correlation's <= 0.016; bounds at ~4.5 of those sds
    np.testing.assert_allclose(np.sqrt(np.diag(mc)), sd, rtol=0.05)
    np.testing.assert_allclose(mc / np.outer(sd, sd), rel.covariance_deg2 / np.outer(sd, sd), atol=0.07)


# ------------------------------------------------------------------------------------------------ six_dof


def _residuals(x, M0, b, target, ypr, lat, lon, E):
    """The tangent-plane residuals of every point for the pose (phi about the camera axes, ECEF centre),
    written here from the module's definition: e_i = E_i (b_i - exp([phi x]) M0 r_i(c))."""
    from boresight.geometry.geodesy import M_ned_ecef
    M = Rotation.from_rotvec(x[:3]).as_matrix() @ M0
    A = M321(ypr[:, 0], ypr[:, 1], ypr[:, 2]) @ M_ned_ecef(lat, lon)
    d = np.einsum("nij,nj->ni", A, target - x[3:])
    p = (d / np.linalg.norm(d, axis=1, keepdims=True)) @ M.T
    return np.einsum("nai,ni->na", E, b - p).ravel()


def test_six_dof_prior_as_strong_as_the_data_gives_the_closed_form_map():
    # exact data (at the true centre) and a survey 5 cm off with a prior as informative as the images about the
    # centre: the estimate lies between them, at the MAP of the linearised problem,
    # x = x_true + (J^T W J + P)^-1 P (x_survey - x_true), J by central differences of the residuals above
    obs, M = make_obs(ypr_cam_deg=(20, -10, 5), n_az=5, n_el=4)
    d = np.where(np.arange(obs.n) % 2 == 0, 3.0, 8.0)[:, None]
    target = obs.camera_ecef_m + (obs.target_ecef_m - obs.camera_ecef_m) * d / 4.0
    E = tangent_basis(obs.b_cam)
    w = 1e8                                                                  # 0.1 mrad per point
    args = (M, obs.b_cam, target, obs.ypr_body_ned_rad, obs.lat_rad, obs.lon_rad, E)
    x_true = np.concatenate([np.zeros(3), obs.camera_ecef_m])
    h = 1e-7
    J = np.stack([(_residuals(x_true + h * e, *args) - _residuals(x_true - h * e, *args)) / (2 * h)
                  for e in np.eye(6)], -1)
    H = w * J.T @ J
    Hc = H[3:, 3:] - H[3:, :3] @ np.linalg.solve(H[:3, :3], H[:3, 3:])       # the images' information on c
    P = Hc.copy()                                                            # a prior as strong as the data
    survey = obs.camera_ecef_m + np.array([0.03, -0.02, 0.04])
    Pa = np.zeros((6, 6))
    Pa[3:, 3:] = P
    x_map = x_true + np.linalg.solve(H + Pa, Pa @ np.concatenate([np.zeros(3), survey - obs.camera_ecef_m]))
    start = M321(*np.radians([0.3, -0.2, 0.1])) @ M
    M_hat, c = refine_pose(start, survey, obs.b_cam, target, obs.ypr_body_ned_rad, obs.lat_rad, obs.lon_rad, E,
                           np.tile(np.eye(2) * w, (obs.n, 1, 1)), P)
    # the images alone would give the true centre, the prior alone the survey: the MAP is about half-way
    frac = np.dot(c - obs.camera_ecef_m, survey - obs.camera_ecef_m) / np.sum((survey - obs.camera_ecef_m) ** 2)
    assert 0.2 < frac < 0.8, frac
    np.testing.assert_allclose(c, x_map[3:], rtol=0, atol=5e-4)               # 0.5 mm of a 5.4 cm offset
    phi = Rotation.from_matrix(M_hat @ M.T).as_rotvec()
    np.testing.assert_allclose(phi, x_map[:3], rtol=0, atol=2e-5)
