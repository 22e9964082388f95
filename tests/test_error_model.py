"""The error model is one table of sources: a new source declared once reaches the analytic covariance, the
Monte Carlo, the posterior's nuisances and the planner. Here: a leaning target mast (every target shifted
east by one unknown amount for the whole session), checked against its closed form."""

import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest
from test_uncertainty import make_obs

from boresight.estimate import error_model
from boresight.estimate.error_model import Source, monte_carlo
from boresight.estimate.predict import analytic_covariance, jacobians_with_axes
from boresight.estimate.qmethod import q_method
from boresight.geometry.geodesy import M_ned_ecef
from boresight.planning.single import predict_sigma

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
                        target_sigma_m=3e-3)[0]
    assert row["sigma_by_source_deg"]["mast_lean"][0] > 0.1      # ~0.29 deg at 4 m: the planner sees it


def test_a_new_common_source_becomes_a_posterior_nuisance(with_mast):
    from boresight.estimate.posterior import _Model

    obs, M = make_obs(target_sigma_m=0.01)
    names = [s.name for s, _ in _Model(obs, M).nuisances]
    assert "mast_lean" in names


# --------------------------------------------------------------- each source against its own closed form
# Small errors of the lines of sight b_i (cam frame) move the q-method's rotation vector phi (cam axes) by
# phi = F^-1 sum_i [b_i x]^T db_i with F = sum_i (I - b_i b_i^T) (Wahba's problem linearised; Shuster), so
# Cov(phi) = F^-1 (sum_i [b_i x]^T Cov(db_i) [b_i x]) F^-1; for the identity mounting used here
# (yaw, pitch, roll) = (phi_z, phi_y, phi_x).

def _cross(b):
    return np.array([[0, -b[2], b[1]], [b[2], 0, -b[0]], [-b[1], b[0], 0]])


def _wahba_ypr_covariance(b_cam, cov_db):
    F = sum(np.eye(3) - np.outer(b, b) for b in b_cam)
    G = sum(_cross(b).T @ C @ _cross(b) for b, C in zip(b_cam, cov_db))
    Fi = np.linalg.inv(F)
    return (Fi @ G @ Fi)[::-1, ::-1]


def test_the_source_table_is_the_documented_vocabulary():
    # docs/result-format.md lists the keys of error_budget_deg in order; each source's scope is what the
    # error model's table (and the issue that made it) says it is common to
    doc = (Path(__file__).parents[1] / "docs" / "result-format.md").read_text()
    line = next(x for x in doc.splitlines() if x.startswith("| `error_budget_deg`"))
    documented = re.findall(r"`([a-z_]+)`", line.split("sources", 1)[1].split("(", 1)[0])
    assert error_model.source_names() == tuple(documented)
    scopes = {s.name: s.scope for s in error_model.SOURCES}
    assert scopes == {"target_gps": "acquisition", "camera_gps": "camera", "ahrs_bias": "session",
                      "ahrs_noise": "acquisition", "declination": "session", "pixel": "image",
                      "intrinsics": "camera", "antenna_offset": "camera", "phase_centre": "session"}
    common = {k for k, v in scopes.items() if v in ("camera", "session")}
    assert {s.name for s in error_model.common_sources()} == common
    assert len({s.label for s in error_model.SOURCES}) == len(scopes)        # labels name them apart
    assert [error_model.source(k).name for k in scopes] == list(scopes)
    with pytest.raises(KeyError, match="unknown error source 'gps'.*known: target_gps, camera_gps, ahrs_bias"):
        error_model.source("gps")
    with pytest.raises(dataclasses.FrozenInstanceError):
        error_model.SOURCES[0].step = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        error_model.ChainInputs(np.zeros((1, 1, 3)), np.zeros((1, 3)), np.zeros((1, 1, 3))).uv_px = np.zeros(2)


def test_ahrs_in_window_noise_follows_wahbas_linearisation():
    # a level aircraft facing north: heading, pitch, roll noise of window i rotates its body-frame line of
    # sight about body z, y, x, independently per window (unlike the bias, it averages down)
    noise_deg = (0.05, 0.02, 0.03)                               # heading, pitch, roll
    obs, M = make_obs(n_az=5, n_el=4, noise_deg=noise_deg)
    cov, parts = analytic_covariance(obs, M)
    D = np.diag(np.radians(noise_deg[::-1]) ** 2)                 # (x, y, z) = (roll, pitch, heading)
    cov_db = [_cross(b) @ D @ _cross(b).T for b in obs.b_cam]     # db = -dtheta x b = [b x] dtheta
    np.testing.assert_allclose(parts["ahrs_noise"], _wahba_ypr_covariance(obs.b_cam, cov_db), rtol=2e-3,
                               atol=1e-6 * D.max())
    assert np.sqrt(parts["ahrs_noise"][0, 0]) < np.radians(noise_deg[0]) / np.sqrt(obs.n) * 1.2
    # each point's residual: the rotation's part across its line of sight, E [b x] D [b x]^T E^T
    E = error_model.tangent_basis(obs.b_cam)
    expected = np.einsum("nai,nij,nbj->nab", E, np.stack(cov_db), E)
    np.testing.assert_allclose(error_model.point_covariances(obs, M), expected, rtol=2e-3, atol=1e-6 * D.max())


