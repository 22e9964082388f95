"""The session report: the notebook ``session_report.ipynb`` executed with papermill on one session ->
``report.html`` (one self-contained page), ``result.json`` and the executed notebook; and the HTML tables
the notebook shows.

``run_report(session, out)`` runs the notebook through :func:`boresight.reports.runner.run_notebook`
(staging folder, atomic moves: a failed run leaves nothing). A failing cell raises ``InputError`` or
``SolveError`` (when the cell raised one) or ``ReportError``, with the cell's error on one line.

The tables carry ids and classes a test or a script can find: ``<table id="summary">`` has one
``<tr data-camera=ID>`` per camera whose ``<td class=KEY>`` cells hold the result.json value ``KEY`` at the
printed precision.
"""

from __future__ import annotations

import json
import platform
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pandas as pd

from .. import __version__
from ..errors import InputError
from ..geometry.attitude import ANGLES
from .html import STYLE, escape, fmt, table
from .runner import run_notebook

__all__ = ["NOTEBOOK_NAME", "OUTPUTS", "DECIMALS", "summary_html", "provenance_html", "rejections",
           "rejections_html", "acquisitions_html", "posterior_html", "uncertainty_html", "run_report"]

NOTEBOOK_NAME = "session_report.ipynb"
OUTPUTS = ("result.json", NOTEBOOK_NAME, "report.html")   # report.html last: it is what a reader opens
#: printed precision (decimals) of the summary's columns
DECIMALS = {"deg": 3, "sigma": 3, "rms": 3}


def summary_html(sol) -> str:
    """Per camera yaw/pitch/roll (deg, 3-2-1, paper Table 3) with 1-sigma, rms and points used/rejected."""
    header = ["camera", "yaw (deg)", "pitch (deg)", "roll (deg)", "1-sigma yaw", "1-sigma pitch",
              "1-sigma roll", "rms (deg)", "points used", "points rejected"]
    rows, attrs = [], []
    d, s = DECIMALS["deg"], DECIMALS["sigma"]
    for c in sol.cameras.values():
        sigma = c.uncertainty.sigma_deg if c.uncertainty else {}
        row = [("camera", escape(c.id))]
        row += [(f"{a}_deg", fmt(v, d)) for a, v in zip(ANGLES, c.ypr_deg)]
        row += [(f"sigma_{a}_deg", fmt(sigma.get(a), s)) for a in ANGLES]
        row += [("rms_deg", fmt(c.rms_deg, DECIMALS["rms"])), ("n_used", str(c.n_used)),
                ("n_rejected", str(len(c.points) - c.n_used))]
        rows.append(row)
        attrs.append(f'data-camera="{escape(c.id)}"')
    return STYLE + table("summary", header, rows, "Camera rotation with respect to the AHRS body frame "
                          "(M_cam_body = M321(yaw, pitch, roll))", attrs)


