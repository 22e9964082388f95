"""Session reports: the notebook executed with papermill -> one self-contained ``report.html``; batches.

``run_report(session, out)`` executes ``notebooks/session_report.ipynb`` (parameters injected, kernel
``python3``) in a hidden staging folder next to ``out``; the notebook solves the session and writes
``result.json``; the executed notebook is converted with nbconvert (code hidden, figures embedded as
base64 PNG). Only when everything succeeded are the three files moved into ``out`` (each by an atomic
rename), so a failed run never leaves a half-written report. A failing cell raises ``InputError`` or
``SolveError`` (when the cell raised one) or ``ReportError``, with the cell's error on one line.

``run_batch(sessions, out)`` reports many sessions in parallel processes and writes ``out/index.html``
comparing the cameras' angles across sessions.

The HTML tables of the report (summary, provenance, rejections, uncertainty) are built here with ids
and classes a test or a script can find: ``<table id="summary">`` has one ``<tr data-camera=ID>`` per
camera whose ``<td class=KEY>`` cells hold the result.json value ``KEY`` at the printed precision.
"""

from __future__ import annotations

import base64
import html
import io
import json
import os
import platform
import shutil
import tempfile
from concurrent.futures import ProcessPoolExecutor, as_completed
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pandas as pd

from . import __version__
from .errors import InputError, SolveError

NOTEBOOK_NAME = "session_report.ipynb"
OUTPUTS = ("result.json", NOTEBOOK_NAME, "report.html")
ANGLES = ("yaw", "pitch", "roll")
#: printed precision (decimals) of the summary's columns
DECIMALS = {"deg": 3, "sigma": 3, "rms": 3}


class ReportError(Exception):
    """The report could not be made (a notebook cell failed for another reason than bad input)."""


def notebook_path() -> Path:
    """The report notebook: ``notebooks/`` of the source tree (editable install) or of the package."""
    here = Path(__file__).resolve().parent
    for p in (here.parent / "notebooks" / NOTEBOOK_NAME, here / "notebooks" / NOTEBOOK_NAME):
        if p.is_file():
            return p
    raise ReportError(f"report notebook {NOTEBOOK_NAME} not found next to the package ({here})")


# ------------------------------------------------------------------------------------------ tables

def _e(x) -> str:
    return html.escape("" if x is None else str(x))


def _f(x, decimals: int) -> str:
    return "" if x is None or not np.isfinite(x) else f"{x:.{decimals}f}"


def _table(table_id: str, header: list[str], rows: list[list[tuple[str, str]]], caption: str = "",
           row_attrs: list[str] | None = None) -> str:
    """An HTML table; each cell is (class, already-escaped text)."""
    out = [f'<table id="{table_id}" class="boresight">']
    if caption:
        out.append(f"<caption>{_e(caption)}</caption>")
    out.append("<thead><tr>" + "".join(f"<th>{_e(h)}</th>" for h in header) + "</tr></thead><tbody>")
    for k, row in enumerate(rows):
        attrs = f" {row_attrs[k]}" if row_attrs else ""
        out.append(f"<tr{attrs}>" + "".join(f'<td class="{c}">{t}</td>' for c, t in row) + "</tr>")
    out.append("</tbody></table>")
    return "\n".join(out)


STYLE = """<style>
table.boresight {border-collapse: collapse; margin: 0.5em 0 1em 0; font-size: 13px;}
table.boresight th, table.boresight td {border: 1px solid #ccc; padding: 3px 8px; text-align: right;}
table.boresight th {background: #f3f3f3;}
table.boresight td.text, table.boresight td.camera, table.boresight td.reason {text-align: left;}
details {margin: 0.5em 0 1em 0;} summary {cursor: pointer; font-weight: bold;}
table.boresight caption {caption-side: top; text-align: left; font-weight: bold; padding: 4px 0;}
td.ok {color: #1a7f37;} td.failed {color: #c62828;}
</style>"""


