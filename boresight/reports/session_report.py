"""The session report: the notebook ``session_report.ipynb`` executed with papermill on one session ->
``report.html`` (one self-contained page), ``result.json`` and the executed notebook; and the HTML tables
the notebook shows.

``run_report(session, out)`` runs the notebook through :func:`boresight.reports.runner.run_notebook`
(staging folder, atomic moves: a failed run leaves nothing). A failing cell raises ``InputError`` or
``SolveError`` (when the cell raised one) or ``ReportError``, with the cell's error on one line.

The tables carry ids and classes a test or a script can find: ``<table id="summary">`` has one
``<tr data-camera=ID>`` per camera whose ``<td class=KEY>`` cells hold the result.json value ``KEY`` at the
printed precision. The tables: ``verdict``, ``summary``, ``truth`` and ``draws`` (simulated sessions),
``provenance``, ``files``, ``acquisitions``, ``rejections`` (a note ``rejections-note`` when nothing was rejected),
``rejected-candidates`` (a note ``rejected-candidates-note`` when there is none); a table longer than
``appendix.FIRST_ROWS`` rows is shown as its counts per reason (``<id>-counts``) and first rows (``<id>-first``),
whole in a collapsed ``<details class="appendix">`` (not printed) and in the CSV appendix ``<id>.csv`` next to the
report (``APPENDICES``), ``sigma`` (with the 1-sigma about each camera's axes;
``gimbal-warning`` under it for a camera near nadir), ``chi-square``, ``position`` (6-DoF; else a note
``position-note``), ``relative`` (with the note ``relative-note``), ``posterior`` (sampled by the notebook)
or ``posterior-solve`` (the solve's).
"""

from __future__ import annotations

import platform
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pandas as pd

from .. import __version__
from ..geometry.attitude import ANGLES, wrap_deg
from .appendix import APPENDICES, long_table_html
from .html import escape, fmt, plural, table
from .session_run import NOTEBOOK_NAME, OUTPUTS, _first_date, run_report, title_text  # noqa: F401 - its API
from .uncertainty_tables import DECIMALS

__all__ = ["NOTEBOOK_NAME", "OUTPUTS", "APPENDICES", "title_text", "heading_html", "verdict_html", "summary_html",
           "use_counts", "use_counts_text", "rejected_list_html", "provenance_html", "rejections", "rejections_html",
           "window_rtk_sd", "acquisitions_html", "rejected_candidates_html", "run_report"]

def _text(x) -> str:
    """A reason or label as text: empty for None/NaN (pandas stores a missing reason as NaN)."""
    return x if isinstance(x, str) else ""


def heading_html(data: dict) -> str:
    """The report's heading: the session, the date of its first acquisition and its cameras."""
    date = _first_date(data)
    cams = ", ".join(escape(c["id"]) for c in data.get("cameras", []))
    when = f"first acquisition {escape(date)} ({escape(data.get('time_scale', ''))})" if date else ""
    return (f'<h1 id="report-title">Boresight report: {escape(data.get("session", ""))}</h1>'
            f'<p class="note">{when}; cameras {cams}; boresight {escape(data["software"]["version"])}</p>')


def _verdict_word(v) -> tuple[str, str]:
    return {True: ("pass", "PASS"), False: ("fail", "FAIL")}.get(v, ("none", "not judged"))


