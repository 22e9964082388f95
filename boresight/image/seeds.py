"""Seeds of target candidates: the one pass over a full frame (grey, noise, a scale-space blob filter).

Pixel coordinates are OpenCV's: origin at the centre of the top-left pixel, u right, v down.

``detect_seeds`` gives the grey image's noise ``sigma_n`` (counts: the robust spread of horizontal pixel
differences on ~120 rows, clipped pixels left out, the median interpolated within integer counts) and its
blob seeds: extrema of the scale-normalised Laplacian of Gaussian ``-sigma^2 LoG`` on a pyramid, at radii
``r = sqrt(2) sigma`` = 1.5 px x sqrt(2)^k, two per pyramid level (``sigma`` = 1.06 and 1.5 level pixels,
the pyramid's own blur accounted for; the largest scales on the last level of >= 24 px), from one step
below the smallest searched radius (but from 2.1 px at least: a blurred 1.5 px disc peaks there too) to one
step above the largest. For a disc of contrast ``A`` the response peaks at ``0.736 A`` at
``sigma = r / sqrt(2)`` and stays above 94 % of that between two scales.

A seed is a 3 x 3 maximum (bright) or minimum (dark) of the response, not below the neighbouring scales at
its place, above ``min_snr`` sigma_n of contrast, blob-like (the Hessian of the smoothed image has both
curvatures of one sign, in a ratio below 10: not an edge, a ridge or a saddle), with a sub-pixel position
(parabola at its level), radius (parabola in log-scale), ``strength`` (contrast estimate, counts) and
``softness`` (the response at half its scale over its peak: ~0.1-0.45 for a disc whose edge blur is small
against its radius, 0.64 for a Gaussian blob). A weaker seed is suppressed when it is the same blob as a
stronger one (centre within half the larger radius), a response on the rim of a larger stronger disc
(either side of its edge), or the opposite-sign ring of a much stronger blob's filter response.

OpenCV runs single-threaded during this pass (its thread pool costs more CPU than it saves here); the pyramid
is built in the image's own type and a level converted to float only when one of its scales is searched; the
full-frame arrays are per-thread scratch buffers reused from image to image (a fresh 5 MB array costs its
page faults, ~1-2 ms, every time).
"""

from __future__ import annotations

import threading
from contextlib import contextmanager

import cv2
import numpy as np

__all__ = ["R_MIN_PX", "detect_seeds", "noise_sigma", "median"]

_LOG_PEAK = 2.0 / np.e   # -sigma^2 LoG at the centre of a unit-contrast disc, sigma = r / sqrt(2)
R_MIN_PX = 1.5           # smallest scale of the pyramid (px)
_STEP = np.sqrt(2.0)     # ratio of successive scales
_MIN_SIDE = 24           # smallest pyramid level side (px)
_EDGE_RATIO = 11.0**2 / 10.0  # (ratio + 1)^2 / ratio of the Hessian's curvatures, ratio 10
_MAX_PER_SCALE = 96      # strongest seeds kept per scale


_cv2_lock = threading.Lock()
_cv2_state = {"depth": 0, "saved": 1}


@contextmanager
def _opencv_single_threaded():
    """OpenCV's full-frame filters single-threaded for the duration (re-entrant, restored after)."""
    with _cv2_lock:
        if _cv2_state["depth"] == 0:
            _cv2_state["saved"] = cv2.getNumThreads()
            if _cv2_state["saved"] > 1:
                cv2.setNumThreads(1)
        _cv2_state["depth"] += 1
    try:
        yield
    finally:
        with _cv2_lock:
            _cv2_state["depth"] -= 1
            if _cv2_state["depth"] == 0 and _cv2_state["saved"] > 1:
                cv2.setNumThreads(_cv2_state["saved"])


_pool = threading.local()


def _buffer(name, shape, dtype=np.float32) -> np.ndarray:
    """A per-thread scratch array reused across images of one size: a fresh full-frame array costs its
    page faults (~1-2 ms per 5 MB) every time."""
    bufs = _pool.__dict__.setdefault("bufs", {})
    key = (name, tuple(shape), np.dtype(dtype).str)
    buf = bufs.get(key)
    if buf is None:
        if len(bufs) > 64:
            bufs.clear()
        buf = bufs[key] = np.empty(shape, dtype)
    return buf