def test_pixel_noise_follows_the_pinhole_and_wahbas_linearisation():
    # b = (1, x, y) / rho with x = (u - cx) / fx, y = (v - cy) / fy (no distortion): a pixel error du, dv moves
    # b by (I - b b^T) (0, du / fx, dv / fy) / rho
    sigma_px = 0.3
    obs, M = make_obs(n_az=5, n_el=3, half_fov_deg=(12, 9))
    obs = dataclasses.replace(obs, pixel_sigma_px=sigma_px)
    fx, fy = obs.intrinsics.K[0, 0], obs.intrinsics.K[1, 1]
    K = np.array([[0, 0], [1 / fx, 0], [0, 1 / fy]])
    rho2 = 1 / obs.b_cam[:, 0] ** 2                                # |(1, x, y)|^2
    cov_db = [sigma_px ** 2 / r2 * (np.eye(3) - np.outer(b, b)) @ K @ K.T @ (np.eye(3) - np.outer(b, b))
              for b, r2 in zip(obs.b_cam, rho2)]
    cov, parts = analytic_covariance(obs, M)
    scale = (sigma_px / fx) ** 2
    np.testing.assert_allclose(parts["pixel"], _wahba_ypr_covariance(obs.b_cam, cov_db), rtol=5e-3, atol=1e-6 * scale)
    E = error_model.tangent_basis(obs.b_cam)
    expected = np.einsum("nai,nij,nbj->nab", E, np.stack(cov_db), E)
    np.testing.assert_allclose(error_model.point_covariances(obs, M), expected, rtol=5e-3, atol=1e-6 * scale)


def test_declination_error_is_a_heading_error_common_to_every_point():
    obs, M = make_obs(n_az=3, n_el=3)
    obs = dataclasses.replace(obs, declination_sigma_deg=0.2)
    _, parts = analytic_covariance(obs, M)
    assert np.degrees(np.sqrt(parts["declination"][0, 0])) == pytest.approx(0.2, rel=1e-6)
    assert np.sqrt(parts["declination"][1, 1]) + np.sqrt(parts["declination"][2, 2]) < 1e-6 * np.radians(0.2)


def test_target_gps_point_covariance_is_the_position_error_over_the_range():
    # an isotropic target error s at range d is s / d (rad) in azimuth and in elevation at every point
    obs, M = make_obs(target_sigma_m=0.01, distance_m=4.0)
    C = error_model.point_covariances(obs, M)
    np.testing.assert_allclose(C, np.broadcast_to(np.eye(2) * (0.01 / 4.0) ** 2, C.shape), rtol=2e-3,
                               atol=1e-4 * (0.01 / 4.0) ** 2)


def _level_north(**kw):
    """make_obs's forward camera on a level aircraft facing north, with M_ecef_body set (body = NED here)."""
    obs, M = make_obs(**kw)
    return dataclasses.replace(obs, M_ecef_body=M_ned_ecef(obs.lat_rad, obs.lon_rad).T), M


def test_antenna_offset_error_shifts_the_camera_along_body_axes():
    # a camera shifted by e along body y (right) or z (down) turns every line of sight to a target d away by
    # e / d in azimuth or elevation: yaw and pitch; along x (the optical axis here) it changes nothing
    obs, M = _level_north(half_fov_deg=(2, 1.5))
    obs = dataclasses.replace(obs, antenna_offset_sigma_m=(0.01, 0.02, 0.03))
    _, parts = analytic_covariance(obs, M)
    s = np.sqrt(np.diag(parts["antenna_offset"]))
    assert s[0] == pytest.approx(0.02 / 4.0, rel=2e-3)          # measured 8e-5 (a 1 m step: 2 %)
    assert s[1] == pytest.approx(0.03 / 4.0, rel=2e-3)


def test_phase_centre_error_moves_every_target_vertically():
    # the visual centre h below the phase centre: every target h higher or lower, at d = 4 m an elevation
    # (pitch) error h / d common to all points, no yaw
    obs, M = _level_north(half_fov_deg=(2, 1.5))
    obs = dataclasses.replace(obs, phase_centre_sigma_m=0.02)
    _, parts = analytic_covariance(obs, M)
    s = np.sqrt(np.diag(parts["phase_centre"]))
    assert s[1] == pytest.approx(0.02 / 4.0, rel=2e-3)          # measured 8e-5
    assert s[0] < 1e-3 * s[1]


