"""The session report: notebook executed on a simulated session (paper preset, with [requirements] and a
rejected acquisition), HTML checked against result.json, session.toml and truth.json; failures leave no
half-written report; the batch index (date order, moved cameras, failed rows). The page in headless
Chromium: tests/test_report_browser.py."""

from __future__ import annotations

import json
import re
import shutil
import tomllib
from html.parser import HTMLParser

import nbformat
import numpy as np
import pandas as pd
import pytest

from boresight.errors import InputError
from boresight.reports import reuse
from boresight.reports.appendix import APPENDICES
from boresight.reports.batch import index_html
from boresight.reports.runner import notebook_path
from boresight.reports.session_report import NOTEBOOK_NAME, run_report
from boresight.reports.uncertainty_tables import DECIMALS

pytestmark = pytest.mark.slow  # end to end (docs/testing.md: make test-fast deselects it)

SECTIONS = ["Summary", "Simulated session: the truth", "Target angular positions", "Angular error per point",
            "Influence of each point", "Residual vectors",
            "AHRS and RTK stability", "Target detections", "Intrinsics: distortion", "Parallax", "Uncertainty",
            "Relative rotations", "Monte Carlo against the analytic propagation", "Posterior (emcee)", "Provenance"]


def expected_figures(n_cameras: int, solve_posterior: bool = False) -> int:
    # per camera: angular positions, thumbnails, Monte Carlo vs analytic (and, sampled by the notebook, the
    # posterior corner plot); once: errors, influence, quivers, AHRS, RTK, distortion, parallax, budget (and,
    # sampled by the solve, the posterior intervals)
    return (3 + (not solve_posterior)) * n_cameras + 8 + solve_posterior


class Page(HTMLParser):
    """Headings, <img> sources and the cells of every <table id=...> (by row data-camera and cell class)."""

    def __init__(self):
        super().__init__()
        self.headings, self.images, self.tables, self.title = [], [], {}, None
        self._heading = None
        self._in_title = False
        self._table = self._row = self._cell = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag in ("h1", "h2", "h3"):
            self._heading = ""
        elif tag == "title":
            self._in_title, self.title = True, ""
        elif tag == "img":
            self.images.append(a.get("src", ""))
        elif tag == "table" and a.get("id"):
            self._table = self.tables.setdefault(a["id"], [])
        elif tag == "tr" and self._table is not None:
            self._row = {"_camera": a.get("data-camera")}
            self._table.append(self._row)
        elif tag == "td" and self._row is not None:
            self._cell = a.get("class", "").split()[-1] if a.get("class") else ""
            self._row[self._cell] = ""

    def handle_endtag(self, tag):
        if tag == "title":
            self._in_title = False
        if tag in ("h1", "h2", "h3") and self._heading is not None:
            self.headings.append(self._heading.replace("¶", "").strip())
            self._heading = None
        elif tag == "td":
            self._cell = None
        elif tag == "table":
            self._table = self._row = None

    def handle_data(self, data):
        if self._in_title:
            self.title += data
        if self._heading is not None:
            self._heading += data
        if self._cell is not None:
            self._row[self._cell] += data


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    from boresight.simulate import simulate_session

    path = tmp_path_factory.mktemp("report") / "sim"
    simulate_session(path, preset="paper", seed=3, grid={"pan": (3, 2), "colour": (3, 2), "ir": (3, 2)})
    # the AHRS pitch drifts 0.3 deg during the second acquisition: the window must be rejected and shown
    acq = pd.read_csv(path / "acquisitions.csv", dtype=str)
    ahrs = pd.read_csv(path / "ahrs.csv", dtype={"time": str})
    t = pd.to_datetime(ahrs["time"])
    w = ((t >= pd.Timestamp(acq.start[1])) & (t <= pd.Timestamp(acq.end[1]))).to_numpy()
    ahrs.loc[w, "pitch_deg"] += np.linspace(0.0, 0.3, w.sum())
    ahrs.to_csv(path / "ahrs.csv", index=False, float_format="%.4f")
    # requirements every camera meets but one: the IR camera's roll is weakly determined (about 0.3 deg)
    with open(path / "session.toml", "a") as f:
        f.write("\n[requirements]\nsigma_deg = [0.5, 0.5, 0.25]\nmin_points = 4\nnominal_tolerance_deg = 3.0\n")
    return path


