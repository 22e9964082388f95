"""The paper's figures from a solved session (:class:`boresight.pipeline.Solution`).

Every function takes a ``Solution`` or a ``CameraSolution`` and returns a new ``matplotlib.figure.Figure``
(made without pyplot, so nothing stays open and a notebook shows each figure once, as the cell's value).
Angles are in degrees; azimuth is positive right and elevation positive up (docs/architecture.md).

====================================  ==================================================================
function                              figure
====================================  ==================================================================
:func:`plot_angular_positions`        target azimuth/elevation, image vs GPS/AHRS (paper Figures 9-11)
:func:`plot_angular_errors`           angle between measured and predicted per point, rms line (Fig. 12)
:func:`plot_residual_quivers`         magnified azimuth/elevation residuals over the image (Fig. 13)
:func:`plot_ahrs_stability`           heading/pitch/roll over each acquisition window
:func:`plot_rtk_uncertainty`          target RTK sd per epoch, windows and gate (Figure 8)
:func:`plot_thumbnails`               target crops with the found centre marked
:func:`plot_distortions`              each camera's distortion map (Figure 4)
:func:`plot_parallax`                 camera-AHRS parallax against range (Figure 2)
:func:`plot_error_budget`             1-sigma per error source and angle
:func:`plot_batch_angles`             angles per camera across sessions (batch index)
====================================  ==================================================================
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from ..estimate.align import point_vectors
from ..estimate.qmethod import azimuth_elevation
from ..geometry.attitude import ANGLES
from ..image.target import thumbnail
from .camera_figures import plot_distortion

__all__ = ["MEASURED", "PREDICTED", "camera_angles", "plot_angular_positions", "plot_angular_errors", "plot_residual_quivers", "plot_ahrs_stability", "plot_rtk_uncertainty", "plot_thumbnails", "plot_distortions", "target_ranges_m", "plot_parallax", "plot_error_budget", "plot_batch_angles", "plot_monte_carlo", "plot_posterior"]

MEASURED = dict(marker="o", mfc="none", mec="tab:blue", ls="none", ms=7, label="measured (image)")
PREDICTED = dict(marker="x", color="tab:red", ls="none", ms=7, label="predicted (GPS/AHRS + rotation)")


def _figure(w=6.4, h=4.8, **kw) -> Figure:
    return Figure(figsize=(w, h), layout="constrained", **kw)


def _grid(n, ncols, w_each=4.2, h_each=3.6, **kw):
    ncols = max(1, min(ncols, n))
    nrows = int(np.ceil(n / ncols)) if n else 1
    fig = _figure(w_each * ncols, h_each * nrows)
    axes = np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False, **kw).ravel())
    for ax in axes[n:]:
        ax.set_visible(False)
    return fig, axes


def camera_angles(cam) -> dict:
    """Per point of a camera: measured and predicted azimuth/elevation (deg), and ``used``.

    Measured = the undistorted target pixel; predicted = ``M_cam_body @ r_body`` (GPS/AHRS line of
    sight rotated by the estimated mounting). NaN where a point has no pixel or no GPS position."""

    p = cam.points
    b, r = point_vectors(p, cam.observations.intrinsics)
    pred = r @ np.asarray(cam.M_cam_body).T
    az_m, el_m = np.degrees(azimuth_elevation(b))
    az_p, el_p = np.degrees(azimuth_elevation(pred))
    return {"az_meas": az_m, "el_meas": el_m, "az_pred": az_p, "el_pred": el_p,
            "used": p["used"].to_numpy(bool), "acquisition": p["acquisition"].to_numpy()}


# ---------------------------------------------------------------------------------------- residuals

def plot_angular_positions(cam) -> Figure:
    """Target angular positions in one camera: measured in the image (blue circles) and predicted from
    GPS/AHRS with the estimated rotation (red crosses); rejected points in grey (paper Figures 9-11)."""
    a = camera_angles(cam)
    u = a["used"]
    fig = _figure(6.4, 4.6)
    ax = fig.subplots()
    ax.plot(a["az_meas"][u], a["el_meas"][u], **MEASURED)
    ax.plot(a["az_pred"][u], a["el_pred"][u], **PREDICTED)
    if (~u).any():
        ax.plot(a["az_meas"][~u], a["el_meas"][~u], marker="o", mfc="none", mec="0.6", ls="none", ms=7,
                label="rejected (measured)")
    for i in np.flatnonzero(np.isfinite(a["az_meas"])):
        ax.annotate(str(a["acquisition"][i]), (a["az_meas"][i], a["el_meas"][i]), xytext=(4, 4),
                    textcoords="offset points", fontsize=7, color="0.35")
    ax.set(xlabel="azimuth (deg, positive right)", ylabel="elevation (deg, positive up)",
           title=f"{cam.id}: target angular positions ({cam.n_used} points used)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    fig.legend(loc="outside lower center", ncol=3, fontsize=8)
    return fig


def plot_angular_errors(sol) -> Figure:
    """Per camera, the angle (deg) between the measured and the predicted line of sight of each used point,
    with the rms as a red line (paper Figure 12); rejected points as grey crosses."""
    cams = list(sol.cameras.values())
    fig, axes = _grid(len(cams), 3, 4.2, 3.4, sharey=True)
    for ax, cam in zip(axes, cams):
        p = cam.points
        used = p["used"].to_numpy(bool)
        x = np.arange(len(p))
        res = p["residual_deg"].to_numpy(float)
        ax.plot(x[used], res[used], "o", color="tab:blue", ms=5, label="used")
        if (~used).any():
            ax.plot(x[~used], res[~used], "x", color="0.6", ms=6, label="rejected")
        ax.axhline(cam.rms_deg, color="tab:red", lw=1.5, label=f"rms {cam.rms_deg:.3f} deg")
        ax.set_xticks(x, p["acquisition"].tolist(), rotation=90, fontsize=7)
        ax.set(title=cam.id, xlabel="acquisition")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[0].set_ylabel("angular error (deg)")
    return fig


def plot_residual_quivers(sol, magnify: float = 10.0) -> Figure:
    """Azimuth/elevation residuals (measured minus predicted) of the used points as arrows at the target
    pixel, over the image frame, magnified ``magnify`` times in pixel-equivalent units (paper Figure 13).
    A systematic pattern (all arrows alike, a swirl, growth towards the edge) would point at a model
    error; random directions are what a good alignment looks like."""
    cams = list(sol.cameras.values())
    fig, axes = _grid(len(cams), 3, 4.4, 3.8)
    for ax, cam in zip(axes, cams):
        p = cam.points[cam.points["used"].astype(bool)]
        intr = cam.observations.intrinsics
        px_per_deg = 1.0 / intr.ifov_deg
        du = p["d_azimuth_deg"].to_numpy(float) * px_per_deg * magnify     # azimuth right = +u
        dv = -p["d_elevation_deg"].to_numpy(float) * px_per_deg * magnify  # elevation up = -v
        ax.add_patch(_frame(intr))
        ax.quiver(p["u_px"], p["v_px"], du, dv, angles="xy", scale_units="xy", scale=1, color="tab:blue",
                  width=0.006)
        ax.plot(p["u_px"], p["v_px"], ".", color="k", ms=3)
        key_deg = _nice(0.5 * np.nanmax(np.hypot(p["d_azimuth_deg"], p["d_elevation_deg"])) if len(p) else 0.1)
        pad = 0.06 * intr.width
        x0, y0 = 0.0, intr.height + 1.6 * pad  # key arrow below the frame
        x1 = x0 + key_deg * px_per_deg * magnify
        ax.annotate("", xy=(x1, y0), xytext=(x0, y0), arrowprops=dict(arrowstyle="->", color="tab:red"))
        ax.text(x1 + 0.02 * intr.width, y0, f"{key_deg:g} deg", color="tab:red", fontsize=8, va="center")
        ax.set(xlim=(-pad, intr.width + pad), ylim=(intr.height + 2.4 * pad, -pad), xlabel="u (px)", ylabel="v (px)",
               title=f"{cam.id}: residuals x{magnify:g}")
        ax.set_aspect("equal")
    return fig


def _plain_log_ticks(axis):
    """Log axis ticks at 1, 2, 5 x 10^k labelled as plain numbers."""
    from matplotlib.ticker import FormatStrFormatter, LogLocator, NullFormatter
    axis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    axis.set_major_formatter(FormatStrFormatter("%g"))
    axis.set_minor_formatter(NullFormatter())


def _frame(intr):
    from matplotlib.patches import Rectangle
    return Rectangle((-0.5, -0.5), intr.width, intr.height, fill=False, ec="0.4", lw=1)


def _nice(x: float) -> float:
    """A round number (1, 2 or 5 times a power of ten) not larger than x."""
    if not np.isfinite(x) or x <= 0:
        return 0.1
    e = 10.0 ** np.floor(np.log10(x))
    return float(max(m * e for m in (1, 2, 5) if m * e <= x))


# ---------------------------------------------------------------------------------- stability (input)

def _dt64(t):
    """datetime64[ns] of a Timestamp, a datetime64 or an array/Series of them."""
    if np.ndim(t) == 0:
        return pd.Timestamp(t).to_datetime64().astype("datetime64[ns]")
    return pd.to_datetime(pd.Series(np.asarray(t))).to_numpy("datetime64[ns]")


def _minutes(t, t0):
    return (_dt64(t) - t0) / np.timedelta64(60, "s")


def plot_ahrs_stability(sol) -> Figure:
    """Heading, pitch and roll samples of each acquisition window minus that window's mean, against the
    session time: the in-window noise and drift that the quality gates test (red = window rejected)."""
    ahrs = sol.session.ahrs
    acq = sol.acquisitions
    t = _dt64(ahrs["time"])
    t0 = _dt64(acq["start"].min())
    fig = _figure(10, 6.6)
    axes = fig.subplots(3, 1, sharex=True)
    for a in acq.itertuples(index=False):
        w = slice(int(np.searchsorted(t, _dt64(a.start), "left")), int(np.searchsorted(t, _dt64(a.end), "right")))
        x = _minutes(t[w], t0)
        colour = "tab:blue" if a.used else "tab:red"
        for ax, name in zip(axes, ("heading", "pitch", "roll")):
            y = ahrs[f"{name}_deg"].to_numpy(float)[w]
            if name == "heading":
                y = (y - y[0] + 180.0) % 360.0 - 180.0
            ax.plot(x, y - np.mean(y), lw=0.8, color=colour)
        axes[0].text(np.mean(x) if len(x) else 0, 1.0, a.id, transform=axes[0].get_xaxis_transform(),
                     ha="center", va="bottom", fontsize=7, color=colour)
    for ax, name in zip(axes, ("heading", "pitch", "roll")):
        ax.set_ylabel(f"{name} - window mean (deg)")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time since the first acquisition (min); blue used, red rejected")
    axes[0].set_title("AHRS stability in each acquisition window", pad=16)
    return fig


def plot_rtk_uncertainty(sol) -> Figure:
    """RTK-reported 1-sigma of the target position (largest axis, cm) per epoch (paper Figure 8), the
    acquisition windows shaded (green used, red rejected), float epochs marked, the quality gate dashed."""
    tgt = sol.session.target
    ep = tgt.epochs
    t = _dt64(ep["time"])
    acq = sol.acquisitions
    t0 = _dt64(acq["start"].min())
    sd_cm = 100 * np.sqrt(np.max(np.diagonal(tgt.cov_ecef_m2, axis1=1, axis2=2), axis=1))
    x = _minutes(t, t0)
    fixed = ep["Q"].to_numpy() == 1
    fig = _figure(10, 3.8)
    ax = fig.subplots()
    ax.plot(x[fixed], sd_cm[fixed], ".", ms=2, color="tab:blue", label="fixed (Q=1)")
    if (~fixed).any():
        ax.plot(x[~fixed], sd_cm[~fixed], ".", ms=3, color="tab:orange", label="not fixed (ignored)")
    for a in acq.itertuples(index=False):
        ax.axvspan(_minutes(a.start, t0), _minutes(a.end, t0),
                   color="tab:green" if a.used else "tab:red", alpha=0.15, lw=0)
    ax.axhline(100 * sol.session.quality.max_rtk_sd_m, color="k", ls="--", lw=1, label="quality gate")
    ax.set_yscale("log")
    _plain_log_ticks(ax.yaxis)
    ax.set(xlabel="time since the first acquisition (min); shaded: windows (green used, red rejected)",
           ylabel="target RTK sd, largest axis (cm)", title="RTK auto-estimated uncertainty of the target")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="upper right")
    return fig


# ------------------------------------------------------------------------------------ images, optics

def plot_thumbnails(cam, size_px: int | None = None, ncols: int = 10) -> Figure:
    """Crops around every extracted target of one camera with the found centre marked (green cross: ok,
    red: not ok), labelled with the acquisition and the confidence (red label: point not used), drawn as
    one mosaic. ``size_px`` (default: about two target diameters, at least 48 px) is each crop's side."""

    dets = cam.detections
    if size_px is None:
        radii = [d.radius_px for d, _, _ in dets.values() if np.isfinite(d.radius_px)]
        size_px = int(max(48, 2 * np.ceil(2 * np.median(radii)))) if radii else 64
    used = dict(zip(cam.points["acquisition"], cam.points["used"].astype(bool)))
    n = len(dets)
    ncols = max(1, min(ncols, n))
    nrows = max(1, int(np.ceil(n / ncols)))
    gap, label = 2, 14  # px between crops, px for the label above each crop
    cell_w, cell_h = size_px + gap, size_px + gap + label
    mosaic = np.full((nrows * cell_h, ncols * cell_w, 3), 255, np.uint8)
    fig = _figure(max(3.0, ncols * cell_w / 100), max(1.2, nrows * cell_h / 100 + 0.4))
    ax = fig.subplots()
    for k, (acq, (det, crop, (u0, v0))) in enumerate(dets.items()):
        r, c = divmod(k, ncols)
        y0, x0 = r * cell_h + label, c * cell_w
        local = replace(det, u_px=det.u_px - u0, v_px=det.v_px - v0)   # the crop's own pixel coordinates
        mosaic[y0:y0 + size_px, x0:x0 + size_px] = thumbnail(crop, local, size_px)[:, :, ::-1]
        ax.text(x0 + size_px / 2, y0 - 2, f"{acq} {det.confidence:.2f}", ha="center", va="bottom", fontsize=6.5,
                color="k" if used.get(acq, False) else "tab:red")
    ax.imshow(mosaic, interpolation="nearest")
    ax.set_axis_off()
    if n == 0:
        ax.text(0.5, 0.5, "no extracted target (pixels picked by hand)", ha="center", va="center",
                transform=ax.transAxes)
    ax.set_title(f"{cam.id}: target crops {size_px} px (label: acquisition, confidence; red = not used)",
                 fontsize=9)
    return fig


