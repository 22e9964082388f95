"""Session -> per-acquisition averages -> per-camera observations -> q-method alignment -> result.

The steps are the paper's section 2:

1. per acquisition window ``[start, end]``: average the static AHRS samples (heading circularly),
   correct magnetic heading to true with the declination, and average the *fixed* (Q=1) RTK epochs of
   the target; quality gates reject a window with a reason a person understands;
2. per camera: the mean of its RTK survey is its projection centre; target - camera (ECEF) -> NED at the
   camera -> body with ``M321(heading, pitch, roll)`` gives ``r_body``;
3. the target pixel in each image (extracted, or picked by hand in ``pixels.csv``) -> undistorted unit
   vector ``b_cam``;
4. Davenport's q-method gives ``M_cam_body``; residuals (angle, azimuth, elevation) per point; an
   iterated outlier test on the normalised residuals; an error budget (``uncertainty.py``).

Nothing is dropped silently: every acquisition and every point stays in the result with ``used`` and a
``reason``.
"""

from __future__ import annotations

import dataclasses
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from .. import __version__
from ..errors import InputError, SolveError
from ..formats.output import atomic_write_text
from ..formats.session import Session, load_session
from ..geometry.attitude import (
    circular_mean,
    euler321_from_matrix,
    quaternion_wxyz_from_matrix,
    wrap_deg,
    wrap_pi,
)
from ..geometry.camera import cam_to_pixel, pixel_to_cam
from ..geometry.declination import decimal_year, wmm_declination_deg
from ..geometry.geodesy import ecef_to_geodetic
from .observations import CameraObservations, line_of_sight_body
from .qmethod import q_method, residuals

SCHEMA = "boresight.result/1"

#: 1-sigma of the drawing's nominal mounting used to predict where the target should appear (deg).
NOMINAL_SIGMA_DEG = 3.0


@dataclass
class CameraSolution:
    """One camera's alignment. ``points`` has one row per acquisition the camera was meant to see."""

    id: str
    M_cam_body: np.ndarray | None
    ypr_deg: tuple[float, float, float] | None
    rms_deg: float | None
    points: pd.DataFrame
    observations: CameraObservations | None
    detections: dict = field(default_factory=dict)
    uncertainty: dict = field(default_factory=dict)
    mc_draws_rad: np.ndarray | None = None  # (trials, 3) Monte Carlo yaw/pitch/roll errors, when run
    warnings: list = field(default_factory=list)
    error: str | None = None

    @property
    def n_used(self) -> int:
        return int(self.points["used"].sum()) if len(self.points) else 0


@dataclass
class Solution:
    session: Session
    acquisitions: pd.DataFrame
    cameras: dict
    declination_deg: float
    declination_sigma_deg: float
    declination_source: str

    def to_dict(self) -> dict:
        return result_dict(self)


# ----------------------------------------------------------------------------------------------
# step 1: acquisition windows


def _window(times: np.ndarray, start, end) -> slice:
    """Index range of sorted ``times`` inside ``[start, end]`` (inclusive)."""
    start, end = np.datetime64(start, "ns"), np.datetime64(end, "ns")
    return slice(int(np.searchsorted(times, start, "left")), int(np.searchsorted(times, end, "right")))


def _drift_deg(t_s: np.ndarray, x_deg: np.ndarray) -> float:
    """Change over the window of a straight line fitted to the samples (deg)."""
    if len(t_s) < 3 or t_s[-1] == t_s[0]:
        return 0.0
    slope = np.polyfit(t_s - t_s[0], x_deg, 1)[0]
    return float(abs(slope) * (t_s[-1] - t_s[0]))


