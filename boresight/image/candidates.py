"""Target candidates in one image: every disc-like blob at every scale, refined, judged, with reasons.

Pixel coordinates are OpenCV's: origin at the centre of the top-left pixel, u right, v down.

Method (``find_candidates``):

1. One pass over the full frame (``seeds.detect_seeds``): the noise ``sigma_n`` and the blob seeds of every
   searched scale (scale-space extrema of the normalised Laplacian of Gaussian, not edges, with a sub-pixel
   position, a radius, a contrast estimate and a softness; duplicates, rims and side lobes suppressed).
2. A seed of radius >= 12 px whose filter response at half its scale is large against its peak (a soft
   blob: clutter, a warm patch) is refined last, and only 3 of them.
3. Seeds are refined strongest first (strength x prediction prior) by ``disc_fit.fit_disc`` until
   ``max_candidates`` plausible candidates are found and no remaining seed could beat the weakest of them
   (a seed's fitted contrast can be up to 1.4 + 2.4 / r^0.8 times its filter estimate: 3 x for a blurred
   1.5 px disc, 1.5 x at 40 px), or after ``_MAX_FITS`` fits. A seed lying on a disc already fitted is not
   refitted. (``detect_target`` also skips the seeds that could be neither the best nor its rival.)
4. A fitted candidate is plausible (``ok``) if its fit converged inside its window with the requested
   polarity, a contrast ``|A| >= 6 sigma_n``, a radius >= 1 px and within the searched range, an edge blur
   ``<= 5 px`` (wider is a soft blob - a warm patch, a shadow - not the antenna) and a residual consistent
   with a disc (``shape >= 0.1``), and, with a prediction, within 5 sigma of the predicted pixel; else its
   ``reason`` says which test failed. ``snr = |A| / sigma_n``; ``shape = 1 / (1 + (excess sigma_n / (0.05
   |A|))^2)`` with ``excess`` the residual rms beyond the noise, in noise units (the larger of the window's
   robust rms and the edge's trimmed rms: a square misses on its edge); ``size`` is 1, or with
   ``expected_radius_px`` the log-normal (30 %) radius mismatch; ``looks = sqrt(snr) * shape * size``
   (target-likeness, independent of position); ``strength = looks * prior`` with the heavy-tailed prior
   ``1 / (1 + d^2 / 2)`` of the distance ``d`` (in predicted sigmas) to the predicted pixel (1 without a
   prediction). A plausible fit on the same blob as a stronger one is rejected as such.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .disc_fit import GreyWindows, fit_disc
from .seeds import R_MIN_PX, detect_seeds

__all__ = ["RIVAL_SIGMA", "Candidate", "CandidateSet", "find_candidates", "search_candidates"]

_MIN_SNR = 6.0           # minimum fitted contrast / noise of a plausible candidate
_SEED_SNR = 0.5 * _MIN_SNR  # seeds: filter contrast estimate above this many sigma_n
_GATE_SIGMA = 5.0        # candidates farther than this many predicted sigmas are implausible
_MAX_BLUR_PX = 5.0       # an edge blur wider than this is a soft blob, not the target
_MIN_SHAPE = 0.1
_LOG_UNDER = 1.4         # a seed's fitted contrast is at most (this + 2.4 / r^0.8) x its filter estimate
                         # (measured: 2.7 below 3 px, 1.74 at 5-10 px, 1.3 at 20-40 px, blur up to 3 px)
_MAX_FITS = 24           # fits per image at most
_SOFT = 0.55             # a seed of radius >= 12 px whose response at half its scale is above this
_SOFT_LARGE = 0.4        # (this from 20 px) fraction of its peak is soft (a disc with an edge blur of up
_SOFT_MIN_R = 12.0       # to 3 px: 0.3-0.48 at 12-14 px, ~0.2 from 20 px; a Gaussian blob 0.64)
_MAX_SOFT_FITS = 3       # soft seeds are refined last, and only this many
RIVAL_SIGMA = 4.0        # detect_target: a look-alike this close to the prediction is a rival


@dataclass(frozen=True)
class Candidate:
    """One refined blob. ``u_px, v_px`` sub-pixel centre, ``radius_px``, ``blur_px`` (edge Gaussian sigma),
    ``contrast`` fitted A in counts (positive bright, negative dark), ``snr = |A| / sigma_n``, ``shape``
    (0..1, 1 = residual at the noise level), ``looks`` (target-likeness, independent of position),
    ``strength`` (looks x prediction prior), ``ok`` (plausible), ``reason`` (why not, when rejected)."""

    u_px: float
    v_px: float
    radius_px: float
    blur_px: float
    contrast: float
    snr: float
    shape: float
    looks: float
    strength: float
    ok: bool
    reason: str | None


@dataclass(frozen=True)
class CandidateSet:
    """Result of ``find_candidates``: the image noise ``sigma_n`` (counts) and the candidates, the
    plausible ones first (strongest first, at most ``max_candidates``), then every refined-but-rejected one
    with its reason, in refinement order. ``n_seeds``: filter seeds considered (after suppression and the
    prediction gate). ``reason``: why nothing was searched (empty image, no contrast), else None."""

    sigma_n: float
    candidates: tuple[Candidate, ...]
    n_seeds: int = 0
    reason: str | None = None

    @property
    def plausible(self) -> tuple[Candidate, ...]:
        return tuple(c for c in self.candidates if c.ok)

    @property
    def rejected(self) -> tuple[Candidate, ...]:
        return tuple(c for c in self.candidates if not c.ok)


def _judge(fit, sign, sigma_n, r_range, expected_r, pred, psig):
    """Candidate from a fit: its measures and, when implausible, the first failed test as ``reason``."""
    snr = abs(fit.A) / sigma_n
    resid = max(fit.rms, fit.edge_rms) if np.isfinite(fit.edge_rms) else fit.rms
    excess = max(0.0, resid / sigma_n - 1.0)  # residual beyond noise, in noise units
    shape = 1.0 / (1.0 + (excess * sigma_n / (0.05 * max(abs(fit.A), 1e-9))) ** 2)
    size = 1.0
    if expected_r:
        size = float(np.exp(-0.5 * (np.log(max(fit.r, 1e-3) / expected_r) / 0.3) ** 2))
    prior, d = 1.0, np.nan
    if pred is not None:
        d = float(np.hypot(fit.u - pred[0], fit.v - pred[1]) / psig)
        prior = 1.0 / (1.0 + 0.5 * d * d)  # heavy-tailed: the prediction itself may be off by 2-3 sigma
    looks = float(np.sqrt(snr) * shape * size)
    tests = [  # (failed, reason), in order; a fit stopped after its coarse stage skips the window tests
        (fit.s > _MAX_BLUR_PX, f"edge blur {fit.s:.1f} px > {_MAX_BLUR_PX:g} px: a soft blob, not a disc"),
        (fit.refined and not fit.inside, "fit did not converge inside its window"),
        (np.sign(fit.A) != sign, "fit converged to the opposite polarity"),
        (snr < _MIN_SNR, f"contrast below {_MIN_SNR:g} sigma (SNR {snr:.1f})"),
        (fit.r < 1.0, f"radius {fit.r:.2f} px below 1 px"),
        (not r_range[0] <= fit.r <= r_range[1],
         f"outside the expected radius range (radius {fit.r:.1f} px, range {r_range[0]:.1f}-{r_range[1]:.1f} px)"),
        (fit.refined and shape < _MIN_SHAPE,
         f"not disc-shaped (residual {resid / sigma_n:.2f} sigma_n, shape {shape:.3f})"),
        (pred is not None and d > _GATE_SIGMA, f"{d:.1f} sigma from the predicted pixel (gate {_GATE_SIGMA:g})"),
        (not fit.refined, "stopped after the coarse fit"),
    ]
    reason = next((why for failed, why in tests if failed), None)
    if reason is not None and not fit.refined:
        reason += " (coarse fit)"
    return Candidate(fit.u, fit.v, fit.r, fit.s, fit.A, float(snr), float(shape), looks, looks * prior,
                     reason is None, reason)


def _hopeless(sign, sigma_n, r_range, pred, psig):
    """The test of a coarse fit that no refinement could make plausible (with margins)."""
    def test(f):
        return bool(f.s > 1.5 * _MAX_BLUR_PX or np.sign(f.A) != sign or abs(f.A) < 0.6 * _MIN_SNR * sigma_n
                    or not 0.6 * r_range[0] <= f.r <= 1.5 * r_range[1]
                    or (pred is not None and np.hypot(f.u - pred[0], f.v - pred[1]) > 1.5 * _GATE_SIGMA * psig))
    return test


def _radius_range(shape, expected_radius_px, radius_range_px):
    """(searched lo, hi), (accepted lo, hi) radii, px."""
    if radius_range_px is not None:
        lo, hi = (float(x) for x in radius_range_px)
        if not 0 < lo <= hi:
            raise ValueError("radius_range_px must be (lo, hi) with 0 < lo <= hi")
        return (max(lo, 1.0), hi), (lo, hi)
    if expected_radius_px:
        lo, hi = 0.6 * expected_radius_px, 1.7 * expected_radius_px
        return (max(lo, 1.0), hi), (lo, hi)
    hi = max(3.0, min(shape) / 8)
    return (R_MIN_PX, hi), (1.0, 1.3 * hi)  # a blurred 1.5 px disc fits ~1.0-1.5 px


def _refine(src, seeds, bound, looks, soft, sigma_n, k, accept, expected_r, pred, psig, rival_ratio=None):
    """Fit seeds in decreasing ``bound`` (the best strength each could reach) until k plausible ones are
    found that no remaining seed could beat, or _MAX_FITS fits (of which _MAX_SOFT_FITS ``soft`` seeds at
    most). With ``rival_ratio``, a seed is skipped when it could neither score nor (within 4 sigma of the
    prediction) look ``rival_ratio`` times as much as the best plausible one. Returns (plausible, rejected)."""
    plausible, rejected, fitted, n_fits, n_soft = [], [], [], 0, 0
    for i in np.argsort(-bound, kind="stable"):
        u0, v0, r0, _, sign, _ = seeds[i]
        if n_fits >= _MAX_FITS or (len(plausible) >= k
                                    and bound[i] < sorted(q.strength for q in plausible)[-k]):
            break
        if rival_ratio is not None and plausible:
            best = max(plausible, key=lambda q: q.strength)
            near = pred is not None and np.hypot(u0 - pred[0], v0 - pred[1]) <= RIVAL_SIGMA * psig + r0
            if bound[i] < rival_ratio * best.strength and not (near and looks[i] >= rival_ratio * best.looks):
                continue
        if any(np.hypot(u0 - f[0], v0 - f[1]) < max(0.5 * f[2], 1.5) and 0.5 < r0 / f[2] < 2.0
               for f in fitted):
            continue  # a blob already fitted
        if soft[i]:
            if n_soft >= _MAX_SOFT_FITS:
                continue
            n_soft += 1
        n_fits += 1
        fit = fit_disc(src, u0, v0, r0, 1.0, sign, hopeless=_hopeless(sign, sigma_n, accept, pred, psig),
                       max_blur=_MAX_BLUR_PX)
        if fit is None:
            rejected.append(Candidate(u0, v0, r0, np.nan, np.nan, np.nan, np.nan, 0.0, 0.0, False,
                                      "no fit: window degenerate (at the image border)"))
            continue
        cand = _judge(fit, sign, sigma_n, accept, expected_r, pred, psig)
        if cand.ok or (fit.refined and fit.inside and fit.s <= _MAX_BLUR_PX):
            fitted.append((cand.u_px, cand.v_px, cand.radius_px))  # a disc: its other seeds are not refitted
        if not cand.ok:
            rejected.append(cand)
            continue
        same = next((q for q in plausible if np.hypot(cand.u_px - q.u_px, cand.v_px - q.v_px)
                     < max(0.5 * max(cand.radius_px, q.radius_px), 2.0)), None)
        if same is not None:
            if same.strength >= cand.strength:
                rejected.append(_rejected(cand, same))
                continue
            plausible.remove(same)
            rejected.append(_rejected(same, cand))
        plausible.append(cand)
    plausible.sort(key=lambda q: -q.strength)
    return plausible, rejected


def find_candidates(image, *, max_candidates: int = 5, expected_radius_px=None, radius_range_px=None,
                    polarity: str = "auto", predicted_uv=None, predicted_sigma_px=None) -> CandidateSet:
    """The target-like blobs of an image, strongest first, and every rejected one with its reason.

    ``max_candidates``: plausible candidates kept. ``expected_radius_px``: searches 0.6-1.7 x this radius
    and scores the radius mismatch (``size``); ``radius_range_px`` = (lo, hi) px searches and accepts only
    that range (default, with neither: searches 1.5 px to 1/8 of the image's smaller side and accepts fitted
    radii from 1 px, as a blurred 1.5 px disc fits smaller). ``polarity``: "auto", "bright" or "dark".
    ``predicted_uv`` (u, v) px and ``predicted_sigma_px`` (1-sigma px; default 5 % of the image size):
    only blobs within 5 sigma can be plausible, and ``strength`` includes the prior of the distance.
    See the module docstring for the method.
    """
    return search_candidates(image, max_candidates=max_candidates, expected_radius_px=expected_radius_px,
                             radius_range_px=radius_range_px, polarity=polarity, predicted_uv=predicted_uv,
                             predicted_sigma_px=predicted_sigma_px)


def search_candidates(image, *, max_candidates, expected_radius_px, radius_range_px, polarity, predicted_uv,
                      predicted_sigma_px, rival_ratio=None) -> CandidateSet:
    """``find_candidates``; with ``rival_ratio`` (``detect_target``'s ambiguity ratio), seeds that could be
    neither the best candidate nor its rival are not refined (the single-image judgement needs no more)."""
    if polarity not in ("auto", "bright", "dark"):
        raise ValueError("polarity must be auto, bright or dark")
    if int(max_candidates) < 1:
        raise ValueError("max_candidates must be >= 1")
    img = np.asarray(image)
    if img.size == 0 or img.ndim not in (2, 3) or min(img.shape[:2]) < 8:
        return CandidateSet(float("nan"), (), 0, "empty image")
    search, accept = _radius_range(img.shape[:2], expected_radius_px, radius_range_px)
    signs = {"bright": (1,), "dark": (-1,), "auto": (1, -1)}[polarity]
    sigma_n, seeds = detect_seeds(img, search[0], search[1], signs, _SEED_SNR)
    if seeds is None:
        return CandidateSet(sigma_n, (), 0, "image has no contrast")
    pred = None if predicted_uv is None else np.asarray(predicted_uv, dtype=float)
    psig = float(predicted_sigma_px) if predicted_sigma_px else 0.05 * float(max(img.shape[:2]))
    prior = np.ones(len(seeds))
    if pred is not None:  # only seeds within the prediction gate can become plausible
        seeds = [c for c in seeds if np.hypot(c[0] - pred[0], c[1] - pred[1]) <= _GATE_SIGMA * psig + c[2]]
        prior = np.array([1.0 / (1.0 + 0.5 * (np.hypot(c[0] - pred[0], c[1] - pred[1]) / psig) ** 2)
                          for c in seeds])
    # the best strength each seed could reach; a soft large blob (clutter, a warm patch) is refined last
    soft = np.array([c[2] >= _SOFT_MIN_R and c[5] > (_SOFT if c[2] < 20 else _SOFT_LARGE) for c in seeds], bool)
    radius = np.array([c[2] for c in seeds])
    under = _LOG_UNDER + 2.4 / np.maximum(radius, 1.0) ** 0.8  # fitted / filter contrast, at most
    looks = np.sqrt(under * np.array([c[3] for c in seeds]) / sigma_n)
    bound = looks * prior * np.where(soft, 0.2, 1.0)
    plausible, rejected = _refine(GreyWindows(img), seeds, bound, looks, soft, sigma_n, int(max_candidates), accept,
                                  expected_radius_px, pred, psig, rival_ratio)
    return CandidateSet(sigma_n, tuple(plausible[: int(max_candidates)]) + tuple(rejected), len(seeds))


def _rejected(c: Candidate, better: Candidate) -> Candidate:
    reason = f"same blob as the stronger candidate at ({better.u_px:.1f}, {better.v_px:.1f})"
    return Candidate(c.u_px, c.v_px, c.radius_px, c.blur_px, c.contrast, c.snr, c.shape, c.looks, c.strength,
                     False, reason)
