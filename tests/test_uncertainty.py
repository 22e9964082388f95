"""The error model against closed forms (Shuster's covariance, common-mode heading) and Monte Carlo."""

import dataclasses

import numpy as np
import pytest

from boresight.estimate.error_model import chi_square, monte_carlo, normalised_residuals
from boresight.estimate.observations import CameraObservations
from boresight.estimate.predict import analytic_covariance
from boresight.estimate.qmethod import q_method
from boresight.geometry.attitude import M321
from boresight.geometry.camera import Intrinsics, cam_to_pixel
from boresight.geometry.geodesy import M_ned_ecef, geodetic_to_ecef

LAT, LON = np.radians(41.116), np.radians(14.178)
INTR = Intrinsics(1280, 960, np.array([[1417.0, 0, 640], [0, 1410.0, 480], [0, 0, 1]]), np.zeros(5))


def make_obs(ypr_cam_deg=(0.0, 0.0, 0.0), ypr_body_deg=(0.0, 0.0, 0.0), n_az=5, n_el=3, half_fov_deg=(20, 15),
             distance_m=4.0, target_sigma_m=0.0, camera_sigma_m=0.0, noise_deg=(0.0, 0.0, 0.0)):
    """Noise-free observations of a grid of targets (exact b_cam)."""
    cam = geodetic_to_ecef(LAT, LON, 70.0)
    M_body_ned = M321(*np.radians(ypr_body_deg))
    M_cam_body = M321(*np.radians(ypr_cam_deg))
    az, el = np.meshgrid(np.radians(np.linspace(-half_fov_deg[0], half_fov_deg[0], n_az)),
                         np.radians(np.linspace(-half_fov_deg[1], half_fov_deg[1], n_el)))
    b = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), -np.sin(el)], -1).reshape(-1, 3)
    r_body = b @ M_cam_body  # rows: M_cam_body.T @ b
    d_ecef = distance_m * r_body @ M_body_ned @ M_ned_ecef(LAT, LON)
    n = len(b)
    obs = CameraObservations(
        camera_id="c", acquisition_ids=tuple(str(i) for i in range(n)), uv_px=cam_to_pixel(b, INTR), b_cam=b,
        target_ecef_m=cam + d_ecef, target_cov_ecef_m2=np.tile(np.eye(3) * target_sigma_m ** 2, (n, 1, 1)),
        camera_ecef_m=cam, camera_cov_ecef_m2=np.eye(3) * camera_sigma_m ** 2,
        ypr_body_ned_rad=np.tile(np.radians(ypr_body_deg), (n, 1)),
        ypr_noise_sigma_rad=np.tile(np.radians(noise_deg), (n, 1)), lat_rad=LAT, lon_rad=LON, intrinsics=INTR)
    return obs, M_cam_body


def errors(obs, bias=(0.0, 0.0, 0.0), pixel=0.0):
    """The observations with the AHRS bias (deg) and pixel (px) 1-sigma of the error model set."""
    return dataclasses.replace(obs, ahrs_bias_sigma_deg=tuple(bias), pixel_sigma_px=pixel)


def test_target_noise_matches_shusters_covariance():
    # isotropic target error sigma at distance d: angular noise sigma/d perpendicular to each line of sight;
    # Shuster: P_phi = s^2 (sum (I - b b^T))^-1, and for a near-identity mounting (roll, pitch, yaw) ~ phi.
    s = 0.01
    obs, M = make_obs(target_sigma_m=s)
    cov, parts = analytic_covariance(obs, M)
    F = sum(np.eye(3) - np.outer(b, b) for b in obs.b_cam)
    P = (s / 4.0) ** 2 * np.linalg.inv(F)
    expected = P[::-1, ::-1]  # (x, y, z) -> (yaw, pitch, roll) = (z, y, x)
    np.testing.assert_allclose(cov, expected, rtol=1e-5, atol=1e-12)        # measured 3e-7
    assert np.allclose(parts["pixel"], 0) and np.allclose(parts["ahrs_bias"], 0)


def test_heading_bias_passes_straight_into_yaw_and_does_not_shrink_with_points():
    for n_az in (3, 9):
        obs, M = make_obs(n_az=n_az)
        cov, parts = analytic_covariance(errors(obs, bias=(0.1, 0.0, 0.0)), M)
        assert np.degrees(np.sqrt(cov[0, 0])) == pytest.approx(0.1, rel=1e-9)     # measured 7e-12
        assert np.degrees(np.sqrt(cov[1, 1])) < 1e-6