def acquisition_table(session: Session, declination_deg: float) -> pd.DataFrame:
    """One row per acquisition with the window averages and the quality-gate verdict.

    Columns: ``id, start, end, n_ahrs, heading_deg`` (true), ``pitch_deg, roll_deg``,
    ``heading_std_deg, pitch_std_deg, roll_std_deg, heading_drift_deg, pitch_drift_deg, roll_drift_deg``,
    ``n_epochs, n_fixed, target_x_m, target_y_m, target_z_m, target_cov_ecef_m2`` (3x3, error of the mean),
    ``target_sd_max_m, target_spread_m`` (rms scatter of the fixed positions along their widest axis),
    ``used, reason`` (``None`` or the gates that failed, joined by ``"; "``).
    """
    q = session.quality
    ahrs = session.ahrs
    t_ahrs = ahrs["time"].to_numpy()
    epochs = session.target.epochs
    t_gnss = epochs["time"].to_numpy()
    q_flag = epochs["Q"].to_numpy()
    xyz = epochs[["x_m", "y_m", "z_m"]].to_numpy()
    cov = session.target.cov_ecef_m2
    h_offset = declination_deg if session.heading_reference == "magnetic" else 0.0
    rows = []
    for acq in session.acquisitions.itertuples(index=False):
        row = {"id": acq.id, "start": acq.start, "end": acq.end}
        reasons = []
        w = _window(t_ahrs, acq.start, acq.end)
        n = w.stop - w.start
        if n == 0:
            raise InputError(f"acquisition {acq.id!r}: no AHRS sample in window {acq.start} .. {acq.end} (GPST): "
                             "the files or time scales do not match", file=session.acquisitions_file,
                             line=int(acq.line))
        t_s = (t_ahrs[w] - t_ahrs[w.start]) / np.timedelta64(1, "s")
        hdg = np.radians(ahrs["heading_deg"].to_numpy()[w])
        hdg_mean = circular_mean(hdg)
        hdg_unwrapped = np.degrees(hdg_mean + wrap_pi(hdg - hdg_mean))
        angles = {"heading": hdg_unwrapped, "pitch": ahrs["pitch_deg"].to_numpy()[w],
                  "roll": ahrs["roll_deg"].to_numpy()[w]}
        row["n_ahrs"] = n
        row["heading_deg"] = float(np.mod(np.degrees(hdg_mean) + h_offset, 360.0))
        row["pitch_deg"] = float(np.mean(angles["pitch"]))
        row["roll_deg"] = float(np.mean(angles["roll"]))
        for k, (name, x) in enumerate(angles.items()):
            std = float(np.std(x, ddof=1)) if n > 1 else 0.0
            drift = _drift_deg(t_s, x)
            row[f"{name}_std_deg"] = std
            row[f"{name}_drift_deg"] = drift
            if std > q.ahrs_max_std_deg[k]:
                reasons.append(f"AHRS {name} std {std:.2f} deg > {q.ahrs_max_std_deg[k]:.2f} deg")
            if drift > q.ahrs_max_drift_deg[k]:
                reasons.append(f"AHRS {name} drift {drift:.2f} deg > {q.ahrs_max_drift_deg[k]:.2f} deg")
        if n < q.min_ahrs_samples:
            reasons.insert(0, f"{n} AHRS samples in window < {q.min_ahrs_samples}")

        g = _window(t_gnss, acq.start, acq.end)
        n_epochs = g.stop - g.start
        if n_epochs == 0:
            raise InputError(f"acquisition {acq.id!r}: no RTK epoch of the target in window {acq.start} .. "
                             f"{acq.end} (GPST): the files or time scales do not match",
                             file=session.acquisitions_file, line=int(acq.line))
        fixed = np.flatnonzero(q_flag[g] == 1) + g.start
        row["n_epochs"] = n_epochs
        row["n_fixed"] = len(fixed)
        if len(fixed) == 0:
            reasons.insert(0, f"no fixed RTK epoch in window ({n_epochs} epochs of {Path(session.target.path).name}, "
                              "none with Q=1)")
            row.update(target_x_m=np.nan, target_y_m=np.nan, target_z_m=np.nan,
                       target_cov_ecef_m2=np.full((3, 3), np.nan), target_sd_max_m=np.nan,
                       target_spread_m=np.nan)
        else:
            mean = xyz[fixed].mean(axis=0)
            # RTK errors are time-correlated: the sd columns are the error of the window's mean, so the
            # epochs' covariances are averaged, not divided by their number.
            c = cov[fixed].mean(axis=0)
            sd_max = float(np.sqrt(np.max(np.diag(c))))  # the gate judges the file's own sd columns
            if session.errors.target_sigma_m is not None:
                c = np.eye(3) * session.errors.target_sigma_m ** 2
            # scatter of the fixed positions themselves: a static target does not move; a target that was
            # still being carried (mistimed window, wrong time scale) does
            spread = (float(np.sqrt(np.linalg.eigvalsh(np.cov(xyz[fixed].T))[-1])) if len(fixed) > 1 else 0.0)
            row.update(target_x_m=mean[0], target_y_m=mean[1], target_z_m=mean[2],
                       target_cov_ecef_m2=c, target_sd_max_m=sd_max, target_spread_m=spread)
            if len(fixed) < q.min_fixed_epochs:
                reasons.append(f"{len(fixed)} fixed RTK epochs in window < {q.min_fixed_epochs}")
            if sd_max > q.max_rtk_sd_m:
                reasons.append(f"RTK sd {100 * sd_max:.1f} cm > {100 * q.max_rtk_sd_m:.1f} cm")
            if spread > q.max_target_spread_m:
                reasons.append(f"target moved during the window: RTK positions spread {100 * spread:.1f} cm > "
                               f"{100 * q.max_target_spread_m:.1f} cm (window mistimed? check time_scale)")
        row["used"] = not reasons
        row["reason"] = "; ".join(reasons) if reasons else None
        rows.append(row)
    return pd.DataFrame(rows)


