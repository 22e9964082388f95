"""What `report` and `plan` print and title (issue 32): both output paths as the user gave them (report.html and
report.pdf, relative stays relative), and the planning page titled with its session, its cameras, or "single
camera FOV ..." when there is no pod."""

from __future__ import annotations

from boresight.cli import main
from boresight.reports.planning_report import plan_title


def test_report_prints_both_paths_as_given(tmp_path, monkeypatch, capsys):
    import boresight.reports.pdf as pdf
    import boresight.reports.session_run as sr

    monkeypatch.chdir(tmp_path)
    (tmp_path / "s").mkdir()
    (tmp_path / "s" / "session.toml").write_text('name = "s"\n')

    def fake_report(session, out, **kw):
        out.mkdir(parents=True, exist_ok=True)
        (out / "report.html").write_text("<html></html>")
        return {"verdict": {"pass": None}}

    monkeypatch.setattr(sr, "run_report", fake_report)
    monkeypatch.setattr(pdf, "find_chromium", lambda: "/bin/true")
    monkeypatch.setattr(pdf, "print_pdf", lambda html, out, **kw: (tmp_path / "r" / "report.pdf").resolve())
    assert main(["report", "s", "--out", "r", "--pdf", "--quiet"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out == ["wrote r/report.html", "wrote r/report.pdf"], out


def test_planning_title():
    params = {"hfov_deg": 48.6, "vfov_deg": 37.6, "ifov_deg": 0.040444, "cameras": None}
    assert plan_title(params) == "Boresight test plan: single camera FOV 48.6 x 37.6 deg, IFOV 0.0404 deg"
    pod = {**params, "cameras": [{"id": "pan"}, {"id": "ir"}]}
    assert plan_title(pod, "jan") == "Boresight test plan: jan (pan, ir)"
    assert plan_title(pod) == "Boresight test plan: cameras pan, ir"
