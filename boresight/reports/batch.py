"""Batches: many sessions reported in parallel processes, and ``index.html`` comparing them.

The index lists the sessions in date order (first acquisition start) and tests each camera's mounting
against the previous session that has it with ``boresight compare``'s pod test
(:func:`boresight.estimate.compare.compare_results`: every camera's change, every pair's relative change and
the pod jointly, Holm at alpha; "moved" is the verdict of the simplest explanation the data do not reject).
Each row gives the camera's verdict against the requirements (PASS, FAIL with the failing checks, or "no
requirement") and the page opens with "N sessions: P pass, F fail, R no requirement, E not reported; M
cameras moved": the ``counts`` of ``index.json`` (schema ``boresight.batch/1``, :func:`index_data`), written
next to it from the same object. A session that could not be reported is one row with its one-line reason.
"""

from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from .. import __version__
from ..formats.output import atomic_write_text
from ..geometry.attitude import ANGLES
from .html import STYLE, escape, figure_png_base64, fmt, plural, table
from .session_run import run_report  # not session_report: each worker process imports this module

__all__ = ["INDEX_SCHEMA", "VERDICTS", "run_batch", "session_date", "ordered", "changes", "index_data",
           "summary_text", "index_html", "write_index"]

INDEX_SCHEMA = "boresight.batch/1"
#: a session's verdict in index.json and index.html, one word per meaning
VERDICTS = ("PASS", "FAIL", "no requirement", "not reported")


def _one_line(err: Exception) -> str:
    """The error's message on one line (its class name only when it has no message)."""
    return " ".join(str(err).split()) or type(err).__name__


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
    # spawned, not forked: a child forked while a thread of this process (tqdm's monitor, a BLAS or OpenCV pool)
    # holds a lock waits on that lock forever; a report takes seconds, a spawned start a fraction of that
    with ProcessPoolExecutor(max_workers=max(1, jobs), mp_context=multiprocessing.get_context("spawn")) as pool:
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
    """{(session name, camera id): that camera's entry of the comparison (schema ``boresight.compare/3``,
    :func:`boresight.estimate.compare.compare_results`) with the previous successful session holding it, plus
    ``"previous"`` (that session's name), ``"finding"`` (the comparison's sentence) and ``"common"`` (the
    comparison's common change: AHRS or whole pod)}."""
    from ..estimate.compare import compare_results

    last, out = {}, {}
    for r in rows:
        if not r["ok"]:
            continue
        by_prev = {}
        for c in r["result"]["cameras"]:
            if c["id"] in last:
                by_prev.setdefault(last[c["id"]], []).append(c["id"])
            last[c["id"]] = r["name"]
        for prev_name, ids in by_prev.items():
            prev = next(p for p in rows if p["name"] == prev_name)
            cmp = compare_results(prev["result"], r["result"], alpha)
            for c in cmp["cameras"]:
                if c["id"] in ids:
                    out[(r["name"], c["id"])] = {**c, "previous": prev_name, "finding": cmp["finding"],
                                                 "common": cmp["common"]["moved"]}
    return out


def _session_entry(r: dict, ch: dict) -> dict:
    """One ``sessions[]`` entry of index.json (:func:`index_data`)."""
    from ..estimate.verdict import check_text

    base = {"name": r["name"], "path": r["session"], "report": None, "date": None, "verdict": "not reported",
            "reason": r["error"], "failing_checks": [], "moved_cameras": [], "undecided_cameras": [],
            "common_change": None}
    if not r["ok"]:
        return base
    res = r["result"]
    v = res.get("verdict") or {}
    mine = [(cid, c) for (name, cid), c in ch.items() if name == r["name"]]
    common = {c["common"] for _, c in mine} - {None, False}
    return {**base, "report": f"{r['name']}/report.html", "date": session_date(res) or None,
            "verdict": {True: "PASS", False: "FAIL"}.get(v.get("pass"), "no requirement"), "reason": v.get("reason"),
            "failing_checks": [{"camera": c["id"], "check": check_text(k)} for c in res.get("cameras", [])
                               for k in (c.get("verdict") or {}).get("checks", []) if not k["pass"]],
            "moved_cameras": [cid for cid, c in mine if c["moved"] is True],
            "undecided_cameras": [cid for cid, c in mine if c["moved"] == "undecided"],
            "common_change": (True if True in common else "undecided") if common else (False if mine else None)}


def index_data(rows: list[dict], alpha: float = 0.01, ch: dict | None = None) -> dict:
    """index.json (schema ``boresight.batch/1``): ``{"schema", "alpha", "sessions": [{"name", "path",
    "report", "date", "verdict" (PASS, FAIL, no requirement, not reported), "reason", "failing_checks",
    "moved_cameras", "undecided_cameras", "common_change"}], "counts": {"sessions", "pass", "fail",
    "no_requirement", "not_reported", "moved_cameras"}}``; index.html states these counts and no others.
    ``ch``: :func:`changes` of ``rows`` when already computed."""
    ch = changes(rows, alpha) if ch is None else ch
    sessions = [_session_entry(r, ch) for r in rows]
    n = {v: sum(s["verdict"] == v for s in sessions) for v in VERDICTS}
    counts = {"sessions": len(sessions), "pass": n["PASS"], "fail": n["FAIL"], "no_requirement": n["no requirement"],
              "not_reported": n["not reported"], "moved_cameras": sum(len(s["moved_cameras"]) for s in sessions)}
    return {"schema": INDEX_SCHEMA, "alpha": alpha, "sessions": sessions, "counts": counts}


def summary_text(counts: dict) -> str:
    """``N sessions: P pass, F fail, R no requirement, E not reported; M cameras moved`` (the words of the
    verdict column)."""
    return (f"{plural(counts['sessions'], 'session')}: {counts['pass']} pass, {counts['fail']} fail, "
            f"{counts['no_requirement']} no requirement, {counts['not_reported']} not reported; "
            f"{plural(counts['moved_cameras'], 'camera')} moved")


