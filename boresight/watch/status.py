"""status.json (schema ``boresight.watch/1``): what the crew needs to know now.

``{"schema", "session", "updated", "done", "why", "windows": [{"id", "used", "reason"}], "cameras":
[{"id", "n_used", "not_solved", "sigma_deg", "verdict", "next"}], "next"}`` (README "On the test day"):

- ``windows``: every closed window in acquisitions.csv order; ``used`` when its gates pass and at least one
  camera uses its point (or keeps it: a camera not solvable yet); ``reason`` (null when used by every
  camera that has an image of it): why not, with what to do ("AHRS heading std 0.59 deg > 0.20 deg: the
  aircraft moved during the window - repeat this point"), and the cameras that rejected its point with their reasons;
- ``cameras``: ``n_used`` points used (so far: for a camera not solvable yet, the number its refusal
  names), ``not_solved`` (why it cannot be solved yet, or null), ``sigma_deg`` {yaw, pitch, roll} (the
  analytic 1-sigma, deg, as ``boresight solve`` reports it) or null while the camera cannot be solved,
  ``verdict`` (result.json's camera verdict against the stated requirements, or null), ``next``
  (:mod:`boresight.watch.predict`: the placements this camera sees);
- ``next``: the pod's one list of placements (:func:`pod_next`), each once with the cameras that see it;
  empty once done;
- ``done``: every camera's verdict passes; ``why``: one sentence saying why (not) done.
"""

from __future__ import annotations

import datetime as dt

from ..estimate.reasons import TEMPLATES
from .verdicts import failing_text, stated

__all__ = ["SCHEMA", "ADVICE", "advice", "pod_next", "status_dict"]

SCHEMA = "boresight.watch/1"

#: what to do about a rejection, by reason code (estimate.reasons)
ADVICE = {
    "ahrs_samples": "the AHRS log has a gap - check the AHRS logger and repeat this point",
    "ahrs_std": "the aircraft moved during the window - repeat this point",
    "ahrs_drift": "the aircraft moved during the window - repeat this point",
    "no_fixed_epoch": "RTK is not fixed - wait for a fix and repeat this point",
    "fixed_epochs": "RTK is not fixed long enough - wait for a steady fix and repeat this point",
    "rtk_sd": "RTK accuracy too poor - wait for a better fix and repeat this point",
    "target_moved": "the target moved during the window - hold the antenna still (or check the window times) "
                    "and repeat this point",
    "damaged_image": "the camera wrote a damaged image file - check its recorder and repeat this point",
    "not_found": "the target was not found in the image - check it is in view and unobstructed, repeat this point",
    "not_identified": "the target was not identified - check it is in view and unobstructed, repeat this point",
    "ambiguous": "the target is ambiguous in the image - remove look-alikes from the view and repeat this point",
    "low_confidence": "the target is faint in the image - improve its contrast and repeat this point",
    "outlier": "the point disagrees with the others - repeat this point",
    "cut_by_border": "the target is cut by the image border - move it further inside the view and repeat this point",
    "mark_residual": "check the antenna is on the mark (the right rivet) and its body_m, then survey it again",
    "mark_no_fix": "wait for an RTK fix and survey the mark again",
    "mark_alone": "survey a second mark (a baseline of several metres)",
}
assert set(ADVICE) == set(TEMPLATES), "every reason code needs its advice"


_REPEAT = "repeat this point"


def _what_to_do(reasons) -> tuple[list[str], bool]:
    """Each reason in words with what to do about it, the common "repeat this point" taken off (said once by
    the caller); and whether any reason asks for it."""
    out, repeat = [], False
    for r in reasons:
        text = ADVICE.get(r.code, _REPEAT)
        for sep in (" and ", " - ", ", ", ""):
            if text.endswith(sep + _REPEAT):
                text, repeat = text[:len(text) - len(sep + _REPEAT)], True
                break
        out.append(f"{r}: {text}" if text else str(r))
    return out, repeat


def _joined(parts: list[str], repeat: bool) -> str | None:
    return ("; ".join(parts) + (f" - {_REPEAT}" if repeat else "")) if parts else None


def advice(reasons) -> str | None:
    """Reasons (typed) in words, each followed by what to do, "repeat this point" said once at the end when
    any asks for it; None when there is none."""
    return _joined(*_what_to_do(reasons))


