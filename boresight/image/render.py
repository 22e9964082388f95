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

Scene elements beside the target (see ``render_target_image``), in drawing order: the background
(flat, gradient or clutter) and its ``vignetting``; ``hot_spots``; the ``pole`` under the antenna; the
target (less its ``occlusion``); ``distractors`` and ``lookalikes``; then the optics blur and the noise.
None of them draws random numbers, so a scene without them is unchanged, and the positions are the
caller's (a static distractor is the same pixel in every image of a camera; a moving one follows the
target). The true centre stays exactly ``centre_uv`` for an unoccluded target: vignetting only dims the
background, and a pole, a hot spot or a distractor is an object beside the disc (it may pull a fit, but
the truth is known). With an ``occlusion`` the truth is still the centre of the full disc; the visible
part's centroid is ``occlusion_centroid_shift(radius_px, fraction)`` px away from it, away from the
occluded side (a bound of the bias to expect from a fit; leave occluded images out of accuracy tests).
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np
from scipy.optimize import brentq
from scipy.special import erfc

__all__ = ["IR16_OFFSET_COUNTS", "IR16_SPAN_COUNTS", "occlusion_centroid_shift", "render_target_image"]

IR16_OFFSET_COUNTS = 7000.0
IR16_SPAN_COUNTS = 2000.0
_SUPERSAMPLE = 8


def _disc_coverage(u0, v0, radius_px, height, width, margin_px, cut=None):
    """Pixel-area coverage (0..1) of a disc, on a window around it. Returns (coverage, row slice, col slice).
    ``cut`` = (nx, ny, d): only the part with (x - u0) nx + (y - v0) ny <= d (the rest is occluded)."""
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
    if cut is not None:
        proj = dv[:, None] * cut[1] + du[None, :] * cut[0]
        cov *= np.clip((cut[2] - proj) * s + 0.5, 0.0, 1.0)
    cov = cov.reshape(r1 - r0, s, c1 - c0, s).mean(axis=(1, 3))
    return cov, slice(r0, r1), slice(c0, c1)


def _add_disc(img, u0, v0, radius_px, amplitude, cut=None):
    cov, rs, cs = _disc_coverage(u0, v0, radius_px, img.shape[0], img.shape[1], margin_px=2, cut=cut)
    if cov is not None:
        img[rs, cs] += np.float32(amplitude) * cov.astype(np.float32)


def _segment_fraction(d, r):
    """Area fraction of a disc of radius r beyond a chord at distance d from its centre."""
    t = 2.0 * np.arccos(np.clip(d / r, -1.0, 1.0))
    return (t - np.sin(t)) / (2.0 * np.pi)


def _chord_distance(radius_px, fraction):
    """Distance from the centre of the chord that cuts ``fraction`` (0..1) of the disc's area."""
    if fraction <= 0:
        return float(radius_px)
    if fraction >= 1:
        return -float(radius_px)
    return float(brentq(lambda d: _segment_fraction(d, radius_px) - fraction, -radius_px, radius_px))


def occlusion_centroid_shift(radius_px: float, fraction: float) -> float:
    """Distance (px) from the full disc's centre to the centroid of its visible part when ``fraction`` of
    its area is hidden beyond a straight chord: the visible part's centre of mass moves this far away from
    the occluded side (0.05 -> 0.075 r, 0.1 -> 0.15 r, 0.2 -> 0.30 r for r the radius, roughly)."""
    if not 0 <= fraction < 1:
        raise ValueError("fraction must be in [0, 1)")
    if fraction == 0:
        return 0.0
    d = _chord_distance(radius_px, fraction)
    t = 2.0 * np.arccos(d / radius_px)
    seg_centroid = 4.0 * radius_px * np.sin(t / 2) ** 3 / (3.0 * (t - np.sin(t)))
    return float(fraction * seg_centroid / (1.0 - fraction))


