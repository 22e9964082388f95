"""The paper's figures from a solved session (:class:`boresight.estimate.result.SessionResult`).

Every function takes a ``SessionResult`` or a ``CameraResult`` and returns a new ``matplotlib.figure.Figure``
(made without pyplot, so nothing stays open and a notebook shows each figure once, as the cell's value).
The uncertainty figures (influence, error budget, Monte Carlo, posterior) live in :mod:`.uncertainty_figures`,
the thumbnails in :mod:`.thumbnails`, and are called from there.
Angles are in degrees; azimuth is positive right and elevation positive up (docs/architecture.md).

====================================  ==================================================================
function                              figure
====================================  ==================================================================
:func:`plot_angular_positions`        target azimuth/elevation, image vs GPS/AHRS (paper Figures 9-11)
:func:`plot_angular_errors`           angle between measured and predicted per point, rms line (Fig. 12)
:func:`plot_residual_quivers`         azimuth/elevation residuals over the image, one scale (Fig. 13)
:func:`plot_ahrs_stability`           heading/pitch/roll over each acquisition window
:func:`plot_rtk_uncertainty`          target RTK sd per epoch, windows and gate (Figure 8)
:func:`plot_influence`                how much each angle moves when one point is left out, per camera
:func:`plot_thumbnails`               target crops, the chosen candidate and the rejected ones marked
:func:`plot_distortions`              each camera's distortion map (Figure 4)
:func:`plot_parallax`                 camera-AHRS parallax against range (Figure 2)
:func:`plot_error_budget`             1-sigma per error source and angle
:func:`plot_posterior_intervals`      the solve's posterior intervals against the analytic 1-sigma
:func:`plot_batch_angles`             angles per camera across sessions (batch index)
====================================  ==================================================================
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from ..estimate.align import point_vectors
from ..estimate.qmethod import azimuth_elevation
from ..geometry.attitude import ANGLES
from .camera_figures import plot_distortion
from .layout import new_figure, panel_grid

__all__ = ["MEASURED", "PREDICTED", "camera_angles", "plot_angular_positions", "plot_angular_errors",
           "plot_residual_quivers", "plot_ahrs_stability", "rtk_sd_axes", "plot_rtk_uncertainty", "plot_distortions",
           "target_ranges_m", "plot_parallax", "plot_batch_angles",
           "LEGEND_MARKERSCALE"]

MEASURED = dict(marker="o", mfc="none", mec="tab:blue", ls="none", ms=7, label="measured (image)")
PREDICTED = dict(marker="x", color="tab:red", ls="none", ms=7, label="predicted (GPS/AHRS + rotation)")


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
    fig = new_figure(6.4, 4.6)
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
    fig, axes = panel_grid(len(cams), 3, 4.2, 3.4, sharey=True)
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


def plot_residual_quivers(sol, arrow_fraction: float = 0.12) -> Figure:
    """Azimuth/elevation residuals (measured minus predicted) of the used points as arrows at the target
    pixel, over the image frame (paper Figure 13). One scale for the whole figure: the same angle draws
    the same length in every panel, the largest residual ``arrow_fraction`` of a panel's width, and the red
    key arrow below each frame gives that scale in degrees; the axes hold every arrow.
    A systematic pattern (all arrows alike, a swirl, growth towards the edge) would point at a model
    error; random directions are what a good alignment looks like."""
    cams = list(sol.cameras.values())
    used = {c.id: c.points[c.points["used"].astype(bool)] for c in cams}
    largest = max([float(np.nanmax(np.hypot(p["d_azimuth_deg"].to_numpy(float), p["d_elevation_deg"].to_numpy(float)),
                                    initial=0.0)) for p in used.values()] + [0.0])
    largest = largest if np.isfinite(largest) and largest > 0 else 0.1
    key_deg = _nice(largest)
    fig, axes = panel_grid(len(cams), 3, 4.4, 3.9)
    for ax, cam in zip(axes, cams):
        p, intr = used[cam.id], cam.observations.intrinsics
        px_per_deg = arrow_fraction * intr.width / largest          # this panel's pixels per degree of residual
        u, v = p["u_px"].to_numpy(float), p["v_px"].to_numpy(float)
        du = p["d_azimuth_deg"].to_numpy(float) * px_per_deg       # azimuth right = +u
        dv = -p["d_elevation_deg"].to_numpy(float) * px_per_deg    # elevation up = -v
        ax.add_patch(_frame(intr))
        ax.quiver(u, v, du, dv, angles="xy", scale_units="xy", scale=1, color="tab:blue", width=0.006)
        ax.plot(u, v, ".", color="k", ms=3)
        pad = 0.04 * intr.width
        y_key = intr.height + 3 * pad                                 # key arrow below the frame
        x1 = key_deg * px_per_deg
        ax.annotate("", xy=(x1, y_key), xytext=(0.0, y_key),
                    arrowprops=dict(arrowstyle="-|>", color="tab:red", lw=1.5, shrinkA=0, shrinkB=0))
        ax.text(x1 + pad, y_key, f"{key_deg:g} deg", color="tab:red", fontsize=9, va="center")
        tips_u, tips_v = np.r_[u + du, -0.5, intr.width - 0.5], np.r_[v + dv, -0.5, y_key + pad]
        ax.set(xlim=(np.nanmin(tips_u) - pad, np.nanmax(tips_u) + pad),
               ylim=(np.nanmax(tips_v) + pad, np.nanmin(tips_v) - pad),
               xlabel="u (px)", ylabel="v (px)", title=f"{cam.id}: {len(p)} points")
        ax.set_aspect("equal")
    fig.suptitle(f"Residuals, measured - predicted: one scale for every camera (red arrow = {key_deg:g} deg)",
                 fontsize=10)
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
    fig = new_figure(10, 7.2)
    axes = fig.subplots(3, 1, sharex=True)
    every = max(1, int(np.ceil(len(acq) / 20)))          # at most about 20 window labels
    for k, a in enumerate(acq.itertuples(index=False)):
        w = slice(int(np.searchsorted(t, _dt64(a.start), "left")), int(np.searchsorted(t, _dt64(a.end), "right")))
        x = _minutes(t[w], t0)
        colour = "tab:blue" if a.used else "tab:red"
        for ax, name in zip(axes, ("heading", "pitch", "roll")):
            y = ahrs[f"{name}_deg"].to_numpy(float)[w]
            if name == "heading":
                y = (y - y[0] + 180.0) % 360.0 - 180.0
            ax.plot(x, y - np.mean(y), lw=0.6, color=colour)
        if len(x) and (k % every == 0 or not a.used):
            axes[0].annotate(a.id, (np.mean(x), 1.0), xycoords=("data", "axes fraction"), xytext=(0, 2),
                             textcoords="offset points", ha="center", va="bottom", fontsize=7, color=colour)
    for ax, name in zip(axes, ("heading", "pitch", "roll")):
        ax.set_ylabel(f"{name} (deg)")
        ax.grid(alpha=0.3)
    fig.supylabel("sample minus its window's mean", fontsize=10)
    axes[-1].set_xlabel("time since the first acquisition (min); blue used, red rejected")
    fig.suptitle("AHRS stability in each acquisition window (labels: acquisition ids)", fontsize=11)
    return fig


def rtk_sd_axes(pos) -> tuple[tuple[str, str, str], tuple[str, str, str]]:
    """The sd columns of a ``PosSolution`` in the file's own frame and their axis names: ``(sdn_m, sde_m,
    sdu_m), (n, e, u)`` for an llh file, ``(sdx_m, sdy_m, sdz_m), (x, y, z)`` (ECEF) for an xyz file."""
    if pos.layout == "llh":
        return ("sdn_m", "sde_m", "sdu_m"), ("n", "e", "u")
    return ("sdx_m", "sdy_m", "sdz_m"), ("x", "y", "z")


#: the RTK figure's legend draws its 2.5-pt dots this many times larger, to be seen
LEGEND_MARKERSCALE = 3.0


def plot_rtk_uncertainty(sol) -> Figure:
    """RTK-reported 1-sigma of the target position per epoch, the file's own sd columns in its own frame
    (n, e, u for an llh file; cm; paper Figure 8), the acquisition windows shaded (green used, red
    rejected), float epochs marked, the quality gate dashed (it tests the largest ECEF-axis sd)."""
    tgt = sol.session.target
    ep = tgt.epochs
    t = _dt64(ep["time"])
    acq = sol.acquisitions
    t0 = _dt64(acq["start"].min())
    x = _minutes(t, t0)
    fixed = ep["Q"].to_numpy() == 1
    fig = new_figure(10, 3.9)
    ax = fig.subplots()
    columns, axes_names = rtk_sd_axes(tgt)
    groups = []        # columns equal at every epoch share one series (else one hides the other)
    for col, name in zip(columns, axes_names):
        sd = ep[col].to_numpy(float)
        same = next((g for g in groups if np.array_equal(g[0], sd, equal_nan=True)), None)
        if same is None:
            groups.append((sd, [name]))
        else:
            same[1].append(name)
    for k, (sd, names) in enumerate(groups):
        label = " = ".join(f"sd{n}" for n in names) + (" (equal)" if len(names) > 1 else "")
        ax.plot(x[fixed], 100 * sd[fixed], ".", ms=2.5, color=f"C{k}", label=label)
        if (~fixed).any():
            ax.plot(x[~fixed], 100 * sd[~fixed], "x", ms=4, color=f"C{k}")
    if (~fixed).any():
        # the legend scales markers by LEGEND_MARKERSCALE (for the 2.5-pt dots): this one is drawn at 4 pt
        ax.plot([], [], "x", ms=4 / LEGEND_MARKERSCALE, color="0.3", label="x: not fixed (ignored)")
    for a in acq.itertuples(index=False):
        ax.axvspan(_minutes(a.start, t0), _minutes(a.end, t0),
                   color="tab:green" if a.used else "tab:red", alpha=0.15, lw=0)
    ax.axhline(100 * sol.session.quality.max_rtk_sd_m, color="k", ls="--", lw=1,
               label="quality gate (largest ECEF-axis sd)")
    ax.set_yscale("log")
    _plain_log_ticks(ax.yaxis)
    ax.set(xlabel="time since the first acquisition (min); shaded: windows (green used, red rejected)",
           ylabel="target RTK sd (cm)",
           title=f"RTK auto-estimated uncertainty of the target ({', '.join(axes_names)} as in {Path(tgt.path).name})")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), markerscale=LEGEND_MARKERSCALE)
    return fig


# ------------------------------------------------------------------------------------ images, optics


def plot_distortions(sol) -> Figure:
    """Each camera's distortion map (paper Figure 4), drawn by ``camera_figures.plot_distortion`` with its
    colour bar of the shift (px)."""

    ids = list(sol.cameras)
    fig, axes = panel_grid(len(ids), 2, 6.0, 4.9)
    for ax, cid in zip(axes, ids):
        plot_distortion(sol.session.intrinsics[cid], ax=ax, colorbar=True)
        ax.set_title(f"{cid}: {ax.get_title().splitlines()[-1]}" if ax.get_title() else cid, fontsize=9)
    fig.suptitle("Lens distortion: arrows from the ideal pinhole to the observed pixel (not to scale), "
                 "colours and contours: the shift (px)", fontsize=10)
    return fig


def target_ranges_m(cam) -> np.ndarray:
    """Distances (m) from the camera to the target of its used points."""
    o = cam.observations
    return np.linalg.norm(o.target_ecef_m - o.camera_ecef_m, axis=1)


def plot_parallax(sol, lever_arm_m=1.0, bubble_m: float = 160.0) -> Figure:
    """Parallax angle ``atan(separation / range)`` between a camera's and the AHRS's line of sight to an
    object, against range (paper Figure 2). ``lever_arm_m``: the camera-AHRS separation (m), one number
    or ``{camera id: m}``; it is not in the session. The parallax depends on the separation and the range
    only, so cameras with the same separation share one curve (said in the legend). Each camera's IFOV
    (dotted) shows below which range the parallax exceeds one pixel; the calibration ranges and the paper's
    "bubble" (``bubble_m``, 160 m: the minimum separation between aircraft that must be guaranteed, the range
    below which an obstacle is already a collision risk) are marked."""
    ranges = np.geomspace(1.0, 10_000.0, 400)
    fig = new_figure(8.2, 4.8)
    ax = fig.subplots()
    cams = list(sol.cameras.values())
    arms = {c.id: float(lever_arm_m.get(c.id, 1.0) if isinstance(lever_arm_m, dict) else lever_arm_m) for c in cams}
    by_arm = {}
    for cid, arm in arms.items():
        by_arm.setdefault(arm, []).append(cid)
    for k, (arm, ids) in enumerate(by_arm.items()):
        who = ", ".join(ids) + (" (one curve: same separation)" if len(ids) > 1 else "")
        ax.plot(ranges, np.degrees(np.arctan(arm / ranges)), color="k" if len(by_arm) == 1 else f"C{k}", lw=2,
                ls=("-", "--", "-.", ":")[k % 4], label=f"parallax, separation {arm:g} m: {who}")
    by_ifov = {}
    for cam in cams:
        by_ifov.setdefault(round(cam.observations.intrinsics.ifov_deg, 3), []).append(cam)
    for k, (ifov, group) in enumerate(by_ifov.items()):
        colour = f"C{k}"
        ax.axhline(ifov, color=colour, ls=":", lw=1.2, label=f"{', '.join(c.id for c in group)} IFOV {ifov:.3f} deg")
        r = np.concatenate([target_ranges_m(c) for c in group])
        if len(r):
            ax.axvspan(r.min(), r.max(), color=colour, alpha=0.10, lw=0)
        for c in group:   # where this camera's parallax equals its IFOV
            ax.plot([arms[c.id] / np.tan(np.radians(ifov))], [ifov], "o", color=colour, ms=5)
    ax.axvline(bubble_m, color="k", ls="--", lw=1,
               label=f"bubble {bubble_m:g} m: the minimum separation between aircraft (paper)")
    ax.text(bubble_m * 1.08, 0.8, f"bubble {bubble_m:g} m", transform=ax.get_xaxis_transform(), fontsize=8)
    ax.set(xscale="log", yscale="log")
    _plain_log_ticks(ax.xaxis)
    _plain_log_ticks(ax.yaxis)
    ax.set(xlabel="range to object (m); shaded: calibration target ranges; dots: parallax = IFOV",
           ylabel="parallax (deg)", title="Parallax of each camera with respect to the AHRS")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="lower left")   # below the curve, clear of the bubble line's label
    return fig


# ------------------------------------------------------------------------------------------------ batch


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
    fig = new_figure(max(4.0, 3.2 * len(cam_ids)), 7.5)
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