def _now() -> str:
    return dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds").replace("+00:00", "Z")


def _windows(snapshot, outcome) -> list[dict]:
    acq, points = {}, {}
    if outcome is not None and outcome.acquisitions is not None:
        acq = {a.id: a for a in outcome.acquisitions.itertuples(index=False)}
    if outcome is not None and outcome.result is not None:
        for cid, cr in outcome.result.cameras.items():
            for p in cr.points.itertuples(index=False):
                points.setdefault(p.acquisition, []).append((cid, bool(p.used), p.reasons))
    out = []
    for w in snapshot.windows:
        if w.state in ("open", "waiting"):
            continue
        if w.state == "rejected":
            out.append({"id": w.id, "used": False, "reason": w.reason})
            continue
        a = acq.get(w.id)
        if a is not None and not a.used:
            out.append({"id": w.id, "used": False, "reason": advice(a.reasons)})
            continue
        pts = points.get(w.id, [])
        bad, repeat = [], False
        for cid, used, reasons in pts:
            if not used:
                parts, again = _what_to_do(reasons)
                bad.append(f"camera {cid}: " + "; ".join(parts))
                repeat |= again
        # a camera not solvable yet keeps the point of a window that passed its gates
        pending = outcome is not None and any(cid in outcome.refused for cid in w.images)
        out.append({"id": w.id, "used": pending or any(used for _, used, _ in pts), "reason": _joined(bad, repeat)})
    return out


def status_dict(session_name, snapshot, outcome, next_by_camera, requirements, camera_ids) -> dict:
    """The status (module docstring). ``outcome``: :class:`~boresight.watch.solve.SolveOutcome` or None;
    ``requirements``: the RequirementsSpec judged against (session.toml's with the ``--require-*``
    overrides)."""
    solved = {c["id"]: c for c in (outcome.data["cameras"] if outcome is not None and outcome.data else [])}
    refused = outcome.refused if outcome is not None else {}
    refused_n = getattr(outcome, "refused_n_used", {}) if outcome is not None else {}
    cameras, whys = [], {}
    for cid in camera_ids:
        c = solved.get(cid)
        whys[cid] = None if c else refused.get(cid, "no window has closed yet")
        cameras.append({"id": cid, "n_used": int(c["n_used"]) if c else int(refused_n.get(cid, 0)),
                        "sigma_deg": c["sigma_deg"] if c else None, "verdict": c["verdict"] if c else None,
                        "not_solved": whys[cid],
                        "next": next_by_camera.get(cid, [])})
    if not stated(requirements):
        done, why = False, ("no requirement stated: watch never says done without one (give session.toml "
                            "[requirements] or --require-sigma-deg Y P R)")
    else:
        failing = []
        for c in cameras:
            if c["verdict"] is None:
                failing.append(whys[c["id"]] if whys[c["id"]].startswith("camera ") else
                               f"{c['id']}: {whys[c['id']]}")
            elif c["verdict"]["pass"] is not True:
                failing.append(f"{c['id']}: {failing_text(c['verdict'])}")
        done = not failing
        why = "every camera meets the stated requirements" if done else "not yet: " + "; ".join(failing)
    return {"schema": SCHEMA, "session": session_name, "updated": _now(), "done": done, "why": why,
            "windows": _windows(snapshot, outcome), "cameras": cameras, "next": pod_next(next_by_camera)}


def pod_next(next_by_camera: dict) -> list[dict]:
    """The pod's one list of next placements, in the order they were picked: each placement once, with
    ``seen_by`` and, per camera that sees it, its ``distance_m``, ``azimuth_deg``, ``elevation_deg`` and
    ``sigma_after_deg`` (``cameras``)."""
    picks: dict = {}
    for cid, placements in next_by_camera.items():
        for p in placements:
            q = picks.setdefault(p["pick"], {"x_m": p["x_m"], "y_m": p["y_m"], "z_m": p["z_m"],
                                       "seen_by": list(p["seen_by"]), "cameras": {}})
            if "height_above_floor_m" in p:
                q["height_above_floor_m"] = p["height_above_floor_m"]
            q["cameras"][cid] = {k: p[k] for k in ("distance_m", "azimuth_deg", "elevation_deg", "sigma_after_deg")}
    return [picks[k] for k in sorted(picks)]
