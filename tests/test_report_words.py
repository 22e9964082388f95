"""The words and figures a new reader trips on (issue 22): long tables as a summary and a CSV appendix, no
empty table after "0 of N rejected", the typical/unusual rule over every drawn error, the influence labels
inside their axes, the parallax figure's bubble explained, the RTK legend's marker sizes, the planning
sweeps' legend clear of the panels and the dominance map's distance ticks. Small hand-made inputs: the
functions read only the attributes given here."""

from __future__ import annotations

import csv
from collections import Counter
from types import SimpleNamespace

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402

from boresight.reports.appendix import FIRST_ROWS, long_table_html  # noqa: E402
from boresight.reports.truth import UNUSUAL_Z, truth_html  # noqa: E402


def _rows(n):
    reasons = ["too faint", "moves with the target", "outside the prior"]
    records = [[f"T{k:02d}", f"{k * 1.5:.1f}", reasons[k % 3 if k % 5 else 0]] for k in range(n)]
    rows = [[("text acquisition", r[0]), ("u_px", r[1]), ("reason", r[2])] for r in records]
    return rows, records


def test_long_table_prints_counts_and_first_rows_and_writes_the_whole_csv(tmp_path):
    rows, records = _rows(37)
    html = long_table_html("cands", ["acquisition", "u (px)", "reason"], rows, "Candidates", records=records,
                           csv_name="cands.csv", appendix_dir=tmp_path, reasons=[r[2] for r in records],
                           what=("candidate", "candidates"))
    with open(tmp_path / "cands.csv", newline="", encoding="utf-8") as f:
        back = list(csv.reader(f))
    assert back[0] == ["acquisition", "u (px)", "reason"] and back[1:] == records
    counts = Counter(r[2] for r in records)
    for reason, n in counts.items():
        assert f'<td class="count">{n}</td><td class="reason">{reason}</td>' in html
    first = html[html.index('id="cands-first"'):html.index("</table>", html.index('id="cands-first"'))]
    assert first.count("<tr>") == FIRST_ROWS + 1                     # header + the first rows
    assert (f"37 candidates: how many of each reason (reasons that differ only in their numbers counted together, "
            f"the numbers shown as #), then the first {FIRST_ROWS} below.") in html
    assert 'href="cands.csv"' in html
    whole = html[html.index('<details class="appendix"'):]
    assert whole.count("<tr>") == 37 + 1 and 'id="cands"' in whole


def test_reasons_are_counted_by_kind_without_their_numbers():
    from boresight.reports.appendix import reason_counts_html, reason_kind
    assert reason_kind("edge blur 8.0 px > 5 px: a soft blob, not a disc (coarse fit)") == \
        "edge blur # px > # px: a soft blob, not a disc"
    html = reason_counts_html("c", ["contrast below 6 sigma (SNR 2.8)", "contrast below 6 sigma (SNR 3.1)",
                                    "fit did not converge"], "by reason")
    assert '<td class="count">2</td><td class="reason">contrast below # sigma</td>' in html
    assert html.count("<tr>") == 1 + 2


def test_short_table_is_shown_whole_without_appendix(tmp_path):
    rows, records = _rows(FIRST_ROWS)
    html = long_table_html("cands", ["acquisition", "u (px)", "reason"], rows, "Candidates", records=records,
                           csv_name="cands.csv", appendix_dir=tmp_path, reasons=[r[2] for r in records])
    assert html.startswith('<table id="cands"') and html.count("<tr>") == FIRST_ROWS + 1
    assert "details" not in html and not (tmp_path / "cands.csv").exists()


def _sol(rejected_acq=(), rejected_points=()):
    acq = pd.DataFrame({"id": ["T01", "T02", "T03"], "used": [a not in rejected_acq for a in ("T01", "T02", "T03")],
                        "reason": [("AHRS moving" if a in rejected_acq else None) for a in ("T01", "T02", "T03")]})
    pts = pd.DataFrame({"acquisition": ["T01", "T02", "T03"],
                        "used": [a not in rejected_points for a in ("T01", "T02", "T03")],
                        "reason": [("off the prediction" if a in rejected_points else None) for a in ("T01", "T02",
                                                                                                       "T03")]})
    return SimpleNamespace(acquisitions=acq, cameras={"ir": SimpleNamespace(id="ir", points=pts)})


