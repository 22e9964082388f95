"""Planning: the paper's Table 2 to its printed digits, the 4 m recommendation, the error model, the CLI."""

import json

import numpy as np
import pytest

from boresight.cli import main
from boresight.errors import InputError
from boresight.planning.layout import grid_directions, grid_shape
from boresight.planning.single import (
    fov_table,
    plan,
    predict_sigma,
    recommended_distance_m,
    rtk_sigma_m,
)

DISTANCES = [2, 4, 5, 10, 20]
# Table 2 of the paper, exactly as printed
TABLE2 = {
    ("VIS", "width_m"): ["1.8", "3.6", "4.5", "9.0", "18.0"],
    ("VIS", "height_m"): ["1.4", "2.7", "3.4", "6.8", "13.6"],
    ("IR", "width_m"): ["8.5e-1", "1.7", "2.1", "4.2", "8.5"],
    ("IR", "height_m"): ["6.3e-1", "1.3", "1.6", "3.2", "6.3"],
    ("VIS", "ifov_m"): ["1.4e-3", "2.9e-3", "3.6e-3", "7.2e-3", "1.4e-2"],
    ("IR", "ifov_m"): ["2.6e-3", "5.2e-3", "6.5e-3", "1.3e-2", "2.6e-2"],
}
CAMERAS = {"VIS": (48.6, 37.6, 0.041), "IR": (24.0, 18.0, 0.075)}
# Two printed cells are not the rounding of 2 d tan(H/2) with the Table 1 FOV: 2*20*tan(24.3 deg) = 18.06
# (printed 18.0) and 2*10*tan(12 deg) = 4.251 (printed 4.2). They are within one unit of the last digit.
PAPER_OFF_BY_ONE_DIGIT = {("VIS", "width_m", 20), ("IR", "width_m", 10)}


def rounded_like(value, printed):
    """``value`` rounded to the significant digits of the printed string ``printed``; also the unit."""
    mantissa, _, exponent = printed.partition("e")
    scale = 10.0 ** int(exponent or 0)
    decimals = len(mantissa.partition(".")[2])
    return round(value / scale, decimals), float(mantissa), 10.0 ** -decimals


@pytest.mark.parametrize("camera,column", sorted(TABLE2))
def test_table2_to_its_printed_digits(camera, column):
    rows = fov_table(*CAMERAS[camera], DISTANCES)
    for row, printed in zip(rows, TABLE2[camera, column]):
        ours, paper, unit = rounded_like(row[column], printed)
        if (camera, column, row["distance_m"]) in PAPER_OFF_BY_ONE_DIGIT:
            assert abs(ours - paper) == pytest.approx(unit)
        else:
            assert ours == paper, (camera, column, row["distance_m"], row[column], printed)


def test_recommended_distance_is_about_4_m_for_the_visible_cameras():
    sigma = rtk_sigma_m(3.0, 1.0, baseline_m=10.0)
    assert sigma == pytest.approx(3.01e-3)
    assert recommended_distance_m(sigma, 0.041) == pytest.approx(4.2, abs=0.05)
    assert recommended_distance_m(3e-3, 0.041) == pytest.approx(3e-3 / np.radians(0.041))
    assert plan(hfov_deg=48.6, vfov_deg=37.6, ifov_deg=0.041, gps_sigma_mm=3, gps_ppm=1)[
        "recommended_distance_m"] == pytest.approx(4.2, abs=0.05)


def test_grid_covers_the_fov_fraction_symmetrically():
    assert grid_shape(15, 48.6, 37.6) == (5, 3)
    assert grid_shape(8, 24, 18) == (4, 2)
    b = grid_directions(15, 48.6, 37.6, spread=1.0)
    np.testing.assert_allclose(np.linalg.norm(b, axis=1), 1)
    np.testing.assert_allclose(b[:, 1:].sum(0), 0, atol=1e-15)
    np.testing.assert_allclose(np.abs(b[:, 1] / b[:, 0]).max(), np.tan(np.radians(24.3)))
    np.testing.assert_allclose(np.abs(b[:, 2] / b[:, 0]).max(), np.tan(np.radians(18.8)))


