"""Has a camera moved? Two solved sessions of the same aircraft compared camera by camera (schema
``boresight.compare/1``, ``boresight compare OLD NEW``).

Per camera present in both: the difference NEW - OLD of yaw, pitch and roll (deg, wrapped into
(-180, 180]), its 1-sigma from the two sessions' covariances added (independent sessions share no
common-mode error: each has its own camera survey, AHRS bias draw and target positions), z = difference /
sigma per angle, and the chi-square of the three angles together, ``d^T (C_old + C_new)^-1 d`` with 3
degrees of freedom, its p-value and ``moved = p < alpha``. An unmoved camera is flagged with probability
``alpha`` (the false-alarm rate); without a covariance in either result the test is ``null``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..geometry.attitude import ANGLES, wrap_deg

__all__ = ["SCHEMA", "DEFAULT_ALPHA", "camera_difference", "compare_results", "load_result", "format_compare"]

SCHEMA = "boresight.compare/1"
DEFAULT_ALPHA = 0.01


def _covariance(camera: dict) -> np.ndarray | None:
    c = camera.get("covariance_deg2")
    if c is None:
        return None
    c = np.asarray(c, float)
    return c if c.shape == (3, 3) and np.isfinite(c).all() else None


def camera_difference(old: dict, new: dict, alpha: float = DEFAULT_ALPHA) -> dict:
    """One camera of two result.json dicts: ``diff_deg``, ``sigma_deg``, ``z`` ({yaw, pitch, roll}),
    ``chi2`` (3 dof), ``p_value``, ``moved`` (``p_value < alpha``; null without covariances)."""
    from scipy.stats import chi2 as chi2_dist

    d = wrap_deg(np.array([new[f"{a}_deg"] - old[f"{a}_deg"] for a in ANGLES], float))
    c_old, c_new = _covariance(old), _covariance(new)
    out = {"id": new["id"], "diff_deg": dict(zip(ANGLES, d.tolist()))}
    if c_old is None or c_new is None:
        return {**out, "sigma_deg": None, "z": None, "chi2": None, "p_value": None, "moved": None}
    C = c_old + c_new
    sigma = np.sqrt(np.diag(C))
    chi2 = float(d @ np.linalg.solve(C, d))
    p = float(chi2_dist.sf(chi2, 3))
    return {**out, "sigma_deg": dict(zip(ANGLES, sigma.tolist())), "z": dict(zip(ANGLES, (d / sigma).tolist())),
            "chi2": chi2, "p_value": p, "moved": bool(p < alpha)}


def compare_results(old: dict, new: dict, alpha: float = DEFAULT_ALPHA, *, old_name: str | None = None,
                    new_name: str | None = None) -> dict:
    """The comparison (schema ``boresight.compare/1``) of two result.json dicts, cameras in NEW's order;
    ``old``/``new`` in the output name the sessions (default: their ``session`` names)."""
    if not 0.0 < alpha < 1.0:
        raise InputError(f"must be in (0, 1), got {alpha:g}", field="--alpha")
    old_cams = {c["id"]: c for c in old.get("cameras", [])}
    cameras = [camera_difference(old_cams[c["id"]], c, alpha) for c in new.get("cameras", []) if c["id"] in old_cams]
    return {"schema": SCHEMA, "old": old_name or old.get("session"), "new": new_name or new.get("session"),
            "alpha": alpha, "cameras": cameras}


def load_result(path, *, mc_trials: int = 0) -> dict:
    """A result.json dict from ``path``: a result.json file, a report folder holding one (and no
    session.toml), or a session folder (solved here)."""
    p = Path(path)
    if p.is_file():
        try:
            data = json.loads(p.read_text(encoding="utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as err:
            raise InputError(f"not a result.json: {err}", file=p) from None
        if not isinstance(data, dict) or not str(data.get("schema", "")).startswith("boresight.result/"):
            raise InputError("not a result.json (schema boresight.result/1)", file=p)
        return data
    if p.is_dir() and not (p / "session.toml").exists() and (p / "result.json").is_file():
        return load_result(p / "result.json")
    if not p.is_dir():
        raise InputError("neither a session folder nor a result.json", file=p)
    from .pipeline import result_dict, solve_session
    return result_dict(solve_session(p, mc_trials=mc_trials))


def format_compare(cmp: dict) -> str:
    """The comparison as the table ``boresight compare`` prints."""
    lines = [f"{cmp['new']} - {cmp['old']}: change of each camera's mounting (deg), z = change / 1-sigma, "
             f"chi-square of the three angles (3 dof), moved when p < {cmp['alpha']:g}",
             f"{'camera':<10} {'d yaw':>8} {'d pitch':>8} {'d roll':>8}   {'z yaw':>6} {'z pitch':>7} "
             f"{'z roll':>6} {'chi2':>8} {'p':>8}  verdict"]
    for c in cmp["cameras"]:
        d = c["diff_deg"]
        line = f"{c['id']:<10} " + " ".join(f"{d[a]:>8.3f}" for a in ANGLES)
        if c["z"] is None:
            lines.append(line + "   (no covariance: not tested)")
            continue
        z = c["z"]
        line += f"   {z['yaw']:>6.2f} {z['pitch']:>7.2f} {z['roll']:>6.2f} {c['chi2']:>8.2f} {c['p_value']:>8.2g}"
        lines.append(line + ("  MOVED" if c["moved"] else "  not moved"))
    if not cmp["cameras"]:
        lines.append("(no camera in both sessions)")
    return "\n".join(lines)