@pytest.fixture(scope="module")
def report(session, tmp_path_factory):
    out = tmp_path_factory.mktemp("out") / "sim"
    result = run_report(session, out, mc_trials=100, posterior_steps=200, solve_posterior=True)
    page = Page()
    page.feed((out / "report.html").read_text())
    return {"out": out, "result": result, "page": page, "html": (out / "report.html").read_text()}


def test_outputs_written(report):
    out = report["out"]
    csvs = sorted(p.name for p in out.iterdir() if p.suffix == ".csv")
    kept = [reuse.SOLVE_FILE, reuse.KEY_FILE]                            # the solve, for the next report (reuse.py)
    assert sorted(p.name for p in out.iterdir()) == sorted(["report.html", "result.json", NOTEBOOK_NAME] + csvs + kept)
    assert set(csvs) <= set(APPENDICES) and "files.csv" in csvs        # the session has more than 10 input files
    for name in csvs:                                                    # each appendix linked from the page
        assert f'href="{name}"' in report["html"]
    assert json.loads((out / "result.json").read_text()) == report["result"]
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".")], "staging folder left behind"


def test_sections_and_figures(report):
    page = report["page"]
    for s in SECTIONS:
        assert s in page.headings, f"section {s!r} missing: {page.headings}"
    pngs = [src for src in page.images if src.startswith("data:image/png;base64,")]
    assert len(pngs) == len(page.images) == expected_figures(len(report["result"]["cameras"]), solve_posterior=True)
    assert all(len(src) > 5000 for src in pngs)
    assert not re.search(r'(src|href)=["\']?(https?:)?//', report["html"]), "the report must load nothing"


def test_no_error_output(report):
    nb = nbformat.read(report["out"] / NOTEBOOK_NAME, as_version=4)
    for cell in nb.cells:
        for o in cell.get("outputs", []):
            assert o["output_type"] != "error", o
            assert not (o["output_type"] == "stream" and o["name"] == "stderr"), o["text"]
    assert "Traceback" not in report["html"]
    assert 'class="output_subarea output_stream output_stderr' not in report["html"]
    assert "application/vnd.jupyter.stderr" not in report["html"]


def test_no_code_in_html(report):
    assert "solve_session(" not in report["html"] and "display(" not in report["html"]


def test_summary_equals_result_json(report):
    rows = {r["_camera"]: r for r in report["page"].tables["summary"] if r["_camera"]}
    cams = report["result"]["cameras"]
    assert list(rows) == [c["id"] for c in cams]
    for c in cams:
        row = rows[c["id"]]
        for a in ("yaw", "pitch", "roll"):
            assert row[f"{a}_deg"] == f"{c[f'{a}_deg']:.{DECIMALS['deg']}f}"
            assert row[f"sigma_{a}_deg"] == f"{c['sigma_deg'][a]:.{DECIMALS['sigma']}f}"
        assert row["rms_deg"] == f"{c['rms_deg']:.{DECIMALS['rms']}f}"
        assert int(row["n_used"]) == c["n_used"] and int(row["n_rejected"]) == c["n_rejected"]


def test_title_heading_and_no_nan(report, session):
    """The title names the session, the date of its first acquisition (acquisitions.csv) and the cameras;
    no table cell prints nan."""
    toml = tomllib.loads((session / "session.toml").read_text())
    first = sorted(pd.read_csv(session / "acquisitions.csv", dtype=str)["start"])[0][:10]
    cams = ", ".join(c["id"] for c in toml["cameras"])
    assert report["page"].title == f"Boresight report: {toml['name']}, {first} ({cams})"
    assert report["page"].headings[0] == f"Boresight report: {toml['name']}"
    for t in report["page"].tables.values():
        for row in t:
            assert all(v.strip().lower() != "nan" for k, v in row.items() if k != "_camera"), row
    assert not re.search(r"\bnan\b", visible_text(report["html"]), re.I)


