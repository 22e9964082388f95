"""Has a camera moved? Two solved sessions of the same aircraft compared as a pod (schema
``boresight.compare/3``, ``boresight compare OLD NEW``).

Each camera's absolute angles carry its session's AHRS bias and declination error, one draw for every camera
of the session: a 3-dof test of one camera alone cannot see a re-mount smaller than those. So three kinds of
tests are made, on the cameras present in both results (NEW's order):

- per camera, the absolute change ``d = NEW - OLD`` of (yaw, pitch, roll) (deg, wrapped into (-180, 180]) with
  ``C = C_old + C_new`` (``covariance_deg2``; independent sessions share no error), ``chi2 = d^T C^-1 d``,
  3 dof (:func:`camera_difference`);
- per pair of cameras, the change of their relative rotation (result.json ``relative[]``: angles and
  ``covariance_deg2``, where the common errors cancel), 3 dof;
- the pod: the 3K absolute changes together with ``session_covariance_deg2`` (3K dof).

The false-alarm rate is controlled over all these tests together (Holm's step-down at ``alpha``): unless one of
them is rejected nothing moved, so two sessions of the same mounting are called moved in at most ``alpha`` of
comparisons. What moved is then a choice between explanations (:mod:`.explain`): sets of moved cameras, with or
without a common change of the whole pod or AHRS, each fitted by generalised least squares to the 3K changes
with their joint covariance (every test at once); the simplest one the data do not reject is the finding, and
a camera on which it and another explanation of its size that is not rejected either disagree is
``"undecided"``. Per camera one verdict ``moved`` (true, false or "undecided") with its evidence; the common
change is its own entry (``common``). ``detectable_deg`` per camera and angle is the smallest change of that
angle alone which at least one of the camera's tests detects with 80 % power at its Bonferroni level
``alpha / m`` (the level Holm's first step uses; non-central chi-square).
"""

from __future__ import annotations

import functools

import numpy as np
from scipy.stats import chi2 as chi2_dist

from ..errors import InputError
from ..geometry.attitude import ANGLES, M321, euler321_from_matrix, wrap_deg

__all__ = ["SCHEMA", "DEFAULT_ALPHA", "POWER", "camera_difference", "relative_angles", "holm",
           "detectable_noncentrality", "compare_results", "any_moved", "changed_ids", "format_compare"]

SCHEMA = "boresight.compare/3"
DEFAULT_ALPHA = 0.01
POWER = 0.8


def _covariance(camera: dict) -> np.ndarray | None:
    c = camera.get("covariance_deg2")
    if c is None:
        return None
    c = np.asarray(c, float)
    return c if c.shape == (3, 3) and np.isfinite(c).all() else None


def _ypr(camera: dict) -> np.ndarray:
    return np.array([float(camera[f"{a}_deg"]) for a in ANGLES])


def _chi2_test(d: np.ndarray, C: np.ndarray) -> tuple[float, float]:
    chi2 = float(d @ np.linalg.solve(C, d))
    return chi2, float(chi2_dist.sf(chi2, len(d)))


def camera_difference(old: dict, new: dict, alpha: float = DEFAULT_ALPHA) -> dict:
    """One camera of two result.json dicts on its own: ``diff_deg``, ``sigma_deg``, ``z`` ({yaw, pitch,
    roll}), ``chi2`` (3 dof), ``p_value``, ``moved`` (``p_value < alpha`` for this single test; null without
    covariances). :func:`compare_results` tests the pod and controls the family-wise rate."""
    d = wrap_deg(_ypr(new) - _ypr(old))
    c_old, c_new = _covariance(old), _covariance(new)
    out = {"id": new["id"], "diff_deg": dict(zip(ANGLES, d.tolist()))}
    if c_old is None or c_new is None:
        return {**out, "sigma_deg": None, "z": None, "chi2": None, "p_value": None, "moved": None}
    C = c_old + c_new
    sigma = np.sqrt(np.diag(C))
    chi2, p = _chi2_test(d, C)
    return {**out, "sigma_deg": dict(zip(ANGLES, sigma.tolist())), "z": dict(zip(ANGLES, (d / sigma).tolist())),
            "chi2": chi2, "p_value": p, "moved": bool(p < alpha)}


