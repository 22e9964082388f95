"""Which candidate of each image is the target: the one assignment a single rotation explains.

Every image of a camera has a few target-like candidates (``boresight.image.candidates``): the target,
lamps, reflections, hot spots. The true targets are the one set of candidates that one rotation
``M_cam_body`` maps onto the GPS/AHRS lines of sight. :func:`consensus` searches it like RANSAC: for pairs of
well-separated images and every pair of their candidates, the rotation of those two lines of sight
(q-method); each hypothesis scores, for every image, how close its best candidate is to the predicted
direction (``1 - (d / gate)^2`` when within the gate, 0 beyond), minus a prior penalty
``0.5 (angle from the nominal mounting / nominal sigma)^2`` when a nominal is stated. The best hypothesis is
refined on its inliers. Two hypotheses that assign the images differently and score within one image's worth
are *ambiguous*: reported, never guessed. Candidates that stay at the same pixel while the target moves are
background, whatever their strength (:func:`static_candidates`). All angles in radians.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.attitude import euler321_from_matrix, rotation_angle
from .qmethod import q_method

__all__ = ["Hypothesis", "ConsensusResult", "consensus", "static_candidates", "MAX_PAIRS"]

#: image pairs tried (all when fewer; else a seeded sample of the best-separated)
MAX_PAIRS = 400
_MIN_PAIR_SEPARATION = np.radians(3.0)


@dataclass(frozen=True)
class Hypothesis:
    """A rotation and the candidate it assigns to each image (-1: none within the gate); ``score``."""

    M_cam_body: np.ndarray
    assignment: np.ndarray
    score: float
    n_inliers: int

    def ypr_deg(self) -> tuple[float, float, float]:
        return tuple(float(np.degrees(a)) for a in euler321_from_matrix(self.M_cam_body))


@dataclass(frozen=True)
class ConsensusResult:
    """The best hypothesis, the runner-up that assigns the images differently (or None), and whether the two
    explain the data about equally well (``ambiguous``). ``distance`` (n, k): each candidate's angle (rad) from
    the direction the best rotation predicts for its image."""

    best: Hypothesis | None
    runner_up: Hypothesis | None
    ambiguous: bool
    distance: np.ndarray


def _scores(M, r, b, valid, gate, M_nominal, nominal_sigma):
    """Per hypothesis (H,): score, assignment (H, n), inliers, and the angles (H, n, k)."""
    p = np.einsum("hij,nj->hni", M, r)                                        # predicted directions
    cosang = np.einsum("hni,nki->hnk", p, np.nan_to_num(b))
    d = np.arccos(np.clip(cosang, -1.0, 1.0))
    d = np.where(valid[None], d, np.inf)
    best = np.argmin(d, axis=-1)                                               # (H, n)
    dmin = np.take_along_axis(d, best[..., None], -1)[..., 0]
    gain = np.clip(1.0 - (dmin / gate[None]) ** 2, 0.0, None)
    inlier = dmin < gate[None]
    score = gain.sum(-1)
    if M_nominal is not None:
        score = score - 0.5 * (rotation_angle(M @ M_nominal.T) / nominal_sigma) ** 2
    return score, np.where(inlier, best, -1), inlier.sum(-1), d


def _pairs(r, n_cand, rng):
    """Image pairs with candidates and lines of sight at least 3 deg apart, best separated first."""
    ok = np.flatnonzero(n_cand > 0)
    pairs = [(i, j) for a, i in enumerate(ok) for j in ok[a + 1:]]
    sep = np.array([np.arccos(np.clip(r[i] @ r[j], -1, 1)) for i, j in pairs]) if pairs else np.zeros(0)
    pairs = [p for p, s in zip(pairs, sep) if s >= _MIN_PAIR_SEPARATION]
    if len(pairs) > MAX_PAIRS:
        keep = rng.choice(len(pairs), MAX_PAIRS, replace=False)
        pairs = [pairs[k] for k in sorted(keep)]
    return pairs


def _refine(M, r, b, valid, gate, M_nominal, nominal_sigma, iterations=3):
    """Re-solve on the inliers of M and re-assign, a few times: (Hypothesis, angles (n, k))."""
    for _ in range(iterations):
        score, assign, n_in, d = _scores(M[None], r, b, valid, gate, M_nominal, nominal_sigma)
        use = assign[0] >= 0
        if use.sum() < 2:
            break
        M = q_method(b[np.flatnonzero(use), assign[0][use]], r[use])
    score, assign, n_in, d = _scores(M[None], r, b, valid, gate, M_nominal, nominal_sigma)
    return Hypothesis(M, assign[0], float(score[0]), int(n_in[0])), d[0]


def consensus(b_cand, valid, r_body, gate, *, M_nominal=None, nominal_sigma=None, seed=0) -> ConsensusResult:
    """The assignment one rotation explains (see the module docstring).

    ``b_cand`` (n, k, 3): the candidates' unit vectors in the cam frame per image (anything where not
    ``valid`` (n, k)); ``r_body`` (n, 3) each image's GPS/AHRS line of sight; ``gate`` (n,) rad, each image's
    inlier gate (a few of its modelled per-point sigmas); ``M_nominal`` (3, 3) with ``nominal_sigma`` (rad): the
    stated nominal mounting as a prior, or None."""
    n, k = valid.shape
    rng = np.random.default_rng(seed)
    pairs = _pairs(r_body, valid.sum(1), rng)
    if not pairs:
        return ConsensusResult(None, None, False, np.full((n, k), np.inf))
    hb, hr = [], []
    for i, j in pairs:                                       # every candidate pair of the two images
        for ci in np.flatnonzero(valid[i]):
            for cj in np.flatnonzero(valid[j]):
                hb.append((b_cand[i, ci], b_cand[j, cj]))
                hr.append((r_body[i], r_body[j]))
    M = q_method(np.array(hb), np.array(hr))
    score, assign, n_in, _ = _scores(M, r_body, b_cand, valid, gate, M_nominal, nominal_sigma)
    order = np.argsort(-score)
    best, d = _refine(M[order[0]], r_body, b_cand, valid, gate, M_nominal, nominal_sigma)
    runner = None
    for h in order[1:]:                                      # the best hypothesis that assigns differently
        differ = (assign[h] != best.assignment) & ((assign[h] >= 0) | (best.assignment >= 0))
        if differ.sum() >= 2 and score[h] > best.score - 3.0:
            cand, _ = _refine(M[h], r_body, b_cand, valid, gate, M_nominal, nominal_sigma)
            differ = (cand.assignment != best.assignment) & ((cand.assignment >= 0) | (best.assignment >= 0))
            if differ.sum() >= 2 and (runner is None or cand.score > runner.score):
                runner = cand
        if score[h] <= best.score - 3.0:
            break
    ambiguous = runner is not None and runner.score >= best.score - 1.0
    return ConsensusResult(best, runner, ambiguous, d)


def static_candidates(uv, valid, r_body, *, tol_px=2.0, min_images=3, min_motion=np.radians(2.0)) -> np.ndarray:
    """(n, k) bool: candidates at the same pixel (within ``tol_px``) in at least ``min_images`` images whose
    lines of sight differ by more than ``min_motion``: the target moved, they did not (a lamp, a hot
    exhaust)."""
    n, k = valid.shape
    out = np.zeros((n, k), bool)
    idx = [(i, c) for i in range(n) for c in range(k) if valid[i, c]]
    pts = np.array([uv[i, c] for i, c in idx]) if idx else np.zeros((0, 2))
    for a, (i, c) in enumerate(idx):
        near = np.flatnonzero(np.hypot(*(pts - pts[a]).T) <= tol_px)
        imgs = sorted({idx[m][0] for m in near})
        if len(imgs) >= min_images:
            rr = r_body[imgs]
            if np.arccos(np.clip(rr @ rr.T, -1, 1)).max() > min_motion:
                out[i, c] = True
    return out