def camera_position(session: Session, camera_id: str) -> tuple[np.ndarray, np.ndarray]:
    """Mean ECEF position (m) of a camera's fixed RTK survey epochs and the error covariance (m^2)."""
    sol = session.camera_positions[camera_id]
    fixed = sol.epochs["Q"].to_numpy() == 1
    if not fixed.any():
        raise SolveError(f"camera {camera_id}: no fixed (Q=1) epoch in its RTK survey {sol.path}")
    xyz = sol.epochs[["x_m", "y_m", "z_m"]].to_numpy()[fixed].mean(axis=0)
    cov = sol.cov_ecef_m2[fixed].mean(axis=0)
    if session.errors.camera_sigma_m is not None:
        cov = np.eye(3) * session.errors.camera_sigma_m ** 2
    return xyz, cov


def session_declination(session: Session) -> tuple[float, float, str]:
    """(declination_deg, sigma_deg, source) applied to the AHRS heading."""
    errors = session.errors
    if session.heading_reference == "true":
        return 0.0, 0.0, "none (AHRS heading is true)"
    if session.declination == "wmm":
        lat, lon, h, t = _site_and_date(session)
        decl, sigma = wmm_declination_deg(np.degrees(lat), np.degrees(lon), float(h), decimal_year(t))
        if errors.declination_sigma_deg is not None:
            sigma = errors.declination_sigma_deg
        return decl, sigma, f"WMM2025 at {np.degrees(lat):.5f}, {np.degrees(lon):.5f} on {str(t)[:10]}"
    sigma = errors.declination_sigma_deg if errors.declination_sigma_deg is not None else 0.0
    decl = float(session.declination)
    # a stated declination far from the World Magnetic Model is a sign error (east is positive), a value
    # for another place or epoch, or degrees/radians: refuse it rather than rotate every camera by it
    lat, lon, h, t = _site_and_date(session)
    try:
        wmm, wmm_sigma = wmm_declination_deg(np.degrees(lat), np.degrees(lon), float(h), decimal_year(t))
    except InputError:  # outside WMM2025's validity: nothing to compare with
        wmm = None
    limit = session.quality.max_declination_deviation_deg
    if wmm is not None and abs(wrap_deg(decl - wmm)) > limit:
        raise InputError(
            f"{decl:g} deg differs from the World Magnetic Model (WMM2025: {wmm:.2f} +- {wmm_sigma:.2f} deg at "
            f"{np.degrees(lat):.4f}, {np.degrees(lon):.4f} on {str(t)[:10]}) by {abs(wrap_deg(decl - wmm)):.1f} deg "
            f"> [quality] max_declination_deviation_deg {limit:g}: wrong sign (east is positive), place, epoch "
            "or unit?", file=session.root / "session.toml", line=_toml_line(session, "declination_deg"),
            field="ahrs.declination_deg")
    return decl, float(sigma), "session.toml"


def _toml_line(session, key):
    import re
    try:
        lines = (session.root / "session.toml").read_text().splitlines()
    except (OSError, UnicodeDecodeError):
        return None
    return next((i + 1 for i, t in enumerate(lines) if re.match(rf"\s*{key}\s*=", t)), None)


def _site_and_date(session):
    cam = next(iter(session.camera_positions.values())).epochs
    lat, lon, h = ecef_to_geodetic(cam[["x_m", "y_m", "z_m"]].to_numpy().mean(axis=0))
    return float(lat), float(lon), float(h), session.acquisitions["start"].min()