def visible_text(html: str) -> str:
    """The page's text without its style sheets, scripts and embedded images."""
    html = re.sub(r"<(style|script)\b.*?</\1>", " ", html, flags=re.S | re.I)
    return re.sub(r"<[^>]*>", " ", html)


def _f(x, d):
    return f"{x:.{d}f}"


def test_sigma_about_the_axes_and_relative_rotations_equal_result_json(report):
    """The uncertainty table's 1-sigma about each camera's axes and the relative rotations' angles, 1-sigma
    (analytic, Monte Carlo, about the to camera's axes) and each camera's own yaw 1-sigma are result.json's at
    the printed precision; the sentence under them gives the relative yaw 1-sigma below both cameras' (the
    paper pod: AHRS bias and declination dominate each camera's yaw)."""
    d = DECIMALS["uncertainty"]
    res = report["result"]
    cams = {c["id"]: c for c in res["cameras"]}
    sigma = {r["_camera"]: r for r in report["page"].tables["sigma"] if r["_camera"]}
    for cid, c in cams.items():
        for k in "xyz":
            assert sigma[cid][f"sigma_{k}_deg"] == _f(c["sigma_axes_deg"][k], d)
    assert 'id="gimbal-warning"' not in report["html"] and 'id="position-note"' in report["html"]
    rows = [r for r in report["page"].tables["relative"] if "from" in r]
    assert [(r["from"], r["to"]) for r in rows] == [(r["from"], r["to"]) for r in res["relative"]] and len(rows) == 3
    note = re.search(r'id="relative-note">(.*?)</p>', report["html"], re.S).group(1)
    for row, rel in zip(rows, res["relative"]):
        for a in ("yaw", "pitch", "roll"):
            assert row[f"{a}_deg"] == _f(rel[f"{a}_deg"], DECIMALS["deg"])
            assert row[f"sigma_{a}_deg"] == _f(rel["sigma_deg"][a], d)
            assert row[f"mc_sigma_{a}_deg"] == _f(rel["mc_sigma_deg"][a], d)
        for k in "xyz":
            assert row[f"sigma_{k}_deg"] == _f(rel["sigma_axes_deg"][k], d)
        own = [cams[rel[w]]["sigma_deg"]["yaw"] for w in ("from", "to")]
        assert [row["sigma_yaw_from_deg"], row["sigma_yaw_to_deg"]] == [_f(x, d) for x in own]
        assert rel["sigma_deg"]["yaw"] < min(own)                      # the common terms cancel
        assert f"{rel['sigma_deg']['yaw']:.3f} deg for {rel['from']}→{rel['to']}" in note
    assert "smaller than either camera's own yaw 1-sigma" in note and "not below" not in note


def test_posterior_of_the_solve_shown_not_sampled_again(report):
    """solve_posterior: result.json holds each camera's posterior and the posterior table is its numbers (no
    corner plot: the figure count); the notebook sampled nothing of its own."""
    d = DECIMALS["posterior"]
    rows = {(r["_camera"], r["angle"]): r for r in report["page"].tables["posterior-solve"] if r["_camera"]}
    assert "posterior" not in report["page"].tables
    for c in report["result"]["cameras"]:
        post = c["posterior"]
        assert post["n_steps"] == 200
        for a in ("yaw", "pitch", "roll"):
            row = rows[c["id"], a]
            assert row["mean_deg"] == _f(post[a]["mean"], d)
            assert [row["ci68_lo_deg"], row["ci68_hi_deg"]] == [_f(x, d) for x in post[a]["ci68"]]
            assert [row["ci95_lo_deg"], row["ci95_hi_deg"]] == [_f(x, d) for x in post[a]["ci95"]]
            assert row["sigma_deg"] == _f(c["sigma_deg"][a], d)