def verdict_html(data: dict) -> str:
    """PASS/FAIL per camera with the failing checks in words (result.json ``verdict``), and the
    requirements they were judged against; or that no requirement was stated."""
    from ..estimate.verdict import failed_checks_text

    sv = data.get("verdict") or {}
    req = sv.get("requirements") or {}
    if sv.get("pass") is None:
        head = ('<div class="verdict none" id="session-verdict"><b>No requirement stated</b>: the cameras are '
                "not judged. State them in session.toml <code>[requirements]</code> or with "
                "<code>--require-sigma-deg</code>, <code>--require-max-rms-deg</code>, "
                "<code>--require-min-points</code>, <code>--require-nominal-tolerance-deg</code>.</div>")
    else:
        cls, word = _verdict_word(sv["pass"])
        failed = sv.get("cameras_failed") or []
        more = (f": {plural(len(failed), 'camera')} failed ({escape(', '.join(failed))})" if failed
                else ": every camera meets the requirements")
        head = f'<div class="verdict {cls}" id="session-verdict">Session <b>{word}</b>{more}.</div>'
    rows, attrs = [], []
    for c in data["cameras"]:
        v = c.get("verdict") or {}
        cls, word = _verdict_word(v.get("pass"))
        checks = v.get("checks", [])
        if v.get("pass") is False:
            why = failed_checks_text(v)
        elif v.get("pass"):
            why = f"{'all ' if len(checks) > 1 else ''}{plural(len(checks), 'check')} met"
        else:
            why = v.get("reason", "")
        rows.append([("camera", escape(c["id"])), (cls, word), ("text checks", escape(why))])
        attrs.append(f'data-camera="{escape(c["id"])}"')
    stated = []
    if req.get("sigma_deg"):
        stated.append("1-sigma " + " / ".join(f"{a} {req['sigma_deg'][a]:g}" for a in ANGLES) + " deg")
    for key, words in (("max_rms_deg", "rms <= {:g} deg"), ("min_points", "points used >= {}"),
                       ("nominal_tolerance_deg", "within {:g} deg of the nominal mounting")):
        if req.get(key) is not None:
            stated.append(words.format(req[key]))
    caption = "Verdict" + (f" (required: {'; '.join(stated)})" if stated else "")
    return head + table("verdict", ["camera", "verdict", "failing checks"], rows,
                        caption, attrs) + _advice_html(data)


def _advice_html(data: dict) -> str:
    """What would pass each failed check (result.json ``verdict.checks[].advice``), with its predicted value."""
    from ..estimate.verdict import check_text

    items = []
    for c in data["cameras"]:
        for ch in (c.get("verdict") or {}).get("checks", []):
            if ch["pass"] or not ch.get("advice"):
                continue
            acts = "".join(f"<li>{escape(a['action'])}"
                           + ("" if a["predicted_deg"] is None else f": <b>{a['predicted_deg']:.3f} deg</b>") + "</li>"
                           for a in ch["advice"])
            items.append(f"<li>{escape(c['id'])}, {escape(check_text(ch))}:<ul>{acts}</ul></li>")
    if not items:
        return ""
    return ('<div class="advice" id="verdict-advice"><b>What would pass</b> (each action alone, its predicted value '
            f"from the error model):<ul>{''.join(items)}</ul></div>")


def summary_html(sol, nominal: dict | None = None) -> str:
    """Per camera yaw/pitch/roll (deg, 3-2-1, paper Table 3) with 1-sigma, the estimate minus the session's
    ``nominal_ypr_deg`` per angle, rms and points used/rejected."""
    header = ["camera", "yaw (deg)", "pitch (deg)", "roll (deg)", "1-sigma yaw", "1-sigma pitch",
              "1-sigma roll", "yaw - nominal", "pitch - nominal", "roll - nominal", "rms (deg)", "points used",
              "points rejected"]
    nominal = nominal or {c.id: c.nominal_ypr_deg for c in sol.session.cameras}
    rows, attrs = [], []
    d, s = DECIMALS["deg"], DECIMALS["sigma"]
    for c in sol.cameras.values():
        sigma = c.uncertainty.sigma_deg if c.uncertainty else {}
        off = wrap_deg(np.asarray(c.ypr_deg, float) - np.asarray(nominal.get(c.id, (0, 0, 0)), float))
        row = [("camera", escape(c.id))]
        row += [(f"{a}_deg", fmt(v, d)) for a, v in zip(ANGLES, c.ypr_deg)]
        row += [(f"sigma_{a}_deg", fmt(sigma.get(a), s)) for a in ANGLES]
        row += [(f"{a}_minus_nominal_deg", f"{v:+.{DECIMALS['nominal']}f}") for a, v in zip(ANGLES, off)]
        row += [("rms_deg", fmt(c.rms_deg, DECIMALS["rms"])), ("n_used", str(c.n_used)),
                ("n_rejected", str(len(c.points) - c.n_used))]
        rows.append(row)
        attrs.append(f'data-camera="{escape(c.id)}"')
    return table("summary", header, rows, "Camera rotation with respect to the AHRS body frame "
                 "(M_cam_body = M321(yaw, pitch, roll)); minus nominal: the estimate minus the session's "
                 "nominal_ypr_deg", attrs)