# ----------------------------------------------------------------------------------------------
# step 2-4: per camera


def solve_camera(session: Session, acq: pd.DataFrame, cam, *, declination_sigma_deg: float = 0.0,
                 progress=None) -> CameraSolution:
    """Align one camera from the acquisition table (see :func:`acquisition_table`)."""
    from ..image.target import detect_target, read_image

    intr = session.intrinsics[cam.id]
    cam_ecef, cam_cov = camera_position(session, cam.id)
    lat, lon, _ = ecef_to_geodetic(cam_ecef)
    lat, lon = float(lat), float(lon)
    images = session.acquisitions.set_index("id")[cam.id]
    picked = {}
    if session.pixels is not None and len(session.pixels):
        sel = session.pixels[session.pixels["camera"] == cam.id]
        picked = {r.acquisition: (r.u_px, r.v_px) for r in sel.itertuples(index=False)}
    M_nominal = _M(cam.nominal_ypr_deg)
    sigma_pred_px = float(intr.K[0, 0] * np.radians(NOMINAL_SIGMA_DEG))
    size = {}  # the target's apparent radius x range (px m), from the first good detection

    def detect(row, img, M, sigma_px):
        """Extract the target near the pixel predicted by mounting M; fill the row's pixel fields."""
        pred = cam_to_pixel(M @ row["r_body"], intr) if np.all(np.isfinite(row["r_body"])) else None
        if pred is not None and not np.all(np.isfinite(pred)):
            pred = None
        expected = size["px_m"] / row["range_m"] if size and np.isfinite(row["range_m"]) else None
        det = detect_target(img, predicted_uv=pred, predicted_sigma_px=sigma_px, expected_radius_px=expected)
        if det.ok and not size and np.isfinite(row["range_m"]):
            size["px_m"] = det.radius_px * row["range_m"]
        detections[row["acquisition"]] = (det, img)
        row["pixel_source"], row["confidence"] = "extracted", det.confidence
        row["u_px"], row["v_px"] = det.u_px, det.v_px
        row["detection_reason"] = None
        if not det.ok:
            row["detection_reason"] = f"target not extracted: {det.reason}"
        elif det.confidence < session.quality.min_detection_confidence:
            row["detection_reason"] = (f"detection confidence {det.confidence:.2f} < "
                                       f"{session.quality.min_detection_confidence:.2f}")
        return det

    rows, detections = [], {}
    for a in acq.itertuples(index=False):
        image = str(images.get(a.id, "") or "")
        if not image and a.id not in picked:
            continue
        row = {"acquisition": a.id, "image": image, "window_ok": bool(a.used), "window_reason": _text(a.reason),
               "pixel_source": None, "u_px": np.nan, "v_px": np.nan, "confidence": np.nan,
               "detection_reason": None}
        target = np.array([a.target_x_m, a.target_y_m, a.target_z_m])
        ypr = np.radians([a.heading_deg, a.pitch_deg, a.roll_deg])
        if np.all(np.isfinite(target)):
            row["r_body"] = line_of_sight_body(target[None], cam_ecef, ypr[None], lat, lon)[0]
            row["range_m"] = float(np.linalg.norm(target - cam_ecef))
        else:
            row["r_body"], row["range_m"] = np.full(3, np.nan), np.nan
        if a.id in picked:
            row["u_px"], row["v_px"] = picked[a.id]
            row["pixel_source"], row["confidence"] = "picked", 1.0
        else:
            detect(row, read_image(session.root / image), M_nominal, sigma_pred_px)
        rows.append(row)
        if progress is not None:
            progress.update(1)

    def table():
        pts = pd.DataFrame(rows, columns=["acquisition", "image", "window_ok", "window_reason", "pixel_source",
                                          "u_px", "v_px", "confidence", "detection_reason", "r_body"])
        pts["used"] = pts["window_ok"] & pts["detection_reason"].isna()
        pts["reason"] = ["; ".join(x for x in (w, d) if isinstance(x, str) and x) or None
                         for w, d in zip(pts["window_reason"], pts["detection_reason"])]
        return pts.drop(columns=["window_ok", "window_reason", "detection_reason"])

    points = table()
    sol = CameraSolution(cam.id, None, None, None, points, None, detections=detections)
    if points.empty:
        sol.error = f"camera {cam.id}: no acquisition lists an image for it"
        return sol
    # second pass: where the nominal mounting's wide prediction left the target ambiguous or not found,
    # look again near the pixel predicted by a first solve (a few pixels instead of ~3 deg)
    retry = [r for r in rows if r["detection_reason"] and r["window_ok"] and np.all(np.isfinite(r["r_body"]))]
    if retry and int(points["used"].sum()) >= session.quality.min_points:
        try:
            first = _align(session, sol, acq, cam_ecef, cam_cov, lat, lon, intr, declination_sigma_deg)
        except SolveError:
            first = None
        if first is not None:
            sigma_px = float(intr.K[0, 0] * np.radians(max(2.0 * first.rms_deg, 0.1)))
            for row in retry:
                detect(row, detections[row["acquisition"]][1], first.M_cam_body, sigma_px)
            sol = CameraSolution(cam.id, None, None, None, table(), None, detections=detections)
    return _align(session, sol, acq, cam_ecef, cam_cov, lat, lon, intr, declination_sigma_deg)


