"""Bounded work (issue 19): the options of plan, report and batch are checked before any work (no notebook
started, no session read), each refusal one line naming the option as the user typed it."""

from __future__ import annotations

import time

import pytest

from boresight.cli import main

PLAN = ["plan", "--gps-sigma-mm", "10"]
ONE = ["--fov-deg", "30", "20", "--ifov-deg", "0.02"]


@pytest.mark.parametrize("argv, option, words", [
    (PLAN + ["--fov-deg", "180", "20", "--ifov-deg", "0.02"], "--fov-deg", "[0.01, 180) deg"),
    (PLAN + ["--fov-deg", "30", "180", "--ifov-deg", "0.02"], "--fov-deg", "[0.01, 180) deg"),
    (PLAN + ONE + ["--distances", "0,5"], "--distances", "[0.1, 1000] m"),
    (PLAN + ONE + ["--distances", ",".join(str(d) for d in range(1, 101)), "--points",
                   ",".join(str(p) for p in range(3, 53))], "--distances x --points", "5000 cells: at most 200"),
    (PLAN + ONE + ["--distances", ",".join(str(d) for d in range(1, 22)), "--points", ",".join(map(str, range(3, 13)))],
     "--distances x --points", "210 cells: at most 200"),
    (PLAN + ONE + ["--mc-trials", "1000000000"], "--mc-trials", "0 to 100000 trials"),
    (PLAN + ONE + ["--mc-trials", "-1"], "--mc-trials", "0 to 100000 trials"),
    (PLAN + ONE + ["--posterior-steps", "5"], "--posterior-steps", "0 (off) or 100 to 100000"),
    (PLAN + ONE + ["--posterior-steps", "1000000000000"], "--posterior-steps", "0 (off) or 100 to 100000"),
    (PLAN + ["--fov-deg", "30", "20", "--ifov-deg", "11"], "--ifov-deg", "[1e-05, 10] deg"),
])
def test_plan_bounds_name_the_option(capsys, argv, option, words):
    t0 = time.perf_counter()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"error: {option}: " in err and words in err, err
    assert time.perf_counter() - t0 < 30          # refused up front, not after a sweep


@pytest.fixture
def sess(tmp_path):
    s = tmp_path / "sess"
    s.mkdir()
    (s / "session.toml").write_text("this is not read")     # refused before the session is read
    return s


@pytest.mark.parametrize("extra, option, words", [
    (["--posterior-steps", "1000000000000"], "--posterior-steps", "0 (off) or 100 to 1000000"),
    (["--posterior-steps", "-5"], "--posterior-steps", "0 (off) or 100 to 1000000"),
    (["--mc", "-1"], "--mc", "0 to 10000000"),
    (["--mc", "100000000000"], "--mc", "0 to 10000000"),
    (["--lever-arm-m", "nan"], "--lever-arm-m", "[0.001, 1000] m"),
    (["--lever-arm-m", "0"], "--lever-arm-m", "[0.001, 1000] m"),
])
def test_report_bounds_before_the_notebook(sess, tmp_path, capsys, extra, option, words):
    out = tmp_path / "rep"
    assert main(["report", str(sess), "--out", str(out), "--quiet"] + extra) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"error: {option}: " in err and words in err, err
    assert not out.exists()


def test_batch_mc_bounded(sess, tmp_path, capsys):
    assert main(["batch", str(sess), "--out", str(tmp_path / "b"), "--mc", "-3", "--quiet"]) == 2
    assert "error: --mc: -3: expected a whole number 0 to 1000000 trials" in capsys.readouterr().err
    assert not (tmp_path / "b").exists()


def test_report_refuses_a_folder_another_command_wrote(sess, tmp_path, capsys):
    out = tmp_path / "rep"
    out.mkdir()
    (out / ".boresight-output").write_text('{"command": "export", "entries": ["boresight.urdf"]}')
    (out / "boresight.urdf").write_text("<robot/>")
    assert main(["report", str(sess), "--out", str(out), "--quiet"]) == 2
    assert "written by boresight export, not by boresight report" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == [".boresight-output", "boresight.urdf"]