def _detection_grey(img) -> np.ndarray:
    """The detector's grey image in the image's own type (colour: OpenCV's luminance, rounded for integer
    types; the fit uses the exact float luminance of its windows)."""
    if img.ndim == 3:
        if img.shape[2] == 1:
            img = img[:, :, 0]
        elif img.dtype == np.uint8 or img.dtype == np.uint16:
            img = cv2.cvtColor(np.ascontiguousarray(img[:, :, :3]), cv2.COLOR_BGR2GRAY)
        else:
            img = cv2.cvtColor(img[:, :, :3].astype(np.float32), cv2.COLOR_BGR2GRAY)
    if img.dtype not in (np.uint8, np.uint16, np.float32):
        img = img.astype(np.float32)
    return np.ascontiguousarray(img)


def _float(level, name) -> np.ndarray:
    """float32 copy of a pyramid level (a scratch buffer), or the level itself when already float32."""
    if level.dtype == np.float32:
        return level
    out = _buffer(name, level.shape)
    np.copyto(out, level, casting="unsafe")
    return out


def median(values) -> float:
    """``np.median`` of a 1-D array (the same value, NaN if any is NaN) from one partition and a max: numpy's
    partition at the two middle ranks of an even count is ~10 x slower on an image's 150 000 differences."""
    a = np.asarray(values).ravel()
    n = a.size
    if n == 0:
        return float("nan")
    k = n // 2
    p = np.partition(a, k)
    if np.isnan(p[k:]).any():   # NaN sorts last: any NaN is at rank k or above
        return float("nan")
    if n % 2:
        return float(p[k])
    lo, hi = p[:k].max(), p[k]
    if not np.issubdtype(a.dtype, np.inexact):    # np.mean's promotion: integers average in float64
        lo, hi = float(lo), float(hi)
    return float((lo + hi) / 2)


def _grouped_median(counts, quantum):
    """Median of non-negative values given as counts per multiple of ``quantum``, interpolated within
    its cell (cell k spans (k -+ 0.5) quantum; cell 0 spans 0..0.5 quantum)."""
    cum = np.cumsum(counts)
    half = 0.5 * float(cum[-1])
    m = int(np.searchsorted(cum, half))
    below = float(cum[m - 1]) if m > 0 else 0.0
    frac = (half - below) / max(float(counts[m]), 1.0)
    return quantum * (frac * 0.5 if m == 0 else m - 0.5 + frac)


def _unclipped(rows):
    """Mask of horizontal pixel pairs not both at the rows' minimum or both at their maximum (a region
    clipped black or saturated white has no noise, and would take the estimate to zero), or a slice of
    all of them when under 1 % of the pixels are at either."""
    lo, hi = rows.min(), rows.max()
    n_lo, n_hi = np.count_nonzero(rows == lo), np.count_nonzero(rows == hi)
    if max(n_lo, n_hi) < 0.01 * rows.size:
        return slice(None)
    a, b = rows[:, :-1], rows[:, 1:]
    return ~(((a == lo) & (b == lo)) | ((a == hi) & (b == hi)))


