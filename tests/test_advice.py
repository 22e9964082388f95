"""A failed check says what to do: each action's predicted value, computed by the planner's linearised
propagation, against the error model's own re-solving propagation (estimate.predict.analytic_covariance) of the
changed observations; the dominant source's share against result.json's error budget; advice in result.json and in
solve's output; verdicts judged on the SessionResult."""

from __future__ import annotations

import re
from dataclasses import replace

import numpy as np
import pytest

from boresight.estimate.align import error_model_weighting
from boresight.estimate.error_model import source
from boresight.estimate.pipeline import solve_session
from boresight.estimate.predict import analytic_covariance, predicted_sigma_deg, with_frame_points
from boresight.estimate.serialise import result_dict
from boresight.estimate.verdict import session_result_verdict, with_requirements
from boresight.simulate import simulate_session


@pytest.fixture(scope="module")
def failing(tmp_path_factory):
    path = tmp_path_factory.mktemp("advice") / "ir"
    simulate_session(path, preset="paper", seed=3, camera_ids=("ir",), grid=(3, 2))
    sol = solve_session(path)
    cam = sol.cameras["ir"]
    roll = cam.uncertainty.sigma_deg["roll"]
    limit = 0.8 * roll                           # within reach of a smaller dominant source and of more points
    sol = with_requirements(sol, sigma_deg=(5.0, 5.0, limit))
    return sol, cam, limit


def resolved_sigma_deg(obs, M) -> np.ndarray:
    """1-sigma (deg) by the error model's re-solving chain, the solve's weighting for these sizes."""
    cov, _ = analytic_covariance(error_model_weighting(replace(obs, weights=None, information=None), M), M)
    return np.degrees(np.sqrt(np.diag(cov)))


def test_advice_of_a_failed_sigma_check(failing):
    sol, cam, limit = failing
    data = result_dict(sol)
    check = {c["name"]: c for c in data["cameras"][0]["verdict"]["checks"]}["sigma_roll_deg"]
    assert check["pass"] is False and check["advice"]
    advice = check["advice"]
    assert all(set(a) == {"action", "predicted_deg"} for a in advice)
    # the dominant source and its share, from result.json's error budget
    budget = {k: v["roll"] ** 2 for k, v in data["cameras"][0]["error_budget_deg"].items()}
    top = max(budget, key=budget.get)
    share = budget[top] / sum(budget.values())
    assert f"({share:.0%} of the variance of roll)" in advice[0]["action"]
    assert advice[0]["predicted_deg"] == pytest.approx(np.sqrt(sum(budget.values()) - budget[top]), rel=1e-9)
    # a smaller source size: the predicted value by the re-solving propagation of the changed observations
    sizes = [a for a in advice if "->" in a["action"]]
    assert sizes
    for a in sizes:
        now, new = map(float, re.search(r"([\d.]+) -> ([\d.]+)", a["action"]).groups())
        name = next(k for k, w in (("target_gps", "target RTK"), ("camera_gps", "camera survey"),
                                   ("ahrs_bias", "AHRS bias"), ("pixel", "pixel")) if a["action"].startswith(w))
        obs = cam.observations
        size = source(name).size
        k = new / (size.of(obs) * size.show)
        want = resolved_sigma_deg(source(name).scaled(obs, k), cam.M_cam_body)[2]
        assert a["predicted_deg"] == pytest.approx(want, rel=0.02) and a["predicted_deg"] <= limit * 1.001
    # more points: the fewest that pass, checked by the re-solving propagation
    assert cam.observations.information is not None              # the default estimator: error-model weights
    points = next(a for a in advice if "more point" in a["action"])
    n = int(points["action"].split()[0])
    more = with_frame_points(cam.observations, cam.M_cam_body, n)
    assert points["predicted_deg"] == pytest.approx(resolved_sigma_deg(more, cam.M_cam_body)[2], rel=0.02)
    assert points["predicted_deg"] <= limit
    fewer = with_frame_points(cam.observations, cam.M_cam_body, n - 1)
    assert predicted_sigma_deg(fewer, cam.M_cam_body, "error-model")[2] > limit
    # the session itself: the linearised propagation agrees with the solve's 1-sigma
    assert predicted_sigma_deg(cam.observations, cam.M_cam_body, "error-model")[2] == pytest.approx(
        cam.uncertainty.sigma_deg["roll"], rel=0.02)
    assert any(a["action"].startswith("the targets at ") or "larger distance" in a["action"] for a in advice)


def test_passed_checks_have_no_advice_and_the_verdict_is_judged_on_the_result(failing):
    sol, cam, limit = failing
    v = session_result_verdict(sol)
    checks = v["cameras"]["ir"]["checks"]
    assert [c["advice"] for c in checks if c["pass"]] == [[], []]
    assert v["pass"] is False and v["cameras_failed"] == ["ir"]
    assert session_result_verdict(sol, advice=False)["cameras"]["ir"]["checks"][2].get("advice") is None


def test_solve_prints_the_advice(failing, capsys):
    from boresight.cli.table import format_table

    text = format_table(failing[0])
    assert "1-sigma of roll" in text and "      - dominant source: " in text and " more point" in text