def _verdict_cell(camera: dict) -> tuple:
    from ..estimate.verdict import failed_checks_text

    v = camera.get("verdict") or {}
    if v.get("pass") is None:
        return ("none verdict", "no requirement")
    if v["pass"]:
        return ("pass verdict", "PASS")
    return ("fail verdict", f"FAIL: {escape(failed_checks_text(v))}")


def _rejected_cell(result: dict, camera: dict) -> tuple:
    """The camera's points not used, and how many of its acquisitions (those with a point of it) were rejected."""
    bad = {a["id"] for a in result.get("acquisitions", []) if not a.get("used", True)}
    n_acq = len({p.get("acquisition") for p in camera.get("points", []) if p.get("acquisition") in bad})
    return ("rejected", f"{plural(int(camera.get('n_rejected', 0)), 'point')}, {n_acq} acq.")


def _change_cell(ch) -> tuple:
    if ch is None:
        return ("change", "first")
    if ch["z"] is None:
        return ("change", f"vs {escape(ch['previous'])}: no covariance")
    z = " / ".join(f"{ch['z'][a]:+.1f}" for a in ANGLES)
    word = {True: "moved", "undecided": "undecided"}.get(ch["moved"])
    if word is None and ch.get("common") not in (None, False):
        word = "AHRS or pod moved" if ch["common"] is True else "AHRS or pod undecided"
    if word:
        return ("moved change", f"{word} (z {z}) vs {escape(ch['previous'])}: {escape(ch['finding'])}")
    return ("change", f"z {z} vs {escape(ch['previous'])}")


def index_html(rows: list[dict], alpha: float = 0.01, index: dict | None = None, ch: dict | None = None) -> str:
    """The batch index: the angles figure and one table, sessions in the order given (see :func:`ordered`),
    a row per camera with a link to the report, the date, the rejected counts and the change from the
    previous session ("moved" and its z per angle), a failed session as one row with its reason."""
    from .figures import plot_batch_angles

    good = [r for r in rows if r["ok"]]
    ch = changes(rows, alpha) if ch is None else ch          # each pair of sessions compared once
    index = index or index_data(rows, alpha, ch)
    counts = index["counts"]
    parts = ["<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>boresight batch: "
             f"{plural(counts['sessions'], 'session')}</title>", STYLE,
             "<style>body {font-family: sans-serif; margin: 2em;} td.reason {max-width: 50em; white-space: normal;}"
             "</style></head><body>",
             f"<h1>boresight batch: {plural(counts['sessions'], 'session')}</h1>",
             f"<p class='summary' id='counts'><b>{escape(summary_text(counts))}</b> (index.json: the same "
             f"counts, one entry per session)</p>",
             f"<p>Sessions in date order (first acquisition). Each camera is compared with the previous session "
             f"that has it: z = change / 1-sigma per angle (yaw / pitch / roll); <b>moved</b> by "
             f"<code>boresight compare</code> (every camera's change, every pair's relative change and the pod "
             f"jointly, family-wise false-alarm rate {alpha:g}, Holm; the simplest explanation the data do not "
             f"reject). The verdict is the session's against its requirements: PASS, FAIL, no requirement, or "
             f"not reported (the session could not be reported; its reason).</p>"]
    if good:
        parts.append(f'<img class="figure" alt="angles per camera across sessions" '
                     f'src="data:image/png;base64,{figure_png_base64(plot_batch_angles(good))}">')
    header = ["session", "date (first acquisition)", "status", "verdict", "camera", "yaw (deg)", "pitch (deg)",
              "roll (deg)",
              "1-sigma y/p/r", "rms (deg)", "points used", "rejected", "change from the previous session"]
    trs, attrs = [], []
    for r in rows:
        name = escape(r["name"])
        if not r["ok"]:
            trs.append([("text session", name), ("date", ""), ("failed", "not reported"),
                        ("reason", escape(r["error"]), f'colspan="{len(header) - 3}"')])
            attrs.append(f'data-session="{name}"')
            continue
        res = r["result"]
        link = f'<a href="{name}/report.html">{name}</a>'
        for c in res["cameras"]:
            s = c.get("sigma_deg", {})
            trs.append([("text session", link), ("date", escape(session_date(res)[:16])), ("ok", "reported"),
                        _verdict_cell(c), ("camera", escape(c["id"]))]
                       + [(f"{a}_deg", fmt(c[f"{a}_deg"], 3)) for a in ANGLES]
                       + [("sigma", " / ".join(fmt(s.get(a), 3) for a in ANGLES)),
                          ("rms_deg", fmt(c["rms_deg"], 3)), ("n_used", str(c["n_used"])),
                          _rejected_cell(res, c),
                          _change_cell(ch.get((r["name"], c["id"])))])
            attrs.append(f'data-session="{name}" data-camera="{escape(c["id"])}"')
    parts.append(table("sessions", header, trs, "Sessions", attrs))
    parts.append(f"<p>boresight {__version__}</p></body></html>")
    return "\n".join(parts)


def write_index(rows: list[dict], path, alpha: float = 0.01) -> dict:
    """Write :func:`index_html` of ``rows`` to ``path`` and :func:`index_data`, the object its counts are drawn
    from, to ``index.json`` next to it (both atomically); returns that object."""
    import json

    ch = changes(rows, alpha)
    index = index_data(rows, alpha, ch)
    atomic_write_text(Path(path).with_name("index.json"), json.dumps(index, indent=1, allow_nan=False) + "\n")
    atomic_write_text(path, index_html(rows, alpha, index, ch))
    return index
