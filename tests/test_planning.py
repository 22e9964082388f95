"""Planning: the paper's Table 2 to its printed digits, the 4 m recommendation, the error model, the CLI."""

import json

import numpy as np
import pytest

from boresight.cli import main
from boresight.planning import (
    fov_table,
    gps_sigma_m,
    grid_directions,
    grid_shape,
    plan,
    predict_sigma,
    recommended_distance_m,
    source_covariances,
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
    sigma = gps_sigma_m(3.0, 1.0, baseline_m=10.0)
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
    """For a grid symmetric in y and z, F is diagonal and c = sum b_i / rho_i lies along x."""
    rho = d / b[:, 0]
    f = (1 - b ** 2).sum(0)                                          # diag of F, (roll, pitch, yaw)
    per_point = np.sqrt(((sigma_gps / rho[:, None]) ** 2 * (1 - b ** 2)).sum(0)) / f
    cx = (b[:, 0] / rho).sum()
    common = np.array([0.0, sigma_cam * cx / f[1], sigma_cam * cx / f[2]])
    return per_point, common


@pytest.mark.parametrize("n", [8, 15, 60])
def test_error_model_matches_the_closed_form_for_a_symmetric_grid(n):
    b = grid_directions(n, 48.6, 37.6)
    cov = source_covariances(b, [4.0, 10.0], gps_sigma_m=3e-3, pixel_sigma_rad=0.0, camera_sigma_m=3e-3)
    for i, d in enumerate([4.0, 10.0]):
        per_point, common = closed_form_symmetric_grid(b, d, 3e-3, 3e-3)
        np.testing.assert_allclose(np.sqrt(np.diag(cov["target_gps"][i])), per_point, rtol=1e-12)
        np.testing.assert_allclose(np.sqrt(np.diag(cov["camera_survey"][i])), common, rtol=1e-12, atol=1e-18)
        assert np.abs(cov["target_gps"][i] - np.diag(np.diag(cov["target_gps"][i]))).max() < 1e-20


def sigmas(rows, source):
    return np.array([r["sigma_by_source_deg"][source] for r in rows])   # (rows, 3) yaw pitch roll


def test_per_point_part_scales_like_1_over_d_and_1_over_sqrt_n_common_mode_does_not():
    kw = dict(hfov_deg=48.6, vfov_deg=37.6, ifov_deg=0.041, gps_sigma_m=3e-3, spread=0.8)
    rows = predict_sigma(distances_m=[4.0, 8.0], points=[15, 60, 240], **kw)
    by = {(r["distance_m"], r["points"]): i for i, r in enumerate(rows)}
    gps, cam = sigmas(rows, "target_gps"), sigmas(rows, "camera_survey")
    for n in (15, 60, 240):
        np.testing.assert_allclose(gps[by[8.0, n]], gps[by[4.0, n]] / 2, rtol=1e-12)    # exactly 1/d
    # yaw and pitch: x4 points -> /2 (the grid's shape changes a little with N, hence 10 %)
    np.testing.assert_allclose(gps[by[4.0, 60], :2], gps[by[4.0, 15], :2] / 2, rtol=0.1)
    np.testing.assert_allclose(gps[by[4.0, 240], :2], gps[by[4.0, 60], :2] / 2, rtol=0.1)
    # the camera survey error does not average out: same size for 15 and 240 points, ~ sigma_cam / d
    np.testing.assert_allclose(cam[by[4.0, 240], :2], cam[by[4.0, 15], :2], rtol=0.1)
    assert cam[by[4.0, 15], 0] == pytest.approx(np.degrees(3e-3 / 4.0), rel=0.15)
    # AHRS adds directly, declination to yaw only
    rows = predict_sigma(distances_m=[4.0], points=[15], ahrs_sigma_deg=(0.2, 0.1, 0.05),
                         declination_sigma_deg=0.3, **kw)
    np.testing.assert_allclose(rows[0]["sigma_by_source_deg"]["ahrs"], [0.2, 0.1, 0.05])
    np.testing.assert_allclose(rows[0]["sigma_by_source_deg"]["declination"], [0.3, 0, 0])
    assert rows[0]["dominant_source"] == "declination"
    total = np.sqrt((sigmas(rows, "target_gps") ** 2 + sigmas(rows, "pixel") ** 2
                     + sigmas(rows, "camera_survey") ** 2 + [[0.2 ** 2 + 0.3 ** 2, 0.01, 0.05 ** 2]]))
    np.testing.assert_allclose([rows[0][f"sigma_{a}_deg"] for a in ("yaw", "pitch", "roll")], total[0])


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
