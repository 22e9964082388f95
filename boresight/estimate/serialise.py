"""result.json (schema ``boresight.result/1``, docs/result-format.md): the one serialiser of a
:class:`~boresight.estimate.result.SessionResult`. Every number written is finite or ``null``."""

from __future__ import annotations

import dataclasses
import json

import numpy as np

from .. import __version__
from ..formats.output import atomic_write_text
from ..formats.paths import check_output_path
from ..geometry.attitude import ANGLES, quaternion_wxyz_from_matrix
from .result import CameraResult, SessionResult
from .verdict import with_verdicts

__all__ = ["SCHEMA", "result_dict", "write_result"]

SCHEMA = "boresight.result/1"


def _num(x):
    if x is None:
        return None
    x = float(x)
    return x if np.isfinite(x) else None


def _text(x):
    return x if isinstance(x, str) else None


def _uncertainty(u) -> dict:
    if u is None:
        return {}
    out = {"sigma_deg": u.sigma_deg, "covariance_deg2": np.asarray(u.covariance_deg2).tolist(),
           "error_budget_deg": u.error_budget_deg, "chi_square": u.chi_square, "observability": u.observability}
    if u.mc_trials:
        out.update(mc_sigma_deg=u.mc_sigma_deg, mc_trials=u.mc_trials)
    out.update(sigma_axes_deg=u.sigma_axes_deg, covariance_axes_deg2=np.asarray(u.covariance_axes_deg2).tolist())
    if u.position is not None:
        out["position"] = u.position
    return out


def _relative(r) -> dict:
    sd = np.sqrt(np.diag(r.covariance_deg2))
    out = {"from": r.from_id, "to": r.to_id, "M_to_from": np.asarray(r.M_to_from).tolist(),
           "yaw_deg": r.ypr_deg[0], "pitch_deg": r.ypr_deg[1], "roll_deg": r.ypr_deg[2],
           "sigma_deg": dict(zip(ANGLES, sd.tolist())), "covariance_deg2": np.asarray(r.covariance_deg2).tolist(),
           "sigma_axes_deg": dict(zip("xyz", np.sqrt(np.diag(r.covariance_axes_deg2)).tolist())),
           "covariance_axes_deg2": np.asarray(r.covariance_axes_deg2).tolist()}
    if r.mc_sigma_deg is not None:
        out["mc_sigma_deg"] = r.mc_sigma_deg
    return out


def _camera(c: CameraResult) -> dict:
    points = [{"acquisition": p.acquisition, "used": bool(p.used), "reason": _text(p.reason),
               "pixel_source": _text(p.pixel_source), "u_px": _num(p.u_px), "v_px": _num(p.v_px),
               "confidence": _num(p.confidence), "residual_deg": _num(p.residual_deg),
               "d_azimuth_deg": _num(p.d_azimuth_deg), "d_elevation_deg": _num(p.d_elevation_deg),
               "normalised_residual": _num(p.normalised_residual),
               "influence_deg": (dict(zip(ANGLES, map(float, p.influence_deg)))
                                 if np.all(np.isfinite(p.influence_deg)) else None)}
              for p in c.points.itertuples(index=False)]
    entry = {"id": c.id, "yaw_deg": c.ypr_deg[0], "pitch_deg": c.ypr_deg[1], "roll_deg": c.ypr_deg[2],
             "M_cam_body": np.asarray(c.M_cam_body).tolist(),
             "quaternion_wxyz": quaternion_wxyz_from_matrix(c.M_cam_body).tolist(),
             "rms_deg": c.rms_deg, "n_used": c.n_used, "n_rejected": int(len(c.points) - c.n_used)}
    entry.update(_uncertainty(c.uncertainty))
    intr = c.observations.intrinsics
    entry["intrinsics"] = {"image_width": int(intr.width), "image_height": int(intr.height),
                           "camera_matrix": np.asarray(intr.K).tolist(),
                           "distortion_coefficients": np.asarray(intr.dist, float).ravel().tolist()}
    entry["position_body_m"] = None   # the projection centre in the body frame: not known from a session v1
    if c.posterior is not None:
        entry["posterior"] = c.posterior
    entry["warnings"] = list(c.warnings)
    entry["points"] = points
    return entry


