"""End to end: simulate the paper's session, solve it, recover the true mounting within the error model."""

import json
import subprocess
import sys

import numpy as np
import pytest

from boresight.estimate.serialise import result_dict
from boresight.geometry.attitude import M321


def test_recovers_true_angles_within_3_sigma(paper_session, paper_solution):
    _, truth = paper_session
    for cam_id, sol in paper_solution.cameras.items():
        t = truth["cameras"][cam_id]
        est = np.array(sol.ypr_deg)
        true = np.array([t["yaw_deg"], t["pitch_deg"], t["roll_deg"]])
        sigma = np.array([sol.uncertainty.sigma_deg[k] for k in ("yaw", "pitch", "roll")])
        assert np.all(np.abs(est - true) < 3 * sigma), (cam_id, est - true, sigma)
        assert sol.n_used >= 8


def test_every_image_is_accounted_for(paper_session, paper_solution):
    folder, _ = paper_session
    import pandas as pd
    acq = pd.read_csv(folder / "acquisitions.csv", keep_default_na=False)
    for cam_id, sol in paper_solution.cameras.items():
        listed = set(acq.loc[acq[cam_id] != "", "id"].astype(str))
        assert set(sol.points["acquisition"]) == listed
        bad = sol.points[~sol.points["used"]]
        assert bad["reason"].map(lambda r: isinstance(r, str) and len(r) > 5).all()


def test_result_json_matches_the_matrix_and_quaternion(paper_solution):
    d = result_dict(paper_solution)
    json.dumps(d, allow_nan=False)
    assert d["schema"] == "boresight.result/1"
    for c in d["cameras"]:
        M = np.array(c["M_cam_body"])
        np.testing.assert_allclose(M321(*np.radians([c["yaw_deg"], c["pitch_deg"], c["roll_deg"]])), M, atol=1e-12)
        w, x, y, z = c["quaternion_wxyz"]
        # rotation matrix of a unit quaternion (scipy / Hamilton convention, as in docs/architecture.md)
        R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                      [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                      [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
        np.testing.assert_allclose(R, M, atol=1e-12)
        used = [p["residual_deg"] for p in c["points"] if p["used"]]
        assert c["rms_deg"] == pytest.approx(np.sqrt(np.mean(np.square(used))))
        assert c["n_used"] == len(used)


def test_rms_residual_is_what_the_target_noise_predicts(paper_session, paper_solution):
    # simulated window-mean target error: 1 cm horizontal, 2 cm vertical at ~4 m -> per point residual
    # angle rms ~ sqrt(0.01^2 + 0.02^2)/4 rad ~ 0.32 deg (minus the 3 fitted degrees of freedom)
    for sol in paper_solution.cameras.values():
        assert 0.15 < sol.rms_deg < 0.45


@pytest.mark.slow
def test_cli_solve_prints_the_table_and_writes_json(paper_session, tmp_path):
    folder, _ = paper_session
    out = tmp_path / "r.json"
    p = subprocess.run([sys.executable, "-m", "boresight", "solve", str(folder), "--json", str(out)],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    for cam in ("pan", "colour", "ir"):
        assert cam in p.stdout
    assert json.loads(out.read_text())["cameras"][0]["id"] == "pan"


@pytest.mark.slow
def test_cli_bad_input_exits_2_with_one_line(tmp_path):
    p = subprocess.run([sys.executable, "-m", "boresight", "solve", str(tmp_path / "nope")],
                       capture_output=True, text=True)
    assert p.returncode == 2
    assert len(p.stderr.strip().splitlines()) == 1 and "Traceback" not in p.stderr


@pytest.mark.slow
def test_result_file_is_world_readable_and_unwritable_path_is_a_clean_error(paper_session, tmp_path):
    import os
    import stat
    folder, _ = paper_session
    out = tmp_path / "r.json"
    from boresight.cli import main
    assert main(["solve", str(folder), "--json", str(out)]) == 0
    assert stat.S_IMODE(out.stat().st_mode) == 0o666 & ~_umask()
    blocked = tmp_path / "ro"
    blocked.mkdir()
    os.chmod(blocked, 0o500)
    if os.access(blocked, os.W_OK):  # root ignores permissions: use a path under a regular file instead
        target = tmp_path / "file" / "r.json"
        (tmp_path / "file").write_text("")
    else:
        target = blocked / "r.json"
    p = subprocess.run([sys.executable, "-m", "boresight", "solve", str(folder), "--json", str(target)],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1


def _umask():
    import os
    m = os.umask(0)
    os.umask(m)
    return m


@pytest.mark.slow
def test_hard_images_still_recover_truth_within_3_sigma(tmp_path):
    # clutter, gradients, distractor blobs, more blur, low contrast, some saturated targets
    from boresight.estimate.pipeline import solve_session
    from boresight.simulate import simulate_session

    truth = simulate_session(tmp_path / "hard", preset="hard", seed=2, camera_ids=("pan", "ir"))
    sol = solve_session(tmp_path / "hard")
    for cam_id, cam in sol.cameras.items():
        t = truth["cameras"][cam_id]
        err = np.array(cam.ypr_deg) - [t["yaw_deg"], t["pitch_deg"], t["roll_deg"]]
        sigma = np.array([cam.uncertainty.sigma_deg[k] for k in ("yaw", "pitch", "roll")])
        assert np.all(np.abs(err) < 3 * sigma), (cam_id, err, sigma)
        assert cam.n_used >= 0.8 * len(cam.points)
        # the points it used were extracted correctly: within 0.5 px of the true centre
        for p in cam.points[cam.points["used"]].itertuples():
            img = next(a for a in truth["acquisitions"] if a["id"] == p.acquisition)["images"][cam_id]
            assert np.hypot(p.u_px - img["u_px"], p.v_px - img["v_px"]) < 0.5


def test_analytic_and_monte_carlo_sigmas_agree_on_the_session(paper_solution):
    from boresight.estimate.error_model import common_sources, monte_carlo

    for cam in paper_solution.cameras.values():
        draws = monte_carlo(cam.observations, cam.M_cam_body, 20_000, seed=4)
        mc = np.degrees(draws.std(axis=0, ddof=1))
        analytic = [cam.uncertainty.sigma_deg[k] for k in ("yaw", "pitch", "roll")]
        # 20 000 draws: the Monte Carlo's own sd of a sigma is 0.5 %; dropping the declination from either side
        # (~8 % of yaw here) fails
        np.testing.assert_allclose(mc, analytic, rtol=0.03, err_msg=cam.id)
        # the common-mode sources dominate yaw: the rms residual alone would understate it
        budget = cam.uncertainty.error_budget_deg
        common = np.sqrt(sum(budget[s]["yaw"] ** 2 for s in (c.name for c in common_sources())))
        assert common > budget["target_gps"]["yaw"]
