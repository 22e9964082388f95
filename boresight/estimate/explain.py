"""Which cameras moved: the change of a pod's absolute angles explained by sets of moved cameras, with or
without a common change of the whole pod or AHRS (part of ``boresight.compare/3``, :mod:`.compare`).

The data are the 3K absolute changes ``d = NEW - OLD`` of the K cameras' (yaw, pitch, roll) (deg) with their
joint covariance ``C = S_old + S_new`` (``session_covariance_deg2``: the AHRS bias and declination error are
one draw for every camera of a session). The relative rotations are functions of these same angles (their
changes are, to first order, linear combinations of ``d``), and the pod test is ``d`` itself: one fit of ``d``
with ``C`` is a fit to every test at once, the relative ones included, where the common errors cancel.

An explanation is a set ``M`` of moved cameras, each with its own free change of its three angles, and
optionally a common change ``delta`` of the whole pod or AHRS: every camera's rotation becomes
``M321(ypr_k) @ M321(delta)`` (the body frame rotated), which every absolute angle shows and no relative
rotation does. Its model ``d = X theta`` is fitted by generalised least squares (``theta = (X^T W X)^-1 X^T W
d``, ``W = C^-1``); what remains has ``chi2 = r^T W r`` with ``3K - 3 n`` dof (``n`` = moved cameras plus the
common change); a fit with no dof left is never rejected. The simplest explanation the data do not reject
(``p >= alpha``; fewest moved things, then the larger p) is the finding; any other of the same size that is not
rejected either is one the data cannot separate from it, and a camera (or the common change) the two disagree
on is ``"undecided"``. Common plus all but one camera spans the same changes as every camera moved; both are
listed (neither identifies which camera stayed). With one camera there is no relative rotation to tell a
common change by: only "it moved" is fitted (with respect to the AHRS, however it happened). The caller
decides whether anything changed at all (Holm's family in :func:`boresight.estimate.compare.compare_results`),
which keeps the false-alarm rate at alpha.
"""

from __future__ import annotations

from itertools import combinations

import numpy as np
from scipy.stats import chi2 as chi2_dist

from ..geometry.attitude import ANGLES, M321, euler321_from_matrix, wrap_deg

__all__ = ["MAX_CAMERAS", "common_jacobian", "fit_explanations", "choose", "label", "angles"]

#: explanations are 2^(K+1) fits: above this many cameras only the common change and single cameras are tried
MAX_CAMERAS = 8


def common_jacobian(ypr_deg, h: float = 1e-4) -> np.ndarray:
    """(3, 3): d (yaw, pitch, roll) of ``M321(ypr) @ M321(delta)`` / d ``delta`` at 0 (deg per deg)."""
    R0 = M321(*np.radians(ypr_deg))
    cols = []
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        plus = np.degrees(euler321_from_matrix(R0 @ M321(*np.radians(e))))
        minus = np.degrees(euler321_from_matrix(R0 @ M321(*np.radians(-e))))
        cols.append(wrap_deg(np.asarray(plus) - np.asarray(minus)) / (2 * h))
    return np.stack(cols, -1)


def label(moved, common: bool) -> str:
    """``none``, ``common``, ``ir``, ``pan + ir``, ``common + ir``."""
    names = (["common"] if common else []) + list(moved)
    return " + ".join(names) if names else "none"


def _subsets(ids: list[str]):
    sizes = range(len(ids) + 1) if len(ids) <= MAX_CAMERAS else (0, 1)
    for common in (False, True) if len(ids) > 1 else (False,):    # one camera: nothing to tell a common change by
        for n in sizes:
            if common and n >= len(ids):
                continue        # common plus every camera: more parameters than data
            for moved in combinations(ids, n):
                yield list(moved), common


