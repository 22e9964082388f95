"""Coverage of the deviation card's sigmas from the cameras (sessions without marks, estimate.deviation_cameras):
eight sessions 45 deg apart drawn at the level of the window means (the simulator's noise model written out, as
tests/test_coverage.py does), the AHRS's heading error exactly a card, its pitch and roll biases and the
declination error drawn per session; each session's result dict (the cameras' q-method estimates, the pod's
covariance, the error budget's AHRS-bias share) fed to ``camera_card``. Over 150 repetitions the z^2 of B..E
against their covariance averages 4 (4 degrees of freedom)."""

import numpy as np
import pytest
from _observations import design_pod_cameras

from boresight.estimate.deviation_cameras import camera_card
from boresight.estimate.observations import line_of_sight_body
from boresight.estimate.pod import pod_uncertainty
from boresight.estimate.predict import analytic_covariance
from boresight.estimate.qmethod import q_method
from boresight.geometry.attitude import ANGLES
from boresight.geometry.camera import pixel_to_cam
from boresight.geometry.geodesy import M_ned_ecef
from boresight.simulate import design_geometry, make_config

CARD = np.array([0.2, 0.30, -0.20, 0.10, -0.12])      # A..E deg
TARGET_ENU_M = np.array([0.01, 0.01, 0.02])
CAMERA_M = 0.004
BIAS_SIGMA_DEG = np.array([0.3, 0.05, 0.05])           # stated; the heading's is the card, not a draw
NOISE_OF_MEAN_DEG = np.array([0.05, 0.01, 0.01]) / np.sqrt(400)
DECL_DEG = 0.05
PIXEL_PX = 0.1
HEADINGS = np.arange(0.0, 360.0, 45.0)
TRIALS = 150


def _card(h_deg):
    h = np.radians(h_deg)
    return CARD @ [1, np.sin(h), np.cos(h), np.sin(2 * h), np.cos(2 * h)]


def _session(H):
    """The cameras' observations at true heading H (grids of 3 x 2), their Jacobians, the pod's covariance and each
    camera's AHRS-bias budget: the parts of a result.json that do not depend on the draws."""
    cfg = make_config("paper", heading_deg=float(H), grid=(3, 2))
    geo = design_geometry(cfg, np.random.default_rng(11))
    lat0, lon0 = np.radians(cfg.lat_deg), np.radians(cfg.lon_deg)
    ypr = np.radians([cfg.heading_deg, cfg.pitch_deg, cfg.roll_deg])
    cams = []
    for cam, seen, pc in design_pod_cameras(cfg, geo, ypr, target_enu_m=TARGET_ENU_M, camera_m=CAMERA_M,
                                            noise_of_mean_deg=NOISE_OF_MEAN_DEG, declination_deg=DECL_DEG,
                                            bias_sigma_deg=BIAS_SIGMA_DEG, pixel_px=PIXEL_PX):
        _, parts = analytic_covariance(pc.observations, cam.M_cam_body())
        budget = dict(zip(ANGLES, np.degrees(np.sqrt(np.diag(parts["ahrs_bias"]))).tolist()))
        cams.append((cam, seen, pc, budget))
    cov = pod_uncertainty([c[2] for c in cams]).covariance_deg2
    return cfg, ypr, R_enu(lat0, lon0), len(geo["target_ecef_m"]), cams, cov


def R_enu(lat0, lon0):
    R = M_ned_ecef(lat0, lon0)
    return np.array([R[1], R[0], -R[2]])                  # rows: East, North, Up in ECEF


@pytest.mark.slow   # about 10 s: 8 x 3 cameras' Jacobians, 150 x 8 sessions re-drawn (measured: mean z^2 4.15)
def test_card_sigmas_from_the_cameras_cover_their_errors():
    sessions = [_session(H) for H in HEADINGS]
    rng = np.random.default_rng(34)
    z2 = []
    for _ in range(TRIALS):
        results = []
        for cfg, ypr, E, n_acq, cams, cov in sessions:
            d_target = (TARGET_ENU_M * rng.standard_normal((n_acq, 3))) @ E
            bias = np.radians(BIAS_SIGMA_DEG) * rng.standard_normal(3)
            h_read = np.degrees(ypr[0]) + _card(np.degrees(ypr[0]))           # the card at (about) the heading read
            for _ in range(10):
                h_read = np.degrees(ypr[0]) + _card(h_read)
            bias[0] = np.radians(h_read) - ypr[0] + np.radians(DECL_DEG) * rng.standard_normal()
            windows = ypr + bias + np.radians(NOISE_OF_MEAN_DEG) * rng.standard_normal((n_acq, 3))
            entries = []
            for cam, seen, pc, budget in cams:
                o = pc.observations
                uv = o.uv_px + PIXEL_PX * rng.standard_normal((len(seen), 2))
                r = line_of_sight_body(o.target_ecef_m + d_target[seen], o.camera_ecef_m + CAMERA_M
                                       * rng.standard_normal(3), windows[seen], o.lat_rad, o.lon_rad)
                M = q_method(pixel_to_cam(uv, o.intrinsics), r)
                entries.append({"id": cam.id, "M_cam_body": M.tolist(), "error_budget_deg": {"ahrs_bias": budget}})
            acq = [{"used": True, "heading_deg": float(np.degrees(np.mean(windows[:, 0]))),
                    "pitch_deg": float(np.degrees(np.mean(windows[:, 1]))),
                    "roll_deg": float(np.degrees(np.mean(windows[:, 2])))}]
            results.append({"acquisitions": acq, "declination": {"deg": 0.0}, "session_covariance_deg2": cov,
                            "cameras": entries})
        dev, _ = camera_card(results, [f"h{int(h)}" for h in HEADINGS])
        e = np.array([dev["coefficients_deg"][k] for k in "BCDE"]) - CARD[1:]
        z2.append(e @ np.linalg.solve(np.array(dev["covariance_deg2"]), e))
    # chi-square(4): the mean of 150 has sd sqrt(8 / 150) = 0.23
    assert 3.3 < np.mean(z2) < 4.7, np.mean(z2)
