"""Offsets real set-ups have: the RTK antenna is not at the camera's projection centre ([[cameras]]
antenna_offset_body_m) and the target's visual centre is not its phase centre ([target]
phase_centre_offset_m). A simulated session with both offsets solves to the truth when they are stated, and
ignoring one biases the angles by what the error model's Jacobian predicts (first order)."""

import tomllib

import numpy as np
import pytest
import tomli_w

from boresight.estimate.pipeline import solve_session
from boresight.simulate import PAPER_CAMERAS, simulate_session

pytestmark = pytest.mark.slow  # end to end (docs/testing.md: make test-fast deselects it)

OFFSET_BODY_M = (-0.10, 0.04, -0.08)     # antenna 10 cm behind, 4 cm right of and 8 cm above the camera
PHASE_M = 0.05                           # the phase centre 5 cm above the visual centre (~0.7 deg at 4 m)


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    import dataclasses
    out = tmp_path_factory.mktemp("offsets") / "s"
    pan = dataclasses.replace(PAPER_CAMERAS[0], antenna_offset_body_m=OFFSET_BODY_M, grid=(4, 3))
    truth = simulate_session(out, preset="paper", seed=4, cameras=(pan,), phase_centre_offset_m=PHASE_M)
    return out, truth


def angles(result):
    return np.array(result.cameras["pan"].ypr_deg)


def edit(folder, tmp_path, drop_camera=(), drop_target=(), quality=None):
    import shutil
    dst = tmp_path / "edited"
    shutil.copytree(folder, dst)
    doc = tomllib.loads((dst / "session.toml").read_text())
    for k in drop_camera:
        doc["cameras"][0].pop(k)
    for k in drop_target:
        doc["target"].pop(k)
    if quality:
        doc["quality"] = quality
    (dst / "session.toml").write_text(tomli_w.dumps(doc))
    return dst


@pytest.fixture(scope="module")
def stated(folder):
    return solve_session(folder[0])


def test_stated_offsets_recover_the_truth(folder, stated):
    _, truth = folder
    t = truth["cameras"]["pan"]
    err = angles(stated) - [t["yaw_deg"], t["pitch_deg"], t["roll_deg"]]
    sigma = np.array(list(stated.cameras["pan"].uncertainty.sigma_deg.values()))
    assert np.all(np.abs(err) < 3.5 * sigma), (err, sigma)


def test_ignoring_the_phase_centre_biases_by_the_predicted_amount(folder, stated, tmp_path):
    ignored = solve_session(edit(folder[0], tmp_path,
                                 drop_target=("phase_centre_offset_m", "phase_centre_offset_sigma_m")))
    bias = angles(ignored) - angles(stated)
    J = stated.cameras["pan"].uncertainty.J_euler["phase_centre"][:, 0]        # rad per m (down)
    predicted = np.degrees(J * -PHASE_M)                                         # the target taken 5 cm too high
    assert abs(predicted[1]) > 0.5                                               # ~0.7 deg of pitch: not small
    np.testing.assert_allclose(bias, predicted, atol=0.05 * np.abs(predicted).max())


def test_ignoring_the_antenna_offset_biases_by_the_predicted_amount(folder, stated, tmp_path):
    # a wrong camera position is parallax, not a rotation: the residuals grow and some points fail the outlier
    # test; the first-order prediction is for the same points, so the test is switched off here
    ignored = solve_session(edit(folder[0], tmp_path, drop_camera=("antenna_offset_body_m", "antenna_offset_sigma_m"),
                                 quality={"outlier_sigma": 1000.0}))
    bias = angles(ignored) - angles(stated)
    J = stated.cameras["pan"].uncertainty.J_euler["antenna_offset"]              # rad per m, body axes
    predicted = np.degrees(J @ -np.array(OFFSET_BODY_M))
    assert np.abs(predicted).max() > 0.5
    np.testing.assert_allclose(bias, predicted, atol=0.05 * np.abs(predicted).max())


def test_offset_sigmas_enter_the_error_budget(folder, tmp_path):
    import shutil
    dst = tmp_path / "sig"
    shutil.copytree(folder[0], dst)
    doc = tomllib.loads((dst / "session.toml").read_text())
    doc["cameras"][0]["antenna_offset_sigma_m"] = 0.01
    doc["target"]["phase_centre_offset_sigma_m"] = 0.01
    (dst / "session.toml").write_text(tomli_w.dumps(doc))
    u = solve_session(dst).cameras["pan"].uncertainty
    # a 1 cm error of the vertical offset at ~4 m is ~0.14 deg of pitch (closed form sigma / range)
    assert u.error_budget_deg["phase_centre"]["pitch"] == pytest.approx(np.degrees(0.01 / 4.0), rel=0.25)
    assert u.error_budget_deg["antenna_offset"]["yaw"] == pytest.approx(np.degrees(0.01 / 4.0), rel=0.25)
