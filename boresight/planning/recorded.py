"""The plan of a recorded session: where each camera looks when session.toml does not say (the session's
solve), and each camera's predicted 1-sigma for the session's own recorded targets (``plan --session S
--as-recorded``).

**As recorded** (:func:`predict_recorded`). Every acquisition window that passes the solve's gates
(:func:`boresight.estimate.windows.acquisition_table`) and has an image of the camera gives one point: the
window's mean target position and its covariance (the ``.pos`` sd, or ``[errors] target_sigma_m``), its
mean AHRS attitude and in-window noise, the camera's surveyed position and its covariance
(:func:`boresight.estimate.windows.camera_position`), the session's ``[errors]``, declination sigma,
antenna-offset and phase-centre sigmas. The target's pixel is where the camera at its nominal mounting
(or its solved one) sees it -- no image is read, so the prediction is what the recorded layout is worth,
not what the images made of it; a position outside the frame is not a point. The observations are
weighted as ``[solve] weights`` says and propagated together (:func:`boresight.planning.pod.predict_pod`:
a window is one acquisition for every camera that sees it). Angles in degrees at the edges.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..estimate.align import AlignContext, point_observations
from ..estimate.identify import CameraGeometry
from ..estimate.observations import CameraObservations, line_of_sight_body
from ..estimate.pipeline import solve_session
from ..estimate.pod import PodCamera
from ..estimate.predict import linearised
from ..estimate.windows import acquisition_table, camera_position, mean_attitude_rad
from ..formats.session import Session, load_session, load_session_setup
from ..geometry.attitude import M321
from ..geometry.camera import cam_to_pixel, pixel_to_cam
from ..geometry.geodesy import M_ned_ecef, ecef_to_geodetic
from .pod import predict_pod

__all__ = ["is_recorded", "solved_nominal", "recorded_observations", "predict_recorded"]


def is_recorded(path) -> bool:
    """The session's data exist (its acquisitions file, the target's and every camera's GNSS file): it can be
    loaded and solved (:attr:`boresight.formats.session.SessionSetup.recorded`)."""
    return load_session_setup(path).recorded


def solved_nominal(session) -> dict[str, tuple[float, float, float]]:
    """{camera id: (yaw, pitch, roll) deg} of the session's solve (no uncertainty): where each camera looks
    when session.toml does not give its ``nominal_ypr_deg``."""
    result = solve_session(session, uncertainty=False)
    return {cid: tuple(float(a) for a in c.alignment.ypr_deg) for cid, c in result.cameras.items()}


def recorded_observations(session: Session, acq, camera_id: str, M_cam_body: np.ndarray) -> CameraObservations:
    """Error-free observations of camera ``camera_id`` at mounting ``M_cam_body`` of the session's recorded
    windows (module docstring), with the session's error sizes as a solve reads them
    (:func:`boresight.estimate.align.point_observations`)."""
    cam = next(c for c in session.cameras if c.id == camera_id)
    intr = session.intrinsics[camera_id]
    has_image = session.acquisitions.set_index("id")[camera_id].astype(str).str.strip() != ""
    rows = acq[acq["used"].astype(bool) & acq["id"].map(has_image).fillna(False).astype(bool)]
    survey = session.camera_positions[camera_id].epochs[["x_m", "y_m", "z_m"]].to_numpy().mean(axis=0)
    lat, lon, _ = ecef_to_geodetic(survey)
    M_ecef_body = (M321(*mean_attitude_rad(acq)) @ M_ned_ecef(float(lat), float(lon))).T
    cam_ecef, cam_cov = camera_position(session, camera_id, M_ecef_body)
    lat, lon, _ = ecef_to_geodetic(cam_ecef)
    target = rows[["target_x_m", "target_y_m", "target_z_m"]].to_numpy(float)
    ypr = np.radians(rows[["heading_true_deg", "pitch_deg", "roll_deg"]].to_numpy(float))
    b = line_of_sight_body(target, cam_ecef, ypr, float(lat), float(lon)) @ M_cam_body.T
    uv = cam_to_pixel(b, intr) if len(b) else np.zeros((0, 2))
    inside = ((b[:, 0] > 0) & (uv[:, 0] >= 0) & (uv[:, 0] <= intr.width - 1) & (uv[:, 1] >= 0)
              & (uv[:, 1] <= intr.height - 1))
    points = pd.DataFrame({"acquisition": rows["id"].to_numpy()[inside], "u_px": uv[inside, 0],
                           "v_px": uv[inside, 1]})
    geo = CameraGeometry(camera_id, intr, cam_ecef, cam_cov, float(lat), float(lon), M_cam_body, M_ecef_body)
    ctx = AlignContext(session, geo, acq.set_index("id"), None, antenna_offset_sigma_m=cam.antenna_offset_sigma_m)
    uv = points[["u_px", "v_px"]].to_numpy(float)
    return point_observations(ctx, points, np.ones(len(points), bool), pixel_to_cam(uv, intr))


def predict_recorded(path, *, weights: str | None = None, nominal: dict | None = None) -> dict:
    """Each camera's and pair's predicted 1-sigma for the session's own recorded targets (module
    docstring): :func:`boresight.planning.pod.predict_pod`'s ``{"cameras": [{"id", "n_points", "sigma_deg",
    "covariance_deg2", "sigma_axes_deg"}], "relative"}`` plus per camera ``points`` (acquisition ids),
    ``nominal_ypr_deg`` and ``looks_from`` ("nominal_ypr_deg" or "solve"). ``weights``: the estimator
    (default ``[solve] weights``); ``nominal``: {camera id: ypr deg} where session.toml gives none (default:
    the session's solve)."""
    session = load_session(path) if not isinstance(path, Session) else path
    missing = [c.id for c in session.cameras if c.nominal_ypr_deg is None]
    if missing and not all(cid in (nominal or {}) for cid in missing):
        nominal = {**solved_nominal(session), **(nominal or {})}
    acq = acquisition_table(session)
    pods, looks = [], {}
    for cam in session.cameras:
        ypr = cam.nominal_ypr_deg if cam.nominal_ypr_deg is not None else nominal[cam.id]
        looks[cam.id] = (tuple(float(a) for a in ypr), "nominal_ypr_deg" if cam.nominal_ypr_deg is not None
                         else "solve")
        M = M321(*np.radians(ypr))
        obs, J, Ja = linearised(recorded_observations(session, acq, cam.id, M), M, weights or session.solve.weights)
        pods.append(PodCamera(cam.id, obs, M, J, Ja))
    out = predict_pod(pods)
    for c, p in zip(out["cameras"], pods):
        c.update(points=list(p.observations.acquisition_ids), nominal_ypr_deg=list(looks[c["id"]][0]),
                 looks_from=looks[c["id"]][1])
    return {"as_recorded": True, "session": str(session.root), **out}