def closed_form_symmetric_grid(b, d, sigma_gps, sigma_cam):
    """Linearised equal-weight q-method (Shuster) for a grid symmetric in y and z on the plane at d: the
    per-point GPS error sigma/rho_i across each line of sight gives P = F^-1 [sum sigma_i^2 (I - b b^T)] F^-1
    with F = sum (I - b b^T) diagonal; a camera-position error e shifts every line of sight by
    -(I - b b^T) e / rho_i: dtheta = F^-1 [c x] e, c = sum b_i / rho_i along x. Returns the 1-sigma
    (rad) of the small rotations about the cam axes (x = roll, y = pitch, z = yaw)."""
    rho = d / b[:, 0]
    f = (1 - b ** 2).sum(0)                                          # diag of F, (roll, pitch, yaw)
    per_point = np.sqrt(((sigma_gps / rho[:, None]) ** 2 * (1 - b ** 2)).sum(0)) / f
    cx = (b[:, 0] / rho).sum()
    common = np.array([0.0, sigma_cam * cx / f[1], sigma_cam * cx / f[2]])
    return per_point, common


KW = dict(hfov_deg=48.6, vfov_deg=37.6, ifov_deg=0.041)


@pytest.mark.parametrize("n", [8, 15, 60])
def test_error_model_matches_the_closed_form_for_a_symmetric_grid(n):
    # the planner propagates through the session's error model (finite differences of the whole chain);
    # for a camera aligned with the level body frame it must equal Shuster's closed form
    b = grid_directions(n, 48.6, 37.6)
    rows = predict_sigma(distances_m=[4.0, 10.0], points=[n], target_sigma_m=3e-3, camera_sigma_m=3e-3,
                         pixel_sigma_px=0.0, ahrs_bias_sigma_deg=0.0, weights="equal", **KW)
    for row, d in zip(rows, [4.0, 10.0]):
        per_point, common = closed_form_symmetric_grid(b, d, 3e-3, 3e-3)
        np.testing.assert_allclose(row["sigma_by_source_deg"]["target_gps"], np.degrees(per_point[::-1]), rtol=1e-4)
        np.testing.assert_allclose(row["sigma_by_source_deg"]["camera_gps"], np.degrees(common[::-1]), rtol=1e-4,
                                   atol=1e-9)


def test_anisotropic_rtk_sigma_matches_the_closed_form():
    # RTK vertical sigma twice the horizontal (typical). Closed form (camera along the level body axes,
    # heading north, so cam = body = NED up to the axis names): the target error e_i ~ N(0, C), C =
    # diag(h^2, h^2, v^2) in NED, turns line of sight i by b_i x e_i / rho_i, so the small rotation of the
    # equal-weight solution has P = F^-1 [sum [b_i x] C [b_i x]^T / rho_i^2] F^-1, F = sum (I - b_i b_i^T).
    h, v, d = 3e-3, 6e-3, 4.0
    b = grid_directions(15, 48.6, 37.6)
    rho = d / b[:, 0]
    cross = np.array([[[0, -z, y], [z, 0, -x], [-y, x, 0]] for x, y, z in b])
    F_inv = np.linalg.inv(sum(np.eye(3) - np.outer(u, u) for u in b))
    inner = sum(c @ np.diag([h * h, h * h, v * v]) @ c.T / r ** 2 for c, r in zip(cross, rho))
    expected = np.degrees(np.sqrt(np.diag(F_inv @ inner @ F_inv)))[::-1]      # (yaw, pitch, roll)
    row = predict_sigma(distances_m=[d], points=[15], target_sigma_m=(h, v), camera_sigma_m=0.0, pixel_sigma_px=0.0,
                        ahrs_bias_sigma_deg=0.0, weights="equal", **KW)[0]
    np.testing.assert_allclose(row["sigma_by_source_deg"]["target_gps"], expected, rtol=1e-4)
    iso = predict_sigma(distances_m=[d], points=[15], target_sigma_m=h, camera_sigma_m=0.0, pixel_sigma_px=0.0,
                        ahrs_bias_sigma_deg=0.0, weights="equal", **KW)[0]["sigma_by_source_deg"]["target_gps"]
    assert row["sigma_by_source_deg"]["target_gps"][1] > 1.8 * iso[1]          # the vertical part drives pitch


def sigmas(rows, source):
    return np.array([r["sigma_by_source_deg"][source] for r in rows])   # (rows, 3) yaw pitch roll


