"""The AHRS's deviation card from the cameras alone (sessions without reference marks), and the card applied to
the cameras before ``boresight combine`` averages them (issue 34, part 2).

A heading error ``delta`` of the AHRS rotates every camera of a session alike: the lines of sight are rotated
by ``M321(h + delta, p, r) M321(h, p, r)^T = exp(-delta [d x])``, ``d = M_body_ned @ (0, 0, 1)`` the local down
in the body axes, so each estimate is ``M_k exp(delta [d x]) = exp(delta [M_k d x]) M_k``: a small rotation
``delta u_k``, ``u_k = M_k d``, about the camera's own axes. Over sessions on several headings, per camera
``phi_ks = phi_k + delta(h_s) u_ks + e_ks`` (``phi_ks`` the session's rotation about a reference, ``phi_k`` the
camera's mounting, both unknown); ``delta(h) = B sin h + C cos h + D sin 2h + E cos 2h``: ``A`` cannot be told
from the mountings (the aircraft level, ``d`` is the same in every session) and is ``null``.

Each session's errors ``e_s`` (all its cameras together) have the session's covariance (result.json
``session_covariance_deg2``, in each camera's axes) without its AHRS heading-bias term ``sigma_h^2 u u^T``:
the card is what that term was standing for. ``sigma_h`` is read back from the error budget: the AHRS bias's
share of each camera's angles is ``sum_j sigma_j^2 g_kj^2`` over heading, pitch, roll (``g_kj`` the angles'
derivatives with respect to a body rotation of bias j), solved for the three ``sigma_j^2`` (non-negative
least squares). The generalised least-squares fit gives the mountings and B..E with their covariance.

Applied (:func:`apply_card`): each camera's estimate rotated back by ``-delta_hat(h_s) u_ks``, its covariance the
session's without the heading-bias term plus the card's own uncertainty at that heading.
"""

from __future__ import annotations

import numpy as np

from ..geometry.attitude import (
    ANGLES,
    M321,
    circular_mean,
    euler321_from_matrix,
    matrix_from_rotvec,
    rotvec_from_matrix,
)
from .deviation import COEFFICIENTS, MODEL, headings_span
from .pod import euler_from_axes_jacobian

__all__ = ["camera_card", "apply_card", "with_constant_term"]


def _rotation_axes(ypr_deg) -> np.ndarray:
    """(3, 3): columns the body-axes rotation vectors of a unit heading, pitch and roll bias (rad / rad)."""
    M = M321(*np.radians(ypr_deg))
    cols = []
    for j in range(3):
        e = np.zeros(3)
        e[j] = 1e-6
        cols.append(-rotvec_from_matrix(M321(*(np.radians(ypr_deg) + e)) @ M.T) / 1e-6)
    return np.stack(cols, -1)


def _session(result: dict):
    """(magnetic heading read (deg), rotation axes (3, 3), [M_k], covariance of the stacked phi (3K, 3K) rad^2,
    sigma^2 of the AHRS bias (heading, pitch, roll) rad^2) of one result.json, or None when it lacks them."""
    from scipy.optimize import nnls

    acq = [a for a in result.get("acquisitions", []) if a.get("used") and a.get("heading_deg") is not None]
    cams = result.get("cameras") or []
    if not acq or result.get("session_covariance_deg2") is None or not cams:
        return None
    h = float(np.degrees(circular_mean(np.radians([a["heading_deg"] for a in acq]))))
    axes = _rotation_axes([h, np.mean([a["pitch_deg"] for a in acq]), np.mean([a["roll_deg"] for a in acq])])
    Ms = [np.asarray(c["M_cam_body"], float) for c in cams]
    A = np.zeros((3 * len(cams), 3 * len(cams)))
    rows, rhs = [], []
    for k, (c, M) in enumerate(zip(cams, Ms)):
        D = euler_from_axes_jacobian(M)
        A[3 * k:3 * k + 3, 3 * k:3 * k + 3] = np.linalg.inv(D)
        budget = (c.get("error_budget_deg") or {}).get("ahrs_bias")
        if budget is None:
            return None
        rows.append((D @ M @ axes) ** 2)                    # (3 angles, 3 biases)
        rhs.append(np.radians([budget[a] for a in ANGLES]) ** 2)
    sigma2, _ = nnls(np.concatenate(rows), np.concatenate(rhs))
    C = A @ np.radians(np.radians(np.asarray(result["session_covariance_deg2"], float))) @ A.T
    decl = float((result.get("declination") or {}).get("deg") or 0.0)
    return float(np.mod(h - decl, 360.0)), axes, Ms, C, sigma2


def _harmonics(h_deg) -> np.ndarray:
    h = np.radians(h_deg)
    return np.array([np.sin(h), np.cos(h), np.sin(2 * h), np.cos(2 * h)])


