"""The advice under a failed yaw check held back by a magnetic AHRS's heading bias (0.3 deg) names the levers
that work: sessions on several headings combined (their number, the predicted 1-sigma) and reference marks
(the camera in the aircraft's axes); each predicted value against the error model's re-solving propagation
(estimate.predict.analytic_covariance) of the changed error sizes, not the advice's own linearisation;
and when nothing in reach passes, one line says so with the floor."""

from __future__ import annotations

import re
from dataclasses import replace

import numpy as np
import pytest

from boresight.estimate.advice import MARK_BASELINES_M, MARK_BODY_SIGMA_M
from boresight.estimate.align import error_model_weighting
from boresight.estimate.pipeline import solve_session
from boresight.estimate.predict import analytic_covariance
from boresight.estimate.serialise import result_dict
from boresight.estimate.verdict import with_requirements
from boresight.simulate import simulate_session


def _resolved_yaw_deg(obs, M) -> float:
    cov, _ = analytic_covariance(error_model_weighting(replace(obs, weights=None, information=None), M), M)
    return float(np.degrees(np.sqrt(cov[0, 0])))


@pytest.fixture(scope="module")
def magnetic(tmp_path_factory):
    path = tmp_path_factory.mktemp("magnetic") / "ir"
    simulate_session(path, preset="paper", seed=5, camera_ids=("ir",), grid=(3, 2))
    toml = path / "session.toml"
    text = toml.read_text()
    text = re.sub(r"ahrs_bias_sigma_deg = \[[^\]]*\]", "ahrs_bias_sigma_deg = [0.3, 0.05, 0.05]", text, flags=re.S)
    assert "0.3, 0.05, 0.05" in text
    toml.write_text(text)
    sol = solve_session(path)
    return sol, sol.cameras["ir"]


def _yaw_advice(sol, limit):
    sol = with_requirements(sol, sigma_deg=(limit, 5.0, 5.0))
    check = {c["name"]: c for c in result_dict(sol)["cameras"][0]["verdict"]["checks"]}["sigma_yaw_deg"]
    assert check["pass"] is False
    return check["advice"]


def test_a_heading_bound_yaw_gets_the_headings_and_the_marks(magnetic):
    sol, cam = magnetic
    obs, M = cam.observations, cam.M_cam_body
    yaw = cam.uncertainty.sigma_deg["yaw"]
    assert yaw > 0.25                                   # the 0.3 deg heading bias holds yaw
    limit = 0.15
    advice = _yaw_advice(sol, limit)
    heads = next(a for a in advice if "sessions on different headings" in a["action"])
    k = int(heads["action"].split()[0])
    # k sessions: the heading bias 1/sqrt(k) as large, the rest unchanged (the re-solving propagation)
    want = _resolved_yaw_deg(replace(obs, ahrs_bias_sigma_deg=(0.3 / np.sqrt(k), 0.05, 0.05)), M)
    assert heads["predicted_deg"] == pytest.approx(want, rel=0.02) and heads["predicted_deg"] <= limit
    fewer = _resolved_yaw_deg(replace(obs, ahrs_bias_sigma_deg=(0.3 / np.sqrt(k - 1), 0.05, 0.05)), M)
    assert fewer > limit * 0.995                         # the fewest that pass
    marks = next(a for a in advice if "reference marks" in a["action"])
    rtk = np.sqrt(np.mean(np.trace(obs.target_cov_ecef_m2, axis1=1, axis2=2)) / 3)
    s = np.sqrt(2.0) * np.hypot(rtk, MARK_BODY_SIGMA_M)
    marks_deg = tuple(np.degrees(s / b) for b in (MARK_BASELINES_M[0], MARK_BASELINES_M[0], MARK_BASELINES_M[1]))
    assert marks["predicted_deg"] == pytest.approx(_resolved_yaw_deg(replace(obs, ahrs_bias_sigma_deg=marks_deg), M),
                                                   rel=0.02)
    assert marks["predicted_deg"] <= limit
    assert not any("no lever" in a["action"] for a in advice)


def test_no_lever_in_reach_is_said_with_the_floor(magnetic):
    sol, _ = magnetic
    advice = _yaw_advice(sol, 0.005)
    last = advice[-1]
    assert last["action"].startswith("no lever in reach passes")
    assert last["predicted_deg"] == pytest.approx(min(a["predicted_deg"] for a in advice[1:-1]
                                                      if a["predicted_deg"] is not None))
    assert last["predicted_deg"] > 0.005
