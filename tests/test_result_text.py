"""The table ``make demo`` prints from the report's result.json (one solve, not two)."""

from __future__ import annotations

import json

from boresight.reports.result_text import main, result_table


def _data(mc: bool, verdict):
    cam = {"id": "ir", "n_used": 12, "yaw_deg": 0.8561, "pitch_deg": 0.4209, "roll_deg": -1.5244, "rms_deg": 0.3191,
           "sigma_deg": {"yaw": 0.1320, "pitch": 0.1116, "roll": 0.3512}, "mc_trials": 200 if mc else 0,
           "mc_sigma_deg": {"yaw": 0.133, "pitch": 0.111, "roll": 0.361} if mc else None}
    return {"schema": "boresight.result/1", "session": "demo", "cameras": [cam], "verdict": verdict}


def test_table_rows_and_verdict(tmp_path, capsys):
    text = result_table(_data(True, {"pass": False, "cameras_failed": ["ir"]}))
    lines = text.splitlines()
    assert "MC 1-sigma (200 trials)" in lines[1]
    assert lines[2].split() == ["ir", "12", "0.856", "0.421", "-1.524", "0.319", "0.132", "0.112", "0.351",
                                "0.133", "0.111", "0.361"]
    assert lines[-1] == "verdict: FAIL (ir)"
    none = result_table(_data(False, {"pass": None}))
    assert "MC" not in none and none.splitlines()[-1].startswith("verdict: no requirement stated")
    path = tmp_path / "result.json"
    path.write_text(json.dumps(_data(False, {"pass": True})))
    assert main([str(path)]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == "verdict: PASS"


def test_a_hostile_file_is_refused_in_one_line(tmp_path, capsys):
    """The one result.json reader (formats.result_json): before, json.loads and a KeyError traceback."""
    path = tmp_path / "result.json"
    path.write_text(json.dumps({**_data(False, None), "cameras": [1]}))
    assert main([str(path)]) == 2
    err = capsys.readouterr().err
    assert err == f"error: {path}: cameras[0]: a camera must be an object, got int\n"