def relative_angles(ypr_from_deg, ypr_to_deg) -> np.ndarray:
    """(yaw, pitch, roll) (deg) of ``M_to_from = M321(to) @ M321(from)^T``."""
    M = M321(*np.radians(ypr_to_deg)) @ M321(*np.radians(ypr_from_deg)).T
    return np.degrees(np.array(euler321_from_matrix(M), float))


def _relative_jacobian(ypr_from_deg, ypr_to_deg, h: float = 1e-4) -> np.ndarray:
    """(3, 6): d relative angles / d (from's angles, to's angles), deg per deg, central differences."""
    x0 = np.concatenate([ypr_from_deg, ypr_to_deg]).astype(float)
    cols = []
    for k in range(6):
        e = np.zeros(6)
        e[k] = h
        plus, minus = relative_angles(*np.split(x0 + e, 2)), relative_angles(*np.split(x0 - e, 2))
        cols.append(wrap_deg(plus - minus) / (2 * h))
    return np.stack(cols, -1)


def _pair(result: dict, a: str, b: str):
    """Relative angles (deg) of ``M_b_a`` (from the two cameras' angles) and their covariance (deg^2): from
    ``result['relative']`` (either order), else from ``session_covariance_deg2``; None when neither is there."""
    cams = {c["id"]: c for c in result.get("cameras", [])}
    ya, yb = _ypr(cams[a]), _ypr(cams[b])
    for r in result.get("relative") or []:
        cov = r.get("covariance_deg2")
        if cov is None or {r.get("from"), r.get("to")} != {a, b}:
            continue
        cov = np.asarray(cov, float)
        if r["from"] == a:
            return relative_angles(ya, yb), cov
        J = _relative_jacobian(_ypr(r), np.zeros(3))[:, :3]     # the inverse rotation M_a_b = M321(0) M_b_a^T
        return relative_angles(ya, yb), J @ cov @ J.T
    S = _session_block(result, [a, b])
    if S is None:
        return None
    J = _relative_jacobian(ya, yb)
    return relative_angles(ya, yb), J @ S @ J.T


def _session_block(result: dict, ids: list[str]) -> np.ndarray | None:
    """The (3 len(ids))^2 block of ``session_covariance_deg2`` for ``ids`` (None when absent)."""
    order = [c["id"] for c in result.get("cameras", [])]
    S = result.get("session_covariance_deg2")
    if S is None:
        return None
    S = np.asarray(S, float)
    if S.shape != (3 * len(order),) * 2 or not np.isfinite(S).all():
        return None
    rows = np.concatenate([np.arange(3 * order.index(i), 3 * order.index(i) + 3) for i in ids])
    return S[np.ix_(rows, rows)]


def _pod_covariance(result: dict, ids: list[str]) -> np.ndarray | None:
    S = _session_block(result, ids)
    if S is not None:
        return S
    cams = {c["id"]: c for c in result.get("cameras", [])}
    blocks = [_covariance(cams[i]) for i in ids]
    if any(b is None for b in blocks):
        return None
    out = np.zeros((3 * len(ids),) * 2)
    for k, b in enumerate(blocks):
        out[3 * k:3 * k + 3, 3 * k:3 * k + 3] = b
    return out


def holm(p_values: list[float], alpha: float) -> list[bool]:
    """Holm's step-down: which hypotheses are rejected at family-wise error rate ``alpha``."""
    order = np.argsort(p_values, kind="stable")
    m, out = len(p_values), [False] * len(p_values)
    for rank, i in enumerate(order):
        if p_values[i] >= alpha / (m - rank):
            break
        out[i] = True
    return out


@functools.lru_cache(maxsize=256)
def detectable_noncentrality(dof: int, level: float, power: float = POWER) -> float:
    """The non-centrality ``lambda`` at which a ``dof``-dof chi-square test at ``level`` has ``power``."""
    from scipy.optimize import brentq
    from scipy.stats import chi2, ncx2

    crit = chi2.isf(level, dof)
    return float(brentq(lambda lam: ncx2.sf(crit, dof, lam) - power, 1e-9, 1e4))


