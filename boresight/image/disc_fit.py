"""Sub-pixel fit of a blurred disc on a quadratic background, in a window of an image.

Pixel coordinates are OpenCV's: origin at the centre of the top-left pixel, u right, v down.

Model of a pixel at (x, y), ``rho`` its distance to the centre (u, v)::

    m = A * D + b0 + b1 du + b2 dv + b3 du^2 + b4 du dv + b5 dv^2,   D = erfc((rho - r) / (sqrt(2) s)) / 2

(du, dv: offsets from the window centre over the window half-size, for conditioning). The non-linear
parameters are theta = (u, v, r, log s); the amplitude ``A`` and the 6 background coefficients are solved
linearly for every theta (variable projection). theta is found by Levenberg-Marquardt with the analytic
derivatives (``q = (rho - r) / s``, ``phi`` the standard normal density)::

    dD/du = phi(q) / s * (x - u) / rho     dD/dv = phi(q) / s * (y - v) / rho
    dD/dr = phi(q) / s                     dD/dlog s = q * phi(q)

Each step solves the Gauss-Newton normal equations of (theta, A) with the background eliminated by its
Schur complement (the background's 6 x 6 block is fixed for a weighting, its inverse computed once) - the
Kaufman variable-projection step - damped on the theta block; the linear part is then re-solved exactly (a
1 x 1 Schur complement). Per iteration the pixels are reduced by three small matrix products (5 x n by
n x 5, 5 x n by n x 6, 6 x n by n); n stays below ~8000, where OpenBLAS runs single-threaded (measured in
benchmarks/bench_target_extraction.py: the same CPU time with OPENBLAS_NUM_THREADS=1), so no threads.

``fit_disc`` works in two stages. The coarse stage fits, from the detector's seed, a round window of radius
1.5 r0 + 3 blur0 + 4 sub-sampled on a pixel stride to ~1000 pixels (its cost does not grow with the disc),
the radius started at the steepest edge of the window's radial profile. A caller's ``hopeless`` test may
stop there. The fine stage fits, at full resolution, a round window of radius 1.2 r + 3 s + 4 about the
coarse result (a large disc: only its edge annulus): least squares Huber-weighted from the coarse fit's
residual, then, when that leaves outliers (beyond 4 robust sigmas), a Tukey-biweight pass (a pole, a
neighbour's edge weigh nothing), kept unless it jumps to another solution. The model is radially
symmetric, so its mismatch (a small disc's blurred profile is not exactly an erfc) does not bias the
centre.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.special import erfc

from .seeds import median

__all__ = ["DiscFit", "GreyWindows", "fit_disc"]

_SQRT2 = np.sqrt(2.0)
_INV_SQRT_2PI = 1.0 / np.sqrt(2.0 * np.pi)
_COARSE_PIXELS = 1000   # the coarse stage sub-samples its window to about this many pixels
_FINE_PIXELS = 8000     # the fine stage keeps an annulus about the edge when its disc has more pixels
_LOG_S_MIN = np.log(0.2)
_TUKEY = 4.685
_TRIMMED_RMS = 0.82  # rms of the 92 % smallest of unit Gaussian samples


@dataclass(frozen=True)
class DiscFit:
    """A fitted disc: centre ``u, v`` px, radius ``r`` px, edge blur ``s`` px (Gaussian sigma), amplitude
    ``A`` counts (positive bright), ``rms`` the robust rms of the residual (counts), ``n_pixels`` used,
    ``inside`` True when the fit is sane (centre inside its window, radius within it, blur not at its
    bound, amplitude within the data's range); ``refined`` False when the fit stopped after its coarse
    stage (``fit_disc``'s ``hopeless``); ``edge_rms`` the residual rms on the disc's edge (within 2 s +
    1.5 px of it), its largest 8 % trimmed and scaled to be the noise sigma for pure Gaussian noise: a
    square or a polygon misses there, while the whole window's robust ``rms`` hardly sees it."""

    u: float
    v: float
    r: float
    s: float
    A: float
    rms: float
    n_pixels: int
    inside: bool
    refined: bool = True
    edge_rms: float = float("nan")


class GreyWindows:
    """Float64 grey windows of an image, converted only where asked (colour: OpenCV's BGR -> grey weights
    0.114 B + 0.587 G + 0.299 R, the same as ``cv2.cvtColor``; mono: the counts)."""

    _BGR = np.array([0.114, 0.587, 0.299])

    def __init__(self, image):
        img = np.asarray(image)
        if img.ndim == 3 and img.shape[2] == 1:
            img = img[:, :, 0]
        self.image = img
        self.shape = img.shape[:2]

    def crop(self, r0, r1, c0, c1) -> np.ndarray:
        w = self.image[r0:r1, c0:c1]
        if w.ndim == 3:
            return w[:, :, :3].astype(np.float64) @ self._BGR  # (h, w, 3) @ (3,): a tiny per-pixel sum
        return w.astype(np.float64)


def _profile(x, y, p):
    """D and its four theta-derivatives (rows of a (4, n) array) at the pixels (x, y). The arithmetic of
    ``D = erfc(q / sqrt 2) / 2``, ``phi = exp(-q^2 / 2) / sqrt(2 pi)`` with ``q = (rho - r) / s``, in place (the
    fits' inner loop: a cluttered image fits ~20 discs, ~15 evaluations each)."""
    dx, dy = x - p[0], y - p[1]
    rho = dx * dx
    rho += dy * dy
    np.sqrt(rho, out=rho)
    s = np.exp(p[3])
    q = rho - p[2]
    q /= s
    D = q / _SQRT2
    erfc(D, out=D)
    D *= 0.5
    phi = q * -0.5
    phi *= q
    np.exp(phi, out=phi)
    phi *= _INV_SQRT_2PI
    g = phi / s
    np.maximum(rho, 1e-9, out=rho)
    inv = np.divide(g, rho, out=rho)
    dx *= inv
    dy *= inv
    q *= phi
    return D, (dx, dy, g, q)


class _Problem:
    """One window's data, background design and weights; evaluates the projected cost and the step.

    The background block of the normal equations is fixed for a weighting, so its inverse is computed
    once and the amplitude and the theta step come from small Schur complements (1 x 1 and 5 x 5)."""

    def __init__(self, x, y, z, uc, vc, h):
        self.x, self.y = x, y
        self.z = z - float(np.mean(z))  # the constant background term absorbs the offset
        bu, bv = (x - uc) / h, (y - vc) / h
        self.B = np.stack([np.ones_like(bu), bu, bv, bu * bu, bu * bv, bv * bv])  # (6, n)
        self.set_weights(np.ones_like(z))

    def set_weights(self, sw):
        """sw: square roots of the per-pixel weights."""
        self.sw = sw
        self.Bw = self.B * sw
        self.zw = self.z * sw
        self.ztz = float(self.zw @ self.zw)
        self.Btz = self.Bw @ self.zw
        try:
            self.BtB_inv = np.linalg.inv(self.Bw @ self.Bw.T)
        except np.linalg.LinAlgError:
            self.BtB_inv = np.linalg.pinv(self.Bw @ self.Bw.T)
        self.cz = self.BtB_inv @ self.Btz  # background coefficients of the data alone

    def evaluate(self, p, profile=None):
        """(cost, coef, D, derivatives) at theta p; coef = (A, 6 background coefficients) solved exactly.
        ``profile``: (D, derivatives) already computed at p (for new weights)."""
        D, dD = _profile(self.x, self.y, p) if profile is None else profile
        Dw = D * self.sw
        BtD = self.Bw @ Dw
        cD = self.BtB_inv @ BtD
        den = float(Dw @ Dw - cD @ BtD)  # |D projected off the background|^2
        if not den > 1e-12:
            return np.inf, None, D, dD
        Dtz = float(Dw @ self.zw)
        a = (Dtz - float(cD @ self.Btz)) / den
        c = self.cz - a * cD
        cost = self.ztz - a * Dtz - float(c @ self.Btz)  # residual^2 at the linear optimum
        return cost, np.concatenate([[a], c]), D, dD

    def normal_equations(self, coef, D, dD):
        """Gauss-Newton normal matrix of (theta, A) with the background eliminated (5 x 5) and the gradient."""
        sw = self.sw
        P = np.empty((5, D.size))
        asw = coef[0] * sw
        for i in range(4):
            np.multiply(dD[i], asw, out=P[i])
        np.multiply(D, sw, out=P[4])
        ew = coef[0] * P[4] + coef[1:] @ self.Bw - self.zw
        M1 = P @ P.T            # (5, 5)
        M2 = P @ self.Bw.T      # (5, 6)
        g = np.zeros(5)
        g[:4] = P[:4] @ ew      # the amplitude's and the background's gradients are zero at their optimum
        return M1 - M2 @ self.BtB_inv @ M2.T, g


def _levenberg_marquardt(prob, p, lo, hi, *, max_evals=30, tol_px=1e-4, profile=None):
    """Minimise the projected cost from p within [lo, hi] in at most max_evals evaluations of the model
    (``profile``: the model's (D, derivatives) at p, when known). Returns (p, coef, D, dD) or None."""
    cost, coef, D, dD = prob.evaluate(p, profile)
    if coef is None:
        return None
    lam = 1e-3
    idx = np.arange(4)
    evals = 1
    while evals < max_evals:
        S, g = prob.normal_equations(coef, D, dD)
        diag = np.maximum(np.diag(S)[:4], 1e-12)
        accepted = False
        while lam < 1e10 and evals < max_evals:
            evals += 1
            A = S.copy()
            A[idx, idx] += lam * diag
            try:
                step = np.linalg.solve(A, -g)[:4]
            except np.linalg.LinAlgError:
                lam *= 10
                continue
            p_new = np.clip(p + step, lo, hi)
            c_new, coef_new, D_new, dD_new = prob.evaluate(p_new)
            if c_new <= cost:
                accepted = True
                break
            lam *= 4.0
        if not accepted:
            break
        moved = np.abs(p_new - p)
        p, cost, coef, D, dD = p_new, c_new, coef_new, D_new, dD_new
        lam = max(lam / 3.0, 1e-7)
        if moved[:3].max() < tol_px and moved[3] < tol_px:
            break
    return p, coef, D, dD


def _window(shape, u, v, h, stride=1):
    """Pixel coordinates (x, y) within distance h of (u, v), clipped to the image, on a pixel stride."""
    c0, c1 = max(0, int(round(u)) - h), min(shape[1], int(round(u)) + h + 1)
    r0, r1 = max(0, int(round(v)) - h), min(shape[0], int(round(v)) + h + 1)
    if c1 - c0 < 5 or r1 - r0 < 5:
        return None
    xs = np.arange(c0, c1, stride, dtype=np.float64)
    ys = np.arange(r0, r1, stride, dtype=np.float64)
    return (r0, r1, c0, c1), xs, ys


def _edge_radius(d, z, r0, h, stride, sign):
    """The radius of the steepest fall (sign +1; rise for -1; either for 0) of the radial profile of the
    samples z at distances d, searched in [0.6 r0, min(1.6 r0, h - 2)]; None when there is too little."""
    width = float(stride)
    idx = (d / width).astype(np.intp)
    n = np.bincount(idx)
    total = np.bincount(idx, weights=z)
    prof = total / np.maximum(n, 1)
    if prof.size < 6:
        return None
    prof = np.convolve(np.pad(prof, 1, mode="edge"), [0.25, 0.5, 0.25], mode="valid")
    grad = np.diff(prof)  # grad[i]: profile change between bin centres i and i + 1, at radius (i + 1) width
    radii = (np.arange(grad.size) + 1.0) * width
    sel = (radii >= 0.6 * r0) & (radii <= min(1.6 * r0, h - 2.0)) & (n[1:grad.size + 1] > 0)
    if np.count_nonzero(sel) < 2:
        return None
    score = -grad * sign if sign else np.abs(grad)
    score = np.where(sel, score, -np.inf)
    return float(radii[int(np.argmax(score))])


def _fit_stage(src, u, v, r, s, h, *, stride=1, ring=None, robust=False, max_evals=30, tol_px=1e-4, p0=None,
               sign=None, s_max=None):
    """Fit on the round window of radius h about (u, v); ``ring`` (lo, hi) keeps only pixels whose distance
    to (u, v) is within it; ``sign`` (+1, -1, 0: the disc's polarity, 0 unknown) starts the radius at the
    steepest edge of the radial profile. Returns (p, coef, prob, box, D) or None."""
    win = _window(src.shape, u, v, h, stride)
    if win is None:
        return None
    (r0, r1, c0, c1), xs, ys = win
    img = src.crop(r0, r1, c0, c1)[::stride, ::stride]
    X, Y = np.meshgrid(xs, ys)
    d2 = (X - u) ** 2 + (Y - v) ** 2
    keep = d2 <= h * h if ring is None else (d2 >= ring[0] ** 2) & (d2 <= min(h, ring[1]) ** 2)
    if np.count_nonzero(keep) < 20:
        return None
    x, y, z = X[keep], Y[keep], img[keep]
    if sign is not None and r >= 5:
        r_edge = _edge_radius(np.sqrt(d2[keep]), z, r, h, stride, sign)
        if r_edge is not None:
            r, s = r_edge, max(s, float(stride))
    prob = _Problem(x, y, z, u, v, float(h))
    lo = np.array([c0 - 0.5, r0 - 0.5, 0.5, _LOG_S_MIN])
    hi = np.array([c1 - 0.5, r1 - 0.5, max(2.0 * h, 2.0), np.log(s_max if s_max else max(10.0, r))])
    p = np.clip(np.array([u, v, max(r, 1.0), np.log(max(s, 0.5))]) if p0 is None else np.asarray(p0, float),
                lo + 1e-6, hi - 1e-6)
    profile = None
    if robust:  # Huber weights from the residual of the starting (coarse least-squares) parameters
        cost, coef, D, dD = prob.evaluate(p)
        if coef is None:
            return None
        res = coef[0] * D + coef[1:] @ prob.B - prob.z
        rms = 1.4826 * median(np.abs(res))
        huber_w = np.sqrt(np.minimum(1.0, 2.5 * max(rms, 0.5) / np.maximum(np.abs(res), 1e-12)))
        prob.set_weights(huber_w)
        profile = (D, dD)
    out = _levenberg_marquardt(prob, p, lo, hi, max_evals=max_evals, tol_px=tol_px, profile=profile)
    if out is None:
        return None
    p, coef, D, dD = out
    if robust and _TUKEY:
        res = coef[0] * D + coef[1:] @ prob.B - prob.z
        rms = max(1.4826 * median(np.abs(res)), 0.5)
        if np.count_nonzero(np.abs(res) > 4.0 * rms) <= max(3, 0.002 * res.size):
            return p, coef, prob, (r0, r1, c0, c1, lo, hi, h), D  # no outliers: the biweight would not move
        t = np.clip(res / (_TUKEY * rms), -1.0, 1.0)
        prob.set_weights(1.0 - t * t)  # sqrt of Tukey's biweight (1 - t^2)^2
        out2 = _levenberg_marquardt(prob, p, lo, hi, max_evals=max_evals, tol_px=tol_px, profile=(D, dD))
        # the biweight refines (a pole, a neighbour's edge weigh nothing) but must not jump to another
        # solution (a part of the disc): beyond that, keep the Huber fit
        if out2 is not None and (np.hypot(*(out2[0][:2] - p[:2])) <= max(0.25, 0.05 * p[2])
                                 and abs(out2[0][2] - p[2]) <= 0.1 * p[2]):
            p, coef, D = out2[:3]
        else:
            prob.set_weights(huber_w)
    return p, coef, prob, (r0, r1, c0, c1, lo, hi, h), D


def fit_disc(src: GreyWindows, u0: float, v0: float, r0: float, blur0: float = 1.0, sign: int = 0,
             hopeless: Callable[[DiscFit], bool] | None = None, max_blur: float | None = None
             ) -> DiscFit | None:
    """Fit a blurred disc from the seed (u0, v0, radius r0, blur0) px; None if the window is degenerate.
    ``sign``: the seed's polarity (+1 bright, -1 dark, 0 unknown). ``hopeless``: a test of the coarse
    stage's fit; when true, the fit stops there (``refined`` False: it could not become a plausible
    target, so its refinement would be wasted). ``max_blur``: the fine stage's blur bound is 3 x this.

    ``src`` gives the image's grey windows (:class:`GreyWindows`). The coarse stage uses a round window
    of radius 1.5 r0 + 3 blur0 + 4 (the seed radius is approximate), sub-sampled to ~1000 pixels, the
    radius started at the radial profile's steepest edge; the fine stage a round window of radius
    1.2 r + 3 s + 4 about the coarse centre, at full resolution - but for a disc whose window would hold
    more than 8000 pixels, only its edge annulus (+- 3 s + 4 px at least), sub-sampled to 8000 pixels.
    """
    h1 = int(np.ceil(1.5 * r0 + 3 * blur0 + 4))
    stride = max(1, int(round(np.sqrt(np.pi * h1 * h1 / _COARSE_PIXELS))))
    # the radius starts at the radial profile's steepest edge; else a soft edge (0.15 r0) that overlaps
    # the data's though r0 be 25 % off
    coarse = _fit_stage(src, u0, v0, r0, max(blur0, 0.15 * r0), h1, stride=stride, max_evals=20,
                        tol_px=1e-2 * stride, sign=sign, s_max=max(12.0, 0.3 * r0))
    if coarse is None:
        return None
    p1 = coarse[0]
    u1, v1, r1, s1 = float(p1[0]), float(p1[1]), float(p1[2]), float(np.exp(p1[3]))
    if not (np.isfinite(u1) and np.isfinite(v1)):
        return None
    if hopeless is not None:
        first = _result(*coarse, refined=False)
        if hopeless(first):
            return first
    r1 = min(r1, 2.0 * h1)
    s1 = min(s1, 0.5 * h1 + 1.0)
    h = int(np.ceil(1.2 * r1 + 3 * s1 + 4))
    ring, stride, area = None, 1, np.pi * h * h
    if area > _FINE_PIXELS:  # a large disc: its edge, +- at least 3 s + 4 px
        w = max(3 * s1 + 4, min(3 * s1 + 4 + 0.15 * r1, _FINE_PIXELS / (4 * np.pi * r1)))
        ring = (max(0.0, r1 - w), r1 + w)
        area = np.pi * (min(h, ring[1]) ** 2 - ring[0] ** 2)
        stride = max(1, int(np.ceil(np.sqrt(area / _FINE_PIXELS))))  # beyond r ~ 100 px
    fine = _fit_stage(src, u1, v1, r1, s1, h, stride=stride, ring=ring, robust=True, p0=p1, tol_px=2e-4,
                      max_evals=20, s_max=None if max_blur is None else max(10.0, 3.0 * max_blur))
    if fine is None:
        return None
    return _result(*fine)


def _result(p, coef, prob, box, D, refined=True):
    rr0, rr1, cc0, cc1, lo, hi, h = box
    res = coef[0] * D + coef[1:] @ prob.B - prob.z
    rms = 1.4826 * median(np.abs(res))
    n = prob.z.size
    q = np.partition(prob.z, [int(0.005 * (n - 1)), int(np.ceil(0.995 * (n - 1)))])
    span = float(q[int(np.ceil(0.995 * (n - 1)))] - q[int(0.005 * (n - 1))])
    peak = abs(coef[0]) * -np.expm1(-0.5 * (p[2] / np.exp(p[3])) ** 2)  # the blurred disc's centre height
    inside = bool((cc0 + 1 <= p[0] <= cc1 - 2) and (rr0 + 1 <= p[1] <= rr1 - 2) and p[2] < h
                  and p[3] < hi[3] - 0.05 and peak <= 1.3 * span + 1.0)
    band = np.abs(np.hypot(prob.x - p[0], prob.y - p[1]) - p[2]) < 2.0 * np.exp(p[3]) + 1.5
    edge_rms = np.nan
    if np.count_nonzero(band) >= 10:  # the edge's residual, its largest 8 % trimmed (a pole crossing it)
        e2 = np.sort(res[band] ** 2)[: int(np.ceil(0.92 * np.count_nonzero(band)))]
        edge_rms = float(np.sqrt(e2.mean()) / _TRIMMED_RMS)
    return DiscFit(float(p[0]), float(p[1]), float(p[2]), float(np.exp(p[3])), float(coef[0]), rms,
                   int(prob.z.size), inside, refined, edge_rms)