def test_per_point_part_scales_like_1_over_d_and_1_over_sqrt_n_common_mode_does_not():
    kw = dict(target_sigma_m=3e-3, spread=0.8, weights="equal", **KW)
    rows = predict_sigma(distances_m=[4.0, 8.0], points=[15, 60, 240], **kw)
    by = {(r["distance_m"], r["points"]): i for i, r in enumerate(rows)}
    gps, cam = sigmas(rows, "target_gps"), sigmas(rows, "camera_gps")
    for n in (15, 60, 240):
        np.testing.assert_allclose(gps[by[8.0, n]], gps[by[4.0, n]] / 2, rtol=1e-5)    # 1/d
    # yaw and pitch: x4 points -> /2 (the grid's shape changes a little with N, hence 10 %)
    np.testing.assert_allclose(gps[by[4.0, 60], :2], gps[by[4.0, 15], :2] / 2, rtol=0.1)
    np.testing.assert_allclose(gps[by[4.0, 240], :2], gps[by[4.0, 60], :2] / 2, rtol=0.1)
    # the camera survey error does not average out: same size for 15 and 240 points, ~ sigma_cam / d
    np.testing.assert_allclose(cam[by[4.0, 240], :2], cam[by[4.0, 15], :2], rtol=0.1)
    assert cam[by[4.0, 15], 0] == pytest.approx(np.degrees(3e-3 / 4.0), rel=0.15)
    # AHRS bias adds directly (level aircraft, camera along the body axes), declination to yaw only
    rows = predict_sigma(distances_m=[4.0], points=[15], ahrs_bias_sigma_deg=(0.2, 0.1, 0.05),
                         declination_sigma_deg=0.3, **kw)
    np.testing.assert_allclose(rows[0]["sigma_by_source_deg"]["ahrs_bias"], [0.2, 0.1, 0.05], rtol=1e-6)
    np.testing.assert_allclose(rows[0]["sigma_by_source_deg"]["declination"], [0.3, 0, 0], rtol=1e-6, atol=1e-9)
    assert rows[0]["dominant_source"] == "declination"
    total = np.sqrt((sigmas(rows, "target_gps") ** 2 + sigmas(rows, "pixel") ** 2
                     + sigmas(rows, "camera_gps") ** 2 + [[0.2 ** 2 + 0.3 ** 2, 0.01, 0.05 ** 2]]))
    np.testing.assert_allclose([rows[0][f"sigma_{a}_deg"] for a in ("yaw", "pitch", "roll")], total[0], rtol=1e-6)


@pytest.mark.parametrize("nominal", [(0.0, -89.0, 0.0), (55.0, -20.0, 3.0)], ids=["nadir", "oblique"])
def test_heading_error_passes_into_the_camera_yaw_at_any_mounting(nominal):
    # a heading error d of the aircraft (body rotated about the NED down axis) gives, for ANY mounting,
    # M_cam_body' = M321(yaw, pitch, roll) R3(d) = M321(yaw + d, pitch, roll): exactly a yaw error.
    rows = predict_sigma(distances_m=[4.0, 8.0], points=[15], target_sigma_m=1e-6, camera_sigma_m=0.0,
                         pixel_sigma_px=0.0, ahrs_bias_sigma_deg=(0.2, 0.0, 0.0), nominal_ypr_deg=nominal, **KW)
    for r in rows:
        np.testing.assert_allclose(r["sigma_by_source_deg"]["ahrs_bias"], [0.2, 0.0, 0.0], rtol=1e-6, atol=1e-8)


