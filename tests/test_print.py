"""The session report as it prints (issue 22): the demo session (paper preset, seed 16) on at most 10 A4 pages
and the cluttered one on at most 14, printed by headless Chromium with the page's print style sheet; the long
tables printed as their summary, whole in the CSV appendices next to the report. Slow: two simulated sessions
solved, reported and printed (a few minutes on two cores)."""

from __future__ import annotations

import csv
import os
import re

import pytest

from boresight.reports.pdf import find_chromium, print_pdf
from boresight.reports.session_report import run_report

MAX_PAGES = {"paper": 10, "cluttered": 14}
SEEDS = {"paper": 16, "cluttered": 0}      # the demo's seed (Makefile) and simulate's default


def chromium_or_skip():
    if find_chromium() is None:
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail("chromium is not installed in CI (.ci/run installs it)")
        pytest.skip("chromium not installed")


def pdf_pages(path) -> int:
    """Pages of a PDF: its page objects (``/Type /Page``, not the ``/Pages`` tree nodes); Chromium writes
    them uncompressed."""
    return len(re.findall(rb"/Type\s*/Page(?![s\w])", path.read_bytes()))


@pytest.mark.slow
@pytest.mark.parametrize("preset", ["paper", "cluttered"])
def test_report_prints_within_its_pages(preset, tmp_path, simulated):
    chromium_or_skip()
    session, _ = simulated(preset=preset, seed=SEEDS[preset])     # shared with other test files: only read
    out = tmp_path / "report"
    # the Monte Carlo and the posterior at their smallest: their sections and figures have the same size
    run_report(session, out, mc_trials=50, posterior_steps=100)
    pdf = print_pdf(out / "report.html", out / "report.pdf")
    n = pdf_pages(pdf)
    assert 3 <= n <= MAX_PAGES[preset], f"{preset}: {n} pages"
    html = (out / "report.html").read_text(encoding="utf-8")
    # provenance at the end: its section after the last figure
    last_figure = max(m.start() for m in re.finditer(r'<img[^>]*class="figure', html))
    assert html.rindex('id="Provenance"') > last_figure
    for appendix in out.glob("*.csv"):                  # every appendix whole, linked from the page
        assert f'href="{appendix.name}"' in html
        with open(appendix, newline="", encoding="utf-8") as f:
            rows = list(csv.reader(f))[1:]
        table_id = appendix.stem
        summary = re.search(rf'id="{table_id}-summary">(\d+) ', html)
        assert summary and int(summary.group(1)) == len(rows), appendix.name
    if preset == "cluttered":                           # the 1000-odd rejected candidates: summarised
        assert (out / "rejected-candidates.csv").is_file()
