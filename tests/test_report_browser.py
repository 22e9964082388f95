"""Reports as a reader sees them, in headless Chromium: the faults session's report (and, from
test_report.py, the paper preset's) loaded over HTTP from a local server with a probe that lists every
resource the page fetched, its figures decoded, its title, no table cell reading "nan", the wording of the
counts, a screenshot that is not blank, and `boresight report --pdf`."""

from __future__ import annotations

import json
import os
import re
import subprocess
import tempfile
import threading
from functools import partial
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer

import numpy as np
import pytest

from boresight.reports.pdf import chromium_command, find_chromium

pytestmark = pytest.mark.slow  # end to end (docs/testing.md: make test-fast deselects it)

PROBE = """<script>
window.addEventListener("load", () => {
  const imgs = Array.from(document.images);
  document.body.setAttribute("data-images", imgs.length);
  document.body.setAttribute("data-rendered", imgs.filter(i => i.complete && i.naturalWidth > 0).length);
  document.body.setAttribute("data-title", document.title);
  const res = performance.getEntriesByType("resource").map(e => e.name);
  document.body.setAttribute("data-resources", JSON.stringify(res));
});
</script>"""


def chromium_or_skip():
    path = find_chromium()
    if path is None:
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail("chromium is not installed in CI (.ci/run installs it)")
        pytest.skip("chromium not installed")
    return path


class _Log(SimpleHTTPRequestHandler):
    def log_message(self, *args):   # quiet; requests are counted in .server.paths
        self.server.paths.append(self.path)


def serve(folder):
    """A local HTTP server of ``folder`` on a free port; ``.paths`` lists every path requested."""
    server = ThreadingHTTPServer(("127.0.0.1", 0), partial(_Log, directory=str(folder)))
    server.paths = []
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server


def _attr(dom, name):
    m = re.search(rf'data-{name}="([^"]*)"', dom)
    assert m, f"probe attribute {name} missing: {dom[:300]}"
    return m.group(1).replace("&quot;", '"').replace("&amp;", "&")


def check_page_in_chromium(page, n_figures: int, title: str, tmp_path) -> None:
    """``page`` (report.html) served over HTTP with the probe: every figure decoded, ``title`` shown, the
    page fetched nothing but itself (resource timing and the server's log), the HTML names no external
    src/href, and a screenshot of it is not blank."""
    chromium = chromium_or_skip()
    probed = tmp_path / "probed.html"
    probed.write_text(page.read_text(encoding="utf-8").replace("</body>", PROBE + "</body>"), encoding="utf-8")
    assert not re.search(r'(src|href)=["\']?(https?:)?//', page.read_text(encoding="utf-8"))
    server = serve(tmp_path)
    try:
        url = f"http://127.0.0.1:{server.server_port}/probed.html"
        with tempfile.TemporaryDirectory() as profile:
            dom = subprocess.run(chromium_command(chromium, profile) + ["--virtual-time-budget=10000", "--dump-dom",
                                                                        url],
                                 capture_output=True, text=True, timeout=90).stdout
    finally:
        server.shutdown()
    assert _attr(dom, "images") == str(n_figures) and _attr(dom, "rendered") == str(n_figures)
    assert _attr(dom, "title") == title
    assert json.loads(_attr(dom, "resources")) == [], "the page fetched resources"
    assert [p for p in server.paths if not p.startswith("/favicon")] == ["/probed.html"], server.paths
    png = tmp_path / "shot.png"
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run(chromium_command(chromium, profile) + [f"--screenshot={png}", "--window-size=1200,1600",
                                                              page.as_uri()],
                       capture_output=True, timeout=90, check=True)
    import cv2
    img = cv2.imread(str(png))
    assert img is not None and img.shape[:2] == (1600, 1200)
    assert (np.abs(img.astype(int) - 255).sum(axis=2) > 60).mean() > 0.01, "screenshot is blank"


@pytest.fixture(scope="module")
def faults(tmp_path_factory):
    """The faults preset on a small grid (18 acquisitions, one of each fault), reported with the CLI and
    printed to PDF."""
    from boresight.cli import main
    from boresight.simulate import simulate_session

    chromium_or_skip()
    session = tmp_path_factory.mktemp("faults") / "faults"
    simulate_session(session, preset="faults", seed=1, grid={"pan": (3, 2), "colour": (3, 2), "ir": (3, 2)})
    out = tmp_path_factory.mktemp("out") / "faults"
    try:
        code = main(["report", str(session), "--out", str(out), "--mc", "50", "--posterior-steps", "100",
                     "--quiet", "--pdf", "--require-max-rms-deg", "0.31", "--require-min-points", "12"])
    except SystemExit as exc:                       # a FAIL: exit 3 (cli.exit_codes)
        code = exc.code
    result = json.loads((out / "result.json").read_text())
    assert code == (3 if result["verdict"]["pass"] is False else 0)   # a FAIL exits 3, the report still written
    return {"session": session, "out": out, "html": (out / "report.html").read_text(encoding="utf-8"),
            "result": result}


