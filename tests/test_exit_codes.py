"""A FAIL is visible: `solve`, `report` and `batch` exit 3 when a stated requirement failed (0 with --exit-zero),
batch 1 when a session could not be reported (before 3); the batch index has a verdict column, the summary line
"N sessions: P pass, F fail, E not reported", plurals, each camera's own rejected acquisitions and no Python class
names."""

from __future__ import annotations

import json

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