def test_cli_plan_json(tmp_path, capsys):
    out = tmp_path / "plan.json"
    assert main(["plan", "--fov-deg", "48.6", "37.6", "--ifov-deg", "0.041", "--gps-sigma-mm", "3",
                 "--gps-ppm", "1", "--points", "8,15", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "recommended" in text and "dominant" in text
    result = json.loads(out.read_text())
    assert [r["distance_m"] for r in result["rows"]] == DISTANCES
    assert set(result["rows"][0]) == {"distance_m", "width_m", "height_m", "ifov_m"}
    assert result["recommended_distance_m"] == pytest.approx(4.2, abs=0.05)
    assert len(result["predicted"]) == 10
    keys = {"distance_m", "points", "sigma_yaw_deg", "sigma_pitch_deg", "sigma_roll_deg", "dominant_source"}
    assert keys <= set(result["predicted"][0])
    assert {r["points"] for r in result["predicted"]} == {8, 15}


def test_cli_plan_rejects_bad_input(capsys):
    assert main(["plan", "--fov-deg", "48.6", "37.6", "--ifov-deg", "0.041", "--gps-sigma-mm", "3",
                 "--gps-ppm", "1", "--distances", "2,x"]) == 2
    assert "--distances" in capsys.readouterr().err


# ---------------------------------------------------------------------------------------------------
# The planner's prediction against what a session then gives: simulated session folders solved by the
# pipeline (pixels.csv: the true pixel + the declared pixel noise, so no image extraction), compared on
# their analytic sigma (deterministic given the geometry: no seed luck).

def solved_sigma(tmp_path, cam_id, seed=1, **overrides):
    """(the solved camera's analytic 1-sigma (yaw, pitch, roll) deg and points used, the SimConfig)."""
    from boresight.estimate.pipeline import solve_session
    from boresight.simulate import make_config, simulate_session

    folder = tmp_path / f"{cam_id}-{seed}"
    truth = simulate_session(folder, preset="paper", seed=seed, camera_ids=(cam_id,), **overrides)
    rng = np.random.default_rng(seed)
    sigma_px = truth["noise_model"]["pixel"]["declared_sigma_px"]
    rows = ["acquisition,camera,u_px,v_px"]
    for acq in truth["acquisitions"]:
        img = acq["images"].get(cam_id)
        if img:
            u, v = np.array([img["u_px"], img["v_px"]]) + sigma_px * rng.standard_normal(2)
            rows.append(f"{acq['id']},{cam_id},{u:.4f},{v:.4f}")
    (folder / "pixels.csv").write_text("\n".join(rows) + "\n")
    cam = solve_session(folder).cameras[cam_id]
    return np.array([cam.uncertainty.sigma_deg[a] for a in ("yaw", "pitch", "roll")]), cam.n_used, \
        make_config("paper", camera_ids=(cam_id,), **overrides)


def planner_inputs_of(cfg):
    """The planner's inputs for the simulator's set-up, from the SimConfig: the camera's pinhole FOV and its
    IFOV (1 / fx), the grid (its pixel extent undistorted to the pinhole's tan(angle), as a fraction of the
    FOV), the RTK sigmas (horizontal = East, vertical = Up), the survey, the AHRS bias, the noise of a window's
    mean (per-sample sd / sqrt(samples in the 20 s window at 20 Hz, ends included)), declination, pixel."""
    from boresight.geometry.camera import pixel_to_cam

    cam = cfg.cameras[0]
    intr = cam.intrinsics()
    cx, cy = intr.K[0, 2], intr.K[1, 2]
    bh = pixel_to_cam(np.array([cx + cfg.grid_fill * cam.width / 2, cy]), intr)
    bv = pixel_to_cam(np.array([cx, cy + cfg.grid_fill * cam.height / 2]), intr)
    spread = (bh[1] / bh[0] / np.tan(np.radians(cam.fov_deg[0] / 2))
              + bv[2] / bv[0] / np.tan(np.radians(cam.fov_deg[1] / 2))) / 2
    samples = int(round(cfg.window_s * cfg.ahrs_rate_hz)) + 1
    return dict(hfov_deg=cam.fov_deg[0], vfov_deg=cam.fov_deg[1], ifov_deg=float(np.degrees(1 / intr.K[0, 0])),
                distance_m=cfg.distance_m, points=cam.grid[0] * cam.grid[1],
                target_sigma_m=(cfg.target_sigma_enu_m[0], cfg.target_sigma_enu_m[2]),
                camera_sigma_m=(cfg.camera_survey_sigma_m, cfg.camera_survey_sigma_m),
                pixel_sigma_px=cfg.pixel_sigma_px, ahrs_bias_sigma_deg=cfg.ahrs_bias_sigma_deg,
                ahrs_noise_sigma_deg=np.array(cfg.ahrs_noise_sigma_deg) / np.sqrt(samples),
                declination_sigma_deg=cfg.declination_sigma_deg, spread=spread)


PAPER_RTK = dict(target_sigma_enu_m=(0.003, 0.003, 0.0048), camera_survey_sigma_m=0.004)   # vertical 1.6 x
CASES = {
    "pan-paper": ("pan", PAPER_RTK),
    "ir-paper": ("ir", PAPER_RTK),
    "colour-8m-gps": ("colour", dict(distance_m=8.0, target_sigma_enu_m=(0.01, 0.01, 0.03), pixel_sigma_px=0.5,
                                     ahrs_bias_sigma_deg=(0.02, 0.01, 0.01), declination_sigma_deg=0.0)),
    "pan-2.5m-heading-300": ("pan", dict(distance_m=2.5, target_sigma_enu_m=(0.01, 0.01, 0.03), heading_deg=300.0,
                                         pitch_deg=3.0, roll_deg=2.0, ahrs_bias_sigma_deg=(0.01, 0.01, 0.01),
                                         declination_sigma_deg=0.0)),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(CASES))
def test_planner_predicts_the_sigma_a_solved_session_gives(tmp_path, case):
    cam_id, overrides = CASES[case]
    solved, n_used, cfg = solved_sigma(tmp_path, cam_id, **overrides)
    kw = planner_inputs_of(cfg)
    assert n_used == kw["points"]
    row = predict_sigma(**{k: v for k, v in kw.items() if k not in ("distance_m", "points")},
                        distances_m=[kw["distance_m"]], points=[kw["points"]])[0]
    planned = np.array([row[f"sigma_{a}_deg"] for a in ("yaw", "pitch", "roll")])
    # measured (22 Dec 2026): within 0.68 % per angle on these cases (ir-paper; the others 0.01-0.31 %: grid
    # jitter, distortion, attitude, window means); 2 % is 3x the worst
    np.testing.assert_allclose(planned, solved, rtol=0.02)


# ---------------------------------------------------------------------------------------------------
# The planner's estimator: the error-model weighting of a solve, its Jacobians linearised

@pytest.mark.parametrize("weights", ["equal", "error-model"])
@pytest.mark.parametrize("nominal", [(0.0, 0.0, 0.0), (55.0, -20.0, 3.0), (10.0, -80.0, 5.0)])
def test_linear_jacobians_equal_the_error_models_re_solved_ones(weights, nominal):
    from boresight.estimate.predict import jacobians_with_axes, linear_jacobians
    from boresight.planning.single import layout_observations

    obs, M, _ = layout_observations(distance_m=4.0, points=15, target_sigma_m=(3e-3, 5e-3), pixel_sigma_px=0.3,
                                    ahrs_noise_sigma_deg=(0.01, 0.002, 0.002), nominal_ypr_deg=nominal,
                                    weights=weights, **KW)
    J, Ja = linear_jacobians(obs, M)
    ref, ref_a = jacobians_with_axes(obs, M)            # every perturbation re-solved by the estimator
    for k in ref:
        scale = max(np.abs(ref[k]).max(), 1e-12)
        np.testing.assert_allclose(J[k], ref[k], atol=2e-6 * scale, err_msg=k)
        np.testing.assert_allclose(Ja[k], ref_a[k], atol=2e-6 * max(np.abs(ref_a[k]).max(), 1e-12), err_msg=k)


def test_error_model_weighting_matches_the_generalised_least_squares_closed_form():
    # target GPS only (vertical twice the horizontal), camera along the level body axes heading north (cam =
    # body = NED up to names): point i's tangent-plane residual is e_i = -E_i d_i / rho_i, covariance C_i =
    # E_i C E_i^T / rho_i^2; the GLS estimate's small rotation has P = (sum G_i^T C_i^-1 G_i)^-1 with
    # G_i = E_i [b_i x] (any orthonormal basis E_i of the plane normal to b_i: P does not depend on it)
    h, v, d = 3e-3, 6e-3, 4.0
    b = grid_directions(15, 48.6, 37.6)
    rho = d / b[:, 0]
    C = np.diag([h * h, h * h, v * v])
    info = np.zeros((3, 3))
    for u, r in zip(b, rho):
        E = np.linalg.svd(np.eye(3) - np.outer(u, u))[0][:, :2].T              # (2, 3) orthonormal, normal to u
        G = E @ np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
        info += G.T @ np.linalg.inv(E @ C @ E.T / r ** 2) @ G
    expected = np.degrees(np.sqrt(np.diag(np.linalg.inv(info))))[::-1]      # (yaw, pitch, roll)
    row = predict_sigma(distances_m=[d], points=[15], target_sigma_m=(h, v), camera_sigma_m=0.0, pixel_sigma_px=0.0,
                        ahrs_bias_sigma_deg=0.0, **KW)[0]
    np.testing.assert_allclose(row["sigma_by_source_deg"]["target_gps"], expected, rtol=1e-4)
    equal = predict_sigma(distances_m=[d], points=[15], target_sigma_m=(h, v), camera_sigma_m=0.0, pixel_sigma_px=0.0,
                          ahrs_bias_sigma_deg=0.0, weights="equal", **KW)[0]["sigma_by_source_deg"]["target_gps"]
    assert np.all(np.array(row["sigma_by_source_deg"]["target_gps"]) <= np.array(equal) * (1 + 1e-9))


def test_ahrs_window_noise_and_weights_are_planning_inputs(tmp_path, capsys):
    from boresight.planning.single import planning_inputs

    inp = planning_inputs(gps_sigma_mm=3, gps_ppm=1, ahrs_noise_sigma_deg=[0.003, 0.001, 0.001], weights="equal",
                          **KW)
    assert inp["model"]["ahrs_noise_sigma_deg"] == (0.003, 0.001, 0.001) and inp["model"]["weights"] == "equal"
    with pytest.raises(InputError, match="weights"):
        planning_inputs(gps_sigma_mm=3, gps_ppm=1, weights="optimal", **KW)
    out = tmp_path / "p.json"
    argv = ["plan", "--fov-deg", "48.6", "37.6", "--ifov-deg", "0.041", "--gps-sigma-mm", "3", "--gps-ppm", "1",
            "--pixel-sigma-px", "0", "--distances", "4", "--json", str(out)]
    assert main(argv + ["--ahrs-noise-sigma-deg", "0.05"]) == 0
    noisy = json.loads(out.read_text())["predicted"][0]["sigma_by_source_deg"]["ahrs_noise"]
    assert main(argv) == 0
    assert json.loads(out.read_text())["predicted"][0]["sigma_by_source_deg"]["ahrs_noise"] == [0.0, 0.0, 0.0]
    assert min(noisy) > 0.05 / np.sqrt(15) / 2                               # per point: shrinks like 1/sqrt(N)
    capsys.readouterr()
    assert main(argv + ["--ahrs-noise-sigma-deg", "1", "2"]) == 2
    assert "--ahrs-noise-sigma-deg" in capsys.readouterr().err


def test_cli_plan_says_how_many_headings_reach_a_target_sigma(tmp_path, capsys):
    out = tmp_path / "p.json"
    assert main(["plan", "--fov-deg", "48.6", "37.6", "--ifov-deg", "0.041", "--gps-sigma-mm", "3", "--gps-ppm", "1",
                 "--ahrs-bias-sigma-deg", "0.2", "0", "0", "--required-yaw-sigma-deg", "0.1", "--json", str(out)]) == 0
    assert "session(s) on different headings reach yaw 1-sigma 0.1 deg" in capsys.readouterr().out
    (h,) = json.loads(out.read_text())["headings"]
    k, rest = h["headings"]["headings"], h["headings"]["floor_deg"]
    assert h["headings"]["heading_part_deg"] == pytest.approx(0.2, rel=1e-6)
    assert k == int(np.ceil(0.04 / (0.01 - rest ** 2)))
    assert h["headings"]["required_yaw_sigma_deg"] == 0.1


def test_cli_plan_old_option_spellings_warn_and_mean_the_same(tmp_path, capsys):
    """--ahrs-sigma-deg and --target-sigma-deg, renamed --ahrs-bias-sigma-deg (as import-rosbag and [errors]
    ahrs_bias_sigma_deg) and --required-yaw-sigma-deg, still work for one release, with a warning."""
    base = ["plan", "--fov-deg", "48.6", "37.6", "--ifov-deg", "0.041", "--gps-sigma-mm", "3"]
    new, old = tmp_path / "new.json", tmp_path / "old.json"
    assert main(base + ["--ahrs-bias-sigma-deg", "0.2", "--required-yaw-sigma-deg", "0.1", "--json", str(new)]) == 0
    assert "deprecated" not in capsys.readouterr().err
    assert main(base + ["--ahrs-sigma-deg", "0.2", "--target-sigma-deg", "0.1", "--json", str(old)]) == 0
    err = capsys.readouterr().err
    assert "--ahrs-sigma-deg is deprecated, use --ahrs-bias-sigma-deg" in err
    assert "--target-sigma-deg is deprecated, use --required-yaw-sigma-deg" in err
    assert json.loads(old.read_text()) == json.loads(new.read_text())
    assert "--target-sigma-deg" not in capsys.readouterr().out
    assert main(base + ["--ahrs-sigma-deg", "-1"]) == 2               # checked as the new one, named as typed
    assert "--ahrs-sigma-deg: -1: expected a number in [0, 10] deg" in capsys.readouterr().err


# ---------------------------------------------------------------------------------------------------
# The Monte Carlo and emcee checks of the sweeps

def test_standard_error_of_the_sd_is_calibrated():
    from boresight.planning.checks import sd_standard_error

    rng = np.random.default_rng(0)
    x = np.stack([rng.standard_normal((300, 500)), rng.laplace(size=(300, 500))], -1)   # normal, kurtosis 6
    s, se = np.array([sd_standard_error(xi) for xi in x]).transpose(1, 0, 2)
    np.testing.assert_allclose(se.mean(0), s.std(0), rtol=0.15)
    assert se[:, 0].mean() == pytest.approx(1 / np.sqrt(2 * 500), rel=0.05)             # normal: sd / sqrt(2 n)
    assert se[:, 1].mean() > 1.5 * se[:, 0].mean()                                      # heavier tail, wider


@pytest.mark.slow
def test_monte_carlo_agrees_with_the_analytic_sigma_and_parts_where_the_model_is_not_linear():
    from boresight.planning.checks import monte_carlo_sweep, parted
    from boresight.planning.single import planning_inputs

    m = planning_inputs(gps_sigma_mm=3, gps_ppm=0, ahrs_bias_sigma_deg=0.0, camera_sigma_mm=0, **KW)["model"]
    mc = monte_carlo_sweep(m, "target_sigma_m", [0.003, 0.6], distance_m=1.0, points=15, n_trials=2000, seed=3)
    # 3 mm at 1 m: linear; 0.6 m at 1 m (30 deg per point): the first-order sigma is far off
    assert not mc["parted"][0].any() and np.abs(mc["z"][0]).max() < 3
    assert mc["parted"][1].all() and np.all(mc["mc_sd_deg"][1] > mc["analytic_deg"][1])
    np.testing.assert_allclose(mc["mc_sd_se_deg"][0], mc["mc_sd_deg"][0] / np.sqrt(2 * 2000), rtol=0.15)
    assert len(parted(mc, label="RTK", unit="m")) == 3 and "roll at RTK 0.6 m" in parted(mc, label="RTK", unit="m")[2]


@pytest.mark.slow
def test_posterior_width_of_one_simulated_session_is_the_analytic_sigma():
    from boresight.planning.checks import posterior_widths
    from boresight.planning.single import planning_inputs

    m = planning_inputs(gps_sigma_mm=3, gps_ppm=1, ahrs_bias_sigma_deg=[0.1, 0.05, 0.05], declination_sigma_deg=0.05,
                        **KW)["model"]
    post = posterior_widths(m, [2.0, 8.0], points=15, n_steps=600, seed=2)
    assert not post["parted"].any()
    np.testing.assert_allclose(post["posterior_sd_deg"], post["analytic_deg"], rtol=0.15)


@pytest.mark.slow
def test_report_says_where_the_monte_carlo_parts_from_the_analytic_curve():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from boresight.planning.checks import monte_carlo_sweep
    from boresight.planning.single import planning_inputs, sweep
    from boresight.reports import planning_report as R

    m = planning_inputs(gps_sigma_mm=3, gps_ppm=0, ahrs_bias_sigma_deg=0.0, camera_sigma_mm=0, **KW)["model"]
    kw = dict(distance_m=1.0, points=15, n_trials=1000, seed=3)
    good, bad = (monte_carlo_sweep(m, "target_sigma_m", v, **kw) for v in ([0.003, 0.01], [0.003, 0.6]))
    assert "agree with the analytic curve within 3 standard errors everywhere" in R.checks_html(good, label="RTK")
    text = R.checks_html(bad, label="RTK", unit="mm", scale=1e3)
    assert "part" in text and "roll at RTK 600 mm" in text and "RTK 3 mm" not in text
    fig = R.plot_sweep(sweep(m, "target_sigma_m", np.geomspace(0.003, 0.6, 5), distance_m=1.0, points=15),
                       xlabel="RTK (m)")
    R.overlay_checks(fig, bad)
    labels = fig.axes[-1].get_legend_handles_labels()[1]
    assert "Monte Carlo sd (1000 trials)" in labels and "Monte Carlo sd: parts from the analytic curve" in labels
    plt.close(fig)