def provenance_html(sol, session_path=None) -> str:
    """Where the numbers come from: session, software, declination, every input file and its SHA-256."""
    import matplotlib
    import scipy

    s = sol.session
    info = [("session", s.name), ("session folder", session_path or s.root),
            ("software", f"boresight {__version__} (Python {platform.python_version()}, numpy {np.__version__}, "
                         f"scipy {scipy.__version__}, pandas {pd.__version__}, matplotlib {matplotlib.__version__})"),
            ("heading reference", getattr(s, "heading_reference", "")),
            ("declination applied", f"{sol.declination.deg:.3f} deg ± {sol.declination.sigma_deg:.3f} deg (1-sigma)"),
            ("declination source", sol.declination.source), ("time scale", getattr(s, "time_scale", "")),
            ("report made", datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"))]
    rows = [[("text key", escape(k)), ("text value", escape(v))] for k, v in info]
    files = [[("text file", escape(f)), ("text sha256", f"<code>{escape(h)}</code>")] for f, h in sorted(s.files.items())]
    return (table("provenance", ["item", "value"], rows, "Provenance")
            + f"<details><summary>Input files ({len(files)}) and their SHA-256</summary>"
            + table("files", ["input file", "SHA-256"], files) + "</details>")


def rejections(sol) -> pd.DataFrame:
    """Every rejected acquisition (camera ``all``) and every rejected point of each camera, with the reason."""
    rows = [{"camera": "all", "acquisition": a.id, "reason": a.reason}
            for a in sol.acquisitions.itertuples(index=False) if not a.used]
    for c in sol.cameras.values():
        for p in c.points.itertuples(index=False):
            if not p.used:
                rows.append({"camera": c.id, "acquisition": p.acquisition, "reason": p.reason or "not usable"})
    return pd.DataFrame(rows, columns=["camera", "acquisition", "reason"])


def rejections_html(sol) -> str:
    df = rejections(sol)
    n_acq = int((~sol.acquisitions["used"].astype(bool)).sum())
    caption = (f"{n_acq} of {len(sol.acquisitions)} acquisitions rejected; {int((df['camera'] != 'all').sum())} "
               "points rejected in total")
    rows = [[("camera", escape(r.camera)), ("text acquisition", escape(r.acquisition)), ("reason", escape(r.reason))]
            for r in df.itertuples(index=False)]
    if not rows:
        rows = [[("camera", "-"), ("text acquisition", "-"), ("reason", "nothing rejected")]]
    return table("rejections", ["camera", "acquisition", "reason"], rows, caption)


def acquisitions_html(sol) -> str:
    """Per acquisition: AHRS std/drift, RTK fixed epochs and sd, verdict."""
    header = ["acquisition", "AHRS samples", "heading std", "pitch std", "roll std", "heading drift",
              "RTK fixed/epochs", "RTK sd max (cm)", "used", "reason"]
    rows = []
    for a in sol.acquisitions.itertuples(index=False):
        rows.append([("text acquisition", escape(a.id)), ("n_ahrs", str(a.n_ahrs)),
                     ("heading_std_deg", fmt(a.heading_std_deg, 3)), ("pitch_std_deg", fmt(a.pitch_std_deg, 3)),
                     ("roll_std_deg", fmt(a.roll_std_deg, 3)), ("heading_drift_deg", fmt(a.heading_drift_deg, 3)),
                     ("n_fixed", f"{a.n_fixed}/{a.n_epochs}"), ("target_sd_max_cm", fmt(100 * a.target_sd_max_m, 2)),
                     ("used ok" if a.used else "used failed", "yes" if a.used else "no"),
                     ("reason", escape(a.reason or ""))])
    return table("acquisitions", header, rows, "Acquisitions (angles in deg; std and drift inside the window)")


def posterior_html(rows: list[tuple[str, dict, dict]]) -> str:
    """Analytic vs emcee posterior 1-sigma per camera: rows of (camera id, analytic sigma_deg, summary)."""
    header = ["camera"] + [f"{k} 1-sigma {a}" for a in ANGLES for k in ("analytic", "posterior")] + [
        "acceptance", "effective samples (min)"]
    body = []
    for cam_id, analytic, summ in rows:
        row = [("camera", cam_id)]
        for a in ANGLES:
            row += [(f"analytic_{a}", fmt(analytic[a], 3)), (f"posterior_{a}", fmt(summ["sigma_deg"][a], 3))]
        row.append(("acceptance", fmt(summ["acceptance_fraction"], 2)))
        row.append(("ess", "-" if not summ["ess"] else f"{min(summ['ess'].values()):.0f}"))
        body.append(row)
    return table("posterior", header, body, "1-sigma (deg): first-order propagation vs emcee posterior")


def uncertainty_html(sol) -> str:
    """Analytic vs Monte Carlo 1-sigma, the chi-square test and the observability, per camera."""
    sig_rows, chi_rows = [], []
    for c in sol.cameras.values():
        u = c.uncertainty
        if u is None:
            continue
        a, mc = u.sigma_deg, u.mc_sigma_deg or {}
        row = [("camera", escape(c.id))]
        for ang in ANGLES:
            row += [(f"sigma_{ang}_deg", fmt(a.get(ang), 4)), (f"mc_sigma_{ang}_deg", fmt(mc.get(ang), 4))]
        row.append(("mc_trials", str(u.mc_trials or "-")))
        sig_rows.append(row)
        chi, obs = u.chi_square, u.observability
        chi_rows.append([("camera", escape(c.id)), ("chi2", fmt(chi.get("chi2"), 2)), ("dof", escape(chi.get("dof"))),
                         ("variance_factor", fmt(chi.get("variance_factor"), 3)),
                         ("p_value", fmt(chi.get("p_value"), 3)),
                         ("weakest_axis", fmt(obs.get("weakest_axis_to_optical_axis_deg"), 1)),
                         ("warnings text", "<br>".join(escape(w) for w in c.warnings) or "none")])
    header = ["camera"] + [f"{k} {ang}" for ang in ANGLES for k in ("analytic", "Monte Carlo")] + ["MC trials"]
    chi_header = ["camera", "chi-square", "dof", "variance factor", "p-value",
                  "weakest axis to optical axis (deg)", "warnings"]
    return (table("sigma", header, sig_rows, "1-sigma (deg): analytic (first order, whole chain) vs Monte Carlo")
            + table("chi-square", chi_header, chi_rows,
                     "Residuals against the error model (chi-square, 2N - 3 degrees of freedom)"))



def run_report(session, out=None, *, mc_trials: int = 2000, posterior_steps: int = 1500,
               lever_arm_m: float = 1.0, timeout_s: float | None = 600) -> dict:
    """Report one session into the folder ``out`` (default ``reports/<session name>/``); returns the
    result dict (``result.json``). Raises ``InputError``/``SolveError``/``ReportError``."""
    session = Path(session).resolve()
    if not session.is_dir():
        raise InputError("session folder not found", file=session)
    out = Path(out) if out is not None else Path("reports") / session.name
    params = {"session": str(session), "mc_trials": int(mc_trials), "posterior_steps": int(posterior_steps),
              "lever_arm_m": float(lever_arm_m)}
    page = run_notebook(NOTEBOOK_NAME, params, out, "report.html", OUTPUTS, timeout_s=timeout_s,
                        staging_parameter="out")
    return json.loads((page.parent / "result.json").read_text())