def test_faults_report_in_chromium(faults, tmp_path):
    from test_report import Page, expected_figures

    page = Page()
    page.feed(faults["html"])
    res = faults["result"]
    assert page.title.startswith(f"Boresight report: {res['session']}, ")
    check_page_in_chromium(faults["out"] / "report.html", expected_figures(len(res["cameras"])), page.title, tmp_path)


def test_faults_tables_say_what_was_rejected(faults):
    """No 'nan' in any cell (a used acquisition has an empty reason), counts in words with their plural."""
    from test_report import Page

    page = Page()
    page.feed(faults["html"])
    for t in page.tables.values():
        for row in t:
            assert all(v.strip().lower() != "nan" for k, v in row.items() if k != "_camera"), row
    acq = page.tables["acquisitions"]
    used = [r for r in acq if r.get("ok") == "yes"]         # class "used ok" on a used acquisition
    assert used and all(r["reason"] == "" for r in used)
    res = faults["result"]
    n_points = sum(c["n_rejected"] for c in res["cameras"])
    n_acq = sum(1 for a in res["acquisitions"] if not a["used"])
    caption = re.search(r"<caption>(\d+ of \d+ acquisitions rejected;[^<]*)</caption>", faults["html"]).group(1)
    assert caption == (f"{n_acq} of {len(res['acquisitions'])} acquisitions rejected; "
                       f"{n_points} point{'s' if n_points != 1 else ''} rejected in total")
    assert "1 points" not in faults["html"] and "1 acquisitions" not in faults["html"]
    faulty = json.loads((faults["session"] / "truth.json").read_text())["faults"]
    listed = re.search(r'id="rejected-summary">(.*?)</ul>', faults["html"], re.S).group(1)
    for ids in (faulty["ahrs_disturbed"], faulty["rtk_float"]):
        for i in ids:
            assert f"acquisition <b>{i}</b>" in listed


def test_faults_sigma_about_the_axes_and_posterior_sampled_here(faults):
    """The sigma table's 1-sigma about each camera's axes are result.json's; without the solve's posterior the
    notebook samples its own (the analytic vs posterior table, corner plots in the figure count)."""
    from test_report import Page

    page = Page()
    page.feed(faults["html"])
    res = faults["result"]
    sigma = {r["_camera"]: r for r in page.tables["sigma"] if r["_camera"]}
    for c in res["cameras"]:
        assert [sigma[c["id"]][f"sigma_{k}_deg"] for k in "xyz"] == [f"{c['sigma_axes_deg'][k]:.4f}" for k in "xyz"]
        assert "posterior" not in c
    assert "posterior" in page.tables and "posterior-solve" not in page.tables


def test_cli_requirements_reach_the_verdict(faults):
    """--require-* options given to `boresight report` (the session states none) judge every camera."""
    res = faults["result"]
    req = res["verdict"]["requirements"]
    assert req["max_rms_deg"] == 0.31 and req["min_points"] == 12 and req["sigma_deg"] is None
    failed = [c["id"] for c in res["cameras"] if c["rms_deg"] > 0.31 or c["n_used"] < 12]
    assert res["verdict"]["cameras_failed"] == failed and res["verdict"]["pass"] is (not failed)
    for c in res["cameras"]:
        assert [k["name"] for k in c["verdict"]["checks"]] == ["rms_deg", "n_used"]
    word = "FAIL" if failed else "PASS"
    assert f"Session <b>{word}</b>" in faults["html"]


def test_pdf_printed(faults):
    pdf = faults["out"] / "report.pdf"
    data = pdf.read_bytes()
    assert data[:5] == b"%PDF-" and len(data) > 100_000
    assert max(int(n) for n in re.findall(rb"/Count (\d+)", data)) >= 5     # a document of pages
    kept = {".boresight-output", ".solve.pickle", ".solve-key.json"}      # the marker, the solve kept for reuse
    assert not [p for p in faults["out"].iterdir() if p.name.startswith(".") and p.name not in kept]


def test_pdf_without_chromium_is_one_line(tmp_path, capsys, monkeypatch):
    from boresight.cli import main

    monkeypatch.setenv("BORESIGHT_CHROMIUM", "no-such-browser")
    (tmp_path / "s").mkdir()
    assert main(["report", str(tmp_path / "s"), "--pdf", "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--pdf: no Chromium found" in err[0]
    assert not (tmp_path / "r").exists()