def test_influence_and_candidates(report):
    """The candidates not taken are listed (or said to be none); influence_deg is in result.json for every used
    point (more than 3 used) and null for the others."""
    html = report["html"]
    assert ('id="rejected-candidates"' in html) != ('id="rejected-candidates-note"' in html)
    for c in report["result"]["cameras"]:
        for p in c["points"]:
            assert (p["influence_deg"] is not None) == (p["used"] and c["n_used"] > 3)


def test_summary_against_nominal(report, session):
    """estimate - nominal_ypr_deg of session.toml, per angle, printed with a sign."""
    nominal = {c["id"]: c["nominal_ypr_deg"] for c in tomllib.loads((session / "session.toml").read_text())["cameras"]}
    rows = {r["_camera"]: r for r in report["page"].tables["summary"] if r["_camera"]}
    for c in report["result"]["cameras"]:
        for a, nom in zip(("yaw", "pitch", "roll"), nominal[c["id"]]):
            assert float(rows[c["id"]][f"{a}_minus_nominal_deg"]) == pytest.approx(c[f"{a}_deg"] - nom, abs=6e-4)


def test_verdict_from_the_requirements(report):
    """[requirements] of session.toml: a camera passes when its sigmas, points and distance from nominal meet
    them (checked here against result.json's own numbers and the stated limits)."""
    res = report["result"]
    assert res["verdict"]["requirements"] == {"sigma_deg": {"yaw": 0.5, "pitch": 0.5, "roll": 0.25},
                                              "max_rms_deg": None, "min_points": 4, "nominal_tolerance_deg": 3.0}
    limits = {"yaw": 0.5, "pitch": 0.5, "roll": 0.25}
    expected_fail = [c["id"] for c in res["cameras"]
                     if any(c["sigma_deg"][a] > lim for a, lim in limits.items()) or c["n_used"] < 4]
    assert expected_fail, "the fixture should make at least one camera fail"
    assert res["verdict"]["pass"] is False and res["verdict"]["cameras_failed"] == expected_fail
    rows = {r["_camera"]: r for r in report["page"].tables["verdict"] if r["_camera"]}
    for c in res["cameras"]:
        failed = c["id"] in expected_fail
        assert (rows[c["id"]].get("fail") if failed else rows[c["id"]].get("pass")) == ("FAIL" if failed else "PASS")
        if failed:
            assert "required" in rows[c["id"]]["checks"]
        names = [k["name"] for k in c["verdict"]["checks"]]
        assert names == ["sigma_yaw_deg", "sigma_pitch_deg", "sigma_roll_deg", "n_used", "nominal_distance_deg"]
    assert report["page"].headings.index("Summary") > 0 and "session-verdict" in report["html"].split("Summary")[0]


def test_truth_section(report, session):
    """Error = estimate - truth.json's angle, z = error / 1-sigma, and the typical/unusual statement that
    follows from them."""
    truth = json.loads((session / "truth.json").read_text())
    rows = {r["_camera"]: r for r in report["page"].tables["truth"] if r["_camera"]}
    zs = []
    for c in report["result"]["cameras"]:
        t = truth["cameras"][c["id"]]
        for a in ("yaw", "pitch", "roll"):
            err = c[f"{a}_deg"] - t[f"{a}_deg"]
            z = err / c["sigma_deg"][a]
            zs.append(abs(z))
            assert float(rows[c["id"]][f"error_{a}_deg"]) == pytest.approx(err, abs=6e-4)
            assert float(rows[c["id"]][f"z_{a}"]) == pytest.approx(z, abs=6e-3)
    draws = {r["what"]: r for r in report["page"].tables["draws"] if "what" in r}
    bias = truth["ahrs_bias_deg"]["heading"] / truth["noise_model"]["ahrs"]["bias_sigma_deg"][0]
    assert float(draws["AHRS heading bias"]["z"]) == pytest.approx(bias, abs=6e-3)
    # typical only when every |z| is within 2: the camera angles' and every drawn error's
    zs += [abs(float(r["z"])) for r in draws.values()]
    verdict = re.search(r'id="truth-verdict"><b>(\w+) draw', report["html"]).group(1)
    assert verdict == ("Unusual" if max(zs) > 2 else "Typical")