def summary_html(sol) -> str:
    """Per camera yaw/pitch/roll (deg, 3-2-1, paper Table 3) with 1-sigma, rms and points used/rejected."""
    header = ["camera", "yaw (deg)", "pitch (deg)", "roll (deg)", "1-sigma yaw", "1-sigma pitch",
              "1-sigma roll", "rms (deg)", "points used", "points rejected"]
    rows, attrs = [], []
    d, s = DECIMALS["deg"], DECIMALS["sigma"]
    for c in sol.cameras.values():
        sigma = c.uncertainty.get("sigma_deg", {})
        row = [("camera", _e(c.id))]
        row += [(f"{a}_deg", _f(v, d)) for a, v in zip(ANGLES, c.ypr_deg)]
        row += [(f"sigma_{a}_deg", _f(sigma.get(a), s)) for a in ANGLES]
        row += [("rms_deg", _f(c.rms_deg, DECIMALS["rms"])), ("n_used", str(c.n_used)),
                ("n_rejected", str(len(c.points) - c.n_used))]
        rows.append(row)
        attrs.append(f'data-camera="{_e(c.id)}"')
    return STYLE + _table("summary", header, rows, "Camera rotation with respect to the AHRS body frame "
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
            ("declination applied", f"{sol.declination_deg:.3f} deg ± {sol.declination_sigma_deg:.3f} deg (1-sigma)"),
            ("declination source", sol.declination_source), ("time scale", getattr(s, "time_scale", "")),
            ("report made", datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"))]
    rows = [[("text key", _e(k)), ("text value", _e(v))] for k, v in info]
    files = [[("text file", _e(f)), ("text sha256", f"<code>{_e(h)}</code>")] for f, h in sorted(s.files.items())]
    return (_table("provenance", ["item", "value"], rows, "Provenance")
            + f"<details><summary>Input files ({len(files)}) and their SHA-256</summary>"
            + _table("files", ["input file", "SHA-256"], files) + "</details>")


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
    rows = [[("camera", _e(r.camera)), ("text acquisition", _e(r.acquisition)), ("reason", _e(r.reason))]
            for r in df.itertuples(index=False)]
    if not rows:
        rows = [[("camera", "-"), ("text acquisition", "-"), ("reason", "nothing rejected")]]
    return _table("rejections", ["camera", "acquisition", "reason"], rows, caption)


def acquisitions_html(sol) -> str:
    """Per acquisition: AHRS std/drift, RTK fixed epochs and sd, verdict."""
    header = ["acquisition", "AHRS samples", "heading std", "pitch std", "roll std", "heading drift",
              "RTK fixed/epochs", "RTK sd max (cm)", "used", "reason"]
    rows = []
    for a in sol.acquisitions.itertuples(index=False):
        rows.append([("text acquisition", _e(a.id)), ("n_ahrs", str(a.n_ahrs)),
                     ("heading_std_deg", _f(a.heading_std_deg, 3)), ("pitch_std_deg", _f(a.pitch_std_deg, 3)),
                     ("roll_std_deg", _f(a.roll_std_deg, 3)), ("heading_drift_deg", _f(a.heading_drift_deg, 3)),
                     ("n_fixed", f"{a.n_fixed}/{a.n_epochs}"), ("target_sd_max_cm", _f(100 * a.target_sd_max_m, 2)),
                     ("used ok" if a.used else "used failed", "yes" if a.used else "no"),
                     ("reason", _e(a.reason or ""))])
    return _table("acquisitions", header, rows, "Acquisitions (angles in deg; std and drift inside the window)")


def posterior_html(rows: list[tuple[str, dict, dict]]) -> str:
    """Analytic vs emcee posterior 1-sigma per camera: rows of (camera id, analytic sigma_deg, summary)."""
    header = ["camera"] + [f"{k} 1-sigma {a}" for a in ANGLES for k in ("analytic", "posterior")] + [
        "acceptance", "effective samples (min)"]
    body = []
    for cam_id, analytic, summ in rows:
        row = [("camera", cam_id)]
        for a in ANGLES:
            row += [(f"analytic_{a}", _f(analytic[a], 3)), (f"posterior_{a}", _f(summ["sigma_deg"][a], 3))]
        row.append(("acceptance", _f(summ["acceptance_fraction"], 2)))
        row.append(("ess", "-" if not summ["ess"] else f"{min(summ['ess'].values()):.0f}"))
        body.append(row)
    return _table("posterior", header, body, "1-sigma (deg): first-order propagation vs emcee posterior")


def uncertainty_html(sol) -> str:
    """Analytic vs Monte Carlo 1-sigma, the chi-square test and the observability, per camera."""
    sig_rows, chi_rows = [], []
    for c in sol.cameras.values():
        u = c.uncertainty
        a, mc = u.get("sigma_deg", {}), u.get("mc_sigma_deg", {})
        row = [("camera", _e(c.id))]
        for ang in ANGLES:
            row += [(f"sigma_{ang}_deg", _f(a.get(ang), 4)), (f"mc_sigma_{ang}_deg", _f(mc.get(ang), 4))]
        row.append(("mc_trials", str(u.get("mc_trials", "-"))))
        sig_rows.append(row)
        chi = u.get("chi_square", {})
        obs = u.get("observability", {})
        chi_rows.append([("camera", _e(c.id)), ("chi2", _f(chi.get("chi2"), 2)), ("dof", _e(chi.get("dof"))),
                         ("variance_factor", _f(chi.get("variance_factor"), 3)),
                         ("p_value", _f(chi.get("p_value"), 3)),
                         ("weakest_axis", _f(obs.get("weakest_axis_to_optical_axis_deg"), 1)),
                         ("warnings text", "<br>".join(_e(w) for w in c.warnings) or "none")])
    header = ["camera"] + [f"{k} {ang}" for ang in ANGLES for k in ("analytic", "Monte Carlo")] + ["MC trials"]
    chi_header = ["camera", "chi-square", "dof", "variance factor", "p-value",
                  "weakest axis to optical axis (deg)", "warnings"]
    return (_table("sigma", header, sig_rows, "1-sigma (deg): analytic (first order, whole chain) vs Monte Carlo")
            + _table("chi-square", chi_header, chi_rows,
                     "Residuals against the error model (chi-square, 2N - 3 degrees of freedom)"))


# --------------------------------------------------------------------------------------- one report

def _execution_error(err) -> Exception:
    """The papermill failure as the library's own error, one line."""
    ename = getattr(err, "ename", type(err).__name__)
    evalue = " ".join(str(getattr(err, "evalue", err)).split())
    if ename == "InputError":
        return InputError(evalue)
    if ename == "SolveError":
        return SolveError(evalue)
    cell = getattr(err, "exec_count", None)
    return ReportError(f"report notebook failed{f' in cell {cell}' if cell else ''}: {ename}: {evalue}")


def to_html(nb) -> str:
    """The executed notebook as one self-contained HTML page, code and prompts hidden. nbconvert's CDN
    script tags (require.js, MathJax) are dropped: the reports have no widgets and no math, and a page
    to e-mail must load nothing from the network."""
    import re

    from nbconvert import HTMLExporter

    exporter = HTMLExporter(exclude_input=True, exclude_input_prompt=True, exclude_output_prompt=True)
    body, _ = exporter.from_notebook_node(nb)
    return re.sub(r'<script[^>]*\ssrc="https?://[^"]*"[^>]*>\s*</script>', "", body)


def execute_to_html(notebook: Path, parameters: dict, staging: Path, name: str,
                    timeout_s: float | None) -> str:
    """Execute ``notebook`` with papermill (``parameters`` injected, working folder ``staging``), keep the
    executed copy as ``staging/name`` and return it rendered by :func:`to_html`. A failing cell raises
    its error as ``InputError``/``SolveError`` or a one-line ``ReportError``."""
    import nbformat
    import papermill
    from papermill.exceptions import PapermillExecutionError

    try:
        papermill.execute_notebook(str(notebook), str(staging / name), parameters=dict(parameters),
                                   kernel_name="python3", progress_bar=False, log_output=False,
                                   cwd=str(staging), execution_timeout=timeout_s,
                                   extra_arguments=["--Application.log_level=ERROR"])
    except PapermillExecutionError as err:
        raise _execution_error(err) from None
    return to_html(nbformat.read(staging / name, as_version=4))


def run_report(session, out=None, *, mc_trials: int = 2000, posterior_steps: int = 1500,
               lever_arm_m: float = 1.0, timeout_s: float | None = 600) -> dict:
    """Report one session into the folder ``out`` (default ``reports/<session name>/``); returns the
    result dict (``result.json``). Raises ``InputError``/``SolveError``/``ReportError``."""
    session = Path(session).resolve()
    if not session.is_dir():
        raise InputError("session folder not found", file=session)
    out = Path(out) if out is not None else Path("reports") / session.name
    out = out.resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.", suffix=".tmp"))
    try:
        params = {"session": str(session), "out": str(staging), "mc_trials": int(mc_trials),
                  "posterior_steps": int(posterior_steps), "lever_arm_m": float(lever_arm_m)}
        page = execute_to_html(notebook_path(), params, staging, NOTEBOOK_NAME, timeout_s)
        (staging / "report.html").write_text(page, encoding="utf-8")
        result = json.loads((staging / "result.json").read_text())
        out.mkdir(parents=True, exist_ok=True)
        for name in OUTPUTS:  # report.html last: it is what a reader opens
            os.replace(staging / name, out / name)
        return result
    finally:
        shutil.rmtree(staging, ignore_errors=True)


# ------------------------------------------------------------------------------------------ batches

def _report_job(session, out, kw):
    try:
        return {"ok": True, "result": run_report(session, out, **kw), "error": None}
    except Exception as err:  # noqa: BLE001 - a batch lists every failure and carries on
        return {"ok": False, "result": None, "error": f"{type(err).__name__}: {' '.join(str(err).split())}"}


def _names(sessions) -> list[str]:
    names, seen = [], {}
    for s in sessions:
        base = Path(s).resolve().name or "session"
        seen[base] = seen.get(base, 0) + 1
        names.append(base if seen[base] == 1 else f"{base}-{seen[base]}")
    return names


def run_batch(sessions, out, *, jobs: int | None = None, progress: bool = True, **kw) -> list[dict]:
    """Report every session into ``out/<name>/`` in parallel processes and write ``out/index.html``.
    Returns one row per session (in the given order): ``name, session, ok, result, error``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    names = _names(sessions)
    rows = [{"name": n, "session": str(s), "ok": False, "result": None, "error": None}
            for n, s in zip(names, sessions)]
    jobs = jobs or min(len(rows), os.cpu_count() or 1)
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=len(rows), desc="reports", unit="session")
    with ProcessPoolExecutor(max_workers=max(1, jobs)) as pool:
        futures = {pool.submit(_report_job, r["session"], out / r["name"], kw): r for r in rows}
        for fut in as_completed(futures):
            futures[fut].update(fut.result())
            if bar is not None:
                bar.update(1)
    if bar is not None:
        bar.close()
    write_index(rows, out / "index.html")
    return rows


def figure_png_base64(fig) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    return base64.b64encode(buf.getvalue()).decode("ascii")


def index_html(rows: list[dict]) -> str:
    """The batch index: the angles figure and a table with a link to each report (or its error)."""
    from .plots import plot_batch_angles

    good = [r for r in rows if r["ok"]]
    parts = ["<!DOCTYPE html><html><head><meta charset='utf-8'><title>boresight batch</title>", STYLE,
             "<style>body {font-family: sans-serif; margin: 2em;}</style></head><body>",
             f"<h1>boresight batch: {len(rows)} sessions, {len(rows) - len(good)} failed</h1>"]
    if good:
        parts.append(f'<img alt="angles per camera across sessions" '
                     f'src="data:image/png;base64,{figure_png_base64(plot_batch_angles(good))}">')
    header = ["session", "status", "camera", "yaw (deg)", "pitch (deg)", "roll (deg)", "1-sigma y/p/r",
              "rms (deg)", "points used"]
    trs = []
    for r in rows:
        link = f'<a href="{_e(r["name"])}/report.html">{_e(r["name"])}</a>' if r["ok"] else _e(r["name"])
        if not r["ok"]:
            trs.append([("text session", link), ("failed", "failed"), ("reason", _e(r["error"]))] +
                       [("", "")] * 6)
            continue
        for c in r["result"]["cameras"]:
            s = c.get("sigma_deg", {})
            trs.append([("text session", link), ("ok", "ok"), ("camera", _e(c["id"]))]
                       + [(f"{a}_deg", _f(c[f"{a}_deg"], 3)) for a in ANGLES]
                       + [("sigma", " / ".join(_f(s.get(a), 3) for a in ANGLES)),
                          ("rms_deg", _f(c["rms_deg"], 3)), ("n_used", str(c["n_used"]))])
    parts.append(_table("sessions", header, trs, "Sessions"))
    parts.append(f"<p>boresight {__version__}</p></body></html>")
    return "\n".join(parts)


def write_index(rows: list[dict], path) -> None:
    from .pipeline import atomic_write_text
    atomic_write_text(path, index_html(rows))