def _relative_tests(old: dict, new: dict, ids: list[str], cams_new: dict) -> list[dict]:
    out = []
    for i, a in enumerate(ids):
        for b in ids[i + 1:]:
            po, pn = _pair(old, a, b), _pair(new, a, b)
            entry = {"from": a, "to": b, "diff_deg": None, "sigma_deg": None, "chi2": None, "p_value": None,
                     "rejected": None}
            if po is not None and pn is not None:
                d, C = wrap_deg(pn[0] - po[0]), po[1] + pn[1]
                chi2, p = _chi2_test(d, C)
                entry.update(diff_deg=dict(zip(ANGLES, d.tolist())),
                             sigma_deg=dict(zip(ANGLES, np.sqrt(np.diag(C)).tolist())), chi2=chi2, p_value=p)
                J = _relative_jacobian(_ypr(cams_new[a]), _ypr(cams_new[b]))
                entry["_info"] = {a: J[:, :3].T @ np.linalg.solve(C, J[:, :3]),
                                  b: J[:, 3:].T @ np.linalg.solve(C, J[:, 3:])}
            out.append(entry)
    return out


def _and(ids) -> str:
    return ", ".join(ids[:-1]) + " and " + ids[-1] if len(ids) > 1 else "".join(ids)


def _finding(ids: list[str], choice: dict) -> str:
    """The finding in one sentence from :func:`boresight.estimate.explain.choose`'s choice."""
    e, moved = choice["chosen"], choice["moved"]
    if e["n_parameters"] == 0:
        return ("No camera moved: no test is significant at the family-wise level; detectable_deg gives the "
                "smallest change each camera's tests see.")
    if len(ids) == 1:
        return (f"{ids[0]} changed with respect to the AHRS; with one camera a re-mount cannot be told from an "
                "AHRS move.")
    movers = e["moved"]
    if not movers:
        text = ("Every camera moved alike (no relative rotation changed): the AHRS or the whole pod moved, which no "
                "camera data can tell apart")
    else:
        text = (f"{movers[0]} moved relative to the other cameras" if len(movers) == 1 else f"{_and(movers)} moved")
        if e["common"]:
            text += ", and the AHRS or the whole pod moved too (a change common to every camera)"
        still = [i for i in ids if moved[i] is False]
        text += f"; {_and(still)} did not" if still else ""
    text += f" (explanation {e['label']}: chi2 {e['chi2']:.2f}, {e['dof']} dof, p {e['p_value']:.2g})"
    if choice["alternatives"]:
        alt = choice["alternatives"][0]
        open_ = [i for i in ids if moved[i] == "undecided"] + (["the common change"]
                                                                 if choice["common"] == "undecided" else [])
        text += (f"; the data cannot separate it from {alt['label']} (p {alt['p_value']:.2g}): "
                 f"{_and(open_)} undecided")
    elif choice["next_best"] is not None:
        nb = choice["next_best"]
        why = "rejected" if nb["rejected"] else "more changes than needed"
        text += f"; next-best {nb['label']}: p {nb['p_value']:.2g}, {why}"
    return text + "."


def _detectable(ids, absolute, relative, pod_info, m: int, alpha: float) -> dict:
    """{id: {angle: smallest change of that angle alone detected with POWER by one of the camera's tests}}."""
    level = alpha / max(m, 1)
    lam3 = detectable_noncentrality(3, level)
    out = {}
    for k, (i, c) in enumerate(zip(ids, absolute)):
        infos = [(lam3, c.pop("_info"))] if "_info" in c else []
        infos += [(lam3, r["_info"][i]) for r in relative if "_info" in r and i in r["_info"]]
        if pod_info is not None:
            infos.append((detectable_noncentrality(3 * len(ids), level), pod_info[3 * k:3 * k + 3, 3 * k:3 * k + 3]))
        out[i] = None if not infos else {
            a: float(min(np.sqrt(lam / q[j, j]) for lam, q in infos if q[j, j] > 0)) for j, a in enumerate(ANGLES)}
    return out


def _pod_test(old, new, ids, old_cams, cams_new):
    """(pod entry, the 3K changes, their joint covariance) over ``ids`` (None, None without covariances)."""
    pod = {"chi2": None, "dof": 3 * len(ids), "p_value": None, "rejected": None}
    Co, Cn = _pod_covariance(old, ids), _pod_covariance(new, ids)
    if not ids or Co is None or Cn is None:
        return pod, None, None
    d = wrap_deg(np.concatenate([_ypr(cams_new[i]) - _ypr(old_cams[i]) for i in ids]))
    pod["chi2"], pod["p_value"] = _chi2_test(d, Co + Cn)
    return pod, d, Co + Cn