def test_rejected_list_under_the_summary(report):
    listed = re.search(r'<ul class="rejected" id="rejected-summary">(.*?)</ul>', report["html"], re.S).group(1)
    for a in report["result"]["acquisitions"]:
        if not a["used"]:
            assert f"acquisition <b>{a['id']}</b> (every camera)" in listed
    rejected_acq = {a["id"] for a in report["result"]["acquisitions"] if not a["used"]}
    for c in report["result"]["cameras"]:
        for p in c["points"]:
            if not p["used"] and p["acquisition"] not in rejected_acq:
                assert f"point <b>{p['acquisition']}</b> of {c['id']}" in listed


def test_acquisitions_rtk_sd_as_the_pos_file_states_it(report, session):
    """The RTK sd columns are the .pos file's own (sdn, sde, sdu), rms over each window's fixed epochs."""
    lines = [ln for ln in (session / "gnss" / "target.pos").read_text().splitlines() if ln and not ln.startswith("%")]
    pos = pd.DataFrame([ln.split() for ln in lines]).iloc[:, [0, 1, 5, 7, 8, 9]]
    pos.columns = ["date", "time", "Q", "sdn", "sde", "sdu"]
    t = pd.to_datetime(pos["date"] + " " + pos["time"], format="%Y/%m/%d %H:%M:%S.%f")
    acq = pd.read_csv(session / "acquisitions.csv", dtype=str)
    rows = {r["acquisition"]: r for r in report["page"].tables["acquisitions"] if "acquisition" in r}
    for a in acq.itertuples():
        w = (t >= pd.Timestamp(a.start)) & (t <= pd.Timestamp(a.end)) & (pos["Q"] == "1")
        for axis in ("n", "e", "u"):
            rms_cm = 100 * np.sqrt(np.mean(pos.loc[w, f"sd{axis}"].astype(float) ** 2))
            assert float(rows[a.id][f"target_sd{axis}_cm"]) == pytest.approx(rms_cm, abs=0.006)


def test_provenance_lists_every_file(report):
    files = {r["file"]: r["sha256"] for r in report["page"].tables["files"] if "file" in r}
    assert files == report["result"]["files"]
    prov = {r["key"]: r["value"] for r in report["page"].tables["provenance"] if "key" in r}
    assert prov["declination source"] == report["result"]["declination"]["source"]
    assert report["result"]["software"]["version"] in prov["software"]


def test_rejections_table_lists_every_rejected_point(report):
    rows = [r for r in report["page"].tables["rejections"] if "camera" in r]
    listed = {(r["camera"], r["acquisition"]) for r in rows}
    assert any(r["camera"] == "all" and "pitch drift" in r["reason"] for r in rows), rows
    for c in report["result"]["cameras"]:
        for p in c["points"]:
            if not p["used"]:
                assert (c["id"], p["acquisition"]) in listed
    for a in report["result"]["acquisitions"]:
        if not a["used"]:
            assert ("all", a["id"]) in listed