def point_vectors(points: pd.DataFrame, intr) -> tuple[np.ndarray, np.ndarray]:
    """(b_cam, r_body), each (N, 3), of a camera's points table: the unit vector of each target pixel in
    the cam frame (NaN where the point has no pixel) and the GPS/AHRS line of sight in the body frame."""
    uv = points[["u_px", "v_px"]].to_numpy(float)
    b = np.full((len(points), 3), np.nan)
    ok = np.all(np.isfinite(uv), axis=1)
    if ok.any():
        b[ok] = pixel_to_cam(uv[ok], intr)
    r = np.stack(points["r_body"].to_numpy()) if len(points) else np.zeros((0, 3))
    return b, r


def _align(session, sol, acq, cam_ecef, cam_cov, lat, lon, intr, declination_sigma_deg):
    from .uncertainty import normalised_residuals

    points = sol.points
    by_id = acq.set_index("id")
    uv = points[["u_px", "v_px"]].to_numpy(float)
    b_all, r_all = point_vectors(points, intr)
    ok_px = np.all(np.isfinite(b_all), axis=1)
    q = session.quality

    def observations(mask):
        ids = points["acquisition"][mask].tolist()
        sub = by_id.loc[ids]
        n_ahrs = sub["n_ahrs"].to_numpy(float)
        noise = np.radians(sub[["heading_std_deg", "pitch_std_deg", "roll_std_deg"]].to_numpy(float))
        return CameraObservations(
            camera_id=sol.id, acquisition_ids=tuple(ids), uv_px=uv[mask], b_cam=b_all[mask],
            target_ecef_m=sub[["target_x_m", "target_y_m", "target_z_m"]].to_numpy(float),
            target_cov_ecef_m2=np.stack(sub["target_cov_ecef_m2"].to_numpy()),
            camera_ecef_m=cam_ecef, camera_cov_ecef_m2=cam_cov,
            ypr_rad=np.radians(sub[["heading_deg", "pitch_deg", "roll_deg"]].to_numpy(float)),
            ypr_noise_sigma_rad=noise / np.sqrt(n_ahrs)[:, None], lat_rad=lat, lon_rad=lon, intrinsics=intr,
            declination_sigma_deg=declination_sigma_deg)

    used = points["used"].to_numpy(bool) & ok_px
    points["used"] = used
    # iterated outlier test: refit without the worst point while its normalised residual is too large.
    # One point at a time, worst first, so a gross point that drags the fit cannot make good points look
    # bad; if the test would have to go below min_points the camera is refused (no silent "best effort").
    while True:
        if used.sum() < q.min_points:
            points["used"] = used
            raise SolveError(_too_few_message(session, sol, points, int(used.sum()), q.min_points))
        M = q_method(b_all[used], r_all[used])
        obs = observations(used)
        z = normalised_residuals(obs, M, session.errors)
        worst = int(np.argmax(z))
        if z[worst] <= q.outlier_sigma:
            break
        k = np.flatnonzero(used)[worst]
        used[k] = False
        points.loc[points.index[k], "reason"] = (f"outlier: normalised residual {z[worst]:.1f} > "
                                                 f"{q.outlier_sigma:.1f} sigma of the error model")
    points["used"] = used
    _check_geometry(session, sol, b_all[used])

    angle, d_az, d_el = residuals(b_all, np.nan_to_num(r_all), M)
    ok = ok_px & np.all(np.isfinite(r_all), axis=1)
    points["residual_deg"] = np.where(ok, np.degrees(angle), np.nan)
    points["d_azimuth_deg"] = np.where(ok, np.degrees(d_az), np.nan)
    points["d_elevation_deg"] = np.where(ok, np.degrees(d_el), np.nan)
    points["normalised_residual"] = np.nan
    points.loc[points.index[used], "normalised_residual"] = z
    sol.M_cam_body = M
    yaw, pitch, roll = euler321_from_matrix(M)
    sol.ypr_deg = tuple(float(np.degrees(a)) for a in (yaw, pitch, roll))
    sol.rms_deg = float(np.sqrt(np.mean(points["residual_deg"][used] ** 2)))
    sol.observations = obs
    _check_plausible(session, sol)
    return sol