def test_nothing_rejected_is_a_sentence_not_an_empty_table():
    from boresight.reports.session_report import rejections_html
    html = rejections_html(_sol())
    assert "<table" not in html and 'id="rejections-note"' in html
    assert "0 of 3 acquisitions rejected; 0 points rejected in total" in html
    html = rejections_html(_sol(rejected_acq=("T02",), rejected_points=("T03",)))
    assert '<table id="rejections"' in html and html.count("<tr>") == 1 + 2


# ------------------------------------------------------------------------------- typical / unusual draw

def _truth_case(roll_bias_z: float, yaw_z: float = 0.5):
    sigma = {"yaw": 0.1, "pitch": 0.1, "roll": 0.3}
    truth = {"preset": "paper", "seed": 7, "cameras": {"ir": {"yaw_deg": 10.0, "pitch_deg": -2.0, "roll_deg": 0.5}},
             "ahrs_bias_deg": {"heading": 0.01, "pitch": -0.02, "roll": roll_bias_z * 0.05},
             "noise_model": {"ahrs": {"bias_sigma_deg": [0.1, 0.05, 0.05]}}}
    data = {"cameras": [{"id": "ir", "yaw_deg": 10.0 + yaw_z * 0.1, "pitch_deg": -2.0 - 0.05, "roll_deg": 0.5 + 0.1,
                         "sigma_deg": sigma, "error_budget_deg": {"ahrs_bias": sigma}}]}
    return data, truth


def test_a_drawn_error_beyond_two_sigma_makes_the_draw_unusual():
    data, truth = _truth_case(roll_bias_z=3.06)
    html = truth_html(data, truth)
    assert "Typical draw" not in html and "<b>Unusual draw</b>" in html
    assert "AHRS roll bias drawn at +3.06 sigma" in html           # 0.153 deg against 0.05 deg
    assert '<td class="z fail">+3.06</td>' in html


def test_typical_draw_reports_the_largest_z_over_angles_and_draws():
    data, truth = _truth_case(roll_bias_z=1.8, yaw_z=0.5)
    html = truth_html(data, truth)
    assert "<b>Typical draw</b>" in html
    # largest |z|: the roll bias 1.8 (camera angles: 0.5, 0.5, 0.33; other draws 0.1, 0.4)
    assert "is at most 1.80" in html and 1.8 <= UNUSUAL_Z


# ---------------------------------------------------------------------------------------------- figures

def _renderer(fig):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    canvas = FigureCanvasAgg(fig)          # the report's figures are made without pyplot: no canvas of their own
    canvas.draw()
    return canvas.get_renderer()


def _inside(fig, artist, ax) -> bool:
    r = _renderer(fig)
    a, b = artist.get_window_extent(r), ax.get_window_extent(r)
    return a.x0 >= b.x0 - 0.5 and a.x1 <= b.x1 + 0.5 and a.y0 >= b.y0 - 0.5 and a.y1 <= b.y1 + 0.5


def test_influence_labels_stay_inside_the_axes():
    from boresight.reports.uncertainty_figures import plot_influence
    n = 12
    infl = np.full((n, 3), 0.001)
    infl[0] = [0.009, 0.001, 0.002]            # the largest yaw at the first point, roll at the last: both ends
    infl[-1] = [0.002, 0.003, 0.03]
    infl[-2, 1] = 0.02
    pts = pd.DataFrame({"acquisition": [f"T{k + 27:02d}" for k in range(n)], "used": True,
                        "influence_deg": list(infl)})
    sol = SimpleNamespace(cameras={"ir": SimpleNamespace(id="ir", points=pts)})
    fig = plot_influence(sol)
    ax = fig.axes[0]
    labels = [t for t in ax.texts if t.get_text().startswith("T")]
    assert {t.get_text().splitlines()[0] for t in labels} == {"T27", "T37", "T38"}
    for t in labels:
        assert _inside(fig, t, ax), t.get_text()


def _obs(ifov_deg, ranges_m):
    tgt = np.c_[np.asarray(ranges_m, float), np.zeros(len(ranges_m)), np.zeros(len(ranges_m))]
    return SimpleNamespace(intrinsics=SimpleNamespace(ifov_deg=ifov_deg), target_ecef_m=tgt,
                           camera_ecef_m=np.zeros_like(tgt))


