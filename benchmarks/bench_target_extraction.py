"""Target extraction benchmark: the new disc fit against the old one (CPU time and accuracy, measured in
one run on the same images and seeds), the centre bias, the BLAS threads, the scene options, accuracy sweeps
and robustness on rendered images with a known centre.

Prints tables and writes benchmarks/out/target_extraction.png and benchmarks/out/target_extraction.json.

    .venv/bin/python benchmarks/bench_target_extraction.py [--n 30] [--n-robust 1000] [--quick]

The old extraction (before issue 10: scipy ``least_squares`` with numerical Jacobians, a LoG pyramid of
ratio 1.2, at most 8 fits per image) is copied below, verbatim but renamed ``old_*``, to be measured against;
the library has only the new one.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import cv2
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy.optimize import least_squares  # noqa: E402
from scipy.special import erfc  # noqa: E402

from boresight.image.candidates import find_candidates  # noqa: E402
from boresight.image.disc_fit import GreyWindows, fit_disc  # noqa: E402
from boresight.image.render import occlusion_centroid_shift, render_target_image  # noqa: E402
from boresight.image.target import Detection, detect_target, thumbnail  # noqa: E402

OUT = Path(__file__).parent / "out"

# ----------------------------------------------------------------------------------------------
# the old extraction (boresight/image/target.py before issue 10), for comparison only

_LOG_PEAK = 2.0 / np.e
_MIN_SNR = 6.0
_AMBIGUITY_RATIO = 0.5
_GATE_SIGMA = 5.0
_RIVAL_SIGMA = 4.0
_SURE_SNR = 10.0
_MAX_REFINED = 8


def old_grey(image) -> np.ndarray:
    img = np.asarray(image)
    if img.ndim == 3:
        if img.shape[2] == 1:
            img = img[:, :, 0]
        else:
            img = cv2.cvtColor(img[:, :, :3].astype(np.float32), cv2.COLOR_BGR2GRAY)
    return img.astype(np.float32)


def old_noise_sigma(g) -> float:
    d = np.diff(g[::4] if g.shape[0] > 400 else g, axis=1)  # every 4th row of a large image is plenty
    s = 1.4826 * float(np.median(np.abs(d - np.median(d)))) / np.sqrt(2)
    return max(s, 0.5)  # at least the quantisation noise of integer counts, with margin


def old_log_candidates(g, radii_px, sign, min_strength):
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


def old_suppress(cands):
    """Non-maximum suppression across scales: a weaker candidate overlapping a stronger one goes
    (this also removes the LoG's side responses around a strong blob)."""
    kept = []
    for c in sorted(cands, key=lambda c: -c[3]):
        if all(np.hypot(c[0] - k[0], c[1] - k[1]) > max(k[2] + c[2], 2.0) for k in kept):
            kept.append(c)
    return kept


def old_fit_disc(g, u0, v0, r0, blur0=1.0):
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


def old_not_found(reason, n=0, ambiguous=False, u=np.nan, v=np.nan, r=np.nan, conf=0.0):
    return Detection(float(u), float(v), float(conf), False, reason, ambiguous, n, float(r))


def old_detect_target(image, *, predicted_uv=None, predicted_sigma_px=None, expected_radius_px=None,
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
        return old_not_found("empty image")
    g = old_grey(img)
    sigma_n = old_noise_sigma(g)
    if float(g.max() - g.min()) < 6 * sigma_n:
        return old_not_found("no blob found (image has no contrast)")
    if expected_radius_px:
        r_lo, r_hi = 0.6 * expected_radius_px, 1.7 * expected_radius_px
    else:
        r_lo, r_hi = 2.0, max(3.0, min(g.shape) / 8)
    r_lo = max(r_lo, 1.5)
    radii = np.geomspace(r_lo, r_hi, max(2, int(np.ceil(np.log(r_hi / r_lo) / np.log(1.2))) + 1))
    signs = {"bright": [1], "dark": [-1], "auto": [1, -1]}[polarity]

    cands = []
    for sign in signs:
        cands += [c + (sign,) for c in old_log_candidates(g, radii, sign, 0.5 * _MIN_SNR * sigma_n)]
    cands = old_suppress([c for c in cands if c[3] >= 0.5 * _MIN_SNR * sigma_n])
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
        fit = old_fit_disc(g, u0, v0, r0)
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
        return old_not_found("no blob found" + (" near the predicted pixel" if pred is not None else ""),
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




# ----------------------------------------------------------------------------------------------
# measurements

def _cpu(f, *a, **k):
    t = time.process_time()
    out = f(*a, **k)
    return out, time.process_time() - t


FIT_CONDITIONS = [  # (label, width, height, radius, render options)
    ("visible 1280x960 mono8 r=10", 1280, 960, 10, dict(background="gradient")),
    ("visible 1280x960 mono8 r=15", 1280, 960, 15, dict(background="gradient")),
    ("visible 1280x960 mono8 r=20", 1280, 960, 20, dict(background="gradient")),
    ("visible 1280x960 mono8 r=38 (3 m)", 1280, 960, 38, dict(background="gradient")),
    ("visible 1280x960 rgb8 r=15", 1280, 960, 15, dict(kind="rgb8", background="gradient")),
    ("IR 320x240 ir16 r=5", 320, 240, 5, dict(kind="ir16", background="gradient")),
    ("IR 320x240 ir16 r=6", 320, 240, 6, dict(kind="ir16", background="gradient")),
    ("IR 320x240 ir16 r=8", 320, 240, 8, dict(kind="ir16", background="gradient")),
    ("clutter 640x480 mono8 r=10", 640, 480, 10, dict(background="clutter")),
    ("clutter 320x240 ir16 r=6", 320, 240, 6, dict(kind="ir16", background="clutter")),
    ("hard 1280x960 mono8 r=10", 1280, 960, 10, dict(background="clutter", contrast=0.2, blur_sigma_px=2.0,
                                                    noise_sigma=0.03)),
]


def fit_comparison(n, rng):
    """Old and new fit from the same seed (truth + N(0, 0.5) px, radius x U(0.85, 1.15)) on the same images:
    CPU ms per fit and centre error, old and new interleaved (a shared machine's load hits both alike)."""
    rows = []
    for label, w, h, r, kw in FIT_CONDITIONS:
        t_old = t_new = 0.0
        e_old, e_new = [], []
        for _ in range(n):
            c = rng.uniform([r + 20, r + 20], [w - r - 20, h - r - 20])
            img = render_target_image(w, h, c, r, rng=rng, **kw)
            seed = c + rng.normal(0, 0.5, 2)
            r0 = r * rng.uniform(0.85, 1.15)
            sign = 1
            t = time.process_time()
            fo = old_fit_disc(old_grey(img), seed[0], seed[1], r0)  # the old fit took the full-frame grey
            t_old += time.process_time() - t
            t = time.process_time()
            fn = fit_disc(GreyWindows(img), seed[0], seed[1], r0, 1.0, sign, max_blur=5.0)
            t_new += time.process_time() - t
            e_old.append([fo["u"] - c[0], fo["v"] - c[1]] if fo else [np.nan, np.nan])
            e_new.append([fn.u - c[0], fn.v - c[1]] if fn else [np.nan, np.nan])
        e_old, e_new = np.array(e_old), np.array(e_new)
        rms = lambda e: float(np.sqrt(np.nanmean((e ** 2).sum(axis=1))))
        rows.append(dict(condition=label, old_ms=1e3 * t_old / n, new_ms=1e3 * t_new / n, ratio=t_old / t_new,
                         old_rms_px=rms(e_old), new_rms_px=rms(e_new)))
    return rows


def detect_comparison(n, rng):
    """Old and new detect_target on the same images: CPU ms per image and centre rms, with the expected
    radius (as the pipeline after its first image; n images) and without (its first image; n / 3)."""
    rows = []
    for label, w, h, r, kw in FIT_CONDITIONS:
        if r == 38:
            continue
        for expected in (r, None):
            res = {"old": [0.0, [], 0], "new": [0.0, [], 0]}
            m = n if expected else max(3, n // 3)  # the old search without hints takes seconds in clutter
            for _ in range(m):
                c = rng.uniform([r + 20, r + 20], [w - r - 20, h - r - 20])
                img = render_target_image(w, h, c, r, rng=rng, **kw)
                for name, f in (("old", old_detect_target), ("new", detect_target)):
                    d, dt = _cpu(f, img, expected_radius_px=expected)
                    res[name][0] += dt
                    if d.ok:
                        res[name][1].append(np.hypot(d.u_px - c[0], d.v_px - c[1]))
                    else:
                        res[name][2] += 1
            row = dict(condition=label, expected_radius=expected is not None, images=m)
            for name, (t, e, fails) in res.items():
                row[f"{name}_ms"] = 1e3 * t / m
                row[f"{name}_rms_px"] = float(np.sqrt(np.mean(np.square(e)))) if e else float("nan")
                row[f"{name}_not_ok"] = fails
            row["ratio"] = row["old_ms"] / row["new_ms"]
            rows.append(row)
    return rows


def bias(n, rng):
    """Mean centre error per axis (new extraction) over n noisy renders at random sub-pixel centres."""
    out = {}
    for label, w, h, r, kw in (("mono8 r=8", 320, 240, 8, {}), ("ir16 r=6", 320, 240, 6, dict(kind="ir16")),
                               ("rgb8 r=12 clutter", 320, 240, 12, dict(kind="rgb8", background="clutter"))):
        e = []
        for _ in range(n):
            c = rng.uniform([60, 60], [w - 60, h - 60])
            d = detect_target(render_target_image(w, h, c, r, rng=rng, **kw), expected_radius_px=r)
            if d.ok:
                e.append([d.u_px - c[0], d.v_px - c[1]])
        e = np.array(e)
        out[label] = dict(mean_u_px=float(e[:, 0].mean()), mean_v_px=float(e[:, 1].mean()),
                          sem_px=float(e.std() / np.sqrt(len(e))), n=len(e))
    return out


_BLAS_PROBE = """
import time, numpy as np
from boresight.image.render import render_target_image
from boresight.image.disc_fit import GreyWindows, fit_disc
rng = np.random.default_rng(0)
imgs = [(render_target_image(640, 480, (320.3, 240.6), r, rng=rng), r) for r in (6, 15, 38, 38, 60)]
t = time.process_time()
for _ in range(20):
    for img, r in imgs:
        fit_disc(GreyWindows(img), 320.0, 241.0, 1.1 * r, 1.0, 1)
print(time.process_time() - t)
"""


def blas_check():
    """CPU s of the same fits with OpenBLAS free to use its threads and limited to one: equal if the fit
    never calls a multithreaded BLAS routine (spinning threads would add CPU time)."""
    out = {}
    for _ in range(3):  # alternated, the least of three each: a shared machine's load comes and goes
        for label, env in (("default", {}), ("OPENBLAS_NUM_THREADS=1", {"OPENBLAS_NUM_THREADS": "1"})):
            p = subprocess.run([sys.executable, "-c", _BLAS_PROBE], capture_output=True, text=True, check=True,
                               env={**os.environ, **env})
            out[label] = min(out.get(label, np.inf), float(p.stdout.strip()))
    return out


def scene_options(n, rng):
    """Centre error (new extraction) with the renderer's scene options; occlusion against the visible
    part's centroid shift (the truth is the full disc's centre)."""
    conds = [("plain r=14", {}), ("pole 4 px, 0.3", dict(pole=(4, 0.3))), ("pole 8 px, 0.5", dict(pole=(8, 0.5))),
             ("vignetting 0.5 + clutter", dict(vignetting=0.5, background="clutter")),
             ("2 look-alikes (0.9-1.1)", "look")]
    conds += [(f"occlusion {f:.2f} (centroid shift {occlusion_centroid_shift(14, f):.2f} px)", dict(occlusion=(f, 0)))
              for f in (0.05, 0.1, 0.2)]
    rows = []
    for label, kw in conds:
        e, fails = [], 0
        for _ in range(n):
            c = rng.uniform([60, 60], [580, 360])
            if kw == "look":
                opts = dict(lookalikes=[(c[0] + 150 * s, c[1] + 40, rng.uniform(0.9, 1.1), rng.uniform(0.9, 1.1))
                                        for s in (-1, 1)])
            else:
                opts = kw
            img = render_target_image(640, 480, c, 14, rng=rng, **opts)
            if kw == "look":  # three alike: the target must be among the top 3 candidates
                cs = find_candidates(img, expected_radius_px=14)
                hit = [q for q in cs.plausible[:3] if np.hypot(q.u_px - c[0], q.v_px - c[1]) < 0.5]
                if hit:
                    e.append([hit[0].u_px - c[0], hit[0].v_px - c[1]])
                else:
                    fails += 1
                continue
            d = detect_target(img, expected_radius_px=14)
            if d.ok:
                e.append([d.u_px - c[0], d.v_px - c[1]])
            else:
                fails += 1
        e = np.array(e).reshape(-1, 2)
        nan = float("nan")
        rows.append(dict(condition=label, mean_u_px=float(e[:, 0].mean()) if len(e) else nan,
                         mean_v_px=float(e[:, 1].mean()) if len(e) else nan,
                         rms_px=float(np.sqrt((e ** 2).sum(axis=1).mean())) if len(e) else nan, not_found=fails))
    return rows


def accuracy(n, rng, width=640, height=480, radius=10.0, kind="mono8", contrast=0.5, blur=1.0, noise=0.01,
             background="gradient"):
    """rms and max centre error (px), not-ok count and median CPU time per image over n random centres."""
    err, failed, times = [], 0, []
    for _ in range(n):
        c = rng.uniform([radius + 20, radius + 20], [width - radius - 20, height - radius - 20])
        img = render_target_image(width, height, c, radius, kind=kind, contrast=contrast, blur_sigma_px=blur,
                                  noise_sigma=noise, background=background, rng=rng)
        det, dt = _cpu(detect_target, img, expected_radius_px=radius)
        times.append(dt)
        if not det.ok:
            failed += 1
            continue
        err.append(np.hypot(det.u_px - c[0], det.v_px - c[1]))
    err = np.array(err) if err else np.array([np.nan])
    return dict(rms=float(np.sqrt(np.mean(err**2))), max=float(np.max(err)), failed=failed,
                ms=1e3 * float(np.median(times)))


def robustness(n, rng, psig=15.0):
    """n images (mono8/rgb8 640x480, ir16 320x240, random polarity, radius, blur, noise) with clutter and 1-4
    distractors (amplitude 0.3-1.3 x the target's, radius 0.6-1.5 x); the prediction is off by N(0, psig)
    and in a third of the images the first distractor is placed at N(prediction, 2 psig) (adversarial).
    Counts right / wrong (ok but > 2 px off) / ambiguous / not found; keeps wrong cases as examples."""
    counts = dict(right=0, wrong=0, ambiguous=0, not_found=0)
    errs, examples = [], []
    for i in range(n):
        kind = ("mono8", "rgb8", "ir16")[i % 3]
        w, h, rad = (320, 240, rng.uniform(4, 8)) if kind == "ir16" else (640, 480, rng.uniform(6, 15))
        c = rng.uniform([30, 30], [w - 30, h - 30])
        pred = c + rng.normal(0, psig, 2)
        dis = []
        for k in range(rng.integers(1, 5)):
            for _ in range(100):
                p = (pred + rng.normal(0, 2 * psig, 2)) if (k == 0 and i % 3 == 1) else rng.uniform([10, 10],
                                                                                                   [w - 10, h - 10])
                if np.hypot(*(p - c)) > 3 * rad and 5 < p[0] < w - 5 and 5 < p[1] < h - 5:
                    break
            dis.append((p[0], p[1], rad * rng.uniform(0.6, 1.5), 0.5 * rng.uniform(0.3, 1.3)))
        img = render_target_image(w, h, c, rad, kind=kind, background="clutter", distractors=dis,
                                  polarity=int(rng.choice([1, -1])), noise_sigma=rng.uniform(0.005, 0.02),
                                  blur_sigma_px=rng.uniform(0.7, 1.5), rng=rng)
        det = detect_target(img, predicted_uv=pred, predicted_sigma_px=psig, expected_radius_px=rad)
        wrong = False
        if det.ok:
            e = np.hypot(det.u_px - c[0], det.v_px - c[1])
            wrong = e > 2
            counts["wrong" if wrong else "right"] += 1
            if not wrong:
                errs.append(e)
        else:
            counts["ambiguous" if det.ambiguous else "not_found"] += 1
        if wrong:
            print(f"  WRONG image {i}: truth {c}, prediction {pred}, distractors {dis}, {det}")
            examples.insert(0, (img, det, c))
        elif len(examples) < 4 and (i % 3 == 1 or not det.ok):
            examples.append((img, det, c))
    return counts, float(np.sqrt(np.mean(np.square(errs)))), examples


def _table(rows, cols):
    print("  ".join(f"{c:>{w}s}" for c, w in cols))
    for r in rows:
        cells = []
        for c, w in cols:
            v = r[c]
            cells.append(f"{v:>{w}.4f}" if isinstance(v, float) and "px" in c else
                         f"{v:>{w}.2f}" if isinstance(v, float) else f"{str(v):>{w}s}")
        print("  ".join(cells))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=30, help="images per condition")
    ap.add_argument("--n-robust", type=int, default=1000, help="images with distractors")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true", help="fewer images everywhere (a smoke run)")
    args = ap.parse_args()
    if args.quick:
        args.n, args.n_robust = 6, 60
    rng = np.random.default_rng(args.seed)
    OUT.mkdir(parents=True, exist_ok=True)
    report = {}

    print("== disc fit alone, old (least_squares, numerical Jacobian) vs new (analytic LM), same images and seeds")
    report["fit"] = fit_comparison(args.n, rng)
    _table(report["fit"], [("condition", 36), ("old_ms", 8), ("new_ms", 8), ("ratio", 6), ("old_rms_px", 11),
                           ("new_rms_px", 11)])
    print("\n== detect_target per image, old vs new (CPU ms; expected radius given = the pipeline's usual call)")
    report["detect"] = detect_comparison(args.n, rng)
    _table(report["detect"], [("condition", 36), ("expected_radius", 6), ("images", 6), ("old_ms", 8), ("new_ms", 8),
                              ("ratio", 6), ("old_rms_px", 11), ("new_rms_px", 11), ("old_not_ok", 5),
                              ("new_not_ok", 5)])
    print("\n== centre bias (new), mean error per axis over random sub-pixel centres")
    report["bias"] = bias(max(args.n, 100) if not args.quick else 20, rng)
    for k, v in report["bias"].items():
        print(f"  {k:20s} mean u {v['mean_u_px']:+.4f}  mean v {v['mean_v_px']:+.4f}  "
              f"(sem {v['sem_px']:.4f}, n {v['n']})")
    print("\n== BLAS threads: CPU s of the same fits, OpenBLAS default vs one thread")
    report["blas"] = blas_check()
    print("  " + ", ".join(f"{k}: {v:.2f} s" for k, v in report["blas"].items()))
    print("\n== scene options (new), r=14 640x480")
    report["scenes"] = scene_options(args.n, rng)
    _table(report["scenes"], [("condition", 46), ("mean_u_px", 10), ("mean_v_px", 10), ("rms_px", 8),
                              ("not_found", 9)])

    rows = []
    print(f"\n{'condition':44s} {'rms px':>8s} {'max px':>8s} {'not ok':>6s} {'cpu ms':>7s}")

    def run(label, **kw):
        r = accuracy(args.n, rng, **kw)
        rows.append((label, kw, r))
        print(f"{label:44s} {r['rms']:8.4f} {r['max']:8.4f} {r['failed']:6d} {r['ms']:7.1f}")
        return r

    sweeps = {"radius_px": [3, 5, 8, 12, 20, 30], "contrast": [0.03, 0.05, 0.1, 0.2, 0.5],
              "blur_sigma_px": [0.3, 0.5, 1.0, 2.0, 3.0], "noise_sigma": [0.003, 0.01, 0.02, 0.05, 0.1]}
    keymap = {"radius_px": "radius", "contrast": "contrast", "blur_sigma_px": "blur", "noise_sigma": "noise"}
    sweep_res = {}
    for name, values in sweeps.items():
        sweep_res[name] = [run(f"sweep 640x480 mono8 {name}={v}", **{keymap[name]: v}) for v in values]
    report["sweeps"] = {k: v for k, v in ((lab, r) for lab, _, r in rows)}

    t = time.process_time()
    counts, rms_robust, examples = robustness(args.n_robust, rng)
    dt = time.process_time() - t
    print(f"\nrobustness over {args.n_robust} images with clutter + distractors (prediction sigma 15 px): {counts}"
          f"; rms of right ones {rms_robust:.4f} px; {1e3 * dt / args.n_robust:.0f} cpu ms/img (render + detect)")
    report["robustness"] = dict(counts=counts, rms_px=rms_robust, cpu_ms_per_image=1e3 * dt / args.n_robust)
    (OUT / "target_extraction.json").write_text(json.dumps(report, indent=1))

    fig, axes = plt.subplots(2, 4, figsize=(15, 7))
    for ax, (name, values) in zip(axes[0], sweeps.items()):
        ax.semilogy(values, [r["rms"] for r in sweep_res[name]], "o-", label="rms")
        ax.semilogy(values, [r["max"] for r in sweep_res[name]], "s--", label="max")
        ax.axhline(0.05, color="k", lw=0.8, ls=":")
        ax.set_xlabel(name)
        ax.set_ylabel("centre error (px)")
        ax.legend()
        ax.grid(True, which="both", alpha=0.3)
    for ax, (img, det, c) in zip(axes[1], examples):
        ax.imshow(thumbnail(img, det, 96)[:, :, ::-1])
        ax.set_title(f"ok={det.ok} err={np.hypot(det.u_px - c[0], det.v_px - c[1]):.2f}px"
                     if det.ok else (det.reason or "")[:40], fontsize=8)
        ax.axis("off")
    fig.suptitle(f"target extraction (640x480 mono8 base: r=10, contrast 0.5, blur 1, noise 0.01); "
                 f"robustness {counts}", fontsize=9)
    fig.tight_layout()
    fig.savefig(OUT / "target_extraction.png", dpi=110)
    print(f"wrote {OUT / 'target_extraction.png'} and target_extraction.json")


if __name__ == "__main__":
    main()
