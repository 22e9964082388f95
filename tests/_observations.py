"""Test helpers shared by test modules that build observations from the simulator (imported as
``from _observations import ...``, the way test modules import each other's helpers; not a test module)."""

import numpy as np

from boresight.estimate.observations import CameraObservations
from boresight.estimate.pod import PodCamera
from boresight.estimate.predict import jacobians_with_axes
from boresight.geometry.camera import pixel_to_cam
from boresight.geometry.geodesy import ecef_to_geodetic, enu_cov_to_ecef


def design_pod_cameras(cfg, geo, ypr_rad, *, target_enu_m, camera_m, noise_of_mean_deg, declination_deg,
                       bias_sigma_deg, pixel_px):
    """Each camera's observations of a simulator design geometry, at the level of the window means.

    Parameters
    ----------
    cfg : SimConfig
        The simulator's configuration (site, cameras).
    geo : dict
        ``boresight.simulate.design_geometry(cfg, rng)``: the true pixels, targets and camera positions.
    ypr_rad : array_like, shape (3,)
        The airframe's true (yaw, pitch, roll) in the NED frame, rad: every window's reading.
    target_enu_m, noise_of_mean_deg, bias_sigma_deg : array_like, shape (3,)
        The target's ENU sigmas (m), the AHRS's window-mean noise and bias sigmas (yaw, pitch, roll; deg).
    camera_m, declination_deg, pixel_px : float
        The camera's survey sigma per axis (m), the declination's sigma (deg), the pixel sigma (px).

    Returns
    -------
    list of (Camera, ndarray, PodCamera)
        Per camera of ``cfg.cameras``: the camera, the indices of the acquisitions it sees, and its
        ``PodCamera`` (its ``CameraObservations`` and the error model's Jacobians at its true ``M_cam_body``).
    """
    lat0, lon0 = np.radians(cfg.lat_deg), np.radians(cfg.lon_deg)
    C_t = enu_cov_to_ecef(np.diag(np.asarray(target_enu_m) ** 2), lat0, lon0)
    cams = []
    for k, cam in enumerate(cfg.cameras):
        seen = np.flatnonzero(geo["seen"][:, k])
        lat, lon, _ = ecef_to_geodetic(geo["camera_ecef_m"][k])
        n, intr = len(seen), cam.intrinsics()
        obs = CameraObservations(
            camera_id=cam.id, acquisition_ids=tuple(map(str, seen)), uv_px=geo["uv_px"][seen, k],
            b_cam=pixel_to_cam(geo["uv_px"][seen, k], intr), target_ecef_m=geo["target_ecef_m"][seen],
            target_cov_ecef_m2=np.broadcast_to(C_t, (n, 3, 3)), camera_ecef_m=geo["camera_ecef_m"][k],
            camera_cov_ecef_m2=np.eye(3) * camera_m ** 2, ypr_body_ned_rad=np.broadcast_to(ypr_rad, (n, 3)),
            ypr_noise_sigma_rad=np.broadcast_to(np.radians(noise_of_mean_deg), (n, 3)), lat_rad=float(lat),
            lon_rad=float(lon), intrinsics=intr, declination_sigma_deg=declination_deg,
            ahrs_bias_sigma_deg=tuple(bias_sigma_deg), pixel_sigma_px=pixel_px)
        J_euler, J_axes = jacobians_with_axes(obs, cam.M_cam_body())
        cams.append((cam, seen, PodCamera(cam.id, obs, cam.M_cam_body(), J_euler, J_axes)))
    return cams


def write_noisy_pixels(folder, truth, rng):
    """Write ``folder/pixels.csv``: every target pixel of the simulator's truth (each acquisition's cameras in
    truth's order) + N(0, the declared pixel sigma) drawn from ``rng``, so that a solve tests the error model,
    not the extractor."""
    sigma_px = truth["noise_model"]["pixel"]["declared_sigma_px"]
    rows = ["acquisition,camera,u_px,v_px"]
    for acq in truth["acquisitions"]:
        for cid, img in acq["images"].items():
            u, v = np.array([img["u_px"], img["v_px"]]) + sigma_px * rng.standard_normal(2)
            rows.append(f"{acq['id']},{cid},{u:.4f},{v:.4f}")
    (folder / "pixels.csv").write_text("\n".join(rows) + "\n")