def test_parallax_bubble_is_explained_and_clear_of_the_legend():
    from boresight.reports.figures import plot_parallax
    sol = SimpleNamespace(cameras={"pan": SimpleNamespace(id="pan", observations=_obs(0.04, [3.8, 4.2])),
                                   "ir": SimpleNamespace(id="ir", observations=_obs(0.076, [3.9, 4.1]))})
    fig = plot_parallax(sol, lever_arm_m=1.0)
    ax = fig.axes[0]
    leg = ax.get_legend()
    assert any("bubble 160 m: the minimum separation between aircraft" in t.get_text() for t in leg.get_texts())
    r = _renderer(fig)
    label = next(t for t in ax.texts if t.get_text() == "bubble 160 m")
    assert not label.get_window_extent(r).overlaps(leg.get_window_extent(r))


def test_rtk_legend_markers_have_the_plotted_sizes():
    from boresight.reports.figures import LEGEND_MARKERSCALE, plot_rtk_uncertainty
    t = pd.date_range("2026-06-01T10:00:00", periods=40, freq="1s")
    q = np.ones(40, int)
    q[5:9] = 2
    epochs = pd.DataFrame({"time": t, "Q": q, "sdn_m": 0.004, "sde_m": 0.003, "sdu_m": 0.008})
    session = SimpleNamespace(target=SimpleNamespace(epochs=epochs, layout="llh", path="target.pos"),
                              quality=SimpleNamespace(max_rtk_sd_m=0.02))
    acq = pd.DataFrame({"id": ["T01"], "start": [t[2]], "end": [t[30]], "used": [True]})
    fig = plot_rtk_uncertainty(SimpleNamespace(session=session, acquisitions=acq))
    ax = fig.axes[0]
    plotted_x = {ln.get_markersize() for ln in ax.lines if ln.get_marker() == "x" and len(ln.get_xdata())}
    handles = dict(zip([t.get_text() for t in ax.get_legend().get_texts()], ax.get_legend().legend_handles))
    assert handles["x: not fixed (ignored)"].get_markersize() == pytest.approx(plotted_x.pop())
    assert handles["sdn"].get_markersize() == pytest.approx(2.5 * LEGEND_MARKERSCALE)


def _planning_model():
    from boresight.planning import single as P
    inp = P.planning_inputs(hfov_deg=24.0, vfov_deg=18.0, ifov_deg=0.075, gps_sigma_mm=3.0, gps_ppm=1.0)
    return P, inp["model"], inp["recommended_distance_m"]


def test_planning_sweep_legend_covers_no_panel():
    from boresight.reports.planning_report import overlay_checks, plot_sweep
    P, model, d = _planning_model()
    sw = P.sweep(model, "ahrs_bias_sigma_deg", np.geomspace(0.005, 1.0, 12), distance_m=d, points=15)
    fig = plot_sweep(sw, xlabel="AHRS absolute error, each axis (deg)", mark=0.1)
    x = np.array([0.01, 0.1, 1.0])
    mc = {"values": x, "n_trials": 50, "mc_sd_deg": sw["total_deg"][[1, 6, 11]],
          "mc_sd_se_deg": 0.05 * sw["total_deg"][[1, 6, 11]], "parted": np.zeros((3, 3), bool)}
    overlay_checks(fig, mc)
    assert all(ax.get_legend() is None for ax in fig.axes) and len(fig.legends) == 1
    r = _renderer(fig)
    box = fig.legends[0].get_window_extent(r)
    assert not any(box.overlaps(ax.get_window_extent(r)) for ax in fig.axes[:3])
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "total" in labels and "Monte Carlo sd (50 trials)" in labels


def test_dominance_map_distance_axis_has_plain_ticks():
    from boresight.reports.planning_report import plot_dominance_map
    P, model, d = _planning_model()
    fig = plot_dominance_map(P.dominance_map(model, np.geomspace(1.0, 30.0, 12), [6, 15]))
    ax = fig.axes[0]
    _renderer(fig)
    lo, hi = ax.get_xlim()
    shown = [t.get_text() for t, v in zip(ax.get_xticklabels(), ax.get_xticks()) if lo <= v <= hi]
    assert {"1", "2", "5", "10", "20"} <= set(shown)