@pytest.fixture(scope="module")
def nadir_pod(tmp_path_factory):
    """Two cameras, pan looking forward and colour near nadir (pitch -88), targets at 3 m and 8 m, a poor
    camera survey (both camera positions estimated) and a cluttered scene (two target-like discs in every
    image, the antenna on a pole, blur, low contrast): candidates rejected near the target. Solved here,
    without a kernel."""
    import dataclasses

    from boresight.estimate.pipeline import solve_session
    from boresight.estimate.serialise import result_dict
    from boresight.simulate import PAPER_CAMERAS, simulate_session

    path = tmp_path_factory.mktemp("nadir") / "s"
    nadir = dataclasses.replace(PAPER_CAMERAS[1], ypr_deg=(12.0, -88.0, 4.0))
    simulate_session(path, preset="two-distance", seed=5, cameras=(PAPER_CAMERAS[0], nadir), grid=(3, 2),
                     camera_survey_sigma_m=0.03, n_lookalikes=2, pole=True, blur_sigma_px=1.5, contrast=0.3,
                     backgrounds=("gradient", "clutter"))
    sol = solve_session(path, estimate_position=True)
    return sol, result_dict(sol)


def test_nadir_warning_and_position_block(nadir_pod):
    """The camera near nadir is flagged under the sigma table (its row marked) with its 1-sigma about its own
    axes; the 6-DoF table holds result.json's position block in mm and each angle's 1-sigma with and without
    the position; the relative rotation of the pair is compared about the to camera's axes, not in 3-2-1
    angles."""
    from boresight.reports.uncertainty_tables import position_html, relative_html, uncertainty_html

    sol, res = nadir_pod
    html = uncertainty_html(sol) + position_html(sol) + relative_html(sol)
    page = Page()
    page.feed(html)
    warning = re.search(r'id="gimbal-warning">(.*?)</div>', html, re.S).group(1)
    assert "<b>colour</b> is near nadir" in warning and "<b>pan</b>" not in warning
    assert 'data-camera="colour" class="gimbal"' in html and 'data-camera="pan" class="gimbal"' not in html
    d = DECIMALS["uncertainty"]
    sigma = {r["_camera"]: r for r in page.tables["sigma"] if r["_camera"]}
    pos = {r["_camera"]: r for r in page.tables["position"] if r["_camera"]}
    for c in res["cameras"]:
        ax = c["sigma_axes_deg"]
        assert [sigma[c["id"]][f"sigma_{k}_deg"] for k in "xyz"] == [_f(ax[k], d) for k in "xyz"]
        assert f"x (optical axis) {ax['x']:.3f}, y {ax['y']:.3f}, z {ax['z']:.3f} deg" in warning or c["id"] == "pan"
        p, row = c["position"], pos[c["id"]]
        for k, off, sd in zip("xyz", p["offset_body_m"], p["sigma_body_m"]):
            assert row[f"offset_{k}_mm"] == _f(1000 * off, DECIMALS["mm"])
            assert row[f"sigma_{k}_mm"] == _f(1000 * sd, DECIMALS["mm"])
        for a in ("yaw", "pitch", "roll"):
            assert row[f"sigma_{a}_deg"] == _f(c["sigma_deg"][a], d)
            assert row[f"sigma_{a}_without_deg"] == _f(p["sigma_deg_without_position"][a], d)
    note = re.search(r'id="relative-note">(.*?)</p>', html, re.S).group(1)
    rel = res["relative"][0]
    assert "pan→colour the 3-2-1 angles are ill-conditioned" in note and "smaller than" not in note
    assert ", ".join(f"{k} {rel['sigma_axes_deg'][k]:.3f}" for k in "xyz") in note


def test_influence_and_thumbnail_figures(nadir_pod):
    """One influence panel per camera, its title naming the point that moves an angle most (result.json's
    influence_deg); the thumbnails' legend line under the mosaic; candidate labels from their reasons."""
    from boresight.reports.thumbnails import candidate_label, plot_thumbnails
    from boresight.reports.uncertainty_figures import plot_influence

    sol, res = nadir_pod
    fig = plot_influence(sol)
    panels = [ax for ax in fig.axes if ax.get_visible()]
    assert len(panels) == len(res["cameras"])
    for ax, c in zip(panels, res["cameras"]):
        pts = [p for p in c["points"] if p["influence_deg"] is not None]
        acq, angle, v = max(((p["acquisition"], a, abs(x)) for p in pts for a, x in p["influence_deg"].items()),
                            key=lambda t: t[2])
        assert ax.get_title() == f"{c['id']}: largest {acq}, {angle} {v:.3f} deg"
    legend = plot_thumbnails(sol.cameras["pan"])._supxlabel.get_text()
    assert legend.startswith("green +: the chosen candidate")
    assert candidate_label("static background: at the same pixel in several images while the target moved") == "bg"
    assert candidate_label("not explained by the session's rotation (1.08 deg from the predicted direction)") == "rot"
    assert candidate_label("contrast below 6 sigma (SNR 3.1)") == "snr"
    assert candidate_label("7.1 sigma from the predicted pixel (gate 5)") == "far"
    assert candidate_label("something new") == "other"