def plot_distortions(sol) -> Figure:
    """Each camera's distortion map (paper Figure 4), drawn by ``camera_plots.plot_distortion``."""

    ids = list(sol.cameras)
    fig, axes = _grid(len(ids), 3, 4.6, 3.9)
    for ax, cid in zip(axes, ids):
        plot_distortion(sol.session.intrinsics[cid], ax=ax)
        ax.set_title(f"{cid}: {ax.get_title().splitlines()[-1]}" if ax.get_title() else cid, fontsize=8)
    fig.suptitle("Lens distortion: arrows from the ideal pinhole to the observed pixel (not to scale), "
                 "contours of the shift (px)", fontsize=10)
    return fig


def target_ranges_m(cam) -> np.ndarray:
    """Distances (m) from the camera to the target of its used points."""
    o = cam.observations
    return np.linalg.norm(o.target_ecef_m - o.camera_ecef_m, axis=1)


def plot_parallax(sol, lever_arm_m=1.0, bubble_m: float = 160.0) -> Figure:
    """Parallax angle ``atan(separation / range)`` between a camera's and the AHRS's line of sight to an
    object, against range (paper Figure 2). ``lever_arm_m``: the camera-AHRS separation (m), one number
    or ``{camera id: m}``; it is not in the session. Each camera's IFOV (dotted) shows below which range
    the parallax exceeds one pixel; the calibration ranges and the 160 m "bubble" are marked."""
    ranges = np.geomspace(1.0, 10_000.0, 400)
    fig = _figure(7.5, 4.6)
    ax = fig.subplots()
    for k, cam in enumerate(sol.cameras.values()):
        arm = lever_arm_m.get(cam.id, 1.0) if isinstance(lever_arm_m, dict) else float(lever_arm_m)
        colour = f"C{k}"
        ax.plot(ranges, np.degrees(np.arctan(arm / ranges)), color=colour, lw=2 if k == 0 else 1.2,
                ls="-" if k == 0 else (0, (4, 2 * k)), label=f"{cam.id}: separation {arm:g} m")
        ax.axhline(cam.observations.intrinsics.ifov_deg, color=colour, ls=":", lw=1,
                   label=f"{cam.id} IFOV {cam.observations.intrinsics.ifov_deg:.3f} deg")
        r = target_ranges_m(cam)
        if len(r):
            ax.axvspan(r.min(), r.max(), color=colour, alpha=0.12, lw=0)
    ax.axvline(bubble_m, color="k", ls="--", lw=1)
    ax.text(bubble_m * 1.08, 0.8, f"bubble {bubble_m:g} m", transform=ax.get_xaxis_transform(), fontsize=8)
    ax.set(xscale="log", yscale="log")
    _plain_log_ticks(ax.xaxis)
    _plain_log_ticks(ax.yaxis)
    ax.set(xlabel="range to object (m); shaded: calibration target ranges",
           ylabel="parallax (deg)", title="Parallax of each camera with respect to the AHRS")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="lower left")
    return fig