def _add_soft_disc(img, u0, v0, radius_px, amplitude, edge_px):
    """A disc with an erfc edge of Gaussian sigma ``edge_px`` (a warm blob), on a window around it."""
    h, w = img.shape
    m = radius_px + 4.0 * edge_px + 2.0
    c0, c1 = max(0, int(np.floor(u0 - m))), min(w, int(np.ceil(u0 + m)) + 1)
    r0, r1 = max(0, int(np.floor(v0 - m))), min(h, int(np.ceil(v0 + m)) + 1)
    if c1 <= c0 or r1 <= r0:
        return
    rho = np.hypot(np.arange(c0, c1)[None, :] - u0, np.arange(r0, r1)[:, None] - v0)
    img[r0:r1, c0:c1] += np.float32(amplitude) * (0.5 * erfc((rho - radius_px) / (np.sqrt(2) * edge_px))
                                                  ).astype(np.float32)


def _pole_coverage(u0, v0, width_px, height, width):
    """Pixel-area coverage of a vertical bar of ``width_px`` centred on column u0, from row v0 down to the
    bottom of the image. Returns (coverage, row slice, col slice)."""
    c0, c1 = max(0, int(np.floor(u0 - width_px / 2 - 1))), min(width, int(np.ceil(u0 + width_px / 2 + 1)) + 1)
    r0 = max(0, int(np.floor(v0)))
    if c1 <= c0 or r0 >= height:
        return None, slice(0, 0), slice(0, 0)
    x = np.arange(c0, c1, dtype=float)
    cov_u = np.clip(np.minimum(x + 0.5, u0 + width_px / 2) - np.maximum(x - 0.5, u0 - width_px / 2), 0, 1)
    y = np.arange(r0, height, dtype=float)
    cov_v = np.clip(y + 0.5 - v0, 0, 1)
    return np.outer(cov_v, cov_u), slice(r0, height), slice(c0, c1)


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


def _vignette(img, strength):
    """Multiply by 1 - strength (rho / rho_corner)^2, rho the distance to the image centre."""
    h, w = img.shape
    uu = (np.arange(w, dtype=np.float32) - np.float32((w - 1) / 2)) ** 2
    vv = (np.arange(h, dtype=np.float32) - np.float32((h - 1) / 2)) ** 2
    corner = np.float32(((w - 1) / 2) ** 2 + ((h - 1) / 2) ** 2)
    img *= 1 - np.float32(strength) * (vv[:, None] + uu[None, :]) / corner


def _add_target(img, u0, v0, radius_px, amp, pole, occlusion, polarity):
    """The target disc (less its occluded part) and the pole behind it (hidden by the whole disc)."""
    cut = None
    if occlusion is not None:
        fraction, direction_deg = (float(x) for x in occlusion)
        if not 0 <= fraction < 1:
            raise ValueError("occlusion fraction must be in [0, 1)")
        a = np.radians(direction_deg)
        cut = (np.cos(a), np.sin(a), _chord_distance(radius_px, fraction))
    if pole is not None:
        pole_w, pole_amp = (float(x) for x in pole)
        cov, rs, cs = _pole_coverage(u0, v0, pole_w, img.shape[0], img.shape[1])
        if cov is not None:
            disc, drs, dcs = _disc_coverage(u0, v0, radius_px, img.shape[0], img.shape[1], margin_px=2)
            hidden = np.zeros_like(cov)  # the disc in front of the pole
            if disc is not None:
                r_a, r_b = max(rs.start, drs.start), min(rs.stop, drs.stop)
                c_a, c_b = max(cs.start, dcs.start), min(cs.stop, dcs.stop)
                if r_b > r_a and c_b > c_a:
                    hidden[r_a - rs.start:r_b - rs.start, c_a - cs.start:c_b - cs.start] = \
                        disc[r_a - drs.start:r_b - drs.start, c_a - dcs.start:c_b - dcs.start]
            img[rs, cs] += np.float32(polarity * pole_amp) * (cov * (1.0 - hidden)).astype(np.float32)
    _add_disc(img, u0, v0, radius_px, amp, cut=cut)


def _check_options(kind, background, polarity, vignetting) -> None:
    if kind not in ("mono8", "rgb8", "ir16"):
        raise ValueError(f"kind must be mono8, rgb8 or ir16, not {kind!r}")
    if background not in ("flat", "gradient", "clutter"):
        raise ValueError(f"background must be flat, gradient or clutter, not {background!r}")
    if polarity not in (1, -1):
        raise ValueError("polarity must be +1 (bright target) or -1 (dark target)")
    if not 0 <= vignetting < 1:
        raise ValueError("vignetting must be in [0, 1)")