def _explain(ids, tested, cams_new, d, C, tests, alpha) -> tuple[list[dict], dict]:
    """(every explanation fitted, the choice) over the ``tested`` cameras (:mod:`.explain`)."""
    from .explain import choose, fit_explanations

    if not tested or d is None:
        return [], {"chosen": None, "alternatives": [], "next_best": None, "moved": {}, "common": None}
    expl = fit_explanations(tested, {i: _ypr(cams_new[i]) for i in tested}, d, C, alpha)
    return expl, choose(tested, expl, any(t["rejected"] for t in tests))


def _camera_entry(c: dict, relative: list[dict], choice: dict, detectable) -> dict:
    """One camera of ``cameras[]``: its verdict, the data and the evidence (absolute, relative, explanation)."""
    from .explain import angles

    i, e = c["id"], choice["chosen"]
    rel = [{"with": r["to"] if r["from"] == i else r["from"], "p_value": r["p_value"], "rejected": r["rejected"]}
           for r in relative if i in (r["from"], r["to"])]
    return {"id": i, "moved": choice["moved"].get(i), "diff_deg": c["diff_deg"], "sigma_deg": c["sigma_deg"],
            "z": c["z"], "fitted_deg": angles(e["change_deg"].get(i)) if e else None, "detectable_deg": detectable,
            "evidence": {"absolute": {"chi2": c["chi2"], "dof": 3, "p_value": c["p_value"], "rejected": c["rejected"]},
                         "relative": rel, "explanation": e["label"] if e else None}}


def _common_entry(choice: dict, pod: dict) -> dict:
    from .explain import angles

    e = choice["chosen"]
    fitted = e is not None and e["common"]
    return {"moved": choice["common"] if len(choice["moved"]) > 1 else None,
            "change_deg": angles(e["change_deg"]["common"]) if fitted else None,
            "sigma_deg": angles(e["sigma_deg"]["common"]) if fitted else None,
            "evidence": {"pod": dict(pod), "explanation": e["label"] if e else None}}


def _explanation_entry(expl: list[dict], choice: dict) -> dict:
    keys = ("label", "moved", "common", "n_parameters", "chi2", "dof", "p_value", "rejected")
    pick = (lambda e: e["label"] if e else None)
    return {"chosen": pick(choice["chosen"]), "next_best": pick(choice["next_best"]),
            "separated": not choice["alternatives"], "candidates": [{k: e[k] for k in keys} for e in expl]}


def compare_results(old: dict, new: dict, alpha: float = DEFAULT_ALPHA, *, old_name: str | None = None,
                    new_name: str | None = None) -> dict:
    """The comparison (schema ``boresight.compare/3``, module docstring) of two result.json dicts, cameras in
    NEW's order; ``old``/``new`` in the output name the sessions (default: their ``session`` names)."""
    if not 0.0 < alpha < 1.0:
        raise InputError(f"must be in (0, 1), got {alpha:g}", field="--alpha")
    old_cams = {c["id"]: c for c in old.get("cameras", [])}
    cams_new = {c["id"]: c for c in new.get("cameras", [])}
    ids = [i for i in cams_new if i in old_cams]
    absolute = []
    for i in ids:
        c = camera_difference(old_cams[i], cams_new[i], alpha)
        c.pop("moved")
        if c["chi2"] is not None:
            c["_info"] = np.linalg.inv(_covariance(old_cams[i]) + _covariance(cams_new[i]))
        absolute.append(c)
    relative = _relative_tests(old, new, ids, cams_new)
    tested = [c["id"] for c in absolute if c["chi2"] is not None]
    pod, d, C = _pod_test(old, new, tested, old_cams, cams_new)
    tests = [t for t in absolute + relative + ([pod] if len(tested) > 1 else []) if t["p_value"] is not None]
    for t, rejected in zip(tests, holm([t["p_value"] for t in tests], alpha)):
        t["rejected"] = bool(rejected)
    if len(tested) == 1 and pod["p_value"] is not None:
        pod["rejected"] = absolute[ids.index(tested[0])]["rejected"]   # one camera: the pod test is its own
    for c in absolute:
        c.setdefault("rejected", None)
    expl, choice = _explain(ids, tested, cams_new, d, C, tests, alpha)
    pod_info = np.linalg.inv(C) if C is not None and len(tested) == len(ids) else None
    detectable = _detectable(ids, absolute, relative, pod_info, len(tests), alpha)
    for r in relative:
        r.pop("_info", None)
    cameras = [_camera_entry(c, relative, choice, detectable[c["id"]]) for c in absolute]
    finding = _finding(tested, choice) if choice["chosen"] else "No camera is tested (no covariance in both)."
    return {"schema": SCHEMA, "old": old_name or old.get("session"), "new": new_name or new.get("session"),
            "alpha": alpha, "n_tests": len(tests), "cameras": cameras, "common": _common_entry(choice, pod),
            "relative": relative, "pod": pod, "explanation": _explanation_entry(expl, choice),
            "finding": finding if ids else "No camera is in both sessions."}