def _one_source(name):
    """Observations where only source ``name`` has a non-zero size."""
    kw = {"target_gps": dict(target_sigma_m=0.01), "camera_gps": dict(camera_sigma_m=0.01),
          "ahrs_noise": dict(noise_deg=(0.05, 0.02, 0.03))}.get(name, {})
    obs, M = _level_north(ypr_body_deg=(0.0, 0.0, 0.0), **kw)
    extra = {"ahrs_bias": dict(ahrs_bias_sigma_deg=(0.1, 0.05, 0.05)), "declination": dict(declination_sigma_deg=0.2),
             "pixel": dict(pixel_sigma_px=0.3), "antenna_offset": dict(antenna_offset_sigma_m=(0.01, 0.02, 0.03)),
             "phase_centre": dict(phase_centre_sigma_m=0.02),
             "intrinsics": dict(intrinsics_sigma=np.array([3.0, 3.0, 2.0, 1.0, 0.01, 0, 0, 0, 0]))}.get(name, {})
    return dataclasses.replace(obs, **extra), M


@pytest.mark.parametrize("name", error_model.source_names())
def test_each_sources_draws_match_its_analytic_contribution(name):
    # the Monte Carlo of one source alone against that source's linearised contribution: 6000 draws give a
    # sigma to 0.9 % (1 sd); 4 % is > 4 sd, and a draw of the wrong size or a missing draw fails it
    obs, M = _one_source(name)
    cov, parts = analytic_covariance(obs, M)
    others = sum(np.abs(p).max() for k, p in parts.items() if k != name)
    assert np.abs(parts[name]).max() > 0 and others == 0
    sd = monte_carlo(obs, M, 6000, seed=11).std(axis=0)
    big = np.sqrt(np.diag(cov)) > 1e-2 * np.sqrt(np.diag(cov)).max()
    np.testing.assert_allclose(sd[big], np.sqrt(np.diag(cov))[big], rtol=0.04)


def test_tangent_basis_is_the_unit_azimuth_and_elevation_directions():
    # v(az, el) = (cos el cos az, cos el sin az, -sin el): e_az = (dv/daz) / cos el, e_el = dv/del
    rng = np.random.default_rng(1)
    az, el = rng.uniform(-np.pi, np.pi, 50), rng.uniform(-1.4, 1.4, 50)
    v = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), -np.sin(el)], -1)
    e_az = np.stack([-np.sin(az), np.cos(az), np.zeros_like(az)], -1)
    e_el = np.stack([-np.sin(el) * np.cos(az), -np.sin(el) * np.sin(az), -np.cos(el)], -1)
    E = error_model.tangent_basis(v * rng.uniform(0.5, 2.0, (50, 1)))      # any length
    np.testing.assert_allclose(E[:, 0], e_az, atol=1e-12)
    np.testing.assert_allclose(E[:, 1], e_el, atol=1e-12)


def test_the_error_model_weighted_estimate_has_the_gauss_markov_covariance():
    # unequal, anisotropic per-point errors (targets 3 to 9 m away, RTK sd larger in height): the generalised
    # least-squares estimate's covariance is (sum_i H_i^T C_i^-1 H_i)^-1, H_i = E_i [b_i x] the residual's
    # derivative by the rotation, C_i each point's residual covariance; the equal-weight one is larger
    from boresight.estimate.align import error_model_weighting

    obs, M = make_obs(n_az=5, n_el=4)
    rng = np.random.default_rng(2)
    scale = rng.uniform(0.75, 2.25, obs.n)
    cam = obs.camera_ecef_m
    R = M_ned_ecef(obs.lat_rad, obs.lon_rad).T
    cov = np.stack([R @ np.diag([0.004, 0.004, 0.012]) ** 2 @ R.T * s for s in rng.uniform(0.5, 2.0, obs.n)])
    obs = dataclasses.replace(obs, target_ecef_m=cam + (obs.target_ecef_m - cam) * scale[:, None],
                              target_cov_ecef_m2=cov)
    gls = error_model_weighting(obs, M)
    C = error_model.point_covariances(obs, M)
    E = error_model.tangent_basis(obs.b_cam)
    H = np.einsum("nai,nij->naj", E, np.stack([_cross(b) for b in obs.b_cam]))
    expected = np.linalg.inv(np.einsum("nai,nab,nbj->ij", H, np.linalg.inv(C), H))[::-1, ::-1]
    got, _ = analytic_covariance(gls, M)
    np.testing.assert_allclose(got, expected, rtol=2e-3, atol=1e-4 * np.abs(expected).max())
    equal, _ = analytic_covariance(obs, M)
    assert np.all(np.diag(equal) > np.diag(got) * 1.01)
    draws = monte_carlo(gls, M, 4000, seed=4)
    np.testing.assert_allclose(draws.std(axis=0), np.sqrt(np.diag(got)), rtol=0.05)


