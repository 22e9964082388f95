"""Acquisition windows: the static AHRS attitude and the fixed RTK target position averaged over each
window ``[start, end]``, and the quality gates that reject a window with a reason (paper section 2:
"a critical point is the control of attitude angles drift ... and the control of GPS estimated accuracy").

Headings are averaged circularly (359.9 and 0.1 deg average to 0) and corrected from magnetic to true with
the session's declination. RTK errors are time-correlated: the sd columns are the error of a window's
*mean*, so the epochs' covariances are averaged, not divided by their number.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import InputError, quoted
from ..formats.session import Session
from ..geometry.attitude import circular_mean, wrap_pi
from ..geometry.geodesy import M_ned_ecef, ecef_to_geodetic
from .reasons import reason, refusal, text

__all__ = ["acquisition_table", "camera_position", "mean_attitude_rad", "ACQUISITION_COLUMNS"]

#: the columns of :func:`acquisition_table`
ACQUISITION_COLUMNS = (
    "id", "start", "end", "n_ahrs", "heading_true_deg", "pitch_deg", "roll_deg", "heading_std_deg",
    "heading_drift_deg", "pitch_std_deg", "pitch_drift_deg", "roll_std_deg", "roll_drift_deg", "n_epochs",
    "n_fixed", "target_x_m", "target_y_m", "target_z_m", "target_cov_ecef_m2", "target_sd_max_m",
    "target_spread_m", "target_sd_file_m", "used", "reasons", "reason")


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


def _ahrs_window(session: Session, acq, row: dict, reasons: list) -> None:
    """Average the AHRS samples of one window into ``row``; gate them into ``reasons``."""
    q = session.quality
    ahrs = session.ahrs
    t_ahrs = ahrs["time"].to_numpy()
    w = _window(t_ahrs, acq.start, acq.end)
    n = w.stop - w.start
    if n == 0:
        raise InputError(f"acquisition {quoted(acq.id)}: no AHRS sample in window {acq.start} .. {acq.end} (GPST): "
                         "the files or time scales do not match", file=session.acquisitions_file,
                         line=int(acq.line))
    t_s = (t_ahrs[w] - t_ahrs[w.start]) / np.timedelta64(1, "s")
    hdg = np.radians(ahrs["heading_deg"].to_numpy()[w])
    hdg_mean = circular_mean(hdg)
    hdg_unwrapped = np.degrees(hdg_mean + wrap_pi(hdg - hdg_mean))
    angles = {"heading": hdg_unwrapped, "pitch": ahrs["pitch_deg"].to_numpy()[w],
              "roll": ahrs["roll_deg"].to_numpy()[w]}
    h_offset = session.declination.deg if session.heading_reference == "magnetic" else 0.0
    row["n_ahrs"] = n
    row["heading_true_deg"] = float(np.mod(np.degrees(hdg_mean) + h_offset, 360.0))
    row["pitch_deg"] = float(np.mean(angles["pitch"]))
    row["roll_deg"] = float(np.mean(angles["roll"]))
    for k, (name, x) in enumerate(angles.items()):
        std = float(np.std(x, ddof=1)) if n > 1 else 0.0
        drift = _drift_deg(t_s, x)
        row[f"{name}_std_deg"] = std
        row[f"{name}_drift_deg"] = drift
        if std > q.ahrs_max_std_deg[k]:
            reasons.append(reason("ahrs_std", angle=name, value=std, limit=q.ahrs_max_std_deg[k]))
        if drift > q.ahrs_max_drift_deg[k]:
            reasons.append(reason("ahrs_drift", angle=name, value=drift, limit=q.ahrs_max_drift_deg[k]))
    if n < q.min_ahrs_samples:
        reasons.insert(0, reason("ahrs_samples", n=n, limit=q.min_ahrs_samples))


def _rtk_window(session: Session, acq, row: dict, reasons: list) -> None:
    """Average the fixed RTK epochs of the target in one window into ``row``; gate them into ``reasons``."""
    q = session.quality
    epochs = session.target.epochs
    t_gnss = epochs["time"].to_numpy()
    g = _window(t_gnss, acq.start, acq.end)
    n_epochs = g.stop - g.start
    if n_epochs == 0:
        raise InputError(f"acquisition {quoted(acq.id)}: no RTK epoch of the target in window {acq.start} .. "
                         f"{acq.end} (GPST): the files or time scales do not match",
                         file=session.acquisitions_file, line=int(acq.line))
    fixed = np.flatnonzero(epochs["Q"].to_numpy()[g] == 1) + g.start
    row["n_epochs"] = n_epochs
    row["n_fixed"] = len(fixed)
    if len(fixed) == 0:
        reasons.insert(0, reason("no_fixed_epoch", n_epochs=n_epochs, file=Path(session.target.path).name))
        row.update(target_x_m=np.nan, target_y_m=np.nan, target_z_m=np.nan,
                   target_cov_ecef_m2=np.full((3, 3), np.nan), target_sd_max_m=np.nan, target_spread_m=np.nan,
                   target_sd_file_m=(np.nan,) * 3)
        return
    xyz = epochs[["x_m", "y_m", "z_m"]].to_numpy()[fixed]
    mean = xyz.mean(axis=0)
    if session.phase_centre.offset_m:           # RTK measures the phase centre; the images see the visual centre
        lat, lon, _ = ecef_to_geodetic(mean)
        mean = mean + session.phase_centre.offset_m * M_ned_ecef(float(lat), float(lon))[2]
    c = session.target.cov_ecef_m2[fixed].mean(axis=0)
    sd_max = float(np.sqrt(np.max(np.diag(c))))  # the gate judges the file's own sd columns
    if session.errors.target_sigma_m is not None:
        c = np.eye(3) * session.errors.target_sigma_m ** 2
    # scatter of the fixed positions themselves: a static target does not move; a target that was still
    # being carried (mistimed window, wrong time scale) does
    spread = float(np.sqrt(np.linalg.eigvalsh(np.cov(xyz.T))[-1])) if len(fixed) > 1 else 0.0
    cols = ("sdn_m", "sde_m", "sdu_m") if session.target.layout in ("llh", "nmea") else ("sdx_m", "sdy_m", "sdz_m")
    sd_file = (tuple(np.sqrt(np.mean(epochs[list(cols)].to_numpy(float)[fixed] ** 2, axis=0)))
               if all(k in epochs for k in cols) else (np.nan,) * 3)
    row.update(target_x_m=mean[0], target_y_m=mean[1], target_z_m=mean[2], target_cov_ecef_m2=c,
               target_sd_max_m=sd_max, target_spread_m=spread, target_sd_file_m=sd_file)
    if len(fixed) < q.min_fixed_epochs:
        reasons.append(reason("fixed_epochs", n=len(fixed), limit=q.min_fixed_epochs))
    if sd_max > q.max_rtk_sd_m:
        reasons.append(reason("rtk_sd", value_cm=100 * sd_max, limit_cm=100 * q.max_rtk_sd_m))
    if spread > q.max_target_spread_m:
        reasons.append(reason("target_moved", value_cm=100 * spread, limit_cm=100 * q.max_target_spread_m))


def acquisition_table(session: Session) -> pd.DataFrame:
    """One row per acquisition with the window averages and the quality-gate verdict.

    Columns (:data:`ACQUISITION_COLUMNS`): ``id, start, end, n_ahrs, heading_true_deg`` (declination
    applied), ``pitch_deg, roll_deg``, per angle ``*_std_deg`` (sample std in the window) and ``*_drift_deg``
    (trend across it), ``n_epochs, n_fixed, target_x_m, target_y_m, target_z_m`` (ECEF mean of the fixed
    epochs), ``target_cov_ecef_m2`` (3x3, error of that mean), ``target_sd_max_m`` (largest ECEF-axis sd of
    the file's covariance), ``target_spread_m`` (rms scatter of the fixed positions along their widest axis),
    ``used``, ``reasons`` (tuple of :class:`~boresight.estimate.reasons.Reason`) and ``reason`` (their text,
    ``None`` when used).
    """
    rows = []
    for acq in session.acquisitions.itertuples(index=False):
        row, reasons = {"id": acq.id, "start": acq.start, "end": acq.end}, []
        _ahrs_window(session, acq, row, reasons)
        _rtk_window(session, acq, row, reasons)
        row["used"] = not reasons
        row["reasons"] = tuple(reasons)
        row["reason"] = text(reasons)
        rows.append(row)
    table = pd.DataFrame(rows, columns=list(ACQUISITION_COLUMNS))
    table["reason"] = pd.Series([r["reason"] for r in rows], dtype=object, index=table.index)  # None stays None
    return table


def mean_attitude_rad(acq: pd.DataFrame) -> np.ndarray:
    """(heading, pitch, roll) rad of the aircraft averaged over the used windows (heading circularly)."""
    used = acq[acq["used"].astype(bool)] if acq["used"].any() else acq
    h = np.radians(used["heading_true_deg"].to_numpy(float))
    return np.array([circular_mean(h), np.radians(used["pitch_deg"].mean()), np.radians(used["roll_deg"].mean())])


def camera_position(session: Session, camera_id: str, M_ecef_body: np.ndarray | None = None
                    ) -> tuple[np.ndarray, np.ndarray]:
    """ECEF position (m) of a camera's projection centre and the error covariance (m^2) of its survey: the
    mean of the fixed RTK epochs of its antenna plus the antenna offset (``[[cameras]]
    antenna_offset_body_m``, body frame) mapped by ``M_ecef_body`` (the mean parked attitude)."""
    survey = session.camera_positions[camera_id]
    fixed = survey.epochs["Q"].to_numpy() == 1
    if not fixed.any():
        raise refusal("no_survey_fix", camera=camera_id, file=survey.path)
    xyz = survey.epochs[["x_m", "y_m", "z_m"]].to_numpy()[fixed].mean(axis=0)
    cov = survey.cov_ecef_m2[fixed].mean(axis=0)
    if session.errors.camera_sigma_m is not None:
        cov = np.eye(3) * session.errors.camera_sigma_m ** 2
    offset = np.asarray(next(c for c in session.cameras if c.id == camera_id).antenna_offset_body_m, float)
    if np.any(offset) and M_ecef_body is not None:
        xyz = xyz + M_ecef_body @ offset
    return xyz, cov
