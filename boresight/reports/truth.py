"""Simulated sessions: the solved angles against the simulator's ``truth.json`` (error and z = error / 1-sigma
per angle), and, when a seed's draw is unusual (some |z| > 2), which drawn error explains it.

truth.json (``format: boresight-truth v1``, written by :mod:`boresight.simulate`) states every error it
drew: the AHRS bias per axis against ``noise_model.ahrs.bias_sigma_deg``, the stated declination's error
against ``noise_model.declination.sigma_deg``, each camera's survey error against
``noise_model.camera_survey.offset_sigma_m``. Each becomes a draw with its own z; a large camera-angle z
is put down to the draws of the error sources that dominate that angle's error budget. A draw is typical only
when every |z| is within :data:`UNUSUAL_Z`: the camera angles' and every drawn error's.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from ..geometry.attitude import ANGLES, wrap_deg
from .html import escape, table

__all__ = ["UNUSUAL_Z", "load_truth", "truth_errors", "error_draws", "explain", "draw_notes", "truth_html"]

#: |z| above which a seed's draw is called unusual
UNUSUAL_Z = 2.0
TRUTH_FORMAT = "boresight-truth v1"
#: the largest truth.json read (bytes)
MAX_TRUTH_BYTES = 100_000_000


def load_truth(session_dir) -> dict | None:
    """The simulator's truth.json of a session folder, or ``None`` when there is none (a real session)."""
    from ..formats.textfile import read_regular_file
    p = Path(session_dir) / "truth.json"
    if not os.path.lexists(p):
        return None
    data = read_regular_file(p, max_bytes=MAX_TRUTH_BYTES, what="truth.json")   # the input door: no FIFO, loop
    try:
        truth = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        return None
    return truth if isinstance(truth, dict) and truth.get("format") == TRUTH_FORMAT else None


def truth_errors(data: dict, truth: dict) -> list[dict]:
    """Per camera in both (result.json ``data``, ``truth``): ``{"id", "truth_deg", "error_deg", "sigma_deg",
    "z"}`` with {yaw, pitch, roll} dicts; error = estimate - truth (wrapped), z = error / analytic 1-sigma."""
    rows = []
    for c in data["cameras"]:
        t = truth.get("cameras", {}).get(c["id"])
        if t is None:
            continue
        sigma = c.get("sigma_deg") or {}
        err = {a: float(wrap_deg(c[f"{a}_deg"] - t[f"{a}_deg"])) for a in ANGLES}
        z = {a: (err[a] / sigma[a] if sigma.get(a) else None) for a in ANGLES}
        rows.append({"id": c["id"], "truth_deg": {a: float(t[f"{a}_deg"]) for a in ANGLES}, "error_deg": err,
                     "sigma_deg": {a: sigma.get(a) for a in ANGLES}, "z": z})
    return rows


def error_draws(truth: dict) -> list[dict]:
    """The errors the simulator drew, each ``{"source", "camera", "what", "value", "sigma", "unit", "z"}``;
    ``source`` is the error-budget source it feeds (``ahrs_bias``, ``declination``, ``camera_gps``),
    ``camera`` is ``None`` when every camera shares it."""
    nm = truth.get("noise_model", {})
    draws = []
    bias, bias_sigma = truth.get("ahrs_bias_deg"), nm.get("ahrs", {}).get("bias_sigma_deg")
    if bias and bias_sigma:
        for axis, s in zip(("heading", "pitch", "roll"), bias_sigma):
            if s:
                draws.append({"source": "ahrs_bias", "camera": None, "what": f"AHRS {axis} bias",
                              "value": float(bias[axis]), "sigma": float(s), "unit": "deg"})
    s = nm.get("declination", {}).get("sigma_deg")
    if s and "declination_stated_deg" in truth and "declination_true_deg" in truth:
        draws.append({"source": "declination", "camera": None, "what": "declination stated - true",
                      "value": float(truth["declination_stated_deg"] - truth["declination_true_deg"]),
                      "sigma": float(s), "unit": "deg"})
    s = nm.get("camera_survey", {}).get("offset_sigma_m")
    for cid, cam in truth.get("cameras", {}).items():
        e = cam.get("survey_error_ecef_m")
        if s and e is not None:
            k = int(np.argmax(np.abs(e)))
            draws.append({"source": "camera_gps", "camera": cid, "what": f"{cid} position survey error "
                          f"(largest ECEF axis, {'xyz'[k]})", "value": float(e[k]), "sigma": float(s), "unit": "m"})
    for d in draws:
        d["z"] = d["value"] / d["sigma"]
    return draws


def _dominant_sources(camera: dict, angle: str, share: float = 0.2) -> list[str]:
    """Error-budget sources whose variance is at least ``share`` of the angle's total."""
    budget = camera.get("error_budget_deg") or {}
    var = {s: v.get(angle, 0.0) ** 2 for s, v in budget.items()}
    total = sum(var.values())
    return [s for s, v in var.items() if total and v >= share * total]


