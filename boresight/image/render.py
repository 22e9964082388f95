"""Synthetic target images with a known centre: the GPS antenna seen as a blurred disc.

The scene is built in "fraction of full scale" units (0 = black, 1 = full scale), then blurred, given
noise, clipped to [0, 1] and quantised to the output pixel type:

* ``mono8``: uint8 (H, W), full scale 255;
* ``rgb8``: uint8 (H, W, 3) in OpenCV's BGR order, a slightly tinted grey scene with per-channel noise;
* ``ir16``: uint16 (H, W) radiometric counts of a thermal camera: the scene's [0, 1] maps to
  ``IR16_OFFSET_COUNTS + f * IR16_SPAN_COUNTS`` (about 7000..9000 counts of 65535; a warm antenna
  with ``contrast=0.5`` is ~1000 counts above the background).

Pixel coordinates are OpenCV's: origin at the centre of the top-left pixel, u right, v down. The disc is
integrated over each pixel's area (8 x 8 supersampling, each subsample itself antialiased by its edge
distance), so the intensity is radially symmetric about ``centre_uv`` and the true centre is exactly
``centre_uv``.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

IR16_OFFSET_COUNTS = 7000.0
IR16_SPAN_COUNTS = 2000.0
_SUPERSAMPLE = 8


def _disc_coverage(u0, v0, radius_px, height, width, margin_px):
    """Pixel-area coverage (0..1) of a disc, on a window around it. Returns (coverage, row slice, col slice)."""
    r = float(radius_px)
    c0 = max(0, int(np.floor(u0 - r - margin_px)))
    c1 = min(width, int(np.ceil(u0 + r + margin_px)) + 1)
    r0 = max(0, int(np.floor(v0 - r - margin_px)))
    r1 = min(height, int(np.ceil(v0 + r + margin_px)) + 1)
    if c1 <= c0 or r1 <= r0:
        return None, slice(0, 0), slice(0, 0)
    s = _SUPERSAMPLE
    sub = (np.arange(s) + 0.5) / s - 0.5  # subsample offsets within a pixel
    du = (np.arange(c0, c1)[:, None] + sub[None, :]).ravel() - u0  # (ncols*s,)
    dv = (np.arange(r0, r1)[:, None] + sub[None, :]).ravel() - v0
    d = np.sqrt(dv[:, None] ** 2 + du[None, :] ** 2)
    cov = np.clip((r - d) * s + 0.5, 0.0, 1.0)  # each subsample antialiased over its own width
    cov = cov.reshape(r1 - r0, s, c1 - c0, s).mean(axis=(1, 3))
    return cov, slice(r0, r1), slice(c0, c1)


def _add_disc(img, u0, v0, radius_px, amplitude):
    cov, rs, cs = _disc_coverage(u0, v0, radius_px, img.shape[0], img.shape[1], margin_px=2)
    if cov is not None:
        img[rs, cs] += np.float32(amplitude) * cov.astype(np.float32)


def _clutter(height, width, rng, amplitude=0.15):
    """Smooth random background: low-frequency noise, a few soft edges and a few large soft blobs."""
    gh, gw = max(2, height // 80), max(2, width // 80)
    img = cv2.resize(rng.normal(0, amplitude / 2, (gh, gw)).astype(np.float32), (width, height),
                     interpolation=cv2.INTER_CUBIC)
    uu = np.arange(width, dtype=np.float32)[None, :]
    vv = np.arange(height, dtype=np.float32)[:, None]
    for _ in range(3):  # soft step edges (buildings, horizon, hangar doors), 1..6 px wide
        a = rng.uniform(0, np.pi)
        c = rng.uniform(0, 1) * (width * abs(np.cos(a)) + height * abs(np.sin(a)))
        w = rng.uniform(1, 6)
        dist = uu * np.float32(np.cos(a) / w) + (vv * np.float32(np.sin(a) / w) - np.float32(c / w))
        img += np.float32(rng.uniform(-amplitude, amplitude) / 2) * (1 + np.tanh(dist))
    for _ in range(4):  # large soft blobs (separable Gaussians)
        cu, cv_, s = rng.uniform(0, width), rng.uniform(0, height), rng.uniform(0.05, 0.2) * min(width, height)
        gu = np.exp(-((uu - cu) ** 2) / np.float32(2 * s * s))
        gv = np.exp(-((vv - cv_) ** 2) / np.float32(2 * s * s))
        img += np.float32(rng.uniform(-amplitude, amplitude)) * (gv * gu)
    return img


def _noise(shape, sigma, rng):
    """White Gaussian noise (float32). OpenCV's generator (seeded from ``rng``) is ~5x faster than numpy's."""
    out = np.empty(shape, dtype=np.float32)
    cv2.setRNGSeed(int(rng.integers(0, 2**31 - 1)))
    cv2.randn(out.reshape(shape[0], -1), 0.0, float(sigma))
    return out


def render_target_image(width: int, height: int, centre_uv, radius_px: float, *, kind: str = "mono8",
                        contrast: float = 0.5, polarity: int = +1, blur_sigma_px: float = 1.0,
                        noise_sigma: float = 0.01, background: str = "flat",
                        distractors: Sequence[tuple[float, float, float, float]] = (),
                        saturate: bool = False, rng=None) -> np.ndarray:
    """Render a target disc of ``radius_px`` centred on ``centre_uv`` = (u, v) px.

    ``contrast``: target minus background, fraction of full scale; ``polarity`` +1 bright target, -1 dark.
    ``background``: "flat", "gradient" (linear ramp across the image) or "clutter" (smooth random blobs,
    soft edges and low-frequency texture). ``distractors``: (u, v, radius_px, amplitude) discs, amplitude
    signed in fraction of full scale along the target's polarity (a negative value is the opposite polarity).
    ``saturate``: the target is three times brighter than ``contrast`` and the sensor clips at full scale
    (after the optics blur, as a real pixel saturates: a flat-topped blob). ``noise_sigma``: white Gaussian noise, fraction of full scale.
    ``rng``: a numpy Generator or a seed.
    """
    if kind not in ("mono8", "rgb8", "ir16"):
        raise ValueError(f"kind must be mono8, rgb8 or ir16, not {kind!r}")
    if background not in ("flat", "gradient", "clutter"):
        raise ValueError(f"background must be flat, gradient or clutter, not {background!r}")
    if polarity not in (1, -1):
        raise ValueError("polarity must be +1 (bright target) or -1 (dark target)")
    rng = np.random.default_rng(rng)
    width, height = int(width), int(height)
    level = 0.5 - polarity * contrast / 2 if not saturate else (0.3 if polarity > 0 else 0.7)
    img = np.full((height, width), level, dtype=np.float32)
    if background == "gradient":
        a = rng.uniform(0, 2 * np.pi)
        uu = (np.arange(width, dtype=np.float32) / width - 0.5) * np.float32(np.cos(a))
        vv = (np.arange(height, dtype=np.float32) / height - 0.5) * np.float32(np.sin(a))
        img += np.float32(0.2) * (vv[:, None] + uu[None, :])
    elif background == "clutter":
        img += _clutter(height, width, rng)
    amp = polarity * contrast * (3.0 if saturate else 1.0)
    _add_disc(img, float(centre_uv[0]), float(centre_uv[1]), radius_px, amp)
    for du, dv, dr, da in distractors:
        _add_disc(img, float(du), float(dv), float(dr), polarity * float(da))
    if blur_sigma_px > 0:
        img = cv2.GaussianBlur(img, (0, 0), float(blur_sigma_px), borderType=cv2.BORDER_REFLECT)
    if kind == "rgb8":
        img = cv2.merge([img * np.float32(g) for g in (0.92, 1.0, 1.06)])  # BGR tint
    if noise_sigma > 0:
        img += _noise(img.shape, noise_sigma, rng)
    np.clip(img, 0.0, 1.0, out=img)
    if kind == "ir16":  # convertScaleAbs-like rounding; values stay within 0..65535
        return (img * np.float32(IR16_SPAN_COUNTS) + np.float32(IR16_OFFSET_COUNTS + 0.5)).astype(np.uint16)
    return (img * np.float32(255.0) + np.float32(0.5)).astype(np.uint8)
