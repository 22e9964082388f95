"""Calibration of the error model: over many simulated sessions the stated 1-sigma must be honest.

Sessions are drawn at the level of the window means (what the pipeline averages the files into), with
the noise model of the simulator's paper preset written out here independently of
``boresight.estimate.error_model``: target window-mean error N(0, C_enu) per acquisition, camera survey error,
one AHRS bias and one declination error per session, in-window AHRS noise of the means, pixel noise.
The analytic sigma of each angle must give normalised errors with mean square ~1 and 68% coverage.
"""

import numpy as np
import pytest
from _observations import write_noisy_pixels

from boresight.estimate.observations import CameraObservations, line_of_sight_body
from boresight.estimate.predict import analytic_covariance
from boresight.estimate.qmethod import q_method
from boresight.geometry.attitude import euler321_from_matrix, wrap_pi
from boresight.geometry.camera import pixel_to_cam
from boresight.geometry.geodesy import ecef_to_geodetic, enu_cov_to_ecef
from boresight.simulate import design_geometry, make_config

pytestmark = pytest.mark.slow  # end to end (docs/testing.md: make test-fast deselects it)

N_SESSIONS = 2000
TARGET_ENU_M = np.array([0.01, 0.01, 0.02])
CAMERA_M = 0.004
BIAS_DEG = np.array([0.1, 0.05, 0.05])
NOISE_OF_MEAN_DEG = np.array([0.05, 0.01, 0.01]) / np.sqrt(400)  # 20 Hz x 20 s windows
DECL_DEG = 0.05
PIXEL_PX = 0.1


def enu_to_ecef(v, lat, lon):
    s, c = np.sin, np.cos
    E = np.array([-s(lon), c(lon), 0.0])
    N = np.array([-s(lat) * c(lon), -s(lat) * s(lon), c(lat)])
    U = np.array([c(lat) * c(lon), c(lat) * s(lon), s(lat)])
    return v[..., :1] * E + v[..., 1:2] * N + v[..., 2:3] * U


@pytest.mark.parametrize("cam_index", [0, 1, 2], ids=["pan", "colour", "ir"])
def test_normalised_errors_have_unit_mean_square_and_68_percent_coverage(cam_index):
    cfg = make_config("paper")
    geo = design_geometry(cfg, np.random.default_rng(11))
    cam = cfg.cameras[cam_index]
    intr = cam.intrinsics()
    seen = geo["seen"][:, cam_index]
    target = geo["target_ecef_m"][seen]
    uv_true = geo["uv_px"][seen, cam_index]
    cam_ecef = geo["camera_ecef_m"][cam_index]
    lat, lon, _ = ecef_to_geodetic(cam_ecef)
    lat0, lon0 = np.radians(cfg.lat_deg), np.radians(cfg.lon_deg)
    ypr_true = np.radians([cfg.heading_deg, cfg.pitch_deg, cfg.roll_deg])
    n = len(target)
    truth = np.array(cam.ypr_deg)

    rng = np.random.default_rng(2024 + cam_index)
    S = N_SESSIONS
    d_target = enu_to_ecef(TARGET_ENU_M * rng.standard_normal((S, n, 3)), lat0, lon0)
    d_cam = CAMERA_M * rng.standard_normal((S, 3))
    d_ypr = (np.radians(BIAS_DEG) * rng.standard_normal((S, 1, 3))
             + np.radians(NOISE_OF_MEAN_DEG) * rng.standard_normal((S, n, 3)))
    d_ypr[..., 0] += np.radians(DECL_DEG) * rng.standard_normal((S, 1))
    uv = uv_true + PIXEL_PX * rng.standard_normal((S, n, 2))

    r = line_of_sight_body(target + d_target, cam_ecef + d_cam, ypr_true + d_ypr, float(lat), float(lon))
    M = q_method(pixel_to_cam(uv, intr), r)
    err_deg = np.degrees(wrap_pi(np.stack(euler321_from_matrix(M), -1) - np.radians(truth)))

    obs = CameraObservations(
        camera_id=cam.id, acquisition_ids=tuple(map(str, range(n))), uv_px=uv_true,
        b_cam=pixel_to_cam(uv_true, intr), target_ecef_m=target,
        target_cov_ecef_m2=np.broadcast_to(enu_cov_to_ecef(np.diag(TARGET_ENU_M ** 2), lat0, lon0), (n, 3, 3)),
        camera_ecef_m=cam_ecef, camera_cov_ecef_m2=np.eye(3) * CAMERA_M ** 2,
        ypr_body_ned_rad=np.broadcast_to(ypr_true, (n, 3)),
        ypr_noise_sigma_rad=np.broadcast_to(np.radians(NOISE_OF_MEAN_DEG), (n, 3)),
        lat_rad=float(lat), lon_rad=float(lon), intrinsics=intr, declination_sigma_deg=DECL_DEG,
        ahrs_bias_sigma_deg=tuple(BIAS_DEG), pixel_sigma_px=PIXEL_PX)
    cov, _ = analytic_covariance(obs, cam.M_cam_body())
    z = err_deg / np.degrees(np.sqrt(np.diag(cov)))

    mean_square = (z ** 2).mean(axis=0)        # sd of the estimate: sqrt(2 / S) = 0.03
    coverage = (np.abs(z) < 1).mean(axis=0)    # sd of the estimate: sqrt(0.68 * 0.32 / S) = 0.010
    np.testing.assert_allclose(mean_square, 1.0, atol=0.12)
    np.testing.assert_allclose(coverage, 0.6827, atol=0.05)


