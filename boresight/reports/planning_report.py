"""The planning report: ``planning.ipynb`` executed with papermill -> ``planning.html``, and the figures and
HTML tables it shows (the numbers come from :mod:`boresight.planning`)."""

from __future__ import annotations

import numpy as np

from ..estimate import error_model
from ..geometry.attitude import ANGLES
from ..planning.single import common_mode_names, planning_inputs
from .html import escape, table
from .runner import run_notebook

__all__ = ["PLANNING_NOTEBOOK", "PLANNING_OUTPUTS", "SOURCE_COLOURS", "plot_sweep",
           "plot_dominance_map", "plot_variance_shares", "plot_layout", "html_table", "table2_html",
           "predicted_html", "budget_html", "layout_html", "plan_title", "run_planning_report", "overlay_checks",
           "checks_html",
           "plot_camera_views", "pod_layout_html", "pod_sigma_html", "headings_html", "sweep_legend",
           "plot_log_ticks"]

PLANNING_NOTEBOOK = "planning.ipynb"
PLANNING_OUTPUTS = (PLANNING_NOTEBOOK, "planning.html")    # planning.html last: it is what a reader opens
#: colour of each error source in the planning figures: the source table's (``Source.colour``)
SOURCE_COLOURS = {s.name: s.colour for s in error_model.SOURCES}


def _label(name: str) -> str:
    return error_model.source(name).label


def _colour(name: str) -> str:
    return error_model.source(name).colour


# ---------------------------------------------------------------------------------------- figures

def plot_sweep(sw: dict, *, xlabel: str, logx: bool = True, logy: bool = True, mark=None, title: str = ""):
    """Three panels (yaw, pitch, roll): the total 1-sigma (black) and each source's (coloured) vs the
    swept input; ``mark`` draws a vertical line (e.g. the chosen value)."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(11, 3.4), sharey=True, constrained_layout=True)
    x = sw["values"]
    floor = 1e-4 * sw["total_deg"].max()           # below: round-off of an exactly zero contribution
    for j, (ax, a) in enumerate(zip(axes, ANGLES)):
        ax.plot(x, sw["total_deg"][:, j], color="k", lw=2.4, label="total")
        for k in error_model.source_names():
            y = np.where(sw["by_source_deg"][k][:, j] > floor, sw["by_source_deg"][k][:, j], np.nan)
            if np.any(np.isfinite(y)):
                ax.plot(x, y, color=_colour(k), lw=1.3, label=_label(k))
        if mark is not None:
            ax.axvline(mark, color="0.4", ls="--", lw=1)
        ax.set_xscale("log" if logx else "linear")
        ax.set_yscale("log" if logy else "linear")
        ax.set_title(a)
        ax.set_xlabel(xlabel)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("predicted 1-sigma (deg)")
    sweep_legend(fig, axes)
    if title:
        fig.suptitle(title, fontsize=11)
    return fig


def sweep_legend(fig, axes) -> None:
    """One legend for the three panels of a sweep, below them (outside every axes: it covers no curve and no
    Monte Carlo marker): every label drawn in any panel, once; it replaces the one drawn before."""
    legend = {}
    for ax in axes:                                   # every source plotted in any panel, once
        for h, lab in zip(*ax.get_legend_handles_labels()):
            legend.setdefault(lab, h)
        if ax.get_legend() is not None:
            ax.get_legend().remove()
    for old in list(fig.legends):
        old.remove()
    fig.legend(legend.values(), legend.keys(), fontsize=8, loc="outside lower center", ncol=min(4, len(legend)))


def plot_log_ticks(axis) -> None:
    """A log axis ticked at 1, 2 and 5 x 10^k, labelled as plain numbers (not only 10^0 and 10^1)."""
    from matplotlib.ticker import FormatStrFormatter, LogLocator, NullFormatter
    axis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    axis.set_major_formatter(FormatStrFormatter("%g"))
    axis.set_minor_formatter(NullFormatter())


def plot_dominance_map(dm: dict, *, recommended_distance_m=None):
    """Distance x number of points, coloured by the dominant error source; contours of the total
    1-sigma (deg, root-sum-square of yaw, pitch, roll)."""
    import matplotlib.pyplot as plt
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.patches import Patch

    d, p = dm["distances_m"], dm["points"]
    de = np.sqrt(d[1:] * d[:-1])
    de = np.r_[d[0] ** 2 / de[0], de, d[-1] ** 2 / de[-1]]                    # log-centred cell edges
    pe = np.arange(len(p) + 1) - 0.5
    names = error_model.source_names()
    cmap = ListedColormap([_colour(k) for k in names])
    fig, ax = plt.subplots(figsize=(8, 4.2), constrained_layout=True)
    ax.pcolormesh(de, pe, dm["dominant"], cmap=cmap, norm=BoundaryNorm(np.arange(len(names) + 1) - 0.5, len(names)),
                  alpha=0.75)
    total = np.sqrt((dm["total_deg"] ** 2).sum(-1))
    cs = ax.contour(d, np.arange(len(p)), total, colors="k", linewidths=0.8,
                    levels=np.unique(np.round(np.geomspace(total.min(), total.max(), 6), 3)))
    ax.clabel(cs, fontsize=8, fmt="%.3g")
    if recommended_distance_m is not None:
        ax.axvline(recommended_distance_m, color="k", ls="--", lw=1)
    ax.set_xscale("log")
    plot_log_ticks(ax.xaxis)
    ax.set_yticks(np.arange(len(p)), [str(n) for n in p])
    ax.set_xlabel("target distance (m)")
    ax.set_ylabel("number of target points")
    present = sorted(set(dm["dominant"].ravel().tolist()))
    handles = [Patch(color=_colour(names[i]), alpha=0.75, label=_label(names[i])) for i in present]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1), fontsize=8, title="dominant source",
              title_fontsize=8)
    ax.set_title("dominant error source; contours: total 1-sigma (deg, rss of yaw, pitch, roll)", fontsize=10)
    return fig


def plot_variance_shares(shares: dict, distances_m):
    """Stacked bars: share of each source in the variance of yaw, pitch, roll at each distance."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(11, 3.4), sharey=True, constrained_layout=True)
    x = np.arange(len(distances_m))
    for j, (ax, a) in enumerate(zip(axes, ANGLES)):
        bottom = np.zeros(len(x))
        for k in error_model.source_names():
            h = shares[k][:, j]
            if shares[k].max() > 1e-6:
                ax.bar(x, h, bottom=bottom, color=_colour(k), label=_label(k), width=0.7)
            bottom += h
        ax.set_xticks(x, [f"{v:g}" for v in distances_m])
        ax.set_xlabel("target distance (m)")
        ax.set_title(a)
        ax.set_ylim(0, 1)
    axes[0].set_ylabel("share of the variance")
    axes[-1].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1))
    return fig