# ------------------------------------------------------------------------------------------ uncertainty

def plot_error_budget(sol) -> Figure:
    """Per camera, the 1-sigma contribution (deg) of each error source to yaw, pitch and roll (bars),
    from ``CameraResult.uncertainty.error_budget_deg``; the total analytic 1-sigma as a black tick."""
    cams = [c for c in sol.cameras.values() if c.uncertainty is not None]
    fig, axes = _grid(max(len(cams), 1), 3, 4.4, 3.6, sharey=True)
    for ax, cam in zip(axes, cams):
        budget = cam.uncertainty.error_budget_deg
        sources = list(budget)
        x = np.arange(len(sources))
        for j, angle in enumerate(ANGLES):
            ax.bar(x + (j - 1) * 0.27, [budget[s][angle] for s in sources], 0.27, label=angle, color=f"C{j}")
        total = cam.uncertainty.sigma_deg
        for j, angle in enumerate(ANGLES):
            ax.axhline(total[angle], color=f"C{j}", ls="--", lw=0.8)
        ax.set_xticks(x, sources, rotation=35, ha="right", fontsize=8)
        ax.set(title=f"{cam.id} (dashed: total 1-sigma)")
        ax.grid(alpha=0.3, axis="y")
    axes[0].set_ylabel("1-sigma contribution (deg)")
    axes[0].legend(fontsize=8)
    return fig