def _acquisition(a) -> dict:
    return {"id": a.id, "start": str(a.start), "end": str(a.end), "used": bool(a.used), "reason": _text(a.reason),
            "n_ahrs": int(a.n_ahrs), "n_epochs": int(a.n_epochs), "n_fixed": int(a.n_fixed),
            "heading_deg": _num(a.heading_true_deg), "pitch_deg": _num(a.pitch_deg), "roll_deg": _num(a.roll_deg),
            "heading_std_deg": _num(a.heading_std_deg), "pitch_std_deg": _num(a.pitch_std_deg),
            "roll_std_deg": _num(a.roll_std_deg), "heading_drift_deg": _num(a.heading_drift_deg),
            "pitch_drift_deg": _num(a.pitch_drift_deg), "roll_drift_deg": _num(a.roll_drift_deg),
            "target_sd_max_m": _num(a.target_sd_max_m), "target_spread_m": _num(a.target_spread_m)}


def result_dict(result: SessionResult) -> dict:
    """The JSON result (schema ``boresight.result/1``)."""
    s = result.session
    return with_verdicts({
        "schema": SCHEMA, "session": s.name, "software": {"name": "boresight", "version": __version__},
        "declination": {"deg": result.declination.deg, "sigma_deg": result.declination.sigma_deg,
                        "source": result.declination.source},
        "time_scale": s.time_scale, "files": dict(s.files),
        "quality": {k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(s.quality).items()},
        "cameras": [_camera(c) | _camera_datum(result.datum, c.id) for c in result.cameras.values()],
        "acquisitions": [_acquisition(a) for a in result.acquisitions.itertuples(index=False)],
    } | _pod(result.pod) | _datum(result.datum), result)   # verdict: estimate.verdict, judged on the SessionResult


def _pod(pod) -> dict:
    if pod is None:
        return {}
    return {"session_covariance_deg2": np.asarray(pod.covariance_deg2).tolist(),
            "relative": [_relative(r) for r in pod.relative]}


def _attitude(a, name: str) -> dict:
    return {"yaw_deg": a.ypr_deg[0], "pitch_deg": a.ypr_deg[1], "roll_deg": a.ypr_deg[2],
            "sigma_deg": dict(zip(ANGLES, a.sigma_deg)), "covariance_deg2": np.asarray(a.covariance_deg2).tolist(),
            name: np.asarray(a.M).tolist()}


def _camera_datum(datum, camera_id: str) -> dict:
    """``cameras[].datum``: the camera in the body axes the marks define (none without marks)."""
    if datum is None or camera_id not in datum.cameras:
        return {}
    return {"datum": _attitude(datum.cameras[camera_id], "M_cam_datum")}


def _datum(datum) -> dict:
    """``datum``: the marks, the AHRS in the body axes, where roll comes from (no key without marks)."""
    if datum is None:
        return {}
    return {"datum": {
        "marks": [{"id": m.id, "used": m.used, "reason": None if m.reason is None else str(m.reason),
                   "residual_mm": _num(m.residual_mm)} for m in datum.marks],
        "ahrs": None if datum.ahrs is None else _attitude(datum.ahrs, "M_ahrs_datum"),
        "roll_from": datum.roll_from, "warnings": list(datum.warnings)}}


def write_result(result: SessionResult | dict, path) -> None:
    """Write the result JSON atomically (a temporary file in the same folder, then a rename). Refused
    (``InputError``) when ``path`` is, or is inside, one of the session's input files."""
    if not isinstance(result, dict):
        check_output_path(path, inputs=[result.session.root / f for f in result.session.files], what="result")
    data = result if isinstance(result, dict) else result_dict(result)
    atomic_write_text(path, json.dumps(data, indent=1, allow_nan=False) + "\n")