def use_counts(sol) -> dict:
    """The counts the report states about what was used, from the tables it draws (``sol.acquisitions``, each
    camera's ``points``): ``{"acquisitions", "acquisitions_used", "acquisitions_rejected", "cameras": {id:
    {"seen", "used", "rejected"}}}``; a camera's points are the acquisitions whose image of it shows the target
    (``seen``), the others outside its view."""
    acq = sol.acquisitions
    n_bad = int((~acq["used"].astype(bool)).sum())
    cams = {}
    for c in sol.cameras.values():
        used = int(c.points["used"].astype(bool).sum())
        cams[c.id] = {"seen": len(c.points), "used": used, "rejected": len(c.points) - used}
    return {"acquisitions": len(acq), "acquisitions_used": len(acq) - n_bad, "acquisitions_rejected": n_bad,
            "cameras": cams}


def use_counts_text(counts: dict) -> str:
    """``38 acquisitions, 38 used. Target seen by pan in 35 (35 used), ...; the other acquisitions have no image of
    that camera (the target outside its view).`` from :func:`use_counts`."""
    n, cams = counts["acquisitions"], counts["cameras"]
    text = f"{plural(n, 'acquisition')}, {counts['acquisitions_used']} used"
    if counts["acquisitions_rejected"]:
        text += f", {counts['acquisitions_rejected']} rejected (for every camera)"
    per = ", ".join(f"{escape(i)} in {c['seen']} ({c['used']} used"
                    + (f", {c['rejected']} rejected)" if c["rejected"] else ")") for i, c in cams.items())
    text += f". Target seen by {per}" if cams else ""
    if any(c["seen"] < n for c in cams.values()):
        text += "; the other acquisitions have no image of that camera (the target outside its view)"
    return text + "."


def rejected_list_html(sol) -> str:
    """What was seen and used (:func:`use_counts_text`), then a short list of what was not used and why: each
    rejected acquisition (every camera) and each rejected point of an otherwise used acquisition."""
    acq = sol.acquisitions
    rejected = {a.id: _text(a.reason) for a in acq.itertuples(index=False) if not a.used}
    items = [f"<li>acquisition <b>{escape(i)}</b> (every camera): {escape(r)}</li>" for i, r in rejected.items()]
    for c in sol.cameras.values():
        for p in c.points.itertuples(index=False):
            if not p.used and p.acquisition not in rejected:
                items.append(f"<li>point <b>{escape(p.acquisition)}</b> of {escape(c.id)}: "
                             f"{escape(_text(p.reason) or 'not usable')}</li>")
    counts = use_counts_text(use_counts(sol))
    if not items:
        return f'<p class="note" id="rejected-summary">{counts} Nothing was rejected.</p>'
    return (f'<p class="note" id="use-counts">{counts} Not used (details under <i>AHRS and RTK stability</i>):</p>'
            f'<ul class="rejected" id="rejected-summary">{"".join(items)}</ul>')


def provenance_html(sol, session_path=None, appendix_dir=None) -> str:
    """Where the numbers come from: session, software, declination, every input file and its SHA-256 (a long
    list as its first rows and the CSV appendix ``files.csv`` in ``appendix_dir``)."""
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
    items = sorted(s.files.items())
    files = [[("text file", escape(f)), ("text sha256", f"<code>{escape(h)}</code>")] for f, h in items]
    return (table("provenance", ["item", "value"], rows, "Provenance")
            + long_table_html("files", ["input file", "SHA-256"], files, f"Input files ({len(files)}) and their "
                              "SHA-256", records=[list(i) for i in items], csv_name="files.csv",
                              appendix_dir=appendix_dir, what=("input file", "input files")))