def camera_card(results: list[dict], names: list[str]):
    """(``ahrs_heading_deviation`` with ``A`` null, the per-session pieces :func:`apply_card` needs) of sessions
    without marks on headings spanning enough (:func:`boresight.estimate.deviation.headings_span`), else (None, None).
    Every session must hold the same cameras in the same order."""
    sess = [_session(r) for r in results]
    ids = [tuple(c["id"] for c in r.get("cameras", [])) for r in results]
    if any(s is None for s in sess) or len(set(ids)) != 1 or not headings_span([s[0] for s in sess]):
        return None, None
    K = len(ids[0])
    n = 3 * K + 4
    N, b, pieces = np.zeros((n, n)), np.zeros(n), []
    M_ref = sess[0][2]
    for h, axes, Ms, C, sigma2 in sess:
        u = np.concatenate([M @ axes[:, 0] for M in Ms])                           # (3K,) per unit heading error
        C_free = C - sigma2[0] * np.outer(u, u)
        if np.linalg.eigvalsh((C_free + C_free.T) / 2).min() <= 0:     # the budget does not match the covariance
            return None, None
        W = np.linalg.inv(C_free)
        phi = np.concatenate([rotvec_from_matrix(M @ R.T) for M, R in zip(Ms, M_ref)])
        J = np.concatenate([np.eye(3 * K), np.outer(u, _harmonics(h))], 1)         # (3K, 3K + 4)
        N += J.T @ W @ J
        b += J.T @ W @ phi
        pieces.append((h, u, C_free, W, phi, axes[:, 0], sigma2[0]))
    cov = np.linalg.inv(N)
    x = cov @ b
    coef, cov_c = np.degrees(x[3 * K:]), np.degrees(np.degrees(cov[3 * K:, 3 * K:]))
    per = []
    for name, (h, u, C_free, W, phi, _, _) in zip(names, pieces):     # each session's own common shift about d
        info = float(u @ W @ u)
        shift = float(np.degrees(u @ W @ (phi - x[:3 * K]) / info))
        per.append({"name": name, "heading_deg": h, "deviation_deg": shift,
                    "sigma_deg": float(np.degrees(1 / np.sqrt(info))),
                    "residual_deg": shift - float(_harmonics(h) @ coef)})
    card = [{"heading_deg": float(hc), "correction_deg": float(-_harmonics(hc) @ coef),
             "sigma_deg": float(np.sqrt(_harmonics(hc) @ cov_c @ _harmonics(hc)))}
            for hc in np.arange(0.0, 360.0, 30.0)]
    dev = {"model": MODEL, "heading": "magnetic as read", "source": "cameras",
           "coefficients_deg": {"A": None, **dict(zip(COEFFICIENTS[1:], coef.tolist()))},
           "sigma_deg": {"A": None, **dict(zip(COEFFICIENTS[1:], np.sqrt(np.diag(cov_c)).tolist()))},
           "covariance_deg2": cov_c.tolist(), "sessions": per, "card": card}
    return dev, ([p[:3] for p in pieces], coef, cov_c, [p[5:] for p in pieces])


def apply_card(results: list[dict], pieces) -> list[dict]:
    """Each result with its cameras rotated back by the card (module docstring): ``M_cam_body``, the angles,
    ``covariance_deg2`` and ``session_covariance_deg2`` replaced (the relative rotations are unchanged: a
    rotation of the body frame cancels in them)."""
    items, coef, cov_c, _ = pieces
    out = []
    for r, (h, u, C_free) in zip(results, items):
        f = _harmonics(h)
        delta = np.radians(f @ coef)
        C = C_free + np.outer(u, u) * np.radians(np.radians(f @ cov_c @ f))
        cams, D_all = [], np.zeros_like(C)
        for k, c in enumerate(r["cameras"]):
            M = matrix_from_rotvec(-delta * u[3 * k:3 * k + 3]) @ np.asarray(c["M_cam_body"], float)
            D = euler_from_axes_jacobian(M)
            D_all[3 * k:3 * k + 3, 3 * k:3 * k + 3] = D
            ypr = np.degrees(np.array(euler321_from_matrix(M)))
            cams.append({**c, "M_cam_body": M.tolist(), **{f"{a}_deg": float(v) for a, v in zip(ANGLES, ypr)}})
        cov = np.degrees(np.degrees(D_all @ C @ D_all.T))
        for k, c in enumerate(cams):
            c["covariance_deg2"] = cov[3 * k:3 * k + 3, 3 * k:3 * k + 3].tolist()
            c["sigma_deg"] = dict(zip(ANGLES, np.sqrt(np.diag(cov[3 * k:3 * k + 3, 3 * k:3 * k + 3])).tolist()))
        out.append({**r, "cameras": cams, "session_covariance_deg2": cov.tolist()})
    return out


def with_constant_term(cameras: list[dict], pieces) -> list[dict]:
    """The combined cameras (``combine_camera``'s dicts) with the card's constant ``A`` back in their covariance:
    the heading error common to every session, ``sigma_h^2 u u^T`` (``sigma_h`` the sessions' AHRS heading-bias
    sigma, their mean; ``u = M d``, ``d`` the sessions' mean local down in the body axes), which the sessions'
    covariances left out (it cancels between them: their consistency is judged without it)."""
    _, _, _, downs = pieces
    d = np.mean([p[0] for p in downs], axis=0)
    sigma2_h = float(np.mean([p[1] for p in downs]))
    out = []
    for c in cameras:
        M = M321(*np.radians([c[f"{a}_deg"] for a in ANGLES]))
        g = euler_from_axes_jacobian(M) @ (M @ d)
        cov = np.asarray(c["covariance_deg2"], float) + np.degrees(np.degrees(sigma2_h)) * np.outer(g, g)
        out.append({**c, "covariance_deg2": cov.tolist(),
                    "sigma_deg": dict(zip(ANGLES, np.sqrt(np.diag(cov)).tolist()))})
    return out
