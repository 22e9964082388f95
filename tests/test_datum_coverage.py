"""Coverage of the body-axes sigmas (issue 34): over many sessions drawn at the level of the window means, with
the simulator's noise model written out here (as tests/test_coverage.py does) plus four reference marks and a
magnetic AHRS mounted off the airframe's axes (0.4/-0.25/0.2 deg, heading bias sigma 0.3 deg), every camera's
``M_cam_datum`` and the AHRS's ``M_ahrs_datum`` are re-estimated and their errors' z^2 against the joint
covariance of :func:`boresight.estimate.datum._joint` (one problem: the cameras' common errors and the marks'
counted once) must average 3 (3 degrees of freedom). The AHRS's bias cancels in ``M_cam_datum``: each camera's
datum yaw sigma is below 0.4x its yaw sigma in the AHRS's axes."""

import numpy as np
from _observations import design_pod_cameras

from boresight.estimate.datum import _joint
from boresight.estimate.datum_fit import MarkInputs, fit_marks, mark_fit, mark_weights
from boresight.estimate.observations import line_of_sight_body
from boresight.estimate.pod import pod_uncertainty
from boresight.estimate.qmethod import q_method
from boresight.geometry.attitude import M321, euler321_from_matrix, wrap_pi
from boresight.geometry.camera import pixel_to_cam
from boresight.geometry.geodesy import M_ned_ecef, enu_cov_to_ecef
from boresight.simulate import design_geometry, make_config

S = 1500
TARGET_ENU_M = np.array([0.01, 0.01, 0.02])
CAMERA_M = 0.004
BIAS_DEG = np.array([0.3, 0.05, 0.05])
NOISE_OF_MEAN_DEG = np.array([0.05, 0.01, 0.01]) / np.sqrt(400)
DECL_DEG = 0.05
PIXEL_PX = 0.1
MARK_ENU_M = np.array([0.003, 0.003, 0.006])
BODY_SIGMA_M = 0.001
BODY = np.array([[6.2, 0.0, 0.55], [-6.8, 0.0, -0.35], [-0.6, -5.6, -0.25], [-0.6, 5.6, -0.25]])
MOUNT_DEG = (0.4, -0.25, 0.2)


def _setup():
    cfg = make_config("paper")
    geo = design_geometry(cfg, np.random.default_rng(11))
    ypr_true = np.radians([cfg.heading_deg, cfg.pitch_deg, cfg.roll_deg])
    cams = design_pod_cameras(cfg, geo, ypr_true, target_enu_m=TARGET_ENU_M, camera_m=CAMERA_M,
                              noise_of_mean_deg=NOISE_OF_MEAN_DEG, declination_deg=DECL_DEG, bias_sigma_deg=BIAS_DEG,
                              pixel_px=PIXEL_PX)
    return cfg, geo, ypr_true, cams


def _angles(M):
    return np.stack(euler321_from_matrix(M), -1)


def test_datum_sigmas_cover_the_errors_and_the_ahrs_bias_cancels():
    cfg, geo, ypr_true, cams = _setup()
    lat0, lon0 = np.radians(cfg.lat_deg), np.radians(cfg.lon_deg)
    R = M_ned_ecef(lat0, lon0)
    M_ahrs_ned = M321(*ypr_true)
    M_ahrs_datum = M321(*np.radians(MOUNT_DEG))
    M_ned_datum = (M_ahrs_datum.T @ M_ahrs_ned).T
    cov_mark = np.broadcast_to(R @ enu_cov_to_ecef(np.diag(MARK_ENU_M ** 2), lat0, lon0) @ R.T, (4, 3, 3))
    ned = BODY @ M_ned_datum.T
    inputs = MarkInputs(("a", "b", "c", "d"), ned, cov_mark.copy(), BODY, np.full(4, BODY_SIGMA_M))
    used = sorted({int(a) for _, seen, _ in cams for a in seen})
    ids = [str(a) for a in used]
    cov_cam, cov_ahrs = _joint([p for _, _, p in cams], inputs, mark_fit(inputs), M_ahrs_ned, ids)

    rng = np.random.default_rng(34)
    n_acq = len(geo["target_ecef_m"])
    d_target = (TARGET_ENU_M * rng.standard_normal((S, n_acq, 3))) @ np.array([R[1], R[0], -R[2]])  # ENU -> ECEF
    bias = np.radians(BIAS_DEG) * rng.standard_normal((S, 3))
    decl = np.radians(DECL_DEG) * rng.standard_normal(S)
    noise = np.radians(NOISE_OF_MEAN_DEG) * rng.standard_normal((S, n_acq, 3))
    ypr_windows = ypr_true + bias[:, None] + noise
    ypr_windows[..., 0] += decl[:, None]
    reading = ypr_windows[:, used].mean(1)                    # the AHRS as the session reads it (declination applied)
    L = np.linalg.cholesky(cov_mark[0])
    marks_ned = ned + np.einsum("ij,snj->sni", L, rng.standard_normal((S, 4, 3)))
    marks_body = BODY + BODY_SIGMA_M * rng.standard_normal((S, 4, 3))
    M_nd, _ = fit_marks(marks_ned, marks_body, mark_weights(inputs))
    M_ad = M321(reading[:, 0], reading[:, 1], reading[:, 2]) @ M_nd

    z2 = {}
    for cam, seen, pod_cam in cams:
        o = pod_cam.observations
        uv = o.uv_px + PIXEL_PX * rng.standard_normal((S, len(seen), 2))
        d_cam = CAMERA_M * rng.standard_normal((S, 3))
        r = line_of_sight_body(o.target_ecef_m + d_target[:, seen], o.camera_ecef_m + d_cam, ypr_windows[:, seen],
                               o.lat_rad, o.lon_rad)
        M_cd = q_method(pixel_to_cam(uv, o.intrinsics), r) @ M_ad
        e = wrap_pi(_angles(M_cd) - _angles(cam.M_cam_body() @ M_ahrs_datum))
        C = np.radians(np.radians(cov_cam[cam.id].covariance_deg2))
        z2[cam.id] = np.einsum("si,ij,sj->s", e, np.linalg.inv(C), e)
    M_read_true = M321(*(ypr_true[:, None] + bias.T)) @ M_ned_datum          # the AHRS as it read: bias included
    e = wrap_pi(_angles(M_ad) - _angles(M_read_true))
    z2["ahrs"] = np.einsum("si,ij,sj->s", e, np.linalg.inv(np.radians(np.radians(cov_ahrs.covariance_deg2))), e)

    for key, z in z2.items():                 # chi-square(3): the mean of 1500 has sd sqrt(6 / 1500) = 0.063
        assert 2.75 < z.mean() < 3.25, (key, z.mean())
    pod = pod_uncertainty([p for _, _, p in cams])
    for k, (cam, _, _) in enumerate(cams):
        assert cov_cam[cam.id].sigma_deg[0] <= 0.4 * np.sqrt(pod.covariance_deg2[3 * k, 3 * k])