def point_spread_deg(b_cam: np.ndarray) -> tuple[float, float]:
    """RMS angular spread (deg) of unit vectors about their mean direction along the two principal axes of
    their gnomonic projection on the plane normal to it: ``(along, across)`` the best-fit line."""
    b = np.asarray(b_cam, float)
    m = b.sum(axis=0)
    m /= np.linalg.norm(m)
    e1 = np.cross(m, [0.0, 0.0, 1.0] if abs(m[2]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(m, e1)
    p = np.stack([b @ e1, b @ e2], -1) / (b @ m)[:, None]
    p -= p.mean(axis=0)
    s = np.linalg.svd(p, compute_uv=False) / np.sqrt(len(b))
    return float(np.degrees(np.arctan(s[0]))), float(np.degrees(np.arctan(s[1])))


def _check_geometry(session, sol, b_used):
    """Refuse a camera whose used points are bunched in one spot or lie nearly on one line in the image."""
    q = session.quality
    along, across = point_spread_deg(b_used)
    n = len(b_used)
    if along < q.min_point_spread_deg:
        raise SolveError(
            f"camera {sol.id}: degenerate geometry: the {n} used points are bunched in the image (rms spread "
            f"{along:.3f} deg < [quality] min_point_spread_deg {q.min_point_spread_deg:g} deg): the rotation "
            "about the line of sight is not determined; spread the target positions of acquisitions.csv over the "
            "field of view")
    ratio = across / along if along > 0 else 0.0
    if ratio < q.min_spread_ratio:
        raise SolveError(
            f"camera {sol.id}: degenerate geometry: the {n} used points are nearly collinear in the image (rms "
            f"spread across their best-fit line {across:.3f} deg = {100 * ratio:.1f} % of the {along:.2f} deg "
            f"along it < [quality] min_spread_ratio {q.min_spread_ratio:g}); add target positions of acquisitions.csv "
            "off that line")


def _heading_radians_hint(session) -> str | None:
    """A hint when the AHRS headings look like radians: all within [-2 pi, 2 pi] (deg columns)."""
    h = session.ahrs["heading_deg"].to_numpy()
    if len(h) and np.all(np.abs(h) <= 2 * np.pi + 1e-6):
        name = Path(session.ahrs_file).name if getattr(session, "ahrs_file", None) else "ahrs.csv"
        return (f"{name} heading_deg values all lie in {h.min():.2f} .. {h.max():.2f}: heading given in "
                "radians instead of degrees?")
    return None


def _too_few_message(session, sol, points, n_used, need):
    msg = f"camera {sol.id}: only {n_used} usable points (need {need}; [quality] min_points)"
    reasons = points["reason"].map(lambda r: r if isinstance(r, str) else "").tolist()
    n_pred = sum("near the predicted pixel" in r for r in reasons)
    hints = []
    if n_pred and n_pred >= len(points) / 2:
        hints.append(f"the target was not found near the pixel predicted from nominal_ypr_deg in {n_pred} of "
                     f"{len(points)} images: a unit, declination, time or frame mistake, or a wrong "
                     "nominal_ypr_deg")
    n_moved = sum("target moved during the window" in r for r in reasons)
    if n_moved and n_moved >= len(points) / 2:
        hints.append(f"the target RTK positions move during {n_moved} of {len(points)} windows: acquisitions.csv "
                     f"times and the .pos times do not match (session.toml time_scale = {session.time_scale!r}?)")
    radians = _heading_radians_hint(session)
    if radians and n_pred:
        hints.append(radians)
    return "; ".join([msg] + hints) + "; " + _rejection_summary(points)


def _check_plausible(session, sol):
    from ..geometry.attitude import rotation_angle

    cam = next(c for c in session.cameras if c.id == sol.id)
    deviation = float(np.degrees(rotation_angle(sol.M_cam_body @ _M(cam.nominal_ypr_deg).T)))
    limit = session.quality.max_nominal_deviation_deg
    if deviation > limit:
        radians = _heading_radians_hint(session)
        raise SolveError(
            f"camera {sol.id}: estimated mounting (yaw {sol.ypr_deg[0]:.2f}, pitch {sol.ypr_deg[1]:.2f}, "
            f"roll {sol.ypr_deg[2]:.2f} deg) is {deviation:.1f} deg from session.toml nominal_ypr_deg "
            f"{list(cam.nominal_ypr_deg)} (limit [quality] max_nominal_deviation_deg {limit:g} deg): "
            + (radians if radians else
               "the signature of a unit, declination or frame mistake (heading in radians? magnetic vs true or "
               "declination sign? camera axes?) or a wrong nominal_ypr_deg"))


def _M(ypr_deg):
    from ..geometry.attitude import M321
    return M321(*np.radians(ypr_deg))


def _rejection_summary(points, limit: int = 4) -> str:
    """One line: the rejected points, grouped by reason (the first ``limit`` reasons in full)."""
    bad = points[~points["used"].astype(bool)]
    if bad.empty:
        return "no point was rejected"
    import re
    groups: dict[str, list] = {}  # reasons that differ only in their numbers form one group
    for r in bad.itertuples():
        reason = _text(r.reason) or "no pixel"
        groups.setdefault(re.sub(r"\d+(\.\d+)?", "#", reason), []).append((str(r.acquisition), reason))
    parts = []
    for members in list(groups.values())[:limit]:
        ids = ", ".join(a for a, _ in members)
        parts.append(f"{ids}: {members[0][1]}" if len(members) == 1 else f"{ids}: e.g. {members[0][0]}: {members[0][1]}")
    if len(groups) > limit:
        parts.append(f"and {sum(len(v) for v in list(groups.values())[limit:])} more")
    return f"rejected {len(bad)}: " + "; ".join(parts)


# ----------------------------------------------------------------------------------------------
# the whole session


def solve_session(session: Session | str | os.PathLike, *, progress: bool = False,
                  uncertainty: bool = True, mc_trials: int = 0, seed: int = 0) -> Solution:
    """Solve every camera of a session. Raises ``InputError`` on bad input and ``SolveError`` when a
    camera cannot be aligned trustworthily."""
    if not isinstance(session, Session):
        session = load_session(session)
    decl, decl_sigma, decl_source = session_declination(session)
    acq = acquisition_table(session, decl)
    n_images = sum(int((session.acquisitions[c.id].astype(str) != "").sum()) for c in session.cameras)
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=n_images, desc="targets", unit="image", leave=False)
    cameras = {}
    try:
        for cam in session.cameras:
            sol = solve_camera(session, acq, cam, declination_sigma_deg=decl_sigma, progress=bar)
            if sol.error:
                raise SolveError(sol.error)
            cameras[cam.id] = sol
    finally:
        if bar is not None:
            bar.close()
    solution = Solution(session, acq, cameras, decl, decl_sigma, decl_source)
    if uncertainty:
        from .uncertainty import attach_uncertainty
        attach_uncertainty(solution, mc_trials=mc_trials, seed=seed, progress=progress)
    return solution


def _num(x):
    if x is None:
        return None
    x = float(x)
    return x if np.isfinite(x) else None


def _text(x):
    return x if isinstance(x, str) else None


def result_dict(sol: Solution) -> dict:
    """The JSON result (schema ``boresight.result/1``)."""
    s = sol.session
    cams = []
    for c in sol.cameras.values():
        points = []
        for p in c.points.itertuples(index=False):
            points.append({
                "acquisition": p.acquisition, "used": bool(p.used), "reason": _text(p.reason),
                "pixel_source": p.pixel_source, "u_px": _num(p.u_px), "v_px": _num(p.v_px),
                "confidence": _num(p.confidence), "residual_deg": _num(p.residual_deg),
                "d_azimuth_deg": _num(p.d_azimuth_deg), "d_elevation_deg": _num(p.d_elevation_deg),
                "normalised_residual": _num(p.normalised_residual)})
        entry = {"id": c.id, "yaw_deg": c.ypr_deg[0], "pitch_deg": c.ypr_deg[1], "roll_deg": c.ypr_deg[2],
                 "M_cam_body": np.asarray(c.M_cam_body).tolist(),
                 "quaternion_wxyz": quaternion_wxyz_from_matrix(c.M_cam_body).tolist(),
                 "rms_deg": c.rms_deg, "n_used": c.n_used, "n_rejected": int(len(c.points) - c.n_used)}
        entry.update(c.uncertainty)
        entry["warnings"] = list(c.warnings)
        entry["points"] = points
        cams.append(entry)
    acq = []
    for a in sol.acquisitions.itertuples(index=False):
        acq.append({"id": a.id, "start": str(a.start), "end": str(a.end), "used": bool(a.used), "reason": _text(a.reason),
                    "n_ahrs": int(a.n_ahrs), "n_epochs": int(a.n_epochs), "n_fixed": int(a.n_fixed),
                    "heading_deg": _num(a.heading_deg), "pitch_deg": _num(a.pitch_deg), "roll_deg": _num(a.roll_deg),
                    "heading_std_deg": _num(a.heading_std_deg), "pitch_std_deg": _num(a.pitch_std_deg),
                    "roll_std_deg": _num(a.roll_std_deg), "heading_drift_deg": _num(a.heading_drift_deg),
                    "pitch_drift_deg": _num(a.pitch_drift_deg), "roll_drift_deg": _num(a.roll_drift_deg),
                    "target_sd_max_m": _num(a.target_sd_max_m), "target_spread_m": _num(a.target_spread_m)})
    return {
        "schema": SCHEMA, "session": s.name, "software": {"name": "boresight", "version": __version__},
        "declination": {"deg": sol.declination_deg, "sigma_deg": sol.declination_sigma_deg,
                        "source": sol.declination_source},
        "time_scale": s.time_scale, "files": dict(s.files),
        "quality": {k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(s.quality).items()},
        "cameras": cams, "acquisitions": acq,
    }


def write_result(sol: Solution | dict, path) -> None:
    """Write the result JSON atomically (a temporary file in the same folder, then a rename)."""
    data = sol if isinstance(sol, dict) else result_dict(sol)
    atomic_write_text(path, json.dumps(data, indent=1, allow_nan=False) + "\n")




def format_table(sol: Solution) -> str:
    """The per-camera table printed by ``boresight solve``."""
    head = f"{'camera':<10} {'n used':>6} {'yaw':>9} {'pitch':>9} {'roll':>9} {'rms':>7}"
    sig = any("sigma_deg" in c.uncertainty for c in sol.cameras.values())
    if sig:
        head += f"   {'1-sigma yaw/pitch/roll':>24}"
    lines = [f"session {sol.session.name}: camera rotation w.r.t. the AHRS body frame (deg, 3-2-1)", head]
    for c in sol.cameras.values():
        line = (f"{c.id:<10} {c.n_used:>6} {c.ypr_deg[0]:>9.3f} {c.ypr_deg[1]:>9.3f} {c.ypr_deg[2]:>9.3f} "
                f"{c.rms_deg:>7.3f}")
        if sig:
            s = c.uncertainty["sigma_deg"]
            line += f"   {s['yaw']:>7.3f} {s['pitch']:>7.3f} {s['roll']:>7.3f}"
        lines.append(line)
        for w in c.warnings:
            lines.append(f"  warning: {w}")
        acq_used = dict(zip(sol.acquisitions["id"], sol.acquisitions["used"]))
        for p in c.points[~c.points["used"].astype(bool)].itertuples():
            if acq_used.get(p.acquisition, True):  # rejected acquisitions are listed below
                lines.append(f"  point {p.acquisition} not used: {_text(p.reason)}")
    n_rej = int((~sol.acquisitions["used"]).sum())
    if n_rej:
        lines.append(f"{n_rej} acquisition(s) rejected:")
        for a in sol.acquisitions[~sol.acquisitions["used"]].itertuples():
            lines.append(f"  {a.id}: {a.reason}")
    return "\n".join(lines)