def test_camera_position_error_is_common_mode():
    # a 1 cm camera survey error at 4 m moves every line of sight alike: ~ 0.01/4 rad in yaw and pitch,
    # whatever the number of points
    sig = []
    for n in (3, 7):
        obs, M = make_obs(n_az=n, n_el=n, half_fov_deg=(5, 4), camera_sigma_m=0.01)
        cov, _ = analytic_covariance(obs, M)
        sig.append(np.degrees(np.sqrt(np.diag(cov))))
    assert sig[0][0] == pytest.approx(np.degrees(0.01 / 4), rel=0.005)    # measured 9e-4
    assert sig[1][0] == pytest.approx(sig[0][0], rel=0.002)           # measured 3e-4


def test_analytic_and_monte_carlo_agree_within_the_monte_carlos_own_spread():
    obs, M = make_obs(ypr_cam_deg=(-3.94, 0.06, -1.06), ypr_body_deg=(123.4, 0.8, -0.4), target_sigma_m=0.01,
                      camera_sigma_m=0.004, noise_deg=(0.01, 0.003, 0.003))
    obs = errors(dataclasses.replace(obs, declination_sigma_deg=0.05), bias=(0.1, 0.05, 0.05), pixel=0.2)
    cov, _ = analytic_covariance(obs, M)
    draws = monte_carlo(obs, M, 20_000, seed=1)
    # the Monte Carlo's own sd of a sigma is 0.5 % (20 000 draws); the first-order propagation is within 0.09 %
    np.testing.assert_allclose(draws.std(axis=0), np.sqrt(np.diag(cov)), rtol=0.025)


def test_residuals_normalise_to_unit_variance_under_the_model():
    s = 0.01
    obs, M_true = make_obs(target_sigma_m=s, n_az=9, n_el=7)
    rng = np.random.default_rng(5)
    chi = []
    for _ in range(40):
        shifted = obs.target_ecef_m + rng.normal(scale=s, size=obs.target_ecef_m.shape)
        noisy = CameraObservations(**{**obs.__dict__, "target_ecef_m": shifted})
        from boresight.estimate.observations import line_of_sight_body
        r = line_of_sight_body(noisy.target_ecef_m, noisy.camera_ecef_m, noisy.ypr_body_ned_rad, LAT, LON)
        M = q_method(noisy.b_cam, r)
        chi.append(chi_square(noisy, M)["variance_factor"])
        assert normalised_residuals(noisy, M).shape == (obs.n,)
    assert np.mean(chi) == pytest.approx(1.0, abs=0.1)


def test_principal_point_uncertainty_moves_yaw_and_pitch_by_sigma_over_f():
    # a principal-point error dcx moves every line of sight by dcx / fx rad in azimuth (closed form near the
    # optical axis), i.e. the camera yaw; dcy likewise the pitch. Common to all points: no 1/sqrt(N).
    from dataclasses import replace
    obs, M = make_obs(half_fov_deg=(4, 3))
    sig = np.zeros(9)
    sig[2], sig[3] = 2.0, 1.0  # cx, cy (px)
    intr = replace(INTR, extra={"intrinsics_sigma": sig[None, :],
                                "intrinsics_sigma_names": "fx fy cx cy k1 k2 p1 p2 k3"})
    from boresight.estimate.error_model import intrinsics_sigma
    obs = dataclasses.replace(obs, intrinsics=intr, intrinsics_sigma=intrinsics_sigma(intr))
    cov, parts = analytic_covariance(obs, M)
    assert np.degrees(np.sqrt(parts["intrinsics"][0, 0])) == pytest.approx(np.degrees(2.0 / 1417.0), rel=0.005)
    assert np.degrees(np.sqrt(parts["intrinsics"][1, 1])) == pytest.approx(np.degrees(1.0 / 1410.0), rel=0.005)
    draws = monte_carlo(obs, M, 20_000, seed=3)
    np.testing.assert_allclose(draws.std(axis=0)[:2], np.sqrt(np.diag(cov))[:2], rtol=0.025)


def test_calibration_file_sigmas_reach_the_error_model(tmp_path):
    from pathlib import Path

    from boresight.estimate.error_model import INTRINSICS, intrinsics_sigma
    from boresight.formats.intrinsics import read_intrinsics
    from boresight.image.calibrate import calibrate_intrinsics, write_calibration

    images = sorted((Path(__file__).parent / "data" / "chessboard-7x5-320x240").glob("*.jpg"))
    res = calibrate_intrinsics(images, "chessboard", 7, 5, 25.0)
    write_calibration(tmp_path / "cam.yaml", res)
    np.testing.assert_allclose(intrinsics_sigma(read_intrinsics(tmp_path / "cam.yaml")),
                               [res.sigma[k] for k in INTRINSICS], rtol=1e-12)
    assert intrinsics_sigma(INTR).tolist() == [0.0] * 9  # a file without sigmas: no contribution
