"""Calibration figures: the lens distortion field (the paper's Figure 4) and the pattern coverage.

Both take an optional matplotlib ``ax`` and return it (``ax.figure`` is the Figure); nothing is shown,
so they work with the Agg backend. Pixel coordinates are OpenCV's, v down (the y axis is inverted).
"""

from __future__ import annotations

import cv2
import numpy as np

from ..geometry.camera import Intrinsics

__all__ = ["distortion_field", "plot_distortion", "plot_coverage"]


def _axes(ax, figsize):
    if ax is None:
        from matplotlib.figure import Figure
        ax = Figure(figsize=figsize).add_subplot()
    return ax


def distortion_field(intr: Intrinsics, u_px, v_px) -> np.ndarray:
    """Displacement (..., 2) px from the undistorted (ideal pinhole) position to the distorted (observed)
    pixel, for distorted pixels (u_px, v_px)."""
    uv = np.stack(np.broadcast_arrays(np.asarray(u_px, float), np.asarray(v_px, float)), axis=-1)
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-12)
    ideal = cv2.undistortPoints(uv.reshape(-1, 1, 2), intr.K, intr.dist, P=intr.K, criteria=criteria)
    return (uv.reshape(-1, 2) - ideal.reshape(-1, 2)).reshape(uv.shape)


def plot_distortion(intr: Intrinsics, ax=None, step_px: float | None = None, n_contour: int = 80,
                    colorbar: bool = True):
    """Quiver of the distortion displacement on a grid every ``step_px`` (default width / 12), the magnitude
    of the shift (px) as light filled bands with labelled contours and (``colorbar``) a colour bar;
    principal point (o) and image centre (x) marked."""
    ax = _axes(ax, (8, 8 * intr.height / intr.width))
    w, h = intr.width, intr.height
    step = step_px or w / 12
    gu, gv = np.meshgrid(np.arange(0, w, step) + step / 2 - 0.5, np.arange(0, h, step) + step / 2 - 0.5)
    d = distortion_field(intr, gu, gv)
    cu, cv_ = np.meshgrid(np.linspace(-0.5, w - 0.5, n_contour), np.linspace(-0.5, h - 0.5, n_contour))
    mag = np.linalg.norm(distortion_field(intr, cu, cv_), axis=-1)
    filled = ax.contourf(cu, cv_, mag, levels=10, cmap="viridis", alpha=0.35)
    cs = ax.contour(cu, cv_, mag, levels=filled.levels, cmap="viridis", linewidths=0.9)
    ax.clabel(cs, cs.levels[1::2], fmt="%.3g", fontsize=9, inline_spacing=3)
    ax.quiver(gu, gv, d[..., 0], d[..., 1], angles="xy", color="tab:red", width=0.004)
    ax.plot(intr.K[0, 2], intr.K[1, 2], "o", color="k", mfc="none", label="principal point")
    ax.plot((w - 1) / 2, (h - 1) / 2, "x", color="k", label="image centre")
    ax.set_xlim(-0.5, w - 0.5)
    ax.set_ylim(h - 0.5, -0.5)
    ax.set_aspect("equal")
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    if colorbar:
        ax.figure.colorbar(filled, ax=ax, label="shift (px)", shrink=0.9)
    k = ", ".join(f"{n}={x:.3g}" for n, x in zip(("k1", "k2", "p1", "p2", "k3"), intr.dist))
    ax.set_title(f"distortion (arrows: ideal -> observed, not to scale; colours: |shift| px)\n{k}", fontsize=9)
    ax.legend(loc="lower right", fontsize=8)
    return ax


def plot_coverage(result, ax=None):
    """Where the pattern points of every used view fell in the image (one colour per view, outline per
    view); a calibration is trustworthy only where points were."""
    intr = result.intrinsics
    ax = _axes(ax, (8, 8 * intr.height / intr.width))
    import matplotlib

    cmap = matplotlib.colormaps["tab20"]
    for i, pts in enumerate(result.image_points):
        colour = cmap(i % 20)
        ax.plot(pts[:, 0], pts[:, 1], ".", ms=3, color=colour)
        hull = cv2.convexHull(pts.astype(np.float32)).reshape(-1, 2)
        ax.fill(hull[:, 0], hull[:, 1], color=colour, alpha=0.08)
    ax.add_patch(matplotlib.patches.Rectangle((-0.5, -0.5), intr.width, intr.height, fill=False, color="k"))
    ax.set_xlim(-0.5 - 0.02 * intr.width, intr.width - 0.5 + 0.02 * intr.width)
    ax.set_ylim(intr.height - 0.5 + 0.02 * intr.height, -0.5 - 0.02 * intr.height)
    ax.set_aspect("equal")
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    ax.set_title(f"pattern coverage: {len(result.image_points)} views, rms {result.rms_px:.3f} px", fontsize=9)
    return ax