def plot_layout(layout: list[dict], hfov_deg, vfov_deg, ifov_deg, distance_m, frame_px=None):
    """The target grid in the image frame (pixels from the principal point, pinhole with focal length
    1 / IFOV_rad), numbered and joined in the carrying order; the frame is the full FOV, or the camera's
    real frame ``frame_px`` = (width, height) px when given (a session's camera)."""
    import matplotlib.pyplot as plt

    f_px = 1.0 / np.radians(ifov_deg)
    hw, hh = f_px * np.tan(np.radians(hfov_deg) / 2), f_px * np.tan(np.radians(vfov_deg) / 2)
    if frame_px is not None:
        hw, hh = frame_px[0] / 2, frame_px[1] / 2
    u = np.array([r["u_px"] for r in layout])
    v = np.array([r["v_px"] for r in layout])
    fig, ax = plt.subplots(figsize=(7, 7 * hh / hw + 0.6), constrained_layout=True)
    ax.add_patch(plt.Rectangle((-hw, -hh), 2 * hw, 2 * hh, fill=False, lw=1.5, color="k"))
    ax.plot(u, v, color="0.6", lw=1, zorder=1)
    ax.scatter(u, v, s=260, color="tab:blue", zorder=2)
    for r in layout:
        ax.text(r["u_px"], r["v_px"], str(r["point"]), color="w", ha="center", va="center", fontsize=9,
                fontweight="bold", zorder=3)
    ax.plot(0, 0, "k+", ms=12)
    ax.set_xlim(-1.05 * hw, 1.05 * hw)
    ax.set_ylim(1.05 * hh, -1.05 * hh)                                       # image rows grow downwards
    ax.set_aspect("equal")
    ax.set_xlabel("right of the principal point (px)")
    ax.set_ylabel("down from the principal point (px)")
    ax.set_title(f"target positions in the image, in the carrying order (distance {distance_m:.2f} m; "
                 f"the frame is {2 * hw:.0f} x {2 * hh:.0f} px)", fontsize=10)
    return fig