def plot_batch_angles(rows: list[dict]) -> Figure:
    """Angles of every camera across sessions with 1-sigma error bars, one panel per (angle, camera) with
    its own scale: a camera whose mounting moved between sessions stands out.

    ``rows``: one dict per successful session, ``{"name": str, "result": result.json dict}``."""
    cam_ids = []
    for r in rows:
        for c in r["result"]["cameras"]:
            if c["id"] not in cam_ids:
                cam_ids.append(c["id"])
    names = [r["name"] for r in rows]
    fig = _figure(max(4.0, 3.2 * len(cam_ids)), 7.5)
    axes = np.atleast_2d(fig.subplots(3, max(1, len(cam_ids)), squeeze=False))
    x = np.arange(len(rows))
    for j, cid in enumerate(cam_ids):
        for i, angle in enumerate(ANGLES):
            ax = axes[i, j]
            y, e = [], []
            for r in rows:
                c = next((c for c in r["result"]["cameras"] if c["id"] == cid), None)
                y.append(np.nan if c is None else c[f"{angle}_deg"])
                e.append(np.nan if c is None else c.get("sigma_deg", {}).get(angle, np.nan))
            ax.errorbar(x, y, yerr=e, fmt="o", color=f"C{j}", capsize=3)
            y, w = np.array(y, float), 1.0 / np.square(np.array(e, float))
            ok = np.isfinite(y) & np.isfinite(w)
            if ok.any():  # the sessions' weighted mean: a point far from it is a mounting that moved
                ax.axhline(np.sum(w[ok] * y[ok]) / np.sum(w[ok]), color="0.5", ls="--", lw=0.8)
            ax.margins(x=0.25)
            ax.grid(alpha=0.3)
            ax.set_xticks(x, names if i == 2 else [""] * len(x), rotation=45, ha="right", fontsize=8)
            if i == 0:
                ax.set_title(cid)
            if j == 0:
                ax.set_ylabel(f"{angle} (deg)")
    fig.suptitle("Camera angles across sessions (1-sigma error bars; dashed: weighted mean)")
    return fig


