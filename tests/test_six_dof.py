"""Camera position estimated, not only surveyed: with targets at ~3 m and ~8 m (the "two-distance" preset)
a survey error of the projection centre is parallax the images reveal. The 6-DoF estimate finds the true
centre within its sigma and beats the rotation-only estimate when the survey is poor."""

import numpy as np
import pytest
from test_uncertainty import make_obs

from boresight.estimate.error_model import tangent_basis
from boresight.estimate.pipeline import solve_session
from boresight.estimate.six_dof import refine_pose
from boresight.geometry.attitude import M321
from boresight.simulate import simulate_session


def test_pose_refinement_recovers_an_exact_pose_from_a_wrong_survey():
    obs, M = make_obs(ypr_cam_deg=(20, -10, 5), n_az=5, n_el=4)
    d = np.where(np.arange(obs.n) % 2 == 0, 3.0, 8.0)[:, None]          # two distances along each line of sight
    target = obs.camera_ecef_m + (obs.target_ecef_m - obs.camera_ecef_m) * d / 4.0
    W = np.tile(np.eye(2) * 1e8, (obs.n, 1, 1))                           # 0.1 mrad per point
    wrong = obs.camera_ecef_m + [0.03, -0.02, 0.04]                       # the survey 5 cm off
    start = M321(*np.radians([0.3, -0.2, 0.1])) @ M
    M_hat, c = refine_pose(start, wrong, obs.b_cam, target, obs.ypr_body_ned_rad, obs.lat_rad, obs.lon_rad,
                           tangent_basis(obs.b_cam), W, np.eye(3) * 1e-6)  # a weak prior: the data decide
    np.testing.assert_allclose(c, obs.camera_ecef_m, atol=1e-6)
    np.testing.assert_allclose(M_hat, M, atol=1e-9)


@pytest.fixture(scope="module")
def poor_survey(tmp_path_factory):
    out = tmp_path_factory.mktemp("sixdof") / "s"
    truth = simulate_session(out, preset="two-distance", seed=5, camera_ids=("pan",), camera_survey_sigma_m=0.03)
    return out, truth


@pytest.mark.slow
def test_estimated_position_finds_the_centre_and_tightens_the_angles(poor_survey):
    out, truth = poor_survey
    r = solve_session(out, estimate_position=True)
    cam = r.cameras["pan"]
    p = cam.uncertainty.position
    M_body_ecef = np.asarray(cam.observations.M_ecef_body).T
    expected = -M_body_ecef @ np.array(truth["cameras"]["pan"]["survey_error_ecef_m"])   # survey -> true centre
    assert np.all(np.abs(np.array(p["offset_body_m"]) - expected) < 3.5 * np.array(p["sigma_body_m"]))
    assert max(p["sigma_body_m"]) < 0.5 * 0.03                          # the images know the centre better
    with_, without = cam.uncertainty.sigma_deg, p["sigma_deg_without_position"]
    assert with_["yaw"] < 0.8 * without["yaw"] and with_["pitch"] < 0.8 * without["pitch"]
    t = truth["cameras"]["pan"]
    err = np.array(cam.ypr_deg) - [t["yaw_deg"], t["pitch_deg"], t["roll_deg"]]
    assert np.all(np.abs(err) < 3.5 * np.array(list(with_.values())))


@pytest.mark.slow
def test_cli_solve_options_reach_the_solve(poor_survey, tmp_path, capsys):
    from boresight.cli import main
    out, _ = poor_survey
    assert main(["solve", str(out), "--estimate-position", "--weights", "equal", "--json", str(tmp_path / "r.json"),
                 "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "position estimated" in text
    import json
    cam = json.loads((tmp_path / "r.json").read_text())["cameras"][0]
    assert cam["position"]["estimated"] and len(cam["position"]["offset_body_m"]) == 3
    assert main(["solve", str(out), "--mc", "-1"]) == 2