# ------------------------------------------------------------------------------------ HTML tables

def html_table(table_id, columns, rows, caption, row_key=None):
    """columns: [(key, header, format)]; each cell ``<td class=key>``; rows are dicts."""
    cells = [[(k, escape(fmt.format(r[k]) if r[k] is not None else "")) for k, _, fmt in columns] for r in rows]
    fmt = {k: f for k, _, f in columns}
    attrs = None
    if row_key:
        attrs = [f'data-{row_key}="{escape(fmt.get(row_key, "{}").format(r[row_key]))}"' for r in rows]
    return table(table_id, [h for _, h, _ in columns], cells, caption, attrs)


#: printed formats of Table 2 (metres)
TABLE2_FORMATS = {"distance_m": "{:g}", "width_m": "{:.3f}", "height_m": "{:.3f}", "ifov_m": "{:.3e}"}


def table2_html(rows) -> str:
    """Paper Table 2 for the parameters: ``<table id="table2">``, one ``<tr data-distance_m>`` per distance."""
    cols = [("distance_m", "distance (m)", TABLE2_FORMATS["distance_m"]),
            ("width_m", "FOV width (m)", TABLE2_FORMATS["width_m"]),
            ("height_m", "FOV height (m)", TABLE2_FORMATS["height_m"]),
            ("ifov_m", "IFOV length (m)", TABLE2_FORMATS["ifov_m"])]
    return html_table("table2", cols, rows, "Linear dimensions of the FOV and of one IFOV at each distance",
                       row_key="distance_m")


def predicted_html(rows) -> str:
    """Predicted 1-sigma per (distance, points): ``<table id="predicted">``, rows ``data-row="d/N"``."""
    flat = [{**r, "dominant": _label(r["dominant_source"]), "row": f"{r['distance_m']:g}/{r['points']}"}
            for r in rows]
    cols = ([("distance_m", "distance (m)", "{:g}"), ("points", "points", "{:d}")]
            + [(f"sigma_{a}_deg", f"1-sigma {a} (deg)", "{:.4f}") for a in ANGLES]
            + [("dominant", "dominant source", "{}")])
    return html_table("predicted", cols, flat, "Predicted 1-sigma (deg) at the listed distances and point counts",
                       row_key="row")


def budget_html(r: dict) -> str:
    """Error budget per source (1-sigma deg, yaw pitch roll) of one row of
    :func:`boresight.planning.single.predict_sigma` (one distance and point count)."""
    distance_m, points = r["distance_m"], r["points"]
    rows = [{"source": _label(k), "kind": "common-mode" if k in common_mode_names() else "per point",
             **{a: r["sigma_by_source_deg"][k][j] for j, a in enumerate(ANGLES)}} for k in error_model.source_names()]
    rows.append({"source": "total", "kind": "", **{a: r[f"sigma_{a}_deg"] for a in ANGLES}})
    cols = [("source", "source", "{}"), ("kind", "kind", "{}")] + [(a, f"1-sigma {a} (deg)", "{:.4f}")
                                                                    for a in ANGLES]
    return html_table("budget", cols, rows, f"Error budget at {distance_m:.2f} m with {points} points")


def layout_html(layout) -> str:
    """Target positions in metres (``<table id="layout">``), in the carrying order."""
    cols = [("point", "point", "{:d}"), ("right_m", "right (m)", "{:+.3f}"), ("down_m", "down (m)", "{:+.3f}"),
            ("range_m", "range (m)", "{:.3f}"), ("az_deg", "azimuth (deg)", "{:+.2f}"),
            ("el_deg", "elevation (deg)", "{:+.2f}")]
    return html_table("layout", cols, layout, "Target positions on the plane perpendicular to the optical axis "
                       "(offsets from the axis; cam frame: right = y, down = z)", row_key="point")



def plan_title(parameters: dict, session: str | None = None) -> str:
    """The planning page's title: the session and its cameras (``Boresight test plan: jan (pan, ir)``), a pod
    given camera by camera (``... cameras pan, ir``), or ``... single camera FOV 48.6 x 37.6 deg, IFOV 0.0404
    deg`` when there is no pod."""
    ids = [c["id"] for c in parameters.get("cameras") or []]
    if session:
        return f"Boresight test plan: {session}" + (f" ({', '.join(ids)})" if ids else "")
    if ids:
        return f"Boresight test plan: cameras {', '.join(ids)}"
    return (f"Boresight test plan: single camera FOV {parameters['hfov_deg']:.1f} x {parameters['vfov_deg']:.1f} "
            f"deg, IFOV {parameters['ifov_deg']:.3g} deg")