def _add_hot_spots(img, hot_spots) -> None:
    """Warm blobs (u, v, radius_px, amplitude[, edge_px]): a sharp disc below an edge of 0.3 px, else soft."""
    for spot in hot_spots:
        hu, hv, hr, ha = (float(x) for x in spot[:4])
        edge = float(spot[4]) if len(spot) > 4 else 0.5 * hr
        if edge < 0.3:
            _add_disc(img, hu, hv, hr, ha)
        else:
            _add_soft_disc(img, hu, hv, hr, ha, edge)


def render_target_image(width: int, height: int, centre_uv, radius_px: float, *, kind: str = "mono8",
                        contrast: float = 0.5, polarity: int = +1, blur_sigma_px: float = 1.0,
                        noise_sigma: float = 0.01, background: str = "flat",
                        distractors: Sequence[tuple[float, float, float, float]] = (),
                        lookalikes: Sequence[tuple[float, ...]] = (), pole: tuple[float, float] | None = None,
                        vignetting: float = 0.0, occlusion: tuple[float, float] | None = None,
                        hot_spots: Sequence[tuple[float, ...]] = (), saturate: bool = False,
                        rng=None) -> np.ndarray:
    """Render a target disc of ``radius_px`` centred on ``centre_uv`` = (u, v) px.

    ``contrast``: target minus background, fraction of full scale; ``polarity`` +1 bright target, -1 dark.
    ``background``: "flat", "gradient" (linear ramp across the image) or "clutter" (smooth random blobs,
    soft edges and low-frequency texture). ``noise_sigma``: white Gaussian noise, fraction of full scale.
    ``rng``: a numpy Generator or a seed. Scene options (none draws random numbers; see the module
    docstring for what each does to the true centre):

    * ``distractors``: (u, v, radius_px, amplitude) discs, amplitude signed in fraction of full scale along
      the target's polarity (a negative value is the opposite polarity).
    * ``lookalikes``: target-like discs, (u, v) or (u, v, size_scale, brightness_scale): the target's
      radius and amplitude times the scales (a lamp "slightly brighter than the target": scales 0.9-1.1);
      with ``saturate`` they saturate like the target.
    * ``pole``: (width_px, amplitude): a vertical bar from the target's centre down to the bottom of the
      image, behind the target (the antenna on a pole); amplitude as for distractors.
    * ``vignetting``: radial fall-off of the background, 0..1: the background is multiplied by
      ``1 - vignetting * (rho / rho_corner)^2`` (rho the distance to the image centre; the corners lose
      that fraction). Only the background: the discs keep their contrast and symmetry.
    * ``occlusion``: (fraction, direction_deg): an opaque shape with the background's brightness, in
      front of the antenna only, hides ``fraction`` (0..1) of the target disc's area beyond a straight
      chord, on the side the direction points to (0 = +u, 90 = +v, down); the pole still shows under it.
      The truth stays the full disc's centre.
    * ``hot_spots``: warm blobs, (u, v, radius_px, amplitude) or (u, v, radius_px, amplitude, edge_px):
      discs with an erfc edge of Gaussian sigma ``edge_px`` (default half the radius: a soft blob; a small
      edge makes a target-like one), amplitude signed in fraction of full scale (+ warmer / brighter).
      Meant for IR scenes (engines, people, sunlit panels) but drawn in any kind.
    * ``saturate``: the target is three times brighter than ``contrast`` and the sensor clips at full
      scale (after the optics blur, as a real pixel saturates: a flat-topped blob).
    """
    _check_options(kind, background, polarity, vignetting)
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
    if vignetting > 0:
        _vignette(img, vignetting)
    _add_hot_spots(img, hot_spots)
    amp = polarity * contrast * (3.0 if saturate else 1.0)
    u0, v0 = float(centre_uv[0]), float(centre_uv[1])
    _add_target(img, u0, v0, float(radius_px), amp, pole, occlusion, polarity)
    for du, dv, dr, da in distractors:
        _add_disc(img, float(du), float(dv), float(dr), polarity * float(da))
    for look in lookalikes:
        size, bright = (float(look[2]), float(look[3])) if len(look) > 2 else (1.0, 1.0)
        _add_disc(img, float(look[0]), float(look[1]), float(radius_px) * size, amp * bright)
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