def test_the_monte_carlo_errors_are_centred_and_chunked_alike():
    obs, M = make_obs(ypr_cam_deg=(40.0, -20.0, 10.0), target_sigma_m=0.01)
    M = np.asarray(M)
    one = monte_carlo(obs, M, 3000, seed=5)
    sd = one.std(axis=0)
    assert np.all(np.abs(one.mean(axis=0)) < 4 * sd / np.sqrt(3000))      # errors of the angles, not angles
    chunked = monte_carlo(obs, M, 3000, seed=5, chunk=700)
    assert chunked.shape == (3000, 3) and np.all(np.isfinite(chunked))
    assert np.all(np.abs(chunked.mean(axis=0)) < 4 * sd / np.sqrt(3000))
    np.testing.assert_allclose(chunked.std(axis=0), sd, rtol=0.08)


def test_the_camera_position_follows_its_survey_as_the_prior_tightens():
    # 6-DoF (targets at 2 and 8 m): with a survey far tighter than the images can tell, the estimated
    # position moves with the survey (d c / d survey = I); with a loose survey it follows the images (~0)
    from boresight.estimate.align import error_model_weighting

    obs, M = make_obs(n_az=5, n_el=4, target_sigma_m=0.002)
    cam = obs.camera_ecef_m
    scale = np.where(np.arange(obs.n) % 2 == 0, 0.5, 2.0)
    obs = dataclasses.replace(obs, target_ecef_m=cam + (obs.target_ecef_m - cam) * scale[:, None])
    for sigma_m, expected in ((1e-5, np.eye(3)), (10.0, np.zeros((3, 3)))):
        o = dataclasses.replace(error_model_weighting(obs, M), camera_cov_ecef_m2=np.eye(3) * sigma_m ** 2,
                                estimate_position=True)
        _, _, J_pos = jacobians_with_axes(o, M, position=True)
        np.testing.assert_allclose(J_pos["camera_gps"], expected, atol=0.02)
    _, _, none = jacobians_with_axes(error_model_weighting(obs, M), M, position=True)
    assert none is None                                                     # not estimated: no position


def test_the_chi_square_has_2n_minus_3_dof_and_scipys_p_value():
    # one target moved 3 sigma across its line of sight, the rest exact, isotropic target noise s at d:
    # each residual's covariance is (s / d)^2 I, so chi2 = sum |e|^2 / (s / d)^2
    from scipy import stats

    s, d = 0.01, 4.0
    obs, M_true = make_obs(target_sigma_m=s, distance_m=d)
    east = M_ned_ecef(obs.lat_rad, obs.lon_rad)[1]
    moved = obs.target_ecef_m.copy()
    moved[7] += 3 * s * east
    obs = dataclasses.replace(obs, target_ecef_m=moved)
    M = q_method(obs.b_cam, obs.r_body())
    e = error_model.residual_vectors(obs, M)
    pred = obs.r_body() @ M.T
    E = error_model.tangent_basis(obs.b_cam)
    np.testing.assert_allclose(e, np.einsum("nai,ni->na", E, obs.b_cam - pred), atol=1e-15)
    assert e[7, 0] < -2 * s / d                    # the target moved right (east, the camera faces north):
    chi = error_model.chi_square(obs, M)           # measured minus predicted azimuth is negative
    expected = np.sum(e ** 2) / (s / d) ** 2
    assert chi["chi2"] == pytest.approx(expected, rel=1e-3)
    assert chi["dof"] == 2 * obs.n - 3
    assert chi["variance_factor"] == pytest.approx(chi["chi2"] / (2 * obs.n - 3), rel=1e-12)
    assert chi["p_value"] == pytest.approx(stats.chi2.sf(chi["chi2"], 2 * obs.n - 3), rel=1e-9)
    one, M1 = make_obs(n_az=1, n_el=1, target_sigma_m=s)                    # one point: no dof left
    chi1 = error_model.chi_square(one, M1)
    assert chi1["dof"] == -1 and chi1["variance_factor"] is None and chi1["p_value"] is None
    pair, M2 = make_obs(n_az=2, n_el=1, target_sigma_m=s)                   # two points: 1 dof
    chi2 = error_model.chi_square(pair, M2)
    assert chi2["dof"] == 1 and chi2["variance_factor"] is not None and chi2["p_value"] is not None


def test_a_single_monte_carlo_trial_and_a_partial_last_chunk_are_solved():
    obs, M = make_obs(target_sigma_m=0.01)
    assert np.isfinite(monte_carlo(obs, M, 1, seed=1)).all()
    assert np.isfinite(monte_carlo(obs, M, 25, seed=1, chunk=7)).all()
