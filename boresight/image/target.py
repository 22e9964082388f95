"""Target (GPS antenna) extraction: the one target blob of an image, its sub-pixel centre, a confidence,
thumbnails.

Pixel coordinates are OpenCV's: origin at the centre of the top-left pixel, u right, v down.

``detect_target`` judges one image alone, on top of :func:`boresight.image.candidates.find_candidates`
(the blobs of every scale, refined by ``disc_fit.fit_disc``, each plausible or rejected with a reason; see
that module for the method and the candidate measures ``snr``, ``shape``, ``looks``, ``strength``):

* nothing plausible -> not ``ok``, "no blob found" (near the predicted pixel, when there is one);
* the strongest plausible candidate is chosen unless a rival scores at least half as much, or a rival within
  4 sigma of the prediction looks at least half as target-like (``looks``) - the prediction alone never
  decides between two look-alike blobs: then the result is ``ambiguous`` and not ``ok`` (flag, never
  guess). Seeds that could be neither the best nor such a rival are not refined.

``Detection.confidence`` (0..1) = the winner's share of the summed strengths of all plausible candidates
(1 = no rival) times ``min(1, SNR / 10)`` (detection strength: a blob at SNR >= 10 is a sure detection;
blobs below SNR 6 are not accepted at all, so strength alone takes confidence down to 0.6 at most).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .candidates import RIVAL_SIGMA, search_candidates

__all__ = ["Detection", "detect_target", "thumbnail"]

_AMBIGUITY_RATIO = 0.5  # runner-up strength / best strength at or above which the result is ambiguous
_SURE_SNR = 10.0        # a blob at this SNR or more is a sure detection (confidence factor 1)
_MAX_PLAUSIBLE = 8      # plausible candidates weighed against each other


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


def _not_found(reason, n=0, ambiguous=False, u=np.nan, v=np.nan, r=np.nan, conf=0.0):
    return Detection(float(u), float(v), float(conf), False, reason, ambiguous, n, float(r))


def detect_target(image, *, predicted_uv=None, predicted_sigma_px=None, expected_radius_px=None,
                  polarity: str = "auto") -> Detection:
    """Find the target blob and its sub-pixel centre (see the module docstring for the choice).

    ``predicted_uv`` (u, v) px and ``predicted_sigma_px`` (1-sigma, px) come from the nominal mounting and
    GPS/AHRS geometry; ``expected_radius_px`` narrows the searched sizes; ``polarity`` is "auto", "bright"
    or "dark".
    """
    cs = search_candidates(image, max_candidates=_MAX_PLAUSIBLE, expected_radius_px=expected_radius_px,
                           radius_range_px=None, polarity=polarity, predicted_uv=predicted_uv,
                           predicted_sigma_px=predicted_sigma_px, rival_ratio=_AMBIGUITY_RATIO)
    if cs.reason == "empty image":
        return _not_found("empty image")
    if cs.reason is not None:
        return _not_found(f"no blob found ({cs.reason})")
    plausible = cs.plausible
    if not plausible:
        return _not_found("no blob found" + (" near the predicted pixel" if predicted_uv is not None else ""),
                          n=cs.n_seeds)
    best = plausible[0]
    total = sum(q.strength for q in plausible)
    conf = best.strength / total * min(1.0, best.snr / _SURE_SNR)
    n = len(plausible)
    if predicted_uv is not None:
        pred = np.asarray(predicted_uv, dtype=float)
        psig = float(predicted_sigma_px) if predicted_sigma_px else 0.05 * float(max(np.shape(image)[:2]))
        dist = [float(np.hypot(q.u_px - pred[0], q.v_px - pred[1]) / psig) for q in plausible]
    else:
        dist = [np.nan] * n
    # rivals: a similar strength, or (the prediction alone must not decide) a blob that looks at least
    # half as much like the target within RIVAL_SIGMA of the predicted pixel
    rivals = [(q, d) for q, d in zip(plausible[1:], dist[1:]) if q.strength >= _AMBIGUITY_RATIO * best.strength
              or (d <= RIVAL_SIGMA and q.looks >= _AMBIGUITY_RATIO * best.looks)]
    if rivals:
        q, d = rivals[0]
        where = f", {d:.1f} sigma from the prediction" if predicted_uv is not None else ""
        reason = (f"{1 + len(rivals)} candidates alike: best at ({best.u_px:.1f}, {best.v_px:.1f}), rival at "
                  f"({q.u_px:.1f}, {q.v_px:.1f}){where} scoring {q.strength / best.strength:.2f} of it and "
                  f"looking {q.looks / best.looks:.2f} as target-like: ambiguous")
        return Detection(best.u_px, best.v_px, float(conf), False, reason, True, n, best.radius_px, "extracted",
                         best.contrast, best.snr)
    return Detection(best.u_px, best.v_px, float(conf), True, None, False, n, best.radius_px, "extracted",
                     best.contrast, best.snr)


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