# ---------------------------------------------------------------------------------------------------
# The same through files: 200 simulated sessions written, loaded and solved like any session.

N_FILE_SESSIONS = 200


def _normalised_error_of_one_session(seed: int) -> list[float]:
    """Simulate (paper preset, camera pan, 6 acquisitions) with its own seed, give the target pixels in
    pixels.csv as the true pixel + N(0, declared pixel sigma) (the error model is under test here, not the extractor),
    solve, and return (estimate - truth) / sigma_deg for yaw, pitch, roll."""
    import tempfile
    from pathlib import Path

    from boresight.estimate.pipeline import solve_session
    from boresight.simulate import simulate_session

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "s"
        # a 3 x 2 grid (6 acquisitions): 6 of the paper grid's 15 windows to write and parse, the same error model;
        # the AHRS logged at 5 Hz, not 20: a quarter of the rows to write and parse, the same window means to
        # the error model (measured over these 200 seeds at 5 Hz: mean squares 0.999, 0.981, 1.005, 68 %
        # coverage 0.685, 0.690, 0.655; at 20 Hz 0.996, 0.980, 1.005 and 0.685, 0.695, 0.660)
        truth = simulate_session(folder, preset="paper", seed=seed, camera_ids=("pan",), blank_images=True,
                                 grid={"pan": (3, 2)}, ahrs_rate_hz=5.0)
        write_noisy_pixels(folder, truth, np.random.default_rng(10_000 + seed))
        cam = solve_session(folder).cameras["pan"]
    t = truth["cameras"]["pan"]
    err = np.array(cam.ypr_deg) - np.array([t["yaw_deg"], t["pitch_deg"], t["roll_deg"]])
    return (err / np.array([cam.uncertainty.sigma_deg[a] for a in ("yaw", "pitch", "roll")])).tolist()


def test_sigma_is_honest_over_200_simulated_session_folders():
    # in this process: make test's workers keep both cores busy (a forked pool here once hung on a lock)
    z = np.array([_normalised_error_of_one_session(seed) for seed in range(1, N_FILE_SESSIONS + 1)])
    mean_square = (z ** 2).mean(axis=0)       # chi-square(200) / 200: [0.67, 1.42] holds it but for 1e-4 tails
    coverage = (np.abs(z) < 1).mean(axis=0)   # sd of the estimate sqrt(0.68 * 0.32 / 200) = 0.033: +-0.10 is 3 sd
    assert np.all((0.67 < mean_square) & (mean_square < 1.42)), mean_square
    np.testing.assert_allclose(coverage, 0.6827, atol=0.10)
