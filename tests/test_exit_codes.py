"""A FAIL is visible: `solve`, `report` and `batch` exit 3 when a stated requirement failed (0 with --exit-zero),
batch 1 when a session could not be reported (before 3); the batch index has a verdict column, the summary line
"N sessions: P pass, F fail, R no requirement, E not reported; M cameras moved", plurals, each camera's own rejected
acquisitions and no Python class names; index.json's counts equal its rows and the page states the same."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from boresight.cli import main
from boresight.estimate.pipeline import solve_session
from boresight.estimate.serialise import result_dict
from boresight.estimate.verdict import with_requirements
from boresight.simulate import simulate_session


@pytest.fixture(scope="module")
def ir_session(tmp_path_factory):
    path = tmp_path_factory.mktemp("exit") / "ir"
    simulate_session(path, preset="paper", seed=3, camera_ids=("ir",), grid=(3, 2))
    return path


def test_solve_exit_codes(ir_session, capsys):
    assert main(["solve", str(ir_session), "--no-progress"]) == 0           # no requirement: not a failure
    assert "verdict: no requirement stated" in capsys.readouterr().out
    assert main(["solve", str(ir_session), "--no-progress", "--require-sigma-deg", "5", "5", "5"]) == 0
    with pytest.raises(SystemExit) as exc:
        main(["solve", str(ir_session), "--no-progress", "--require-sigma-deg", "0.01", "0.01", "0.01"])
    assert exc.value.code == 3
    assert "verdict: FAIL" in capsys.readouterr().out
    assert main(["solve", str(ir_session), "--no-progress", "--require-sigma-deg", "0.01", "0.01", "0.01",
                 "--exit-zero"]) == 0
    assert main(["solve", str(ir_session), "--require-min-points", "-1"]) == 2


def test_help_states_the_exit_codes(capsys):
    for command in ("solve", "report", "batch"):
        with pytest.raises(SystemExit):
            main([command, "--help"])
        text = " ".join(capsys.readouterr().out.split())
        assert "3 a stated requirement failed" in text and "--exit-zero" in text, command
    assert "1 some sessions could not be reported" in text and "takes precedence over 3" in text


def _row(name, result):
    return {"name": name, "session": name, "ok": True, "result": result, "error": None}


def test_index_verdict_column_summary_and_counts(ir_session):
    from test_report import Page

    from boresight.reports.batch import index_html

    sol = solve_session(ir_session)
    failing = result_dict(with_requirements(sol, sigma_deg=(0.01, 0.01, 0.01)))
    passing = json.loads(json.dumps(result_dict(with_requirements(sol, sigma_deg=(5.0, 5.0, 5.0)))))
    passing["acquisitions"][0]["start"] = "2027" + passing["acquisitions"][0]["start"][4:]     # the later one
    # one rejected point of the ir camera, in a rejected acquisition; another rejected acquisition ir has no image in
    cam = failing["cameras"][0]
    cam["n_rejected"] = 1
    first = cam["points"][0]["acquisition"]
    failing["acquisitions"][[a["id"] for a in failing["acquisitions"]].index(first)]["used"] = False
    failing["acquisitions"].append({**failing["acquisitions"][-1], "id": "T99", "used": False})
    bare = json.loads(json.dumps(passing))
    bare["verdict"] = {"pass": None}
    bare["cameras"][0]["verdict"] = {"pass": None, "checks": []}
    bare["acquisitions"][0]["start"] = "2028" + bare["acquisitions"][0]["start"][4:]
    rows = [_row("a", failing), _row("b", passing), _row("c", bare),
            {"name": "d", "session": "d", "ok": False, "result": None, "error": "d/session.toml: [errors]: bad"}]
    html = index_html(rows)
    assert "4 sessions: 1 pass, 1 fail, 1 no requirement, 1 not reported; 0 cameras moved" in html
    page = Page()
    page.feed(html)
    cells = {r["session"]: r for r in page.tables["sessions"] if "session" in r}
    assert cells["a"]["verdict"].startswith("FAIL: 1-sigma of yaw") and "0.010 deg required" in cells["a"]["verdict"]
    assert cells["b"]["verdict"] == "PASS" and cells["c"]["verdict"] == "no requirement"
    assert cells["a"]["rejected"] == "1 point, 1 acq."                     # T99 has no image of the ir camera
    assert cells["d"]["reason"] == "d/session.toml: [errors]: bad"


@pytest.mark.slow
def test_batch_exit_codes(ir_session, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["batch", str(ir_session), "--out", str(tmp_path / "b"), "--jobs", "1", "--mc", "0", "--quiet",
              "--require-sigma-deg", "0.01", "0.01", "0.01"])
    assert exc.value.code == 3
    assert "1 session: 0 pass, 1 fail, 0 no requirement, 0 not reported" in capsys.readouterr().out
    html = (tmp_path / "b" / "index.html").read_text()
    assert "FAIL: 1-sigma of yaw" in html
    with pytest.raises(SystemExit) as exc:                                 # not reported wins over a FAIL
        main(["batch", str(tmp_path / "missing"), "--out", str(tmp_path / "c"), "--jobs", "1", "--exit-zero",
              "--require-sigma-deg", "0.01", "0.01", "0.01"])
    assert exc.value.code == 1
    err = capsys.readouterr().err
    assert "session folder not found" in err and "InputError" not in err


@pytest.fixture(scope="module")
def verdict_rows(ir_session):
    """A failing session (Jan), a passing one whose ir camera yaw moved by 0.5 deg (Feb, z ~ 3.5 and more: its
    1-sigma is about 0.1 deg) and a session not reported: rows as run_batch returns them."""
    sol = solve_session(ir_session)
    failing = json.loads(json.dumps(result_dict(with_requirements(sol, sigma_deg=(0.01, 0.01, 0.01)))))
    passing = json.loads(json.dumps(result_dict(with_requirements(sol, sigma_deg=(5.0, 5.0, 5.0)))))
    passing["acquisitions"][0]["start"] = "2999" + passing["acquisitions"][0]["start"][4:]     # the later one
    passing["cameras"][0]["yaw_deg"] += 10 * passing["cameras"][0]["sigma_deg"]["yaw"]
    return [_row("jan", failing), _row("feb", passing),
            {"name": "broken", "session": "s/broken", "ok": False, "result": None,
             "error": "s/broken: no session.toml"}]


def test_index_json_counts_equal_its_rows_and_the_page_states_them(verdict_rows, tmp_path):
    from test_report import Page

    from boresight.reports.batch import ordered, write_index

    write_index(ordered(verdict_rows), tmp_path / "index.html")
    idx = json.loads((tmp_path / "index.json").read_text())
    assert idx["schema"] == "boresight.batch/1"
    rows = idx["sessions"]
    assert [(r["name"], r["verdict"]) for r in rows] == [("jan", "FAIL"), ("feb", "PASS"), ("broken", "not reported")]
    assert rows[0]["failing_checks"] and all(c["camera"] == "ir" and "required" in c["check"]
                                             for c in rows[0]["failing_checks"])
    assert rows[1]["moved_cameras"] == ["ir"] and rows[0]["moved_cameras"] == []
    assert rows[1]["report"] == "feb/report.html" and rows[1]["path"] == "feb"
    assert rows[2]["reason"] == "s/broken: no session.toml" and rows[2]["report"] is None
    assert rows[2]["path"] == "s/broken"
    # the counts against a hand count of the rows (one passing, one failing, one broken, one camera moved)
    assert idx["counts"] == {"sessions": 3, "pass": 1, "fail": 1, "no_requirement": 0, "not_reported": 1,
                             "moved_cameras": 1}
    assert idx["counts"]["sessions"] == len(rows) == sum(idx["counts"][k] for k in
                                                         ("pass", "fail", "no_requirement", "not_reported"))
    html = (tmp_path / "index.html").read_text()
    page = Page()
    page.feed(html)
    text = " ".join(html.split())
    assert "3 sessions: 1 pass, 1 fail, 0 no requirement, 1 not reported; 1 camera moved" in text
    assert page.headings[0] == "boresight batch: 3 sessions" and "failed" not in page.headings[0]
    cells = page.tables["sessions"]
    assert sum(1 for r in cells if r.get("failed") == "not reported") == idx["counts"]["not_reported"]
    assert sum(1 for r in cells if r.get("verdict", "").startswith("FAIL")) == idx["counts"]["fail"]
    assert sum(1 for r in cells if r.get("change", "").startswith("moved")) == idx["counts"]["moved_cameras"]


def test_batch_exit_not_reported_before_fail(verdict_rows, tmp_path, capsys, monkeypatch):
    # a FAIL (exit 3) and a session not reported (exit 1) in one batch: 1, with and without --exit-zero
    import boresight.reports.batch as batch

    def fake_run_batch(sessions, out, **kw):
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        rows = batch.ordered([dict(r) for r in verdict_rows])
        batch.write_index(rows, out / "index.html")
        return rows

    monkeypatch.setattr(batch, "run_batch", fake_run_batch)
    (tmp_path / "s").mkdir()
    for extra in ([], ["--exit-zero"]):
        with pytest.raises(SystemExit) as exc:
            main(["batch", str(tmp_path / "s"), "--out", str(tmp_path / f"b{len(extra)}"), "--quiet"] + extra)
        assert exc.value.code == 1, extra
        out = capsys.readouterr()
        assert "broken: s/broken: no session.toml" in out.err
        assert "3 sessions: 1 pass, 1 fail, 0 no requirement, 1 not reported; 1 camera moved" in out.out