def run_planning_report(out, parameters: dict, *, timeout_s: float | None = 600, session: str | None = None):
    """Execute planning.ipynb with papermill (``parameters`` = the notebook's parameters, see
    :func:`boresight.planning.single.planning_inputs`) and write ``out/planning.html`` (code hidden, figures
    embedded, titled by :func:`plan_title` with ``session``'s name) and the executed ``out/planning.ipynb``
    (staging folder, atomic moves). Returns the path of planning.html. A failing cell raises ``InputError``
    (bad parameter) or ``ReportError``."""
    planning_inputs(**parameters)                                       # fail fast, before a kernel starts
    title = plan_title(parameters, session)
    return run_notebook(PLANNING_NOTEBOOK, parameters, out, "planning.html", PLANNING_OUTPUTS,
                        timeout_s=timeout_s, title=title)


# ----------------------------------------------------------- simulation checks, the pod, the headings
# (the numbers come from boresight.planning.checks and boresight.planning.pod)

def overlay_checks(fig, mc: dict | None = None, posterior: dict | None = None, *, scale: float = 1.0):
    """Draw on :func:`plot_sweep`'s figure (panels yaw, pitch, roll) the Monte Carlo sd at each checked value
    with +-1 standard error of that sd (open circles, red where it parts from the analytic curve by more
    than :data:`boresight.planning.checks.PART_SD` of them) and the emcee posterior 1-sigma of one simulated
    session (diamonds, same convention); ``scale`` multiplies the checked values (the sweep's x unit)."""
    axes = fig.axes[:3]
    for check, key, marker, name in ((mc, "mc_sd", "o", "Monte Carlo sd"), (posterior, "posterior_sd", "D",
                                                                           "posterior 1-sigma")):
        if check is None:
            continue
        x = np.asarray(check["values"], float) * scale
        label = name + (f" ({check['n_trials']} trials)" if "n_trials" in check else " (one session)")
        for j, ax in enumerate(axes):
            y, e, bad = check[f"{key}_deg"][:, j], check[f"{key}_se_deg"][:, j], check["parted"][:, j]
            ax.errorbar(x[~bad], y[~bad], yerr=e[~bad], fmt=marker, ms=5, mfc="w", mec="k", ecolor="k", capsize=2,
                        zorder=5, label=label)
            if bad.any():
                ax.errorbar(x[bad], y[bad], yerr=e[bad], fmt=marker, ms=6, mfc="w", mec="tab:red", ecolor="tab:red",
                            capsize=2, zorder=6, label=f"{name}: parts from the analytic curve")
    sweep_legend(fig, axes)
    return fig


def checks_html(mc: dict | None, posterior: dict | None = None, *, label: str, unit: str = "",
                scale: float = 1.0) -> str:
    """One paragraph under a sweep: what the Monte Carlo (and posterior) points are and whether they agree
    with the analytic curve within :data:`~boresight.planning.checks.PART_SD` of their standard errors, or
    where they part."""
    from ..planning.checks import PART_SD, parted

    if mc is None and posterior is None:
        return "<p>Monte Carlo and posterior checks are off (--mc-trials 0, --posterior-steps 0).</p>"
    parts, text = [], []
    if mc is not None:
        text.append(f"Points: the sd of each angle over {mc['n_trials']} simulated sessions of the layout at each of "
                    f"{len(mc['values'])} values (every error source drawn, solved by the same estimator: "
                    "the error model's chain, no images), with +-1 standard error of that sd.")
        parts += parted(mc, label=label, unit=unit, scale=scale)
    if posterior is not None:
        text.append(f"Diamonds: the emcee posterior 1-sigma of one simulated session at each of "
                    f"{len(posterior['values'])} distances ({posterior['n_steps']} steps, common-mode sources as "
                    "nuisance parameters), +-1 standard error from the chain's effective sample size.")
        parts += ["posterior: " + p for p in parted(posterior, label=label, unit=unit, scale=scale)]
    if parts:
        text.append(f"<b>The simulation and the analytic curve part (beyond {PART_SD:g} standard errors)</b> at: "
                    + escape("; ".join(parts)) + ". There the first-order propagation misses a non-linearity: "
                    "trust the simulation.")
    else:
        text.append(f"They agree with the analytic curve within {PART_SD:g} standard errors everywhere.")
    return "<p>" + " ".join(text) + "</p>"


