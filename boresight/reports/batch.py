"""Batches: many sessions reported in parallel processes, and ``index.html`` comparing them."""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from .. import __version__
from ..formats.output import atomic_write_text
from ..geometry.attitude import ANGLES
from .html import STYLE, escape, figure_png_base64, fmt, table
from .session_report import run_report

__all__ = ["run_batch", "index_html", "write_index"]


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


def index_html(rows: list[dict]) -> str:
    """The batch index: the angles figure and a table with a link to each report (or its error)."""
    from .figures import plot_batch_angles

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
        link = f'<a href="{escape(r["name"])}/report.html">{escape(r["name"])}</a>' if r["ok"] else escape(r["name"])
        if not r["ok"]:
            trs.append([("text session", link), ("failed", "failed"), ("reason", escape(r["error"]))] +
                       [("", "")] * 6)
            continue
        for c in r["result"]["cameras"]:
            s = c.get("sigma_deg", {})
            trs.append([("text session", link), ("ok", "ok"), ("camera", escape(c["id"]))]
                       + [(f"{a}_deg", fmt(c[f"{a}_deg"], 3)) for a in ANGLES]
                       + [("sigma", " / ".join(fmt(s.get(a), 3) for a in ANGLES)),
                          ("rms_deg", fmt(c["rms_deg"], 3)), ("n_used", str(c["n_used"]))])
    parts.append(table("sessions", header, trs, "Sessions"))
    parts.append(f"<p>boresight {__version__}</p></body></html>")
    return "\n".join(parts)


def write_index(rows: list[dict], path) -> None:
    atomic_write_text(path, index_html(rows))