def noise_sigma(image) -> float:
    """Robust white-noise sigma (counts) of an image's grey: 1.4826 x the median absolute deviation of
    horizontal pixel differences / sqrt(2), on ~120 rows spread over the image (every row of a small one),
    leaving out pairs clipped at the image's minimum or maximum; at least 0.5. Integer counts' median is
    interpolated within its count (else it would move in steps of ~1 count)."""
    img = np.asarray(image)
    rows = img[:: max(1, img.shape[0] // 120)]
    if rows.ndim == 3 and rows.shape[2] == 1:
        rows = rows[:, :, 0]
    if rows.shape[1] < 2:
        return 0.5
    if rows.ndim == 2 and np.issubdtype(rows.dtype, np.integer):
        r32 = rows.astype(np.int32)
        d = np.diff(r32, axis=1)
        d = d[_unclipped(r32)].ravel()
        if d.size == 0:
            return 0.5
        lo = int(d.min())
        counts = np.bincount(d - lo)
        cum = np.cumsum(counts)
        c = int(np.searchsorted(cum, 0.5 * cum[-1]))  # index of the (integer) median difference
        n = max(c, counts.size - 1 - c) + 1
        padded = np.zeros(2 * n + 1, counts.dtype)
        padded[n - c:n - c + counts.size] = counts  # the median difference at index n
        folded = padded[n:].copy()
        folded[1:] += padded[n - 1::-1][: n]  # |d - median| histogram
        mad = _grouped_median(folded, 1.0)
    else:
        if rows.ndim == 3:
            g = rows[:, :, :3].astype(np.float32) @ np.array([0.114, 0.587, 0.299], np.float32)
        else:
            g = rows.astype(np.float32)
        d = np.diff(g, axis=1)[_unclipped(g)].ravel()
        if d.size == 0:
            return 0.5
        d = d[:: max(1, d.size // 100_000)]  # 100k differences are plenty
        centre = median(d)
        mad = _grouped_median(np.bincount(np.rint(np.abs(d - centre) * 8.0).astype(np.intp)), 0.125)
    return max(1.4826 * mad / np.sqrt(2.0), 0.5)  # at least the quantisation noise of integer counts


_NEIGHBOURS = np.array([(dy, dx) for dy in (-1, 0, 1) for dx in (-1, 0, 1)])  # the 3 x 3 block, centre at 4


def _blocks(a, x, y) -> np.ndarray:
    """(n, 9): the 3 x 3 neighbourhoods of the interior pixels (x, y) of the 2-D array ``a``, in raster order
    (the pixel itself at column 4)."""
    w = a.shape[1]
    return a.ravel()[(y * w + x)[:, None] + (_NEIGHBOURS[:, 0] * w + _NEIGHBOURS[:, 1])]


def _peaks(resp, thr, signs):
    """(x, y, sign, block) of the interior 3 x 3 maxima of sign * resp above thr, for the signs asked;
    ``block``: resp's 3 x 3 neighbourhood of each, (n, 9) in raster order (the peak at column 4)."""
    mask = _buffer("mask", resp.shape, np.uint8)
    found = []
    for sign in signs:
        cv2.compare(resp, sign * float(thr), cv2.CMP_GT if sign > 0 else cv2.CMP_LT, dst=mask)
        pts = cv2.findNonZero(mask)
        if pts is not None:
            pts = pts.reshape(-1, 2).astype(np.intp)
            found.append(np.column_stack([pts, np.full(len(pts), sign, np.intp)]))
    if not found:
        return np.empty(0, np.intp), np.empty(0, np.intp), np.empty(0), np.empty((0, 9), resp.dtype)
    x, y, sg = np.concatenate(found).T
    h, w = resp.shape
    keep = (x > 0) & (y > 0) & (x < w - 1) & (y < h - 1)
    x, y, sg = x[keep], y[keep], sg[keep].astype(np.float32)
    block = _blocks(resp, x, y)
    # a maximum of sign * resp: not below any neighbour (the centre is its own block's, so >= its max)
    ok = sg * block[:, 4] >= (sg[:, None] * block).max(axis=1)
    return x[ok], y[ok], sg[ok].astype(np.float64), block[ok]


def _scale_space(g, r_lo, r_hi):
    """{k: (level, response, smoothed level)}: -sigma^2 LoG at radii 1.5 sqrt(2)^k from one step below r_lo
    (at least 2.1 px) to one above r_hi (as far as the pyramid goes)."""
    # from one step below r_lo, but never below 2.1 px (k = 1): a 1.5 px disc, blurred by the optics,
    # peaks there too (>= 82 % of its response at 1.5 px), and the 1.5 px scale would cost a full-frame filter
    k_lo = max(1, int(np.floor(np.log(r_lo / R_MIN_PX) / np.log(_STEP) + 1e-9)) - 1)
    k_hi = int(np.ceil(np.log(r_hi / R_MIN_PX) / np.log(_STEP) - 1e-9)) + 1
    levels, out, blurred = [g], {}, {}
    for k in range(k_lo, k_hi + 1):
        lvl = k // 2
        while len(levels) <= lvl and min(levels[-1].shape) >= 2 * _MIN_SIDE:
            prev = levels[-1]
            shape = ((prev.shape[0] + 1) // 2, (prev.shape[1] + 1) // 2)  # in the image's type (fast)
            levels.append(cv2.pyrDown(prev, dst=_buffer(f"pyr{len(levels)}", shape, prev.dtype)))
        lvl = min(lvl, len(levels) - 1)  # the largest scales on the last level (sigma up to 5 px)
        sigma = R_MIN_PX * _STEP**k / np.sqrt(2.0) / 2**lvl  # 1.06 or 1.5 level pixels (or more, at the top)
        if sigma > 5.0:
            break
        b = _buffer(f"blur{k}", levels[lvl].shape)
        if (k - 1) in blurred and out[k - 1][0] == lvl:  # from the level's previous scale
            s_e = np.sqrt(sigma**2 - (sigma / _STEP) ** 2)
            cv2.GaussianBlur(blurred[k - 1], (2 * int(np.ceil(2.5 * s_e)) + 1,) * 2, s_e, dst=b)
        else:
            own = np.sqrt(max(0.0, (4.0**lvl - 1) / 3.0)) / 2**lvl  # the pyramid's blur, level pixels
            s_e = np.sqrt(sigma**2 - own**2)
            cv2.GaussianBlur(_float(levels[lvl], f"level{lvl}"), (2 * int(np.ceil(2.5 * s_e)) + 1,) * 2, s_e,
                             dst=b)
        blurred[k] = b
        resp = cv2.Laplacian(b, cv2.CV_32F, dst=_buffer(f"resp{k}", b.shape), ksize=1, scale=-(sigma**2))
        out[k] = (lvl, resp, b)
    return out


def _blob_like(b, x, y):
    """True where the Hessian of the blurred image b is blob-like: both curvatures of one sign and their
    ratio below 10 (an edge, a ridge or a saddle is not; as SIFT's edge test)."""
    n = _blocks(b, x, y)
    dxx = n[:, 5] - 2 * n[:, 4] + n[:, 3]
    dyy = n[:, 7] - 2 * n[:, 4] + n[:, 1]
    dxy = 0.25 * (n[:, 8] - n[:, 6] - n[:, 2] + n[:, 0])
    tr, det = dxx + dyy, dxx * dyy - dxy * dxy
    return (det > 0) & (tr * tr < _EDGE_RATIO * det)


def _sample(space, k, u, v):
    """Responses of scale k at level-0 positions (u, v) (nearest pixels of its level); None if absent."""
    if k not in space:
        return None
    lvl, resp, _ = space[k]
    h, w = resp.shape
    x = np.minimum(np.maximum(np.rint(u / 2**lvl).astype(np.intp), 0), w - 1)
    y = np.minimum(np.maximum(np.rint(v / 2**lvl).astype(np.intp), 0), h - 1)
    return resp.ravel()[y * w + x].astype(np.float64)


def _parabola(a, c, b):
    """Offset (-0.5..0.5) of the vertex of the parabola through (-1, a), (0, c), (1, b); 0 if not a max."""
    den = a - 2 * c + b
    off = np.zeros(den.shape)
    m = den < 0
    off[m] = 0.5 * (a[m] - b[m]) / den[m]
    return np.minimum(np.maximum(off, -0.5), 0.5)


def _softness(space, k, dk, u, v, sign, peak, r1):
    """The response at half the blob's (interpolated) scale over its peak: ~0.1-0.35 for a disc whose
    edge blur is small against its radius, 0.64 for a Gaussian blob; NaN where not computed. ``r1``: the
    responses of scale k - 1 at (u, v) (None if absent)."""
    kh = k + dk - 2.0
    ka = np.floor(kh).astype(int)
    w = kh - ka
    r3, r2 = _sample(space, k - 3, u, v), _sample(space, k - 2, u, v)
    out = np.full(peak.size, np.nan)
    for base, a, b in ((k - 3, r3, r2), (k - 2, r2, r1)):
        sel = ka == base
        if a is not None and b is not None and np.any(sel):
            out[sel] = np.broadcast_to(sign, peak.shape)[sel] * ((1 - w[sel]) * a[sel] + w[sel] * b[sel]) / peak[sel]
    return out


def _extrema(g, r_lo, r_hi, signs, thr):
    """Seeds (u, v, r, strength counts, sign, softness): scale-space extrema, sub-pixel in position and
    scale. ``softness`` = the response at half the scale / the peak (about 0.2 for a sharp disc, 0.64 for
    a Gaussian blob; NaN when that scale was not computed)."""
    space = _scale_space(g, r_lo, r_hi)
    out = []
    for k, (lvl, resp, smooth) in space.items():
        x, y, sg, block = _peaks(resp, thr * _LOG_PEAK, signs)
        if x.size:
            ok = _blob_like(smooth, x, y)
            x, y, sg, block = x[ok], y[ok], sg[ok], block[ok]
        if not x.size:
            continue
        f = 2.0**lvl
        c = sg * block[:, 4]
        du = _parabola(sg * block[:, 3], c, sg * block[:, 5])
        dv = _parabola(sg * block[:, 1], c, sg * block[:, 7])
        u, v = (x + du) * f, (y + dv) * f  # pyrDown's pixel i is centred on level-0 pixel 2^lvl i
        r1, hi = _sample(space, k - 1, u, v), _sample(space, k + 1, u, v)
        keep = np.ones(c.size, bool)
        lo = None
        if r1 is not None:
            lo = sg * r1
            keep &= lo <= c
        if hi is not None:
            hi = sg * hi
            keep &= hi <= c  # else not the blob's scale
        dk, peak = np.zeros(c.size), c
        if lo is not None and hi is not None:
            dk = _parabola(lo, c, hi)
            peak = c - 0.25 * (lo - hi) * dk
        r = R_MIN_PX * _STEP ** (k + dk)
        keep &= (r >= r_lo / 1.3) & (r <= 1.3 * r_hi)
        idx = np.flatnonzero(keep)
        if not idx.size:
            continue
        idx = idx[np.argsort(-peak[idx], kind="stable")[:_MAX_PER_SCALE]]
        soft = _softness(space, k, dk[idx], u[idx], v[idx], sg[idx], peak[idx], None if r1 is None else r1[idx])
        out += zip(u[idx].tolist(), v[idx].tolist(), r[idx].tolist(), (peak[idx] / _LOG_PEAK).tolist(),
                   sg[idx].astype(int).tolist(), soft.tolist())
    return out


def _suppress(seeds):
    """Drop a seed that is the same blob as a stronger one, on the rim of a larger stronger disc (either
    sign: the filter's response just inside and just outside an edge), or the opposite-sign ring of a
    much stronger blob's filter response."""
    seeds = sorted(seeds, key=lambda c: -c[3])
    kept = np.empty((len(seeds), 4))  # u, v, r, strength x sign of the kept seeds
    n = 0
    out = []
    for c in seeds:
        if n:
            k = kept[:n]
            d = np.hypot(c[0] - k[:, 0], c[1] - k[:, 1])
            same_sign = np.sign(k[:, 3]) == c[4]
            strength = np.abs(k[:, 3])
            if np.any((same_sign & (d < np.maximum(0.5 * np.maximum(k[:, 2], c[2]), 1.5)))
                      | ((c[2] < 0.6 * k[:, 2]) & (np.abs(d - k[:, 2]) < c[2] + 2.0 + 0.1 * k[:, 2])
                         & (c[3] < 0.6 * strength))  # on the rim of a larger disc (either side of its edge)
                      | (~same_sign & (d < 1.5 * (c[2] + k[:, 2])) & (3 * c[3] <= strength))):
                continue
        kept[n] = (c[0], c[1], c[2], c[3] * c[4])
        n += 1
        out.append(c)
    return out


def detect_seeds(image, r_lo, r_hi, signs=(1, -1), min_snr=3.0):
    """(sigma_n, seeds) of an image: seeds (u, v, r, strength counts, sign, softness) with radii about
    r_lo..r_hi px, of the polarities ``signs`` (+1 bright, -1 dark), strongest first; ``seeds`` is None
    when the image has no contrast (its range below 6 sigma_n)."""
    img = np.asarray(image)
    with _opencv_single_threaded():
        g = _detection_grey(img)
        sigma_n = noise_sigma(img)
        lo_val, hi_val = cv2.minMaxLoc(g)[:2]
        if hi_val - lo_val < 6 * sigma_n:
            return sigma_n, None
        return sigma_n, _suppress(_extrema(g, r_lo, r_hi, signs, min_snr * sigma_n))