def plot_camera_views(pod: dict):
    """Each pod camera's view of the planned positions (:func:`boresight.planning.pod.plan_pod`): its frame
    in pixels (u right, v down), the positions it sees numbered, coloured by the camera they were laid out
    for."""
    import matplotlib.pyplot as plt

    cams = pod["cameras"]
    ncol = min(len(cams), 3)
    nrow = -(-len(cams) // ncol)
    aspect = max(c["height"] / c["width"] for c in cams)
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 4.2 * nrow * aspect + 0.8), squeeze=False,
                             constrained_layout=True)
    designers = list(dict.fromkeys(t["designed_for"] for t in pod["targets"]))
    colours = {d: f"C{k}" for k, d in enumerate(designers)}
    for ax, c in zip(axes.ravel(), cams):
        ax.add_patch(plt.Rectangle((-0.5, -0.5), c["width"], c["height"], fill=False, lw=1.5, color="k"))
        for p, u, v in zip(c["points"], c["u_px"], c["v_px"]):
            ax.scatter(u, v, s=170, color=colours[pod["targets"][p - 1]["designed_for"]], zorder=2)
            ax.text(u, v, str(p), color="w", ha="center", va="center", fontsize=7, fontweight="bold", zorder=3)
        ax.set_xlim(-0.05 * c["width"], 1.05 * c["width"])
        ax.set_ylim(1.05 * c["height"], -0.05 * c["height"])
        ax.set_aspect("equal")
        ax.set_title(f"{c['id']}: sees {len(c['points'])} positions (needs {c['min_points']})", fontsize=9)
        ax.set_xlabel("u (px)")
        ax.set_ylabel("v (px)")
    for ax in axes.ravel()[len(cams):]:
        ax.set_visible(False)
    handles = [plt.Line2D([], [], marker="o", ls="", color=colours[d], label=f"laid out for {d}") for d in designers]
    fig.legend(handles=handles, loc="outside lower center", ncol=len(designers), fontsize=8)
    return fig


def hangar_words(pod: dict) -> str:
    """The hangar the pod plan is laid in, and which of it is assumed (``pod["hangar"]``)."""
    h = pod["hangar"]
    lo, hi = h["target_height_m"]
    assumed = [k for k in ("floor_m", "target_height_m", "room_m") if k not in h["stated"]]
    text = (f"The floor {h['floor_m']:g} m below the reference camera, the target's stands reaching {lo:g} to "
            f"{hi:g} m above it, {h['room_m']:g} m free ahead. Every position is inside that band and room.")
    if assumed:
        text += (f" **Assumed** (not stated: {', '.join(assumed)}): state them in session.toml `[hangar]` or with "
                 "`--floor-m`, `--target-height-m`, `--room-m`.")
    c = pod.get("distance_choice")
    if c:
        text += (f" The distance, {c['distance_m']:.2f} m, is the shortest at which every camera's worst angle is "
                 f"within {c['within']:.0%} of the best its layout in this hangar reaches up to the room.")
    return text


def plot_hangar_side(pod: dict):
    """The hangar seen from the side (``pod["hangar"]``): the floor, the band of reachable heights, the free
    room, the cameras' projection centre and every planned position (its distance ahead, body x, against its
    height above the floor), coloured by the camera it was laid out for."""
    import matplotlib.pyplot as plt

    h = pod["hangar"]
    lo, hi = h["target_height_m"]
    xs = [t["x_m"] for t in pod["targets"]]
    xmax = max(max(xs), h["room_m"]) * 1.08
    fig, ax = plt.subplots(figsize=(8.0, 3.2), constrained_layout=True)
    ax.axhspan(lo, hi, color="C2", alpha=0.12, label=f"reachable heights {lo:g}-{hi:g} m")
    ax.axhline(0.0, color="k", lw=2)
    ax.text(0.01 * xmax, 0.02 * max(hi, h["floor_m"]), "floor", va="bottom", fontsize=8)
    ax.axvline(h["room_m"], color="C3", ls="--", lw=1, label=f"free room {h['room_m']:g} m")
    ax.plot([0], [h["floor_m"]], marker="s", ms=9, color="k", ls="", label="cameras")
    designers = list(dict.fromkeys(t["designed_for"] for t in pod["targets"]))
    for k, d in enumerate(designers):
        ts = [t for t in pod["targets"] if t["designed_for"] == d]
        ax.scatter([t["x_m"] for t in ts], [t["height_above_floor_m"] for t in ts], s=30, color=f"C{k}",
                   label=f"positions laid out for {d}", zorder=3)
    ax.set_xlim(-0.03 * xmax, xmax)
    ax.set_ylim(-0.1, max(hi, h["floor_m"]) * 1.25)
    ax.set_xlabel("ahead of the cameras (m, body x)")
    ax.set_ylabel("height above the floor (m)")
    ax.set_title(f"side view: {len(pod['targets'])} positions at {pod['distance_m']:.2f} m", fontsize=9)
    ax.legend(fontsize=7, loc="upper left", ncol=2)
    return fig