def test_rejected_candidates_marked_and_listed(nadir_pod):
    """Every candidate not taken (not chosen, not at the point's pixel) is one row of the collapsible table with
    its reason and short label; those inside a crop are red circles on the thumbnails, named on the legend."""
    from matplotlib.patches import Circle

    from boresight.reports.session_report import rejected_candidates_html
    from boresight.reports.thumbnails import CANDIDATE_LABELS, candidate_label, plot_thumbnails

    sol, _ = nadir_pod
    html = rejected_candidates_html(sol)
    page = Page()
    page.feed(html)
    rows = [r for r in page.tables["rejected-candidates"] if "camera" in r]
    expected = []
    for c in sol.cameras.values():
        pixel = {p.acquisition: (p.u_px, p.v_px) for p in c.points.itertuples()}
        for acq, verdicts in c.identification.candidates.items():
            for cand, verdict in verdicts:
                u, v = pixel[acq]
                if verdict != "chosen" and not np.hypot(cand.u_px - u, cand.v_px - v) <= 1.0:
                    expected.append((c.id, acq, f"{cand.u_px:.1f}", f"{cand.v_px:.1f}", verdict))
    assert expected and [(r["camera"], r["acquisition"], r["u_px"], r["v_px"], r["reason"]) for r in rows] == expected
    assert all(r["label"] == candidate_label(r["reason"]) for r in rows)
    assert html.startswith('<p class="note" id="rejected-candidates-head"><b>Rejected target candidates</b>: '
                           f"{len(rows)} candidates in ")
    circles, labels = 0, set()
    for c in sol.cameras.values():
        fig = plot_thumbnails(c)
        circles += sum(isinstance(p, Circle) for p in fig.axes[0].patches)
        legend = fig._supxlabel.get_text()
        labels |= {k for k in CANDIDATE_LABELS if f"{k} = " in legend}
    assert circles > 0 and labels <= {r["label"] for r in rows} and labels


def test_parameters_cell_defaults_to_demo():
    nb = nbformat.read(notebook_path(NOTEBOOK_NAME), as_version=4)
    tagged = [c for c in nb.cells if "parameters" in c.metadata.get("tags", [])]
    assert len(tagged) == 1
    assert 'session = "sessions/demo"' in tagged[0].source
    assert all(not c.get("outputs") for c in nb.cells if c.cell_type == "code"), "notebook kept with outputs"
    # nothing depends on the source tree: an installed package has no repository around it
    assert all("__file__" not in c.source and "parents[" not in c.source for c in nb.cells)


def test_failed_report_leaves_nothing(tmp_path, session):
    bad = tmp_path / "bad"
    shutil.copytree(session, bad)
    (bad / "ahrs.csv").write_text("time,heading_deg,pitch_deg,roll_deg\nnot a time,1,2,3\n")
    out = tmp_path / "reports" / "bad"
    with pytest.raises(InputError, match="ahrs.csv"):
        run_report(bad, out, mc_trials=0)
    assert not out.exists()
    assert list((tmp_path / "reports").iterdir()) == []


