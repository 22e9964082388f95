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
change, the pod jointly, Holm) on every pair of sessions at ``alpha / n_pairs``: ``consistent`` is false for
a camera any comparison calls moved (a re-mount one camera's absolute angles cannot show, behind the AHRS
bias, is seen by the relative rotations).

Independent sessions share no common-mode error: each has its own camera survey, target positions, AHRS
bias draw and declination error, and the combined covariance treats them so. The caveat (:data:`CAVEAT`):
a constant AHRS bias in the *body* frame repeats in every session unless the aircraft is re-levelled and
re-headed; it averages down only when the bias depends on the heading. Angles in degrees at the edges.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from ..errors import InputError
from ..geometry.attitude import ANGLES, M321, euler321_from_matrix
from .pod import euler_from_axes_jacobian

__all__ = ["SCHEMA", "DEFAULT_ALPHA", "CAVEAT", "camera_rotation", "combine_camera", "combine_results",
           "pairwise_consistency", "format_combine"]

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
    Ms = [camera_rotation(c) for c in cameras]
    C_phi = []
    for c, M, where in zip(cameras, Ms, names):
        A = np.linalg.inv(euler_from_axes_jacobian(M))
        C_phi.append(A @ np.radians(np.radians(_covariance(c, where))) @ A.T)   # rad^2, the camera's axes
    W = [np.linalg.inv(C) for C in C_phi]
    W_sum = sum(W)
    M_bar = Ms[0]
    for _ in range(iterations):
        phi = [Rotation.from_matrix(M @ M_bar.T).as_rotvec() for M in Ms]
        step = np.linalg.solve(W_sum, sum(w @ p for w, p in zip(W, phi)))
        M_bar = Rotation.from_rotvec(step).as_matrix() @ M_bar
        if np.linalg.norm(step) < 1e-13:
            break
    phi = [Rotation.from_matrix(M @ M_bar.T).as_rotvec() for M in Ms]
    chi2 = float(sum(p @ w @ p for p, w in zip(phi, W)))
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
    consistency = pairwise_consistency(results, names, alpha)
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


def pairwise_consistency(results: list[dict], names: list[str], alpha: float) -> dict:
    """``boresight compare``'s test on every pair of sessions at ``alpha / n_pairs``: ``{"test", "level",
    "comparisons": [{"old", "new", "moved": [camera ids], "finding"}]}``."""
    from .compare import changed_ids, compare_results

    pairs = [(i, j) for i in range(len(results)) for j in range(i + 1, len(results))]
    level = alpha / len(pairs)
    comparisons = []
    for i, j in pairs:
        cmp = compare_results(results[i], results[j], level, old_name=names[i], new_name=names[j])
        comparisons.append({"old": names[i], "new": names[j], "moved": changed_ids(cmp),
                            "finding": cmp["finding"]})
    return {"test": "boresight.compare/3 (per camera, per pair of cameras, the pod; Holm) on every pair of sessions",
            "level": level, "comparisons": comparisons}


def format_combine(cmb: dict) -> str:
    """The combination as the table ``boresight combine`` prints."""
    lines = [f"{len(cmb['sessions'])} sessions combined: {', '.join(cmb['sessions'])}",
             "camera rotation w.r.t. the AHRS body frame (deg, 3-2-1), inverse-covariance-weighted mean in the tangent "
             "space of the rotation; chi-square of the sessions' deviations; consistent when boresight compare's pod "
             f"test calls no pair of sessions moved (family-wise {cmb['alpha']:g})",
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
