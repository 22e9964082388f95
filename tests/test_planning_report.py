"""The planning report: `boresight plan --report DIR` executes notebooks/planning.ipynb once (IR camera of
the paper, non-default error model) and the HTML is checked for its sections, figures, tables, errors."""

import base64
import json
import re
from html.parser import HTMLParser
from pathlib import Path

import nbformat
import numpy as np
import pytest

from boresight.cli import main
from boresight.errors import InputError
from boresight.planning.single import fov_table, recommended_distance_m, rtk_sigma_m
from boresight.reports.planning_report import (
    PLANNING_NOTEBOOK,
    TABLE2_FORMATS,
    run_planning_report,
)
from boresight.reports.runner import notebook_path

pytestmark = pytest.mark.slow  # end to end (docs/testing.md: make test-fast deselects it)

IR = dict(hfov=24.0, vfov=18.0, ifov=0.075)
DISTANCES = [2.0, 4.0, 5.0, 10.0, 20.0]
POINTS = [8, 15]
SECTIONS = ["Inputs", "Table 2: field of view and IFOV at the target distances", "Recommended target distance",
            "Predicted accuracy at the listed distances and point counts", "Predicted accuracy vs distance",
            "Predicted accuracy vs GPS noise", "Predicted accuracy vs AHRS absolute error (bias)",
            "Predicted accuracy vs number of points",
            "Predicted accuracy vs spread of the points in the field of view", "Which error source dominates",
            "Common-mode errors do not average out", "Recommended target layout", "Model"]
N_FIGURES = 8  # vs distance, GPS, AHRS, points, spread; dominance map; variance shares; layout


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("plan") / "planning"
    argv = ["plan", "--fov-deg", str(IR["hfov"]), str(IR["vfov"]), "--ifov-deg", str(IR["ifov"]),
            "--gps-sigma-mm", "3", "--gps-ppm", "1", "--distances", ",".join(f"{d:g}" for d in DISTANCES),
            "--points", ",".join(map(str, POINTS)), "--ahrs-bias-sigma-deg", "0.1", "0.05", "0.05",
            "--declination-sigma-deg", "0.05", "--spread", "0.9", "--report", str(out),
            "--mc-trials", "200", "--posterior-steps", "200"]     # the checks' sections at a tenth of the default
    assert main(argv) == 0
    return out, (out / "planning.html").read_text(encoding="utf-8")


class _Tables(HTMLParser):
    """Every <table id=...>: {row key (its data-* attribute): {td class: text}}."""

    def __init__(self):
        super().__init__()
        self.tables, self.table, self.row, self.cell = {}, None, None, None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "table" and "id" in a:
            self.table = self.tables.setdefault(a["id"], {})
        elif tag == "tr" and self.table is not None:
            keys = [v for k, v in attrs if k.startswith("data-")]
            self.row = self.table.setdefault(keys[0], {}) if keys else None
        elif tag == "td" and self.row is not None:
            self.cell = a.get("class", "")
            self.row[self.cell] = ""

    def handle_endtag(self, tag):
        if tag == "table":
            self.table = None
        elif tag == "td":
            self.cell = None

    def handle_data(self, data):
        if self.cell is not None:
            self.row[self.cell] += data


def cells(html, table_id):
    parser = _Tables()
    parser.feed(html)
    return parser.tables[table_id]


def test_outputs_are_written_and_nothing_is_left_behind(report):
    out, _ = report
    assert sorted(p.name for p in out.iterdir()) == [".boresight-output", "planning.html", "planning.ipynb"]
    assert not [p for p in out.parent.iterdir() if p.name.endswith(".tmp")]
    nb = nbformat.read(out / "planning.ipynb", as_version=4)
    injected = [c for c in nb.cells if "injected-parameters" in c.metadata.get("tags", [])]
    assert injected and "hfov_deg = 24.0" in injected[0].source and "points = [8, 15]" in injected[0].source
    for c in nb.cells:   # no error, no stream output (warnings) anywhere
        for o in c.get("outputs", []):
            assert o["output_type"] not in ("error", "stream"), o


def test_every_section_and_every_figure_is_there_without_errors(report):
    _, html = report
    headings = re.findall(r"<h2[^>]*>(.*?)<", html)
    assert headings == SECTIONS
    images = re.findall(r'<img[^>]+src="data:image/png;base64,([A-Za-z0-9+/=\s]+)"', html)
    assert len(images) == N_FIGURES
    assert all(base64.b64decode(b)[:8] == b"\x89PNG\r\n\x1a\n" for b in images)
    assert "Traceback" not in html and 'data-mime-type="application/vnd.jupyter.stderr"' not in html
    assert "do not shrink with more points" in html
    assert not re.search(r'src="https?:', html)   # self-contained: figures embedded, no CDN scripts


def test_table2_in_the_html_equals_fov_table(report):
    _, html = report
    rows = cells(html, "table2")
    assert len(rows) == len(DISTANCES)
    for ref in fov_table(IR["hfov"], IR["vfov"], IR["ifov"], DISTANCES):
        row = rows[f"{ref['distance_m']:g}"]
        for key, fmt in TABLE2_FORMATS.items():
            assert row[key] == fmt.format(ref[key]), (key, row[key], ref[key])
            # and the printed value is the number to its printed precision
            assert float(row[key]) == pytest.approx(ref[key], rel=5e-4, abs=5e-4 if key != "ifov_m" else 0)


def test_recommended_distance_and_layout(report):
    _, html = report
    d = recommended_distance_m(rtk_sigma_m(3, 1, 10), IR["ifov"])
    assert f"{d:.2f} m</b>" in html
    layout = cells(html, "layout")
    assert list(layout) == [str(k) for k in range(1, POINTS[0] + 1)]      # 8 points, in carrying order
    right = np.array([float(r["right_m"]) for r in layout.values()])
    down = np.array([float(r["down_m"]) for r in layout.values()])
    half_w = 0.9 * d * np.tan(np.radians(IR["hfov"] / 2))
    assert np.abs(right).max() == pytest.approx(half_w, abs=1e-3)
    assert right[0] < right[1] and down[0] < 0 < down[-1]                 # top row walked left to right
    assert len(cells(html, "predicted")) == len(DISTANCES) * len(POINTS)


def test_notebook_is_kept_without_outputs_and_has_a_parameters_cell():
    nb = json.loads(Path(notebook_path(PLANNING_NOTEBOOK)).read_text())
    code = [c for c in nb["cells"] if c["cell_type"] == "code"]
    assert all(not c["outputs"] and c["execution_count"] is None for c in code)
    assert "parameters" in code[0]["metadata"]["tags"]


def test_bad_parameters_fail_before_a_kernel_starts(tmp_path):
    with pytest.raises(InputError, match="spread"):
        run_planning_report(tmp_path / "r", dict(hfov_deg=48.6, vfov_deg=37.6, ifov_deg=0.041, gps_sigma_mm=3,
                                                 gps_ppm=1, spread=2.0))
    assert not (tmp_path / "r").exists()