def plot_monte_carlo(cam) -> Figure:
    """Histograms of the Monte Carlo errors of yaw, pitch and roll (deg) with the analytic first-order
    Gaussian drawn over them: the two propagations of the same error model, side by side."""
    draws = np.degrees(cam.mc_draws_rad)
    sigma = cam.uncertainty.sigma_deg
    fig, axes = _grid(3, 3, 3.6, 2.9)
    for ax, j, angle in zip(axes, range(3), ANGLES):
        x = draws[:, j]
        ax.hist(x, bins=60, density=True, color=f"C{j}", alpha=0.55, label=f"Monte Carlo ({len(x)} trials)")
        s = sigma[angle]
        grid = np.linspace(-4 * s, 4 * s, 200)
        ax.plot(grid, np.exp(-0.5 * (grid / s) ** 2) / (s * np.sqrt(2 * np.pi)), "k-", lw=1.2,
                label=f"analytic, 1-sigma {s:.3f}")
        ax.set(xlabel=f"{angle} error (deg)", title=f"{cam.id} {angle}: MC 1-sigma {x.std(ddof=1):.3f} deg")
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    return fig


def plot_posterior(samples, truths=None):
    """Corner plot (``corner`` package) of the yaw, pitch, roll deviations in deg; ``truths`` in rad."""
    import corner
    import matplotlib.pyplot as plt

    fig = corner.corner(np.degrees(np.asarray(samples, float)),
                        labels=[f"{a} deviation (deg)" for a in ANGLES],
                        truths=None if truths is None else np.degrees(np.asarray(truths, float)),
                        quantiles=(0.16, 0.5, 0.84), show_titles=True, title_fmt=".4f")
    plt.close(fig)  # corner draws through pyplot: detach, so a notebook shows it only where displayed
    return fig
