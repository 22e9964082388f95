"""Acquisition windows of a logged session (``boresight import-rosbag``): read from a CSV ``id,start,end``
(UTC, ISO 8601) or found from the target antenna's still periods in its GNSS track, and printed as the
table the import shows. Times are integer nanoseconds of Unix time (UTC)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..errors import InputError, quoted
from .textfile import decode_text, read_regular_file

#: the largest windows CSV read (bytes)
MAX_WINDOWS_BYTES = 10_000_000

__all__ = ["ID_PATTERN", "STILL_HALF_WIDTH_S", "STILL_MAX_GAP_S", "STILL_MAX_SPREAD_M", "STILL_MIN_DURATION_S",
           "find_still_windows", "format_windows", "read_windows_csv"]

STILL_MIN_DURATION_S = 10.0
STILL_MAX_SPREAD_M = 0.02
STILL_HALF_WIDTH_S = 1.0
STILL_MAX_GAP_S = 2.0
#: a window (or camera) id: letters, digits, "_", ".", "-"
ID_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")
_ISO = re.compile(r"(\d{4}-\d{2}-\d{2})[T ](\d{2}:\d{2}:\d{2}(\.\d{1,9})?)Z?")


def find_still_windows(t_ns, xyz_m, *, min_duration_s=STILL_MIN_DURATION_S, max_spread_m=STILL_MAX_SPREAD_M,
                       half_width_s=STILL_HALF_WIDTH_S, max_gap_s=STILL_MAX_GAP_S):
    """Still periods of a GNSS track (fixed epochs only, sorted): ``(windows, rejected)``.

    Rule: an epoch is *still* when the epochs within +-``half_width_s`` of it have an rms distance from
    their median position of at most ``max_spread_m``. A window is a run of consecutive still epochs
    with no gap longer than ``max_gap_s``, lasting at least ``min_duration_s``; its start and end are
    its first and last epochs. A run whose own rms spread about its mean exceeds ``max_spread_m`` (a slow
    drift) is not a window: it is returned in ``rejected``. Each window is a dict ``start_ns, end_ns,
    n_epochs, spread_m``; each rejected run has the same keys plus ``reason``.
    """
    t_ns = np.asarray(t_ns, dtype=np.int64)
    xyz = np.asarray(xyz_m, dtype=float).reshape(-1, 3)
    if len(t_ns) == 0:
        return [], []
    t = (t_ns - t_ns[0]) / 1e9
    lo = np.searchsorted(t, t - half_width_s, side="left")
    hi = np.searchsorted(t, t + half_width_s, side="right")
    still = np.empty(len(t), bool)
    for k in range(len(t)):
        nb = xyz[lo[k]:hi[k]]
        still[k] = np.sqrt(np.mean(np.sum((nb - np.median(nb, axis=0)) ** 2, axis=1))) <= max_spread_m
    windows, rejected = [], []
    k = 0
    while k < len(t):
        if not still[k]:
            k += 1
            continue
        j = k
        while j + 1 < len(t) and still[j + 1] and t[j + 1] - t[j] <= max_gap_s:
            j += 1
        if t[j] - t[k] >= min_duration_s:
            p = xyz[k:j + 1]
            spread = float(np.sqrt(np.mean(np.sum((p - p.mean(axis=0)) ** 2, axis=1))))
            w = {"start_ns": int(t_ns[k]), "end_ns": int(t_ns[j]), "n_epochs": j - k + 1, "spread_m": spread}
            if spread <= max_spread_m:
                windows.append(w)
            else:
                rejected.append({**w, "reason": f"rms spread {100 * spread:.1f} cm > {100 * max_spread_m:.1f} cm "
                                                "(the target drifted)"})
        k = j + 1
    return windows, rejected


def read_windows_csv(path) -> list[dict]:
    """A windows CSV ``id,start,end`` (UTC, ISO 8601, naive or with ``Z``) -> dicts ``id, start_ns,
    end_ns, line``. Ids are letters, digits, ``_ . -`` and unique; start < end; windows do not overlap."""
    import csv
    path = Path(path)
    text = decode_text(read_regular_file(path, max_bytes=MAX_WINDOWS_BYTES, what="windows file"), path)
    rows = [(n, [f.strip() for f in r]) for n, r in enumerate(csv.reader(text.splitlines()), 1)
            if any(f.strip() for f in r)]
    if not rows or rows[0][1] != ["id", "start", "end"]:
        raise InputError("header must be exactly id,start,end", file=path, line=rows[0][0] if rows else None)
    out, seen = [], {}
    for n, r in rows[1:]:
        if len(r) != 3:
            raise InputError(f"{len(r)} fields, expected 3 (id,start,end)", file=path, line=n)
        if not ID_PATTERN.fullmatch(r[0]):
            raise InputError(f"{quoted(r[0])}: a window id is letters, digits, '_', '.', '-'",
                             file=path, line=n, field="id")
        if r[0] in seen:
            raise InputError(f"window id {quoted(r[0])} already used on line {seen[r[0]]}",
                             file=path, line=n, field="id")
        seen[r[0]] = n
        t = []
        for value, field in ((r[1], "start"), (r[2], "end")):
            m = _ISO.fullmatch(value)
            try:
                t.append(int(np.datetime64(f"{m[1]}T{m[2]}", "ns").astype(np.int64)) if m else None)
            except ValueError:
                t.append(None)
            if t[-1] is None:
                raise InputError(f"{quoted(value)} is not an ISO 8601 UTC time yyyy-mm-ddThh:mm:ss[.fff]", file=path,
                                 line=n, field=field)
        if t[0] >= t[1]:
            raise InputError("start is not before end", file=path, line=n, field="end")
        out.append({"id": r[0], "start_ns": t[0], "end_ns": t[1], "line": n})
    if not out:
        raise InputError("no window", file=path)
    ordered = sorted(out, key=lambda w: w["start_ns"])
    for prev, w in zip(ordered, ordered[1:]):
        if w["start_ns"] <= prev["end_ns"]:
            later = max(prev, w, key=lambda x: x["line"])
            other = prev if later is w else w
            raise InputError(f"window {quoted(later['id'])} overlaps window {quoted(other['id'])} (line "
                             f"{other['line']}): a frame or an epoch would belong to both",
                             file=path, line=later["line"], field="start")
    return out


def format_windows(summary: dict) -> str:
    """The chosen windows (and the rejected still periods, and the warnings) as a printable table."""
    source = summary["windows"][0]["source"] if summary["windows"] else "-"
    lines = [f"{len(summary['windows'])} acquisition windows ({source}); target epochs and rms spread in each:",
             f"{'window':<8} {'start (UTC)':<23} {'end (UTC)':<23} {'length':>8} {'epochs':>6} {'spread':>8}  frames"]
    for w in summary["windows"]:
        length = (np.datetime64(w["end"]) - np.datetime64(w["start"])) / np.timedelta64(1, "s")
        spread = "-" if w["spread_m"] is None else f"{100 * w['spread_m']:.2f} cm"
        seen = ",".join(c for c, stamp in w.get("frames", {}).items() if stamp is not None) or "-"
        lines.append(f"{w['id']:<8} {w['start'][:23]:<23} {w['end'][:23]:<23} {length:>6.1f} s {w['n_epochs']:>6} "
                     f"{spread:>8}  {seen}")
    for r in summary.get("rejected_windows", []):
        lines.append(f"not a window: {r['start'][:23]} .. {r['end'][:23]}: {r['reason']}")
    lines += [f"warning: {n}" for n in summary.get("warnings", [])]
    return "\n".join(lines)