def rejections(sol) -> pd.DataFrame:
    """Every rejected acquisition (camera ``all``) and every rejected point of each camera, with the reason."""
    rows = [{"camera": "all", "acquisition": a.id, "reason": _text(a.reason)}
            for a in sol.acquisitions.itertuples(index=False) if not a.used]
    for c in sol.cameras.values():
        for p in c.points.itertuples(index=False):
            if not p.used:
                rows.append({"camera": c.id, "acquisition": p.acquisition, "reason": _text(p.reason) or "not usable"})
    return pd.DataFrame(rows, columns=["camera", "acquisition", "reason"])


def rejections_html(sol, appendix_dir=None) -> str:
    """Every rejected acquisition and point with its reason (table ``rejections``; a long one as its counts per
    reason, first rows and the CSV appendix ``rejections.csv``); a note ``rejections-note`` when nothing was
    rejected."""
    df = rejections(sol)
    n_acq = int((~sol.acquisitions["used"].astype(bool)).sum())
    caption = (f"{n_acq} of {plural(len(sol.acquisitions), 'acquisition')} rejected; "
               f"{plural(int((df['camera'] != 'all').sum()), 'point')} rejected in total")
    if df.empty:
        return f'<p class="note" id="rejections-note">{escape(caption)}: nothing to list.</p>'
    rows = [[("camera", escape(r.camera)), ("text acquisition", escape(r.acquisition)), ("reason", escape(r.reason))]
            for r in df.itertuples(index=False)]
    return long_table_html("rejections", ["camera", "acquisition", "reason"], rows, caption,
                           records=df.values.tolist(), csv_name="rejections.csv", appendix_dir=appendix_dir,
                           reasons=list(df["reason"]), what=("rejection", "rejections"))


def window_rtk_sd(sol) -> pd.DataFrame:
    """Per acquisition the target's RTK sd as the .pos file states it, in the file's own frame (n, e, u for
    an llh file, x, y, z ECEF for an xyz file): the root mean square of each sd column over the window's
    fixed epochs (m; NaN without a fixed epoch). Columns ``id`` and ``sd<axis>_m``."""
    from .figures import rtk_sd_axes

    tgt = sol.session.target
    columns, names = rtk_sd_axes(tgt)
    t = tgt.epochs["time"].to_numpy("datetime64[ns]")
    fixed = tgt.epochs["Q"].to_numpy() == 1
    sd = tgt.epochs[list(columns)].to_numpy(float)
    rows = []
    for a in sol.acquisitions.itertuples(index=False):
        lo = np.searchsorted(t, np.datetime64(pd.Timestamp(a.start), "ns"), "left")
        hi = np.searchsorted(t, np.datetime64(pd.Timestamp(a.end), "ns"), "right")
        w = np.flatnonzero(fixed[lo:hi]) + lo
        rms = np.sqrt(np.mean(sd[w] ** 2, axis=0)) if len(w) else np.full(3, np.nan)
        rows.append({"id": a.id, **{f"sd{n}_m": float(v) for n, v in zip(names, rms)}})
    return pd.DataFrame(rows, columns=["id"] + [f"sd{n}_m" for n in names])