def any_moved(cmp: dict) -> bool:
    """True when the comparison does not rule out a change: some camera or the common change moved or is
    undecided."""
    return bool(changed_ids(cmp))


def changed_ids(cmp: dict) -> list[str]:
    """The cameras whose rotation with respect to the AHRS may have changed: ``moved`` true or undecided, and
    every camera when the common change (AHRS or whole pod) is (what ``combine``'s consistency reads)."""
    if cmp.get("common", {}).get("moved") not in (False, None):
        return [c["id"] for c in cmp["cameras"]]
    return [c["id"] for c in cmp["cameras"] if c["moved"] not in (False, None)]


def _triple(d, fmt="{:>8.3f}", width=8) -> str:
    return " ".join(fmt.format(d[a]) for a in ANGLES) if d else " ".join(" " * (width - 1) + "-" for _ in ANGLES)


def _verdict_word(moved) -> str:
    return {True: "MOVED", False: "not moved", "undecided": "UNDECIDED"}.get(moved, "not tested")


def format_compare(cmp: dict) -> str:
    """The comparison as the table ``boresight compare`` prints."""
    lines = [f"{cmp['new']} - {cmp['old']}: change of each camera's mounting (deg); {cmp['n_tests']} chi-square "
             f"tests (per camera 3 dof, per pair 3 dof, the pod 3K dof), family-wise false-alarm rate "
             f"{cmp['alpha']:g} (Holm)",
             f"{'camera':<10} {'d yaw':>8} {'d pitch':>8} {'d roll':>8}   {'z yaw':>6} {'z pitch':>7} "
             f"{'z roll':>6} {'chi2':>8} {'p':>8}   {'detectable yaw/pitch/roll':>26}  moved"]
    for c in cmp["cameras"]:
        line = f"{c['id']:<10} " + _triple(c["diff_deg"])
        if c["z"] is None:
            lines.append(line + "   (no covariance: not tested)")
            continue
        z, a = c["z"], c["evidence"]["absolute"]
        line += f"   {z['yaw']:>6.2f} {z['pitch']:>7.2f} {z['roll']:>6.2f} {a['chi2']:>8.2f} {a['p_value']:>8.2g}"
        lines.append(line + "   " + _triple(c["detectable_deg"]) + "  " + _verdict_word(c["moved"]))
    if cmp["relative"]:
        lines.append("relative rotations (common errors cancel): change of M_to_from (deg), its 1-sigma")
        for r in cmp["relative"]:
            name = f"  {r['from']} -> {r['to']}"
            if r["chi2"] is None:
                lines.append(f"{name:<22} (no covariance: not tested)")
                continue
            lines.append(f"{name:<22} {_triple(r['diff_deg'])}   {_triple(r['sigma_deg'], '{:>6.3f}', 6)}"
                         f"   chi2 {r['chi2']:>7.2f} p {r['p_value']:>8.2g}  {'CHANGED' if r['rejected'] else 'same'}")
    pod, common = cmp["pod"], cmp["common"]
    if pod["chi2"] is not None:
        lines.append(f"pod (all cameras together): chi2 {pod['chi2']:.2f}, {pod['dof']} dof, p {pod['p_value']:.2g}"
                     f" {'CHANGED' if pod['rejected'] else 'same'}")
    if common["moved"] is not None and len(cmp["cameras"]) > 1:
        text = f"common change (AHRS or whole pod): {_verdict_word(common['moved'])}"
        if common["change_deg"]:
            sigma = _triple(common["sigma_deg"], "{:>6.3f}", 6)
            text += f", fitted {_triple(common['change_deg'])} deg (1-sigma {sigma})"
        lines.append(text)
    if not cmp["cameras"]:
        lines.append("(no camera in both sessions)")
    lines.append("finding: " + cmp["finding"])
    lines.append("detectable: the smallest change of one angle that one of the camera's tests detects with "
                 f"{POWER:.0%} power; 'not moved' says nothing about smaller changes")
    return "\n".join(lines)
