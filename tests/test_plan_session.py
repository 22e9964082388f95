"""`plan --session S` right by default on a recorded session (issue 20): no option needed, every error size
from what the session states (the target's and each camera's .pos sd against the simulator's truth, not the
GPS rms for the camera survey), where each camera looks from the solve when nominal_ypr_deg is missing, and
`--as-recorded` predicting each camera's sigma for the session's own targets within 15 % of the solved one
over several seeds."""

import json
import shutil
import tomllib

import numpy as np
import pytest
import tomli_w

from boresight.cli import main
from boresight.estimate.pipeline import solve_session
from boresight.planning.cameras import cameras_from_session
from boresight.planning.recorded import predict_recorded
from boresight.simulate import simulate_session
from boresight.simulate.config import make_config

ANG = ("yaw", "pitch", "roll")
SEEDS = (1, 2, 3)
KW = dict(preset="paper", camera_ids=("pan", "ir"), grid=(3, 2))


@pytest.fixture(scope="module")
def sessions(tmp_path_factory):
    root = tmp_path_factory.mktemp("recorded")
    return {seed: (root / f"s{seed}", simulate_session(root / f"s{seed}", seed=seed, **KW)) for seed in SEEDS}


@pytest.mark.slow  # end to end: several solves (make test-fast deselects it)
def test_as_recorded_sigma_is_within_15_percent_of_the_solved_sigma(sessions):
    for seed, (folder, _) in sessions.items():
        solved = solve_session(folder)
        predicted = {c["id"]: c for c in predict_recorded(folder)["cameras"]}
        for cid, cam in solved.cameras.items():
            p = predicted[cid]
            assert p["looks_from"] == "nominal_ypr_deg"
            assert abs(p["n_points"] - cam.alignment.n_used) <= 1, (seed, cid)
            for a in ANG:
                s = cam.uncertainty.sigma_deg[a]
                assert p["sigma_deg"][a] == pytest.approx(s, rel=0.15), (seed, cid, a)


def test_the_error_sizes_come_from_the_session_not_the_gps_rms(sessions):
    folder, _ = sessions[SEEDS[0]]
    cfg = make_config("paper")
    cams, sizes = cameras_from_session(folder)
    # the simulator writes sd columns of its own draws: the target's window offset sigma (ENU), the survey's
    h, _, v = cfg.target_sigma_enu_m
    assert sizes["target_sigma_m"] == pytest.approx((h, v), rel=0.02)
    for c in cams:
        assert c.survey_sigma_m == pytest.approx((cfg.camera_survey_sigma_m,) * 2, rel=0.02)
    assert sizes["pixel_sigma_px"] == cfg.pixel_sigma_px
    assert sizes["ahrs_bias_sigma_deg"] == pytest.approx(cfg.ahrs_bias_sigma_deg)
    assert sizes["declination_sigma_deg"] == pytest.approx(cfg.declination_sigma_deg)


def test_plan_session_needs_no_option_and_uses_each_cameras_survey(sessions, tmp_path, capsys):
    folder, _ = sessions[SEEDS[0]]
    out = tmp_path / "plan.json"
    assert main(["plan", "--session", str(folder), "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert text.index("pod plan:") < text.index("IFOV length [m]")
    result = json.loads(out.read_text())
    cfg = make_config("paper")
    assert result["target_sigma_hv_m"] == pytest.approx([cfg.target_sigma_enu_m[0], cfg.target_sigma_enu_m[2]],
                                                        rel=0.02)
    # the camera survey is the camera's own 4 mm, not the 10 / 20 mm GPS rms: at 4 m, where the survey error
    # dominates pitch, the plan with the GPS rms as the survey sigma is much worse
    near = ["plan", "--session", str(folder), "--layout-distance-m", "4", "--json", str(out)]
    assert main(near) == 0
    good = json.loads(out.read_text())["pod"]["cameras"]
    assert main(near + ["--camera-sigma-mm", "10", "20"]) == 0
    bad = json.loads(out.read_text())["pod"]["cameras"]
    for g, b in zip(good, bad):
        assert b["sigma_deg"]["pitch"] > 2 * g["sigma_deg"]["pitch"]


def test_without_nominal_the_camera_looks_from_the_solve(sessions, tmp_path):
    src, truth = sessions[SEEDS[1]]
    folder = tmp_path / "s"
    shutil.copytree(src, folder)
    toml = folder / "session.toml"
    doc = tomllib.loads(toml.read_text())
    for c in doc["cameras"]:
        del c["nominal_ypr_deg"]
    toml.write_text(tomli_w.dumps(doc))
    out = tmp_path / "rec.json"
    assert main(["plan", "--session", str(folder), "--as-recorded", "--json", str(out)]) == 0
    cams = json.loads(out.read_text())["pod"]["cameras"]
    for c in cams:
        t = truth["cameras"][c["id"]]
        assert c["looks_from"] == "solve"
        np.testing.assert_allclose(c["nominal_ypr_deg"], [t["yaw_deg"], t["pitch_deg"], t["roll_deg"]], atol=1.0)
        assert set(c["sigma_deg"]) == set(ANG)


def test_as_recorded_needs_a_recorded_session(sessions, tmp_path, capsys):
    assert main(["plan", "--fov-deg", "40", "30", "--ifov-deg", "0.05", "--gps-sigma-mm", "3", "--as-recorded"]) == 2
    assert "--as-recorded" in capsys.readouterr().err
    folder = tmp_path / "s"
    shutil.copytree(sessions[SEEDS[0]][0], folder)
    (folder / "acquisitions.csv").unlink()                # before the test: nothing recorded
    assert main(["plan", "--session", str(folder), "--as-recorded"]) == 2
    err = capsys.readouterr().err
    assert "--as-recorded" in err and "no recorded data" in err and len(err.strip().splitlines()) == 1
    assert main(["plan", "--session", str(folder), "--json", str(tmp_path / "p.json")]) == 0   # planned: fine


def test_a_recorded_sessions_ahrs_window_noise_and_declination_sigma_are_used(sessions):
    from boresight.cli.plan_inputs import plan_parameters

    cfg = make_config("paper")
    p = plan_parameters(session=sessions[SEEDS[0]][0])
    n = cfg.window_s * cfg.ahrs_rate_hz                           # samples per window
    np.testing.assert_allclose(p["ahrs_noise_sigma_deg"], np.asarray(cfg.ahrs_noise_sigma_deg) / np.sqrt(n), rtol=0.1)
    assert p["declination_sigma_deg"] == pytest.approx(cfg.declination_sigma_deg)
    assert p["ahrs_noise_sigma_deg"] != plan_parameters(session=sessions[SEEDS[0]][0],
                                                        ahrs_noise_sigma_deg=[0.0])["ahrs_noise_sigma_deg"]
