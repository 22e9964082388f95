"""Several solved sessions of the same aircraft combined into one estimate per camera (schema
``boresight.combine/1``, ``boresight combine S1 S2 ...``), e.g. the aircraft parked on different headings,
which averages down an AHRS heading error that changes with the heading.

Per camera present in every session: the sessions' rotations ``M_k`` (result.json ``M_cam_body``, or
``M321`` of its angles) are averaged in the tangent space of the rotation, not in Euler angles: about a
reference ``M_bar`` each is a small rotation ``phi_k`` with ``M_k = exp([phi_k x]) M_bar`` (the camera's
own axes), with covariance ``C_k = A_k Ceuler_k A_k^T`` (``A_k`` the inverse of d(yaw, pitch, roll)/d(phi) at
``M_k``, ``Ceuler_k`` result.json ``covariance_deg2``). The inverse-covariance-weighted mean
``phi_bar = (sum C_k^-1)^-1 sum C_k^-1 phi_k`` moves the reference, ``M_bar <- exp([phi_bar x]) M_bar``,
until it stays (a few iterations); then ``cov(phi_bar) = (sum C_k^-1)^-1``, mapped back to yaw, pitch, roll
at ``M_bar``. ``chi2 = sum_k phi_k^T C_k^-1 phi_k`` about the mean (``3 (K - 1)`` degrees of freedom) and
its ``p_value`` are given per camera, but consistency is judged by ``boresight compare``'s pod test
(:func:`boresight.estimate.compare.compare_results`: every camera's absolute change, every pair's relative
change, the pod jointly, Holm) of each session against the combination of the *other* sessions
(:func:`session_consistency`, linear in the sessions): ``consistent`` is false for a camera a session's
comparison calls moved (a re-mount one camera's absolute angles cannot show, behind the AHRS bias, is seen by
the relative rotations).

The others' combination is the generalised least-squares mean of the sessions' 3C angles (C cameras) with
their ``session_covariance_deg2`` (block-diagonal ``covariance_deg2`` where a result has none: the common
errors then do not cancel in the others' relative rotations, a conservative test), linearised
about the first session (the sessions differ by tenths of a degree): with ``W_j = S_j^-1`` and deviations
``d_j``, the mean without session k is ``(W - W_k)^-1 (b - W_k d_k)`` (``W = sum W_j``, ``b = sum W_j d_j``),
its covariance ``(W - W_k)^-1``: one pass over the sessions, not one per pair. Each session's comparison is a
family of ``m_k`` tests; its Bonferroni p-value ``P_k = min(1, m_k min p)`` is valid for "session k agrees
with the others", and Holm's step-down over the K values at ``alpha`` keeps the probability that any session
of one mounting is called moved at most ``alpha``; a session rejected at Holm's level ``alpha / (K - r)``
is compared again at that level to say which camera moved. Two sessions: the one comparison of the second
against the first, at ``alpha``.

Independent sessions share no common-mode error: each has its own camera survey, target positions, AHRS
bias draw and declination error, and the combined covariance treats them so. The caveat (:data:`CAVEAT`):
a constant AHRS bias in the *body* frame repeats in every session unless the aircraft is re-levelled and
re-headed; it averages down only when the bias depends on the heading. Angles in degrees at the edges.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from ..errors import InputError
from ..geometry.attitude import ANGLES, M321, euler321_from_matrix, wrap_deg
from .pod import euler_from_axes_jacobian

__all__ = ["SCHEMA", "DEFAULT_ALPHA", "CAVEAT", "camera_rotation", "combine_camera", "combine_results",
           "session_consistency", "format_combine"]

SCHEMA = "boresight.combine/1"
DEFAULT_ALPHA = 0.01
CAVEAT = ("Independent sessions share no common-mode error, but a constant AHRS bias in the body frame repeats in "
          "every session unless the aircraft is re-levelled and re-headed between them: it averages down only when "
          "the bias depends on the heading.")


def camera_rotation(camera: dict) -> np.ndarray:
    """``M_cam_body`` of a result.json camera: its ``M_cam_body`` when given, else ``M321`` of its angles."""
    if camera.get("M_cam_body") is not None:
        M = np.asarray(camera["M_cam_body"], float)
        if M.shape == (3, 3) and np.all(np.isfinite(M)) and np.allclose(M @ M.T, np.eye(3), atol=1e-6):
            return M
    return M321(*np.radians([float(camera[f"{a}_deg"]) for a in ANGLES]))


def _covariance(camera: dict, where: str) -> np.ndarray:
    c = camera.get("covariance_deg2")
    c = None if c is None else np.asarray(c, float)
    if c is None or c.shape != (3, 3) or not np.all(np.isfinite(c)) or np.any(np.linalg.eigvalsh((c + c.T) / 2) <= 0):
        raise InputError(f"camera {camera.get('id')!r} has no positive-definite covariance_deg2: it cannot be "
                         "weighted", file=where)
    return (c + c.T) / 2


def combine_camera(cameras: list[dict], alpha: float = DEFAULT_ALPHA, *, names: list[str] | None = None,
                   iterations: int = 20) -> dict:
    """One camera of K >= 2 sessions (their result.json camera dicts) combined (module docstring):
    ``{"id", "yaw_deg", "pitch_deg", "roll_deg", "sigma_deg", "covariance_deg2", "chi2", "dof", "p_value",
    "consistent", "n_sessions"}``."""
    from scipy.stats import chi2 as chi2_dist

    names = names or [f"session {k + 1}" for k in range(len(cameras))]
    Ms = np.stack([camera_rotation(c) for c in cameras])
    C_phi = []
    for c, M, where in zip(cameras, Ms, names):
        A = np.linalg.inv(euler_from_axes_jacobian(M))
        C_phi.append(A @ np.radians(np.radians(_covariance(c, where))) @ A.T)   # rad^2, the camera's axes
    W = np.linalg.inv(np.stack(C_phi))
    W_sum = W.sum(0)
    M_bar = Ms[0]
    for _ in range(iterations):
        phi = Rotation.from_matrix(Ms @ M_bar.T).as_rotvec()
        step = np.linalg.solve(W_sum, np.einsum("kij,kj->i", W, phi))
        M_bar = Rotation.from_rotvec(step).as_matrix() @ M_bar
        if np.linalg.norm(step) < 1e-13:
            break
    phi = Rotation.from_matrix(Ms @ M_bar.T).as_rotvec()
    chi2 = float(np.einsum("ki,kij,kj->", phi, W, phi))
    dof = 3 * (len(Ms) - 1)
    D = euler_from_axes_jacobian(M_bar)
    cov = np.degrees(np.degrees(D @ np.linalg.inv(W_sum) @ D.T))
    ypr = np.degrees(np.array(euler321_from_matrix(M_bar)))
    p_value = float(chi2_dist.sf(chi2, dof))   # consistency: combine_results' pod test
    return {"id": cameras[0]["id"], **{f"{a}_deg": float(v) for a, v in zip(ANGLES, ypr)},
            "sigma_deg": dict(zip(ANGLES, np.sqrt(np.diag(cov)).tolist())), "covariance_deg2": cov.tolist(),
            "chi2": chi2, "dof": dof, "p_value": p_value, "consistent": bool(p_value >= alpha),
            "n_sessions": len(Ms)}


def combine_results(results: list[dict], alpha: float = DEFAULT_ALPHA, *, names: list[str] | None = None) -> dict:
    """The combination (schema ``boresight.combine/1``) of K >= 2 result.json dicts: ``{"schema", "sessions"
    (``names``, default their ``session`` names), "alpha", "note" (:data:`CAVEAT`), "cameras": one
    :func:`combine_camera` per camera present in every session, in the first session's order}``."""
    if not 0.0 < alpha < 1.0:
        raise InputError(f"must be in (0, 1), got {alpha:g}", field="--alpha")
    if len(results) < 2:
        raise InputError(f"give at least two sessions to combine, got {len(results)}", field="sessions")
    names = [str(n) for n in names] if names else [str(r.get("session")) for r in results]
    deviation, results, finish = _deviation_card(results, names)
    by_id = [{c["id"]: c for c in r.get("cameras", [])} for r in results]
    ids = [c["id"] for c in results[0].get("cameras", []) if all(c["id"] in b for b in by_id)]
    cameras = finish([combine_camera([b[i] for b in by_id], alpha, names=names) for i in ids])
    consistency = session_consistency(results, names, alpha, ids)
    moved = {i for c in consistency["comparisons"] for i in c["moved"]}
    cameras = [{**c, "consistent": c["id"] not in moved} for c in cameras]
    return {"schema": SCHEMA, "sessions": names, "alpha": alpha, "note": CAVEAT, "cameras": cameras,
            "consistency": consistency, **({"ahrs_heading_deviation": deviation} if deviation else {})}


def _deviation_card(results: list[dict], names: list[str]):
    """(the AHRS's deviation card or None, the results the cameras are combined from, what finishes the combined
    cameras): from the sessions' marks (:mod:`boresight.estimate.deviation`), else from the cameras, whose
    estimates it is then applied to, the card's constant put back into the combined covariance
    (:mod:`boresight.estimate.deviation_cameras`)."""
    from .deviation import heading_deviation
    from .deviation_cameras import apply_card, camera_card, with_constant_term
    deviation = heading_deviation(results, names)
    if deviation is not None:
        return deviation, results, list
    deviation, pieces = camera_card(results, names)
    if deviation is None:
        return None, results, list
    return deviation, apply_card(results, pieces), lambda cams: with_constant_term(cams, pieces)


def session_consistency(results: list[dict], names: list[str], alpha: float, ids: list[str]) -> dict:
    """``boresight compare``'s test of each session against the combination of the others, for the cameras
    ``ids`` (module docstring), Holm over the sessions at ``alpha``: ``{"test", "level", "comparisons": [{"old",
    "new", "p_value" (the session's Bonferroni p-value), "level" (Holm's level it was rejected at, else null),
    "moved": [camera ids], "finding"}]}``."""
    from .compare import changed_ids, compare_results, holm

    K = len(results)
    tested = [1] if K == 2 else list(range(K))
    if K == 2 or not ids:
        rests = {k: results[0] if K == 2 else {"cameras": []} for k in tested}
    else:
        rests = _leave_one_out(results, ids)
    old = names[0] if K == 2 else f"the other {K - 1} sessions combined"
    first = {k: compare_results(rests[k], results[k], alpha / len(tested), old_name=old, new_name=names[k])
             for k in tested}
    p_values = {k: _bonferroni(first[k]) for k in tested}
    rejected = dict(zip(tested, holm([p_values[k] for k in tested], alpha)))   # Holm over the sessions
    order = sorted(tested, key=lambda k: p_values[k])
    levels = {k: alpha / (len(tested) - rank) for rank, k in enumerate(order) if rejected[k]}  # each one's step
    comparisons = []
    for k in tested:
        cmp = first[k]
        if k in levels and levels[k] != alpha / len(tested):    # its attribution at the level it was rejected at
            cmp = compare_results(rests[k], results[k], levels[k], old_name=old, new_name=names[k])
        moved = changed_ids(cmp) if k in levels else []
        comparisons.append({"old": old, "new": names[k], "p_value": p_values[k], "level": levels.get(k),
                            "moved": moved, "finding": cmp["finding"]})
    return {"test": "boresight.compare/3 (per camera, per pair of cameras, the pod; Holm) of each session against "
                    "the combination of the others; Holm over the sessions", "level": alpha,
            "comparisons": comparisons}


def _bonferroni(cmp: dict) -> float:
    """A comparison's family p-value: ``min(1, n_tests * min p)`` (1 when nothing was tested; with one camera
    the pod's test is the camera's own, not counted twice)."""
    tests = [c["evidence"]["absolute"] for c in cmp["cameras"]] + cmp["relative"] + [cmp["pod"]]
    ps = [t["p_value"] for t in tests if t.get("p_value") is not None]
    return min(1.0, cmp["n_tests"] * min(ps)) if ps and cmp["n_tests"] else 1.0


def _leave_one_out(results: list[dict], ids: list[str]) -> dict:
    """{k: a result dict of the cameras ``ids``: the others' generalised least-squares mean and covariance}."""
    from .compare import _pod_covariance

    x = np.array([[float(r_cam[f"{a}_deg"]) for r_cam in _cams(r, ids) for a in ANGLES] for r in results])
    S = []
    for r in results:
        C = _pod_covariance(r, ids)
        if C is None:
            raise InputError("a camera has no covariance_deg2: the session cannot be weighted",
                             file=str(r.get("session")))
        S.append(C)
    W = np.linalg.inv(np.stack(S))
    d = wrap_deg(x - x[0])
    W_all, b_all = W.sum(0), np.einsum("kij,kj->i", W, d)
    out = {}
    for k in range(len(results)):
        cov = np.linalg.inv(W_all - W[k])
        cov = (cov + cov.T) / 2
        mean = wrap_deg(x[0] + cov @ (b_all - W[k] @ d[k]))
        cams = [{"id": i, **{f"{a}_deg": float(mean[3 * n + j]) for j, a in enumerate(ANGLES)},
                 "covariance_deg2": cov[3 * n:3 * n + 3, 3 * n:3 * n + 3].tolist()} for n, i in enumerate(ids)]
        out[k] = {"schema": "boresight.result/1", "cameras": cams, "session_covariance_deg2": cov.tolist()}
    return out


def _cams(result: dict, ids: list[str]) -> list[dict]:
    by_id = {c["id"]: c for c in result.get("cameras", [])}
    return [by_id[i] for i in ids]


def format_combine(cmb: dict) -> str:
    """The combination as the table ``boresight combine`` prints."""
    lines = [f"{len(cmb['sessions'])} sessions combined: {', '.join(cmb['sessions'])}",
             "camera rotation w.r.t. the AHRS body frame (deg, 3-2-1), inverse-covariance-weighted mean in the tangent "
             "space of the rotation; chi-square of the sessions' deviations; consistent when boresight compare's pod "
             f"test of each session against the others calls none moved (family-wise {cmb['alpha']:g})",
             f"{'camera':<10} {'yaw':>9} {'pitch':>9} {'roll':>9}   {'1-sigma yaw/pitch/roll':>23}   {'chi2':>7} "
             f"{'dof':>3} {'p':>8}  verdict"]
    for c in cmb["cameras"]:
        s = c["sigma_deg"]
        lines.append(f"{c['id']:<10} {c['yaw_deg']:>9.3f} {c['pitch_deg']:>9.3f} {c['roll_deg']:>9.3f}   "
                     f"{s['yaw']:>7.3f} {s['pitch']:>7.3f} {s['roll']:>7.3f}   {c['chi2']:>7.2f} {c['dof']:>3d} "
                     f"{c['p_value']:>8.2g}  {'consistent' if c['consistent'] else 'INCONSISTENT'}")
    if not cmb["cameras"]:
        lines.append("(no camera in every session)")
    for c in cmb.get("consistency", {}).get("comparisons", []):
        if c["moved"]:
            lines.append(f"{c['new']} vs {c['old']}: {c['finding']}")
    from .deviation import card_lines
    lines += card_lines(cmb.get("ahrs_heading_deviation"))
    lines.append("note: " + cmb["note"])
    return "\n".join(lines)
