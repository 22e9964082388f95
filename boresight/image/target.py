"""Target (GPS antenna) extraction: a bright or dark blob, its sub-pixel centre, a confidence, thumbnails.

Pixel coordinates are OpenCV's: origin at the centre of the top-left pixel, u right, v down.

Method (``detect_target``):

1. The image becomes float grey (colour -> luminance; 8- and 16-bit keep their counts). The noise
   ``sigma_n`` (counts) is the robust spread of horizontal pixel differences.
2. Candidates: local extrema of the scale-normalised Laplacian of Gaussian, ``sigma^2 LoG``, over radii
   ``r = sqrt(2) sigma`` (a pyramid keeps large scales cheap), non-maximum suppressed across scales.
   For a disc of contrast ``A`` the response peaks at ``-0.736 A`` at ``sigma = r / sqrt(2)``.
3. Each of the strongest candidates is refined by a least-squares fit, in a window around it, of a
   blurred disc ``A * erfc((rho - r) / (sqrt(2) s)) / 2`` (``rho`` distance to the centre) on a quadratic
   background polynomial in (du, dv) (a non-uniform background). The centre, radius ``r``, edge blur ``s``
   are the non-linear parameters; ``A`` and the 6 background coefficients are solved linearly inside
   (variable projection).
   The model is radially symmetric, so its mismatch (a small disc's blurred profile is not exactly an erfc)
   does not bias the centre.
4. A fitted candidate is plausible if it converged inside its window, with the requested polarity, a
   contrast ``|A| >= 6 sigma_n``, a radius within the expected range and a residual consistent with a disc.
   Its score is ``sqrt(SNR) * shape * size * prior`` where ``SNR = |A| / sigma_n``, ``shape`` penalises a poor fit,
   ``size`` the radius mismatch to ``expected_radius_px`` (log-normal, 30 %), and ``prior`` is the
   heavy-tailed ``1 / (1 + d^2 / 2)`` of the distance ``d`` (in ``predicted_sigma_px``) to the predicted
   pixel; candidates farther than 5 sigma from the prediction are implausible.
5. The best candidate is chosen unless a rival scores at least half as much, or a rival within 4 sigma of
   the prediction looks at least half as target-like (``sqrt(SNR) * shape * size``) - the prediction alone
   never decides between two look-alike blobs: then the result is ``ambiguous`` and not ``ok`` (flag,
   never guess).

``Detection.confidence`` (0..1) = the winner's share of the summed scores of all plausible candidates
(1 = no rival) times ``min(1, SNR / 10)`` (detection strength: a blob at SNR >= 10 is a sure detection;
blobs below SNR 6 are not accepted at all, so strength alone takes confidence down to 0.6 at most).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from scipy.optimize import least_squares
from scipy.special import erfc

from ..errors import InputError

_LOG_PEAK = 2.0 / np.e  # |sigma^2 LoG| at the centre of a unit-contrast disc, sigma = r / sqrt(2)
_MIN_SNR = 6.0          # minimum fitted contrast / noise of a plausible candidate
_AMBIGUITY_RATIO = 0.5  # runner-up score / best score at or above which the result is ambiguous
_GATE_SIGMA = 5.0       # candidates farther than this many predicted sigmas are implausible
_RIVAL_SIGMA = 4.0      # a look-alike blob this close to the prediction makes the result ambiguous
_SURE_SNR = 10.0        # a blob at this SNR or more is a sure detection (confidence factor 1)
_MAX_REFINED = 8        # candidates refined by the fit (strongest first, plus the nearest the prediction)


def read_image(path) -> np.ndarray:
    """Read an image unchanged (8-bit mono/BGR, 16-bit IR). InputError if missing, unreadable or empty."""
    path = Path(path)
    if not path.is_file():
        raise InputError("image file not found", file=path)
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise InputError("not a readable image (corrupt or unsupported format)", file=path)
    if img.size == 0:
        raise InputError("image is empty", file=path)
    if img.ndim == 3 and img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
    return img


@dataclass(frozen=True)
class Detection:
    """Result of ``detect_target``. ``u_px, v_px`` the sub-pixel centre (NaN if not found).

    ``confidence`` in 0..1: the winner's share of all plausible candidates' scores times ``min(1, SNR/10)``.
    ``ok`` is False when nothing plausible was found or the choice is ambiguous; ``reason`` says why.
    ``method`` is "extracted" here; the pipeline writes "picked" for pixels given by hand.
    """

    u_px: float
    v_px: float
    confidence: float
    ok: bool
    reason: str | None
    ambiguous: bool
    n_candidates: int
    radius_px: float
    method: str = "extracted"
    contrast: float = float("nan")  # fitted A, counts (positive bright, negative dark)
    snr: float = float("nan")       # |A| / sigma_n


def _grey(image) -> np.ndarray:
    img = np.asarray(image)
    if img.ndim == 3:
        if img.shape[2] == 1:
            img = img[:, :, 0]
        else:
            img = cv2.cvtColor(img[:, :, :3].astype(np.float32), cv2.COLOR_BGR2GRAY)
    return img.astype(np.float32)


def _noise_sigma(g) -> float:
    d = np.diff(g[::4] if g.shape[0] > 400 else g, axis=1)  # every 4th row of a large image is plenty
    s = 1.4826 * float(np.median(np.abs(d - np.median(d)))) / np.sqrt(2)
    return max(s, 0.5)  # at least the quantisation noise of integer counts, with margin


def _log_candidates(g, radii_px, sign, min_strength):
    """(u, v, r, strength) of local extrema of sign * -sigma^2 LoG; strength ~ disc contrast estimate."""
    out = []
    levels = [g]
    for r in radii_px:
        sigma = r / np.sqrt(2)
        lvl = 0
        while sigma / 2**lvl > 3.0 and min(levels[lvl].shape) > 32:
            lvl += 1
            if lvl >= len(levels):
                levels.append(cv2.pyrDown(levels[-1]))
        img = levels[lvl]
        s_l = sigma / 2**lvl
        resp = -sign * cv2.Laplacian(cv2.GaussianBlur(img, (0, 0), s_l), cv2.CV_32F, ksize=1) * np.float32(s_l**2)
        peaks = (resp == cv2.dilate(resp, np.ones((3, 3), np.uint8))) & (resp > min_strength * _LOG_PEAK)
        vs, us = np.nonzero(peaks)
        if vs.size == 0:
            continue
        strength = resp[vs, us] / _LOG_PEAK
        keep = np.argsort(strength)[::-1][:50]
        scale = 2.0**lvl
        for i in keep:  # parabolic sub-pixel peak; pyrDown's pixel i is centred on level-0 pixel 2 i
            y, x = vs[i], us[i]
            du = dv = 0.0
            if 0 < x < resp.shape[1] - 1 and 0 < y < resp.shape[0] - 1:
                a, b, c = resp[y, x - 1], resp[y, x], resp[y, x + 1]
                du = 0.5 * (a - c) / (a - 2 * b + c) if a - 2 * b + c < 0 else 0.0
                a, c = resp[y - 1, x], resp[y + 1, x]
                dv = 0.5 * (a - c) / (a - 2 * b + c) if a - 2 * b + c < 0 else 0.0
            out.append(((x + du) * scale, (y + dv) * scale, r, float(strength[i])))
    return out


def _suppress(cands):
    """Non-maximum suppression across scales: a weaker candidate overlapping a stronger one goes
    (this also removes the LoG's side responses around a strong blob)."""
    kept = []
    for c in sorted(cands, key=lambda c: -c[3]):
        if all(np.hypot(c[0] - k[0], c[1] - k[1]) > max(k[2] + c[2], 2.0) for k in kept):
            kept.append(c)
    return kept


def _fit_disc(g, u0, v0, r0, blur0=1.0):
    """Least-squares blurred-disc fit around (u0, v0). Returns dict or None if the window is degenerate."""
    h = int(np.ceil(1.2 * r0 + 3 * blur0 + 4))  # a round window: as little of any neighbour as possible
    c0, c1 = max(0, int(round(u0)) - h), min(g.shape[1], int(round(u0)) + h + 1)
    r0_, r1 = max(0, int(round(v0)) - h), min(g.shape[0], int(round(v0)) + h + 1)
    if c1 - c0 < 5 or r1 - r0_ < 5:
        return None
    vv, uu = np.mgrid[r0_:r1, c0:c1]
    inside_window = np.hypot(uu - u0, vv - v0) <= h
    win = g[r0_:r1, c0:c1][inside_window].astype(float)
    uu = uu[inside_window].astype(float)
    vv = vv[inside_window].astype(float)
    du, dv = (uu - u0) / h, (vv - v0) / h  # quadratic background, scaled for conditioning

    bg = np.column_stack([np.ones_like(du), du, dv, du * du, du * dv, dv * dv])  # quadratic background

    def disc(p):
        rho = np.hypot(uu - p[0], vv - p[1])
        return 0.5 * erfc((rho - p[2]) / (np.sqrt(2) * np.exp(p[3])))

    def weighted(sw):
        """The background's part of the weighted normal equations, fixed for one weighting pass."""
        bw = bg * sw[:, None]
        return sw, bw, win * sw, bw.T @ bw, bw.T @ (win * sw)

    W = weighted(np.ones_like(win))  # sqrt of the robust (Huber) weights: all 1 in the first pass

    def solve_linear(d):
        """Amplitude and background coefficients for the disc profile d (variable projection)."""
        sw, bw, yw, btb, bty = W
        dw = d * sw
        A = np.empty((7, 7))
        A[0, 0] = dw @ dw
        A[0, 1:] = A[1:, 0] = dw @ bw
        A[1:, 1:] = btb
        b = np.concatenate([[dw @ yw], bty])
        try:
            return np.linalg.solve(A, b)
        except np.linalg.LinAlgError:
            return np.linalg.lstsq(np.column_stack([dw, bw]), yw, rcond=None)[0]

    def model(p):
        d = disc(p)
        coef = solve_linear(d)
        return coef[0] * d + bg @ coef[1:], coef

    def resid(p):
        return (model(p)[0] - win) * W[0]

    p = np.array([u0, v0, max(r0, 1.0), np.log(max(blur0, 0.5))])
    lo = [c0 - 0.5, r0_ - 0.5, 0.5, np.log(0.2)]
    hi = [c1 - 0.5, r1 - 0.5, max(2.0 * h, 2.0), np.log(max(10.0, r0))]
    for _ in range(2):  # least squares, then Huber-reweighted: a neighbour or an edge in part of the window
        p = np.clip(p, np.add(lo, 1e-6), np.subtract(hi, 1e-6))
        try:
            p = least_squares(resid, p, bounds=(lo, hi), x_scale=[0.5, 0.5, 0.5, 0.3], xtol=1e-8, ftol=1e-10,
                              max_nfev=30).x
        except (ValueError, np.linalg.LinAlgError):
            return None
        fitted, coef = model(p)
        res = fitted - win
        rms = 1.4826 * float(np.median(np.abs(res)))  # robust rms of the residual
        W = weighted(np.sqrt(np.minimum(1.0, 2.5 * max(rms, 0.5) / np.maximum(np.abs(res), 1e-12))))
    # a sane fit: centre inside the window, edge blur not at its bound, contrast not beyond the data's range
    span = float(np.percentile(win, 99.5) - np.percentile(win, 0.5))
    inside = ((c0 + 1 <= p[0] <= c1 - 2) and (r0_ + 1 <= p[1] <= r1 - 2) and p[2] < h
              and p[3] < hi[3] - 0.05 and abs(coef[0]) <= 1.3 * span + 1.0)
    return dict(u=float(p[0]), v=float(p[1]), r=float(p[2]), s=float(np.exp(p[3])), A=float(coef[0]),
                rms=rms, inside=inside)


def _not_found(reason, n=0, ambiguous=False, u=np.nan, v=np.nan, r=np.nan, conf=0.0):
    return Detection(float(u), float(v), float(conf), False, reason, ambiguous, n, float(r))


def detect_target(image, *, predicted_uv=None, predicted_sigma_px=None, expected_radius_px=None,
                  polarity: str = "auto") -> Detection:
    """Find the target blob and its sub-pixel centre (see the module docstring for the method).

    ``predicted_uv`` (u, v) px and ``predicted_sigma_px`` (1-sigma, px) come from the nominal mounting and
    GPS/AHRS geometry; ``expected_radius_px`` narrows the searched sizes; ``polarity`` is "auto", "bright"
    or "dark".
    """
    if polarity not in ("auto", "bright", "dark"):
        raise ValueError("polarity must be auto, bright or dark")
    img = np.asarray(image)
    if img.size == 0 or img.ndim not in (2, 3) or min(img.shape[:2]) < 8:
        return _not_found("empty image")
    g = _grey(img)
    sigma_n = _noise_sigma(g)
    if float(g.max() - g.min()) < 6 * sigma_n:
        return _not_found("no blob found (image has no contrast)")
    if expected_radius_px:
        r_lo, r_hi = 0.6 * expected_radius_px, 1.7 * expected_radius_px
    else:
        r_lo, r_hi = 2.0, max(3.0, min(g.shape) / 8)
    r_lo = max(r_lo, 1.5)
    radii = np.geomspace(r_lo, r_hi, max(2, int(np.ceil(np.log(r_hi / r_lo) / np.log(1.2))) + 1))
    signs = {"bright": [1], "dark": [-1], "auto": [1, -1]}[polarity]

    cands = []
    for sign in signs:
        cands += [c + (sign,) for c in _log_candidates(g, radii, sign, 0.5 * _MIN_SNR * sigma_n)]
    cands = _suppress([c for c in cands if c[3] >= 0.5 * _MIN_SNR * sigma_n])
    pred = None if predicted_uv is None else np.asarray(predicted_uv, dtype=float)
    psig = float(predicted_sigma_px) if predicted_sigma_px else None
    if pred is not None and psig is None:
        psig = 0.05 * float(max(g.shape))  # a prediction without a sigma: 5 % of the image size
    if pred is not None:  # only candidates within the prediction gate can be chosen
        cands = [c for c in cands if np.hypot(c[0] - pred[0], c[1] - pred[1]) <= _GATE_SIGMA * psig + c[2]]
    # a blob far weaker than the strongest cannot win (or rival) without the prediction's help; with a
    # prediction, rank by strength x the prediction prior, so a weak blob at the predicted pixel is still
    # refined but the noise peaks around the image are not (each refinement is a least-squares fit)
    if pred is None:
        to_fit = [c for c in cands[:_MAX_REFINED] if c[3] >= 0.2 * cands[0][3]]
    else:
        # side lobes: the opposite-sign ring of a strong blob's filter response, just outside it
        cands = [c for c in cands if not any(k[4] != c[4] and k[3] >= 3 * c[3]
                                             and np.hypot(c[0] - k[0], c[1] - k[1]) < 1.5 * (c[2] + k[2])
                                             for k in cands)]
        d2 = [(np.hypot(c[0] - pred[0], c[1] - pred[1]) / psig) ** 2 for c in cands]
        rank = [c[3] / (1.0 + 0.5 * d) for c, d in zip(cands, d2)]
        order = np.argsort(rank)[::-1][:_MAX_REFINED]
        to_fit = [cands[i] for i in order if rank[i] >= 0.05 * rank[order[0]]] if len(cands) else []

    plausible = []
    for u0, v0, r0, strength, sign in to_fit:
        fit = _fit_disc(g, u0, v0, r0)
        if fit is None or not fit["inside"] or np.sign(fit["A"]) != sign:
            continue
        snr = abs(fit["A"]) / sigma_n
        if snr < _MIN_SNR or fit["r"] < 1.0:
            continue
        excess = max(0.0, fit["rms"] / sigma_n - 1.0)  # residual beyond noise, in noise units
        shape = 1.0 / (1.0 + (excess * sigma_n / (0.05 * abs(fit["A"]))) ** 2)
        if shape < 0.1:
            continue
        size = 1.0
        if expected_radius_px:
            size = float(np.exp(-0.5 * (np.log(fit["r"] / expected_radius_px) / 0.3) ** 2))
            if not r_lo <= fit["r"] <= r_hi:
                continue
        prior, d = 1.0, np.nan
        if pred is not None:
            d = np.hypot(fit["u"] - pred[0], fit["v"] - pred[1]) / psig
            if d > _GATE_SIGMA:
                continue
            prior = 1.0 / (1.0 + 0.5 * d * d)  # heavy-tailed: the prediction itself may be off by 2-3 sigma
        looks = np.sqrt(snr) * shape * size  # how much it looks like the target, regardless of where it is
        plausible.append(dict(fit, snr=snr, d=d, looks=looks, score=looks * prior))

    if not plausible:
        return _not_found("no blob found" + (" near the predicted pixel" if pred is not None else ""),
                          n=len(cands))
    plausible.sort(key=lambda q: -q["score"])
    distinct = []  # a fit overlapping a better one is the same blob (or a side response of it)
    for q in plausible:
        if all(np.hypot(q["u"] - k["u"], q["v"] - k["v"]) > max(q["r"] + k["r"], 2.0) for k in distinct):
            distinct.append(q)
    plausible = distinct
    best = plausible[0]
    total = sum(q["score"] for q in plausible)
    conf = best["score"] / total * min(1.0, best["snr"] / _SURE_SNR)
    n = len(plausible)
    # rivals: a similar total score, or (the prediction alone must not decide) a blob that looks at least
    # half as much like the target within _RIVAL_SIGMA of the predicted pixel
    rivals = [q for q in plausible[1:] if q["score"] >= _AMBIGUITY_RATIO * best["score"]
              or (q["d"] <= _RIVAL_SIGMA and q["looks"] >= _AMBIGUITY_RATIO * best["looks"])]
    if rivals:
        q = rivals[0]
        where = f", {q['d']:.1f} sigma from the prediction" if pred is not None else ""
        reason = (f"{1 + len(rivals)} candidates alike: best at ({best['u']:.1f}, {best['v']:.1f}), rival at "
                  f"({q['u']:.1f}, {q['v']:.1f}){where} scoring {q['score'] / best['score']:.2f} of it and "
                  f"looking {q['looks'] / best['looks']:.2f} as target-like: ambiguous")
        return Detection(best["u"], best["v"], float(conf), False, reason, True, n, best["r"], "extracted",
                         best["A"], best["snr"])
    return Detection(best["u"], best["v"], float(conf), True, None, False, n, best["r"], "extracted",
                     best["A"], best["snr"])


def _to_bgr8(crop) -> np.ndarray:
    c = _grey(crop) if crop.ndim == 3 and crop.dtype != np.uint8 else crop
    if c.dtype != np.uint8:
        lo, hi = np.percentile(c, [0.5, 99.5]) if c.size else (0, 1)
        c = np.clip((c.astype(np.float32) - lo) * (255.0 / max(hi - lo, 1e-6)), 0, 255).astype(np.uint8)
    if c.ndim == 2:
        c = cv2.cvtColor(c, cv2.COLOR_GRAY2BGR)
    return np.ascontiguousarray(c)


def thumbnail(image, det: Detection, size_px: int = 64) -> np.ndarray:
    """8-bit BGR ``size_px`` square crop centred on the detection (the image centre if not found), the
    centre marked by a small cross with a gap (green if ok, red otherwise). 16-bit images are stretched
    to their 0.5..99.5 % range within the crop."""
    img = np.asarray(image)
    h, w = img.shape[:2]
    found = np.isfinite(det.u_px) and np.isfinite(det.v_px)
    uc, vc = (det.u_px, det.v_px) if found else ((w - 1) / 2, (h - 1) / 2)
    half = size_px // 2
    u0, v0 = int(round(uc)) - half, int(round(vc)) - half
    out = np.zeros((size_px, size_px, 3), np.uint8)
    su0, sv0 = max(0, u0), max(0, v0)
    su1, sv1 = min(w, u0 + size_px), min(h, v0 + size_px)
    if su1 > su0 and sv1 > sv0:
        out[sv0 - v0:sv1 - v0, su0 - u0:su1 - u0] = _to_bgr8(img[sv0:sv1, su0:su1])
    if found:
        colour = (0, 200, 0) if det.ok else (0, 0, 255)
        shift = 4  # sub-pixel drawing: coordinates in 1/16 px
        cu, cv_ = (uc - u0) * 2**shift, (vc - v0) * 2**shift
        gap, arm = 2 * 2**shift, 5 * 2**shift
        for du, dv in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            p1 = (int(round(cu + du * gap)), int(round(cv_ + dv * gap)))
            p2 = (int(round(cu + du * arm)), int(round(cv_ + dv * arm)))
            cv2.line(out, p1, p2, colour, 1, cv2.LINE_AA, shift)
    return out
