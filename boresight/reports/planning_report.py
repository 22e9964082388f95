"""The planning report: ``planning.ipynb`` executed with papermill -> ``planning.html``, and the figures and
HTML tables it shows (the numbers come from :mod:`boresight.planning`)."""

from __future__ import annotations

import numpy as np

from ..estimate import error_model
from ..geometry.attitude import ANGLES
from ..planning import common_mode_names, planning_inputs, predict_sigma
from .html import escape, table
from .runner import run_notebook

__all__ = ["PLANNING_NOTEBOOK", "PLANNING_OUTPUTS", "SOURCE_COLOURS", "plot_sweep",
           "plot_dominance_map", "plot_variance_shares", "plot_layout", "html_table", "table2_html",
           "predicted_html", "budget_html", "layout_html", "run_planning_report"]

PLANNING_NOTEBOOK = "planning.ipynb"
PLANNING_OUTPUTS = (PLANNING_NOTEBOOK, "planning.html")    # planning.html last: it is what a reader opens
#: colour of each error source in the planning figures (a source without one is drawn in olive)
SOURCE_COLOURS = {"target_gps": "tab:blue", "camera_gps": "tab:green", "ahrs_bias": "tab:red",
                  "ahrs_noise": "tab:brown", "declination": "tab:purple", "pixel": "tab:orange",
                  "intrinsics": "tab:gray"}


def _label(name: str) -> str:
    return error_model.source(name).label


def _colour(name: str) -> str:
    return SOURCE_COLOURS.get(name, "tab:olive")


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
    legend = {}
    for ax in axes:                                   # every source plotted in any panel, once
        for h, lab in zip(*ax.get_legend_handles_labels()):
            legend.setdefault(lab, h)
    axes[-1].legend(legend.values(), legend.keys(), fontsize=8, loc="best")
    if title:
        fig.suptitle(title, fontsize=11)
    return fig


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
    ax.set_yticks(np.arange(len(p)), [str(n) for n in p])
    ax.set_xlabel("target distance (m)")
    ax.set_ylabel("number of target points")
    present = sorted(set(dm["dominant"].ravel().tolist()))
    ax.legend(handles=[Patch(color=_colour(names[i]), alpha=0.75, label=_label(names[i])) for i in present], loc="upper left", bbox_to_anchor=(1.01, 1), fontsize=8,
              title="dominant source", title_fontsize=8)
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


def plot_layout(layout: list[dict], hfov_deg, vfov_deg, ifov_deg, distance_m):
    """The target grid in the image frame (pixels from the principal point, pinhole with focal length
    1 / IFOV_rad), numbered and joined in the carrying order; the frame is the full FOV."""
    import matplotlib.pyplot as plt

    f_px = 1.0 / np.radians(ifov_deg)
    hw, hh = f_px * np.tan(np.radians(hfov_deg) / 2), f_px * np.tan(np.radians(vfov_deg) / 2)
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


def budget_html(model: dict, distance_m: float, points: int) -> str:
    """Error budget per source (1-sigma deg, yaw pitch roll) at one distance and point count."""
    r = predict_sigma(**model, distances_m=[distance_m], points=(int(points),))[0]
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



def run_planning_report(out, parameters: dict, *, timeout_s: float | None = 600):
    """Execute planning.ipynb with papermill (``parameters`` = the notebook's parameters, see
    :func:`boresight.planning.planning_inputs`) and write ``out/planning.html`` (code hidden, figures
    embedded) and the executed ``out/planning.ipynb`` (staging folder, atomic moves). Returns the path of
    planning.html. A failing cell raises ``InputError`` (bad parameter) or ``ReportError``."""
    planning_inputs(**parameters)                                       # fail fast, before a kernel starts
    title = (f"Boresight test plan: FOV {parameters['hfov_deg']:g} x {parameters['vfov_deg']:g} deg, "
             f"IFOV {parameters['ifov_deg']:g} deg")
    return run_notebook(PLANNING_NOTEBOOK, parameters, out, "planning.html", PLANNING_OUTPUTS,
                        timeout_s=timeout_s, title=title)