def test_cell_errors_become_one_line_library_errors():
    from papermill.exceptions import PapermillExecutionError

    from boresight.errors import SolveError
    from boresight.reports.runner import ReportError, execution_error

    err = execution_error(PapermillExecutionError(3, 5, "src", "SolveError", "camera ir: only 2 usable points", []))
    assert isinstance(err, SolveError) and str(err) == "camera ir: only 2 usable points"
    err = execution_error(PapermillExecutionError(3, 5, "src", "KeyError", "'x'\n more", []))
    assert isinstance(err, ReportError) and str(err) == "report notebook failed in cell 5: KeyError: 'x' more"


def _moved(result, camera, d_yaw_deg):
    out = json.loads(json.dumps(result))
    for c in out["cameras"]:
        if c["id"] == camera:
            c["yaw_deg"] += d_yaw_deg
    return out


def _dated(result, day):
    out = json.loads(json.dumps(result))
    for a in out["acquisitions"]:
        a["start"] = day + a["start"][10:]
    return out


def test_index_html_order_moved_and_failures(report):
    """Sessions in date order; a camera whose yaw changed by 10 sigma of the difference is 'moved' with its
    z; an unchanged one is not; a failed session is one row with its reason."""
    res = report["result"]
    cam = res["cameras"][0]
    s_yaw = np.sqrt(2 * cam["covariance_deg2"][0][0])                 # sigma of the difference of two sessions
    rows = [{"name": "march", "session": "m", "ok": True, "result": _dated(_moved(res, cam["id"], 10 * s_yaw),
                                                                             "2026-03-01"), "error": None},
            {"name": "january", "session": "j", "ok": True, "result": _dated(res, "2026-01-10"), "error": None},
            {"name": "broken", "session": "b", "ok": False, "result": None, "error": "x: bad"}]
    from boresight.reports.batch import ordered
    rows = ordered(rows)
    assert [r["name"] for r in rows] == ["january", "march", "broken"]
    html = index_html(rows)
    page = Page()
    page.feed(html)
    assert len(page.images) == 1 and page.images[0].startswith("data:image/png;base64,")
    cells = page.tables["sessions"]
    failed = [r for r in cells if r.get("failed") == "not reported"]
    assert len(failed) == 1 and failed[0]["reason"] == "x: bad"
    assert 'colspan="10"' in html
    assert sum(1 for r in cells if r.get("ok") == "reported") == 2 * len(res["cameras"])
    march = {r["camera"]: r for r in cells if r.get("ok") == "reported" and r["session"] == "march"}
    assert march[cam["id"]]["change"].startswith("moved (z +10.0 / ")
    for other in res["cameras"][1:]:
        assert "moved" not in march[other["id"]]["change"] and "z +0.0 / +0.0 / +0.0" in march[other["id"]]["change"]
    assert 'href="january/report.html"' in html and "2026-01-10" in html
    assert "1 camera moved" in html


def test_cli_exit_codes(tmp_path, capsys):
    from boresight.cli import main

    assert main(["report", str(tmp_path / "missing"), "--out", str(tmp_path / "r")]) == 2
    assert "session folder not found" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["batch", str(tmp_path / "missing"), "--out", str(tmp_path / "b"), "--jobs", "1"])
    assert exc.value.code == 1
    err = capsys.readouterr().err
    assert "missing: " in err and "InputError" not in err
    assert "session folder not found" in (tmp_path / "b" / "index.html").read_text()


def test_opens_in_chromium(report, tmp_path):
    """The paper-preset page in headless Chromium: every figure decoded, the title, no network request,
    nothing blank (tests/test_report_browser.py holds the helpers and the faults page)."""
    from test_report_browser import check_page_in_chromium
    check_page_in_chromium(report["out"] / "report.html",
                           expected_figures(len(report["result"]["cameras"]), solve_posterior=True),
                           report["page"].title, tmp_path)


def test_simulate_help_lists_every_preset(capsys):
    from boresight.cli import main
    from boresight.simulate import PRESETS

    with pytest.raises(SystemExit):
        main(["simulate", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for name in PRESETS:
        assert f"{name} = " in text, name