def pod_layout_html(pod: dict) -> str:
    """The positions to mark on the floor (``<table id="pod_layout">``, ``data-point``): from the reference
    camera's projection centre, distance, azimuth, elevation, and body-frame x, y, z."""
    rows = [{**t, "seen": " ".join(t["seen_by"])} for t in pod["targets"]]
    cols = [("point", "point", "{:d}"), ("designed_for", "laid out for", "{}"),
            ("distance_m", "distance (m)", "{:.3f}"),
            ("azimuth_deg", "azimuth (deg)", "{:+.2f}"), ("elevation_deg", "elevation (deg)", "{:+.2f}"),
            ("x_m", "x (m)", "{:+.3f}"), ("y_m", "y (m)", "{:+.3f}"), ("z_m", "z (m)", "{:+.3f}"),
            *([("height_above_floor_m", "height above the floor (m)", "{:.2f}")] if pod.get("hangar") else []),
            ("seen", "seen by", "{}")]
    return html_table("pod_layout", cols, rows, "Target positions from the projection centre of "
                      f"{pod['reference_camera']} (body frame: x nose, y right, z down; azimuth from the nose, "
                      "positive right; elevation positive up), in the carrying order", row_key="point")


def pod_sigma_html(pod: dict) -> str:
    """Predicted 1-sigma of every camera and every relative rotation (``<table id="pod_sigma">``, ``data-row``)."""
    rows = [{"row": c["id"], "points": str(c["n_points"]), **{a: c["sigma_deg"][a] for a in ANGLES}}
            for c in pod["cameras"]]
    rows += [{"row": f"{r['to']} from {r['from']}", "points": "", **{a: r["sigma_deg"][a] for a in ANGLES}}
             for r in pod["relative"]]
    cols = [("row", "camera or pair", "{}"), ("points", "points seen", "{}")] + [
        (a, f"1-sigma {a} (deg)", "{:.4f}") for a in ANGLES]
    return html_table("pod_sigma", cols, rows, "Predicted 1-sigma of each camera and of each camera-to-camera "
                      "rotation (the errors the cameras share cancel in it)", row_key="row")


def headings_html(headings: list[dict]) -> str:
    """How many sessions on different headings reach the target yaw 1-sigma, per camera
    (:func:`boresight.planning.pod.headings_to_reach`), with the caveat."""
    items = []
    for c in headings:
        h = c["headings"]
        reach = (f"<b>{h['headings']} session(s)</b> on different headings reach it" if h["headings"] is not None
                 else "<b>no number of headings</b> reaches it: the part that does not average is "
                 f"{h['floor_deg']:.4f} deg")
        items.append(f"<li>{escape(c['id'])}: yaw 1-sigma {h['sigma_yaw_deg']:.4f} deg from one session, of which the "
                     f"AHRS heading bias {h['heading_part_deg']:.4f} deg; {reach}.</li>")
    target = headings[0]["headings"]["required_yaw_sigma_deg"]
    return (f"<p>Target yaw 1-sigma {target:g} deg, assuming the AHRS heading bias averages down like 1/sqrt(k) over "
            "k sessions on different headings (combined with <code>boresight combine</code>) and nothing else does:"
            f"</p><ul>{''.join(items)}</ul><p>A constant AHRS bias in the <i>body</i> frame repeats in every session "
            "unless the aircraft is re-levelled and re-headed: it averages down only when the bias depends on the "
            "heading.</p>")


