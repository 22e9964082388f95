"""The session report: notebook executed on a simulated session, HTML checked against result.json, the
page opened in headless Chromium; failures leave no half-written report; the batch index."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import tempfile
from html.parser import HTMLParser

import nbformat
import numpy as np
import pandas as pd
import pytest

from boresight.errors import InputError
from boresight.reports.batch import index_html
from boresight.reports.runner import notebook_path
from boresight.reports.session_report import DECIMALS, NOTEBOOK_NAME, run_report

SECTIONS = ["Summary", "Target angular positions", "Angular error per point", "Residual vectors",
            "AHRS and RTK stability", "Target detections", "Intrinsics: distortion", "Parallax", "Uncertainty",
            "Monte Carlo against the analytic propagation", "Posterior (emcee)"]


def expected_figures(n_cameras: int) -> int:
    # per camera: angular positions, thumbnails, Monte Carlo vs analytic, posterior corner plot;
    # once: errors, quivers, AHRS, RTK, distortion, parallax, budget
    return 4 * n_cameras + 7


class Page(HTMLParser):
    """Headings, <img> sources and the cells of every <table id=...> (by row data-camera and cell class)."""

    def __init__(self):
        super().__init__()
        self.headings, self.images, self.tables = [], [], {}
        self._heading = None
        self._table = self._row = self._cell = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag in ("h1", "h2", "h3"):
            self._heading = ""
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
        if tag in ("h1", "h2", "h3") and self._heading is not None:
            self.headings.append(self._heading.replace("¶", "").strip())
            self._heading = None
        elif tag == "td":
            self._cell = None
        elif tag == "table":
            self._table = self._row = None

    def handle_data(self, data):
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
    return path


@pytest.fixture(scope="module")
def report(session, tmp_path_factory):
    out = tmp_path_factory.mktemp("out") / "sim"
    result = run_report(session, out, mc_trials=300, posterior_steps=400)
    page = Page()
    page.feed((out / "report.html").read_text())
    return {"out": out, "result": result, "page": page, "html": (out / "report.html").read_text()}


def test_outputs_written(report):
    out = report["out"]
    assert sorted(p.name for p in out.iterdir()) == sorted(["report.html", "result.json", NOTEBOOK_NAME])
    assert json.loads((out / "result.json").read_text()) == report["result"]
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".")], "staging folder left behind"


def test_sections_and_figures(report):
    page = report["page"]
    for s in SECTIONS:
        assert s in page.headings, f"section {s!r} missing: {page.headings}"
    pngs = [src for src in page.images if src.startswith("data:image/png;base64,")]
    assert len(pngs) == len(page.images) == expected_figures(len(report["result"]["cameras"]))
    assert all(len(src) > 5000 for src in pngs)
    assert 'src="http' not in report["html"], "the report must load nothing from the network"


def test_no_error_output(report):
    nb = nbformat.read(report["out"] / NOTEBOOK_NAME, as_version=4)
    for cell in nb.cells:
        for o in cell.get("outputs", []):
            assert o["output_type"] != "error", o
            assert not (o["output_type"] == "stream" and o["name"] == "stderr"), o["text"]
    assert "Traceback" not in report["html"]
    assert 'data-mime-type="application/vnd.jupyter.stderr"' not in report["html"]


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


def test_parameters_cell_defaults_to_demo():
    nb = nbformat.read(notebook_path(NOTEBOOK_NAME), as_version=4)
    tagged = [c for c in nb.cells if "parameters" in c.metadata.get("tags", [])]
    assert len(tagged) == 1
    assert 'session = "sessions/demo"' in tagged[0].source
    assert all(not c.get("outputs") for c in nb.cells if c.cell_type == "code"), "notebook kept with outputs"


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


def test_index_html_lists_failures(report):
    rows = [{"name": "a", "session": "a", "ok": True, "result": report["result"], "error": None},
            {"name": "b", "session": "b", "ok": True, "result": report["result"], "error": None},
            {"name": "broken", "session": "broken", "ok": False, "result": None, "error": "InputError: x: bad"}]
    page = Page()
    page.feed(index_html(rows))
    assert len(page.images) == 1 and page.images[0].startswith("data:image/png;base64,")
    cells = page.tables["sessions"]
    assert any(r.get("reason") == "InputError: x: bad" for r in cells)
    assert sum(1 for r in cells if r.get("ok") == "ok") == 2 * len(report["result"]["cameras"])
    assert 'href="a/report.html"' in index_html(rows)


def test_cli_exit_codes(tmp_path, capsys):
    from boresight.cli import main

    assert main(["report", str(tmp_path / "missing"), "--out", str(tmp_path / "r")]) == 2
    assert "session folder not found" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["batch", str(tmp_path / "missing"), "--out", str(tmp_path / "b"), "--jobs", "1"])
    assert exc.value.code == 1
    assert "missing: InputError" in capsys.readouterr().err
    assert "session folder not found" in (tmp_path / "b" / "index.html").read_text()


def _chromium():
    return shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")


def _chromium_args(profile):
    return [_chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
            "--disable-background-networking", "--disable-component-update", "--disable-sync",
            "--disable-dev-shm-usage", f"--user-data-dir={profile}", "--hide-scrollbars"]


PROBE = """<script>
window.addEventListener("load", () => {
  const imgs = Array.from(document.images);
  document.body.setAttribute("data-images", imgs.length);
  document.body.setAttribute("data-rendered", imgs.filter(i => i.complete && i.naturalWidth > 0).length);
});
</script>"""


def test_opens_in_chromium(report, tmp_path):
    if _chromium() is None:
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail("chromium is not installed in CI (.ci/run installs it)")
        pytest.skip("chromium not installed")
    # a copy of the page with a probe that counts the decoded images once the page has loaded
    probed = tmp_path / "probed.html"
    probed.write_text(report["html"].replace("</body>", PROBE + "</body>"))
    with tempfile.TemporaryDirectory() as profile:
        dom = subprocess.run(_chromium_args(profile) + ["--virtual-time-budget=10000", "--dump-dom",
                                                        probed.as_uri()],
                             capture_output=True, text=True, timeout=60).stdout
    n = expected_figures(len(report["result"]["cameras"]))
    assert f'data-images="{n}"' in dom and f'data-rendered="{n}"' in dom, dom[:300]
    png = tmp_path / "shot.png"
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run(_chromium_args(profile) + [f"--screenshot={png}", "--window-size=1200,1600",
                                                  (report["out"] / "report.html").as_uri()],
                       capture_output=True, timeout=60, check=True)
    import cv2
    img = cv2.imread(str(png))
    assert img is not None and img.shape[:2] == (1600, 1200)
    assert (np.abs(img.astype(int) - 255).sum(axis=2) > 60).mean() > 0.01, "screenshot is blank"