def acquisitions_html(sol, appendix_dir=None) -> str:
    """Per acquisition: AHRS std/drift, RTK fixed epochs and the target's sd as the .pos file states it (its
    own axes, averaged over the window's fixed epochs), used or the reason why not (table ``acquisitions``; a
    long one as its counts per outcome, first rows and the CSV appendix ``acquisitions.csv``)."""
    sd = window_rtk_sd(sol)
    axes = [c[2:-2] for c in sd.columns[1:]]
    header = (["acquisition", "AHRS samples", "heading std", "pitch std", "roll std", "heading drift",
               "RTK fixed/epochs"] + [f"RTK sd{n} (cm)" for n in axes] + ["used", "reason"])
    rows, records = [], []
    for a, s in zip(sol.acquisitions.itertuples(index=False), sd.itertuples(index=False)):
        values = [a.id, str(a.n_ahrs), fmt(a.heading_std_deg, 3), fmt(a.pitch_std_deg, 3), fmt(a.roll_std_deg, 3),
                  fmt(a.heading_drift_deg, 3), f"{a.n_fixed}/{a.n_epochs}"] + [fmt(100 * v, 2) for v in s[1:]]
        keys = (["text acquisition", "n_ahrs", "heading_std_deg", "pitch_std_deg", "roll_std_deg",
                 "heading_drift_deg", "n_fixed"] + [f"target_sd{n}_cm" for n in axes])
        rows.append([(k, escape(v)) for k, v in zip(keys, values)]
                    + [("used ok" if a.used else "used failed", "yes" if a.used else "no"),
                       ("reason", escape(_text(a.reason)))])
        records.append(values + ["yes" if a.used else "no", _text(a.reason)])
    outcome = [("used" if r[-2] == "yes" else f"rejected: {r[-1]}") for r in records]
    return long_table_html("acquisitions", header, rows,
                           f"Acquisitions (angles in deg; std and drift inside the window; RTK sd as "
                           f"{Path(sol.session.target.path).name} states it, {'/'.join(axes)}, rms over the fixed "
                           "epochs)", records=records, csv_name="acquisitions.csv", appendix_dir=appendix_dir,
                           reasons=outcome, what=("acquisition", "acquisitions"))


def _label_reason(label: str, verdict: str) -> str:
    """What a rejected candidate's short label means (the thumbnails' legend), its verdict without numbers when
    no label fits: the kinds of rejection counted on the page."""
    from .thumbnails import CANDIDATE_LABELS
    return f"{label}: {CANDIDATE_LABELS[label][1]}" if label in CANDIDATE_LABELS else verdict


def rejected_candidates_html(sol, appendix_dir=None) -> str:
    """Every candidate of every image that was not taken as the target, with its short label (the thumbnails')
    and its reason, per camera and acquisition (table ``rejected-candidates``): a long list as its counts per
    reason, its first rows and the CSV appendix ``rejected-candidates.csv`` in ``appendix_dir``; a note
    ``rejected-candidates-note`` when there is none."""
    from .thumbnails import candidate_label, rejected_candidates

    rows, records, n_images = [], [], 0
    for c in sol.cameras.values():
        ident = getattr(c, "identification", None)
        n_images += len(ident.candidates) if ident is not None else 0
        for acq, cand, verdict in rejected_candidates(c):
            rows.append([("camera", escape(c.id)), ("text acquisition", escape(acq)), ("u_px", fmt(cand.u_px, 1)),
                         ("v_px", fmt(cand.v_px, 1)), ("radius_px", fmt(cand.radius_px, 1)),
                         ("snr", fmt(cand.snr, 1)), ("text label", escape(candidate_label(verdict))),
                         ("reason", escape(verdict))])
            records.append([c.id, acq, fmt(cand.u_px, 1), fmt(cand.v_px, 1), fmt(cand.radius_px, 1),
                            fmt(cand.snr, 1), candidate_label(verdict), verdict])
    if not rows:
        what = (f"the search found no blob other than the one used in any of the {plural(n_images, 'image')} "
                "searched" if n_images else "no image searched (pixels picked by hand)")
        return f'<p class="note" id="rejected-candidates-note">No candidate rejected: {what}.</p>'
    header = ["camera", "acquisition", "u (px)", "v (px)", "radius (px)", "SNR", "label", "reason"]
    head = (f'<p class="note" id="rejected-candidates-head"><b>Rejected target candidates</b>: '
            f"{plural(len(rows), 'candidate')} in {plural(n_images, 'image')} searched (pixel, label on the "
            "thumbnails, reason).</p>")
    return head + long_table_html("rejected-candidates", header, rows, "Candidates not taken as the target, per "
                                  "acquisition (pixel coordinates of the image: origin at the centre of the top-left "
                                  "pixel)", records=records, csv_name="rejected-candidates.csv",
                                  appendix_dir=appendix_dir,
                                  reasons=[_label_reason(r[-2], r[-1]) for r in records],
                                  what=("candidate", "candidates"))
