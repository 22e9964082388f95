"""Batches: many sessions reported in parallel processes, and ``index.html`` comparing them.

The index lists the sessions in date order (first acquisition start) and tests each camera's mounting
against the previous session that has it (:func:`boresight.estimate.compare.camera_difference`: the change,
its z per angle, a 3-dof chi-square, "moved" when p < alpha). A session that failed is one row with its
one-line reason.
"""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from .. import __version__
from ..formats.output import atomic_write_text
from ..geometry.attitude import ANGLES
from .html import STYLE, escape, figure_png_base64, fmt, plural, table
from .session_report import run_report

__all__ = ["run_batch", "session_date", "ordered", "changes", "index_html", "write_index"]


def _one_line(err: Exception) -> str:
    return f"{type(err).__name__}: {' '.join(str(err).split())}"


def _report_job(session, out, kw):
    try:
        return {"ok": True, "result": run_report(session, out, **kw), "error": None}
    except Exception as err:  # noqa: BLE001 - a batch lists every failure and carries on
        return {"ok": False, "result": None, "error": _one_line(err)}


def _names(sessions) -> list[str]:
    names, seen = [], {}
    for s in sessions:
        base = Path(s).resolve().name or "session"
        seen[base] = seen.get(base, 0) + 1
        names.append(base if seen[base] == 1 else f"{base}-{seen[base]}")
    return names


def run_batch(sessions, out, *, jobs: int | None = None, progress: bool = True, **kw) -> list[dict]:
    """Report every session into ``out/<name>/`` in parallel processes and write ``out/index.html``.
    Returns one row per session in date order (failed sessions last, in the given order): ``name,
    session, ok, result, error``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    names = _names(sessions)
    rows = [{"name": n, "session": str(s), "ok": False, "result": None, "error": None}
            for n, s in zip(names, sessions)]
    jobs = jobs or min(len(rows), os.cpu_count() or 1)
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=len(rows), desc="reports", unit="session", leave=False)
    with ProcessPoolExecutor(max_workers=max(1, jobs)) as pool:
        futures = {pool.submit(_report_job, r["session"], out / r["name"], kw): r for r in rows}
        for fut in as_completed(futures):
            try:
                futures[fut].update(fut.result())
            except Exception as err:  # noqa: BLE001 - a worker that died (memory, signal) is one failed row
                futures[fut].update(ok=False, result=None, error=_one_line(err))
            if bar is not None:
                bar.update(1)
    if bar is not None:
        bar.close()
    rows = ordered(rows)
    write_index(rows, out / "index.html")
    return rows


def session_date(result: dict) -> str:
    """The start of a session's first acquisition (text as in result.json, sortable), or ''."""
    starts = sorted(str(a["start"]) for a in result.get("acquisitions", []) if a.get("start"))
    return starts[0] if starts else ""


def ordered(rows: list[dict]) -> list[dict]:
    """Successful sessions by date (first acquisition start), then the failed ones in their given order."""
    good = sorted((r for r in rows if r["ok"]), key=lambda r: session_date(r["result"]))
    return good + [r for r in rows if not r["ok"]]


def changes(rows: list[dict], alpha: float = 0.01) -> dict:
    """{(session name, camera id): comparison with the previous successful session holding that camera}
    (:func:`boresight.estimate.compare.camera_difference`, plus ``"previous"``: that session's name)."""
    from ..estimate.compare import camera_difference

    last, out = {}, {}
    for r in rows:
        if not r["ok"]:
            continue
        for c in r["result"]["cameras"]:
            if c["id"] in last:
                prev_name, prev = last[c["id"]]
                out[(r["name"], c["id"])] = {**camera_difference(prev, c, alpha), "previous": prev_name}
            last[c["id"]] = (r["name"], c)
    return out


def _change_cell(ch) -> tuple:
    if ch is None:
        return ("change", "first")
    if ch["z"] is None:
        return ("change", f"vs {escape(ch['previous'])}: no covariance")
    z = " / ".join(f"{ch['z'][a]:+.1f}" for a in ANGLES)
    if ch["moved"]:
        return ("moved change", f"moved (z {z}, p {ch['p_value']:.1g}) vs {escape(ch['previous'])}")
    return ("change", f"z {z} vs {escape(ch['previous'])}")


def index_html(rows: list[dict], alpha: float = 0.01) -> str:
    """The batch index: the angles figure and one table, sessions in the order given (see :func:`ordered`),
    a row per camera with a link to the report, the date, the rejected counts and the change from the
    previous session ("moved" and its z per angle), a failed session as one row with its reason."""
    from .figures import plot_batch_angles

    good = [r for r in rows if r["ok"]]
    ch = changes(rows, alpha)
    n_moved = sum(1 for c in ch.values() if c["moved"])
    parts = ["<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>boresight batch: "
             f"{plural(len(rows), 'session')}</title>", STYLE,
             "<style>body {font-family: sans-serif; margin: 2em;} td.reason {max-width: 50em; white-space: normal;}"
             "</style></head><body>",
             f"<h1>boresight batch: {plural(len(rows), 'session')}, {len(rows) - len(good)} failed, "
             f"{plural(n_moved, 'camera')} moved</h1>",
             f"<p>Sessions in date order (first acquisition). Each camera is compared with the previous session "
             f"that has it: z = change / 1-sigma per angle (yaw / pitch / roll), <b>moved</b> when the chi-square "
             f"of the three angles has p &lt; {alpha:g}.</p>"]
    if good:
        parts.append(f'<img class="figure" alt="angles per camera across sessions" '
                     f'src="data:image/png;base64,{figure_png_base64(plot_batch_angles(good))}">')
    header = ["session", "date (first acquisition)", "status", "camera", "yaw (deg)", "pitch (deg)", "roll (deg)",
              "1-sigma y/p/r", "rms (deg)", "points used", "rejected", "change from the previous session"]
    trs, attrs = [], []
    for r in rows:
        name = escape(r["name"])
        if not r["ok"]:
            trs.append([("text session", name), ("date", ""), ("failed", "failed"),
                        ("reason", escape(r["error"]), f'colspan="{len(header) - 3}"')])
            attrs.append(f'data-session="{name}"')
            continue
        res = r["result"]
        link = f'<a href="{name}/report.html">{name}</a>'
        n_acq = sum(1 for a in res.get("acquisitions", []) if not a.get("used", True))
        for c in res["cameras"]:
            s = c.get("sigma_deg", {})
            trs.append([("text session", link), ("date", escape(session_date(res)[:16])), ("ok", "ok"),
                        ("camera", escape(c["id"]))]
                       + [(f"{a}_deg", fmt(c[f"{a}_deg"], 3)) for a in ANGLES]
                       + [("sigma", " / ".join(fmt(s.get(a), 3) for a in ANGLES)),
                          ("rms_deg", fmt(c["rms_deg"], 3)), ("n_used", str(c["n_used"])),
                          ("rejected", f"{c.get('n_rejected', 0)} points, {n_acq} acq."),
                          _change_cell(ch.get((r["name"], c["id"])))])
            attrs.append(f'data-session="{name}" data-camera="{escape(c["id"])}"')
    parts.append(table("sessions", header, trs, "Sessions", attrs))
    parts.append(f"<p>boresight {__version__}</p></body></html>")
    return "\n".join(parts)


def write_index(rows: list[dict], path) -> None:
    atomic_write_text(path, index_html(rows))