def _fit(d, W, X) -> tuple[np.ndarray, np.ndarray, float, int]:
    """GLS of ``d`` on ``X``: (theta, its covariance, chi2 of what remains, dof)."""
    if X.shape[1] == 0:
        return np.zeros(0), np.zeros((0, 0)), float(d @ W @ d), len(d)
    A = X.T @ W @ X
    cov = np.linalg.pinv(A)
    theta = cov @ (X.T @ W @ d)
    r = d - X @ theta
    return theta, cov, float(r @ W @ r), len(d) - int(np.linalg.matrix_rank(A))


def fit_explanations(ids: list[str], ypr_new: dict, d: np.ndarray, C: np.ndarray, alpha: float) -> list[dict]:
    """Every explanation fitted (module docstring), simplest first and, of one size, the better fit first:
    ``{"label", "moved": [ids], "common": bool, "n_parameters", "chi2", "dof", "p_value", "rejected",
    "change_deg": {id or "common": [yaw, pitch, roll]}, "sigma_deg": {...}}``."""
    K = len(ids)
    W = np.linalg.inv(C)
    G = np.concatenate([common_jacobian(ypr_new[i]) for i in ids])          # (3K, 3)
    out = []
    for moved, common in _subsets(ids):
        cols = []
        for i in moved:
            E = np.zeros((3 * K, 3))
            E[3 * ids.index(i):3 * ids.index(i) + 3] = np.eye(3)
            cols.append(E)
        cols += [G] if common else []
        X = np.concatenate(cols, 1) if cols else np.zeros((3 * K, 0))
        theta, cov, chi2, dof = _fit(d, W, X)
        p = float(chi2_dist.sf(chi2, dof)) if dof > 0 else 1.0
        names = list(moved) + (["common"] if common else [])
        sig = np.sqrt(np.clip(np.diag(cov), 0, None))
        out.append({"label": label(moved, common), "moved": list(moved), "common": common,
                    "n_parameters": 3 * len(names), "chi2": chi2, "dof": dof, "p_value": p, "rejected": bool(p < alpha),
                    "change_deg": {n: theta[3 * k:3 * k + 3].tolist() for k, n in enumerate(names)},
                    "sigma_deg": {n: sig[3 * k:3 * k + 3].tolist() for k, n in enumerate(names)}})
    out.sort(key=lambda e: (e["n_parameters"], -e["p_value"], e["common"]))
    return out


def choose(ids: list[str], explanations: list[dict], something_changed: bool) -> dict:
    """The finding among ``explanations`` (:func:`fit_explanations`' order): ``{"chosen", "alternatives"
    (not rejected, of the chosen's size), "next_best" (the best other of its size, else the next simplest),
    "moved": {id: True | False | "undecided"}, "common"}``.
    Nothing changed (the family rejected no test): the empty explanation, every camera ``False``."""
    empty = next(e for e in explanations if e["n_parameters"] == 0)
    rest = [e for e in explanations if e["n_parameters"] > 0]
    if not something_changed or not rest:
        return {"chosen": empty, "alternatives": [], "next_best": rest[0] if rest else None,
                "moved": {i: False for i in ids}, "common": False}
    chosen = next((e for e in rest if not e["rejected"]), rest[-1])
    alternatives = [e for e in rest if e is not chosen and not e["rejected"]
                    and e["n_parameters"] == chosen["n_parameters"]]
    same_size = [e for e in rest if e is not chosen and e["n_parameters"] == chosen["n_parameters"]]
    next_best = (alternatives or same_size or [e for e in rest if e is not chosen] or [None])[0]

    def verdict(is_in) -> bool | str:
        votes = {bool(is_in(e)) for e in [chosen] + alternatives}
        return votes.pop() if len(votes) == 1 else "undecided"

    return {"chosen": chosen, "alternatives": alternatives, "next_best": next_best,
            "moved": {i: verdict(lambda e, i=i: i in e["moved"]) for i in ids},
            "common": verdict(lambda e: e["common"])}


def angles(values) -> dict | None:
    """[yaw, pitch, roll] -> {"yaw", "pitch", "roll"} (None stays None)."""
    return None if values is None else dict(zip(ANGLES, (float(v) for v in values)))