def explain(data: dict, truth: dict) -> list[str]:
    """Plain sentences for each camera angle with |z| > :data:`UNUSUAL_Z`: the draws of the sources that
    dominate that angle's budget, largest |z| first, or that no stated draw stands out."""
    draws = error_draws(truth)
    cams = {c["id"]: c for c in data["cameras"]}
    out = []
    for row in truth_errors(data, truth):
        for a in ANGLES:
            z = row["z"][a]
            if z is None or abs(z) <= UNUSUAL_Z:
                continue
            sources = _dominant_sources(cams[row["id"]], a)
            cand = sorted((d for d in draws if d["source"] in sources and d["camera"] in (None, row["id"])),
                          key=lambda d: -abs(d["z"]))
            head = f"{row['id']} {a}: error {row['error_deg'][a]:+.3f} deg is {z:+.1f} sigma"
            big = [d for d in cand if abs(d["z"]) >= 1.5]
            if big:
                why = "; ".join(f"{d['what']} drawn at {d['z']:+.1f} sigma ({d['value']:+.4g} {d['unit']} vs 1-sigma "
                                f"{d['sigma']:.4g} {d['unit']})" for d in big)
                out.append(f"{head}: explained by this seed's draw: {why}.")
            else:
                out.append(f"{head}: no stated draw of its dominant error sources ({', '.join(sources) or 'none'}) "
                           "is beyond 1.5 sigma; the per-point noise (target positions, pixels) adds up to it.")
    return out


def draw_notes(truth: dict) -> list[str]:
    """Plain sentences for each drawn error with |z| > :data:`UNUSUAL_Z`: an unusual draw even when every
    camera angle stays within it (the estimate absorbed it, or the angle it moves has a wide 1-sigma)."""
    return [f"{d['what']} drawn at {d['z']:+.2f} sigma ({d['value']:+.4g} {d['unit']} vs 1-sigma {d['sigma']:.4g} "
            f"{d['unit']}): beyond {UNUSUAL_Z:g} sigma itself, whatever the camera angles' z."
            for d in error_draws(truth) if abs(d["z"]) > UNUSUAL_Z]


def _f(x, d=3, sign=False):
    return "" if x is None else (f"{x:+.{d}f}" if sign else f"{x:.{d}f}")


def truth_html(data: dict, truth: dict) -> str:
    """The truth table (truth, error, z per angle and camera), the list of drawn errors, and the plain
    statement whether this seed's draw is typical or which draw explains an unusual one."""
    rows, attrs = [], []
    for r in truth_errors(data, truth):
        cells = [("camera", escape(r["id"]))]
        for a in ANGLES:
            z = r["z"][a]
            cells += [(f"truth_{a}_deg", _f(r["truth_deg"][a])), (f"error_{a}_deg", _f(r["error_deg"][a], sign=True)),
                      (f"z_{a}" + (" fail" if z is not None and abs(z) > UNUSUAL_Z else ""), _f(z, 2, sign=True))]
        rows.append(cells)
        attrs.append(f'data-camera="{escape(r["id"])}"')
    header = ["camera"] + [f"{k} {a}" for a in ANGLES for k in ("truth", "error", "z")]
    seed = f"preset {truth.get('preset')}, seed {truth.get('seed')}"
    parts = [table("truth", header, rows, f"Simulated session ({seed}): estimate minus truth (deg) and "
                                          "z = error / 1-sigma", attrs)]
    notes = explain(data, truth) + draw_notes(truth)
    zs = [abs(z) for r in truth_errors(data, truth) for z in r["z"].values() if z is not None]
    zs += [abs(d["z"]) for d in error_draws(truth)]
    if notes:
        parts.append(f'<p class="note" id="truth-verdict"><b>Unusual draw</b> ({seed}): some |z| of a camera angle '
                     f"or of a drawn error exceeds {UNUSUAL_Z:g} (expected in about 1 in 22 by chance).</p>"
                     '<ul class="rejected">' + "".join(f"<li>{escape(n)}</li>" for n in notes) + "</ul>")
    else:
        parts.append(f'<p class="note" id="truth-verdict"><b>Typical draw</b> ({seed}): every |z|, of the camera '
                     f"angles and of the drawn errors, is at most {max(zs, default=0):.2f}, within {UNUSUAL_Z:g} "
                     "sigma.</p>")
    draws = error_draws(truth)
    if draws:
        d_rows = [[("text what", escape(d["what"])), ("value", f"{d['value']:+.4g} {d['unit']}"),
                   ("sigma", f"{d['sigma']:.4g} {d['unit']}"),
                   ("z" + (" fail" if abs(d["z"]) > UNUSUAL_Z else ""), f"{d['z']:+.2f}")] for d in draws]
        parts.append(table("draws", ["drawn error", "value", "1-sigma", "z"], d_rows,
                           "Common-mode errors drawn by the simulator (truth.json)"))
    return "\n".join(parts)
