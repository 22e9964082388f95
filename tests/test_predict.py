"""One prediction (estimate.predict): the planner, verdict advice and watch's next placements give one 1-sigma for
one layout, each through predicted_sigma_deg; and that 1-sigma is the error model's re-solving chain's
(analytic_covariance, jacobians re-solved for every perturbation) to first order."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from boresight.estimate.advice import DISTANCE_FACTORS, check_advice
from boresight.estimate.pipeline import solve_session
from boresight.estimate.predict import (
    FRAME_FILL,
    analytic_covariance,
    frame_pixels,
    grid_pixels,
    joined,
    points_of,
    predicted_sigma_deg,
    weighted,
)
from boresight.estimate.uncertainty import camera_uncertainty
from boresight.formats.session import load_session
from boresight.geometry.attitude import ANGLES
from boresight.planning.single import layout_observations, predict_sigma
from boresight.simulate import simulate_session

#: a planned IR camera whose target GPS dominates (its share falls like 1/d: a larger distance helps)
PLAN = dict(hfov_deg=24.0, vfov_deg=18.0, ifov_deg=0.04, target_sigma_m=(0.004, 0.006), camera_sigma_m=0.002,
            pixel_sigma_px=0.2, ahrs_bias_sigma_deg=0.005, ahrs_noise_sigma_deg=0.005, declination_sigma_deg=0.0)


def _resolved_sigma_deg(obs, M) -> np.ndarray:
    return np.degrees(np.sqrt(np.diag(analytic_covariance(obs, M)[0])))


def test_plan_and_advice_give_one_sigma_for_one_layout():
    d, n, f = 3.0, 12, DISTANCE_FACTORS[0]
    obs, M, _ = layout_observations(**PLAN, distance_m=d, points=n)
    far = predict_sigma(**PLAN, distances_m=[d, f * d], points=[n])
    yaw_here, yaw_far = far[0]["sigma_yaw_deg"], far[1]["sigma_yaw_deg"]
    assert yaw_far < 0.95 * yaw_here
    # advice for a camera "solved" from the planned layout, its yaw required between the two: the first distance
    # factor passes, and advice's 1-sigma there is the planner's at that distance
    limit = (yaw_here + yaw_far) / 2
    cam = SimpleNamespace(observations=obs, M_cam_body=M, uncertainty=camera_uncertainty(obs, M))
    check = {"name": "sigma_yaw_deg", "pass": False, "value": yaw_here, "limit": limit}
    advice = check_advice(check, cam)
    moved = next(a for a in advice if a["action"].startswith("the targets at "))
    assert f"at {f * d:.1f} m instead of {d:.1f} m" in moved["action"]
    assert moved["predicted_deg"] == pytest.approx(yaw_far, rel=1e-9)
    # both the one function, and the re-solving chain to first order (independent of the linearised estimator)
    obs_far, M_far, _ = layout_observations(**PLAN, distance_m=f * d, points=n)
    np.testing.assert_allclose(predicted_sigma_deg(obs_far, M_far), [far[1][f"sigma_{a}_deg"] for a in ANGLES],
                               rtol=1e-12)
    np.testing.assert_allclose(_resolved_sigma_deg(obs_far, M_far), predicted_sigma_deg(obs_far, M_far), rtol=0.02)
    # the planner's own 1-sigma of the layout is the solve's analytic 1-sigma of the same observations
    assert cam.uncertainty.sigma_deg["yaw"] == pytest.approx(yaw_here, rel=0.02)


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    path = tmp_path_factory.mktemp("predict") / "ir"
    simulate_session(path, preset="paper", seed=5, camera_ids=("ir",), grid=(3, 2))
    return load_session(path), solve_session(path)


def test_watch_predicts_the_advice_and_solve_sigma_of_its_layouts(solved):
    from boresight.watch.predict import _cameras, next_placements

    session, result = solved
    cr = result.cameras["ir"]
    [cam], origin, M_ecef_body = _cameras(session, result, None, result.acquisitions)
    # watch's 1-sigma of the camera as solved: advice's (the measured pixels) and the solve's (re-solved chain)
    advice_sigma = predicted_sigma_deg(cr.alignment.observations, cr.M_cam_body, "error-model")
    np.testing.assert_allclose(cam.sigma, advice_sigma, rtol=0.01)
    np.testing.assert_allclose(cam.sigma, [cr.uncertainty.sigma_deg[a] for a in ANGLES], rtol=0.02)
    # its first placement's 1-sigma after: the used points plus that one target, through the one function, and by
    # the re-solving chain of the same observations
    placements, _ = next_placements(session, result, n_next=1)
    p = placements["ir"][0]
    target = origin + M_ecef_body @ np.array([p["x_m"], p["y_m"], p["z_m"]])
    obs = cam.obs
    new = points_of(obs, cam.M, target[None], ypr_rad=obs.ypr_body_ned_rad.mean(0),
                    target_cov_ecef_m2=obs.target_cov_ecef_m2.mean(0),
                    ypr_noise_sigma_rad=obs.ypr_noise_sigma_rad.mean(0))
    layout = joined(weighted(obs, cam.M), weighted(new, cam.M))
    after = [p["sigma_after_deg"][a] for a in ANGLES]
    np.testing.assert_allclose(predicted_sigma_deg(layout, cam.M), after, rtol=1e-9)
    whole = weighted(joined(obs, new), cam.M)                  # weighted at once: the solve's weighting of N + 1 points
    np.testing.assert_allclose(_resolved_sigma_deg(whole, cam.M), after, rtol=0.02)


def test_added_points_span_the_one_frame_fill():
    intr = SimpleNamespace(width=640, height=480)
    ring = frame_pixels(intr, 9)
    grid = grid_pixels(intr, (3, 3))
    for uv in (ring, grid):                 # corners at FRAME_FILL of the half-frame from the centre, each way
        assert uv[:, 0].min() == pytest.approx(319.5 - FRAME_FILL * 320)
        assert uv[:, 0].max() == pytest.approx(319.5 + FRAME_FILL * 320)
        assert uv[:, 1].max() - uv[:, 1].min() == pytest.approx(FRAME_FILL * 480)
    assert sorted(map(tuple, ring)) == sorted(map(tuple, grid))      # 9 points: the same corners, midpoints, centre
