"""The one output guard (formats.paths.check_outputs), enumerated from the argparse tree of
boresight.cli.build_parser(): every sub-command and every output option is refused when it is an input,
lies inside an input or contains one (directly or through a symbolic link), before any work, with the same
one-line text, writing nothing. A new sub-command or output option that this table does not know fails
test_every_command_and_output_is_enumerated; an output option not declared with cli.common.output_argument
fails test_every_output_looking_option_is_marked."""

from __future__ import annotations

import argparse
import json
import os
import signal
from pathlib import Path

import numpy as np
import pytest

from boresight.cli import build_parser, main
from boresight.errors import InputError
from boresight.formats.paths import GUARD_RULE, MARKER, check_outputs, read_marker, replacing_folder
from boresight.geometry.attitude import M321

# argv per sub-command; {name} placeholders are the inputs created by the `work` fixture, {OUT} the output
# under test; OUTPUTS: the output options of the sub-command and a safe value for those not under test.
ARGV = {
    "simulate": ["simulate", "{OUT:OUT}"],
    "solve": ["solve", "{sess}", "--json", "{OUT:--json}"],
    "plan": ["plan", "--session", "{sess}", "--gps-sigma-mm", "10", "--json", "{OUT:--json}",
             "--report", "{OUT:--report}"],
    "report": ["report", "{sess}", "--out", "{OUT:--out}", "--mc", "0", "--quiet"],
    "batch": ["batch", "{sess}", "--out", "{OUT:--out}", "--quiet"],
    "compare": ["compare", "{a}", "{b}", "--json", "{OUT:--json}"],
    "combine": ["combine", "{a}", "{b}", "--json", "{OUT:--json}"],
    "calibrate-intrinsics": ["calibrate-intrinsics", "{img}", "--pattern", "chessboard", "--cols", "9", "--rows", "6",
                             "--spacing-mm", "25", "--out", "{OUT:--out}"],
    "import-rosbag": ["import-rosbag", "{bag}", "{OUT:OUT}", "--imu", "/imu", "--target-fix", "/fix", "--camera",
                      "cam", "/cam_fix", "/image", "{yaml}", "--windows", "{win}", "--heading-reference", "true"],
    "export": ["export", "{a}", "--format", "urdf", "--out", "{OUT:--out}"],
    "watch": ["watch", "{sess}", "--out", "{OUT:--out}", "--timeout", "1", "--poll-s", "0.5"],
    "inspect": ["inspect", "{yaml}", "--json", "{OUT:--json}"],
}
INPUTS = ("sess", "a", "b", "img", "bag", "yaml", "win")
RELATIONS = ("is", "link", "inside", "contains")


def _subcommands(parser) -> dict[str, argparse.ArgumentParser]:
    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(sub.choices)


def _option_name(action) -> str:
    return action.option_strings[0] if action.option_strings else (action.metavar or action.dest.upper())


def _outputs(p) -> dict[str, str]:
    return {_option_name(a): a.boresight_output for a in p._actions if getattr(a, "boresight_output", None)}


def _result(name):
    ypr = (10.0, -2.0, 1.0)
    return {"schema": "boresight.result/1", "session": name,
            "cameras": [{"id": "cam", **{f"{k}_deg": v for k, v in zip(("yaw", "pitch", "roll"), ypr)},
                         "M_cam_body": M321(*np.radians(ypr)).tolist(),
                         "covariance_deg2": np.diag([0.01, 0.01, 0.04]).tolist()}]}


@pytest.fixture
def work(tmp_path, monkeypatch) -> dict[str, Path]:
    """Each input in a folder of its own (so that 'contains' names one input): a session folder, two result
    files, an image, a bag file, an intrinsics YAML, a windows CSV."""
    monkeypatch.chdir(tmp_path)
    paths = {k: tmp_path / f"in_{k}" / n for k, n in (("sess", "sess"), ("a", "a.json"), ("b", "b.json"),
                                                       ("img", "p.png"), ("bag", "b.mcap"), ("yaml", "cam.yaml"),
                                                       ("win", "w.csv"))}
    for p in paths.values():
        p.parent.mkdir()
    (paths["sess"] / "images").mkdir(parents=True)
    (paths["sess"] / "session.toml").write_text("name = 'x'\n")
    (paths["sess"] / "images" / "T01.png").write_bytes(b"\x89PNG")
    paths["a"].write_text(json.dumps(_result("a")))
    paths["b"].write_text(json.dumps(_result("b")))
    paths["img"].write_bytes(b"\x89PNG")
    paths["bag"].write_bytes(b"\x89MCAP0\r\n")
    paths["yaml"].write_text("%YAML:1.0\n")
    paths["win"].write_text("id,start,end\n")
    return paths


def _tree(root: Path) -> dict:
    return {str(p.relative_to(root)): (p.read_bytes() if p.is_file() and not p.is_symlink() else os.readlink(p)
                                       if p.is_symlink() else None) for p in sorted(root.rglob("*"))}


def _argv(command, work, option=None, value=None, tmp=None):
    out = []
    for tok in ARGV[command]:
        if tok.startswith("{OUT:"):
            opt = tok[5:-1]
            out.append(str(value) if opt == option else str(tmp / "safe" / opt.strip("-")))
        elif tok.startswith("{"):
            out.append(str(work[tok[1:-1]]))
        else:
            out.append(tok)
    return out


def _relation(rel, inp: Path, tmp: Path) -> Path:
    if rel == "is":
        return inp
    if rel == "link":
        link = tmp / "links" / f"to_{inp.name}"
        link.parent.mkdir(exist_ok=True)
        if not link.is_symlink():
            link.symlink_to(inp)
        return link
    return inp / "x" if rel == "inside" else inp.parent


def test_every_command_and_output_is_enumerated():
    subs = _subcommands(build_parser())
    assert set(subs) == set(ARGV), "a sub-command without a row in ARGV: add it (and call the guard)"
    for name, p in subs.items():
        declared = {tok[5:-1] for tok in ARGV[name] if tok.startswith("{OUT:")}
        assert set(_outputs(p)) == declared, f"{name}: outputs of the parser != outputs of ARGV"
        assert declared, f"{name} has no output?"


def test_every_output_looking_option_is_marked():
    # an option that writes something must be declared with output_argument, so the table above sees it
    for name, p in _subcommands(build_parser()).items():
        for a in p._actions:
            text = f"{a.help or ''} {a.dest}".lower()
            looks = a.dest in ("out", "json", "report", "output") or "write" in text or "output" in text
            if looks and not isinstance(a, (argparse._StoreTrueAction, argparse._HelpAction)):
                assert getattr(a, "boresight_output", None), f"{name} {_option_name(a)} looks like an output"


CASES = [(cmd, opt, inp, rel) for cmd in ARGV for opt in [t[5:-1] for t in ARGV[cmd] if t.startswith("{OUT:")]
         for inp in [t[1:-1] for t in ARGV[cmd] if t.startswith("{") and t[1:-1] in INPUTS] for rel in RELATIONS]


@pytest.mark.parametrize("command, option, inp, rel", CASES)
def test_output_over_an_input_is_refused_before_any_work(work, tmp_path, capsys, command, option, inp, rel):
    value = _relation(rel, work[inp], tmp_path)
    before = _tree(tmp_path)
    assert main(_argv(command, work, option, value, tmp_path)) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and GUARD_RULE in err and f"{option}: " in err, err
    assert str(value) in err
    assert _tree(tmp_path) == before                # nothing written, every input byte-identical


def test_simulate_has_no_input_but_two_outputs_may_not_overlap(tmp_path):
    # simulate reads nothing; the guard's fourth relation (outputs overlapping each other) for plan
    with pytest.raises(InputError, match="overlaps the output of --json"):
        check_outputs(inputs=[], outputs={"--json": tmp_path / "r", "--report": tmp_path / "r"}, command="plan")
    with pytest.raises(InputError, match="overlaps the output of --json"):
        check_outputs(inputs=[], outputs={"--json": tmp_path / "r" / "p.json", "--report": tmp_path / "r"},
                      command="plan")


def test_a_hard_link_to_an_input_and_a_link_inside_an_input_folder(work, tmp_path):
    hard = tmp_path / "hard.json"
    os.link(work["a"], hard)
    with pytest.raises(InputError, match="is an input of this run"):
        check_outputs(inputs=[work["a"]], outputs={"--json": hard}, command="compare")
    # a session whose images/ is a link elsewhere: that folder is an input too
    ext = tmp_path / "external_images"
    ext.mkdir()
    (work["sess"] / "ext").symlink_to(ext)
    with pytest.raises(InputError, match="via the link"):
        check_outputs(inputs=[work["sess"]], outputs={"--json": ext / "r.json"}, command="solve")


@pytest.fixture
def alarm():
    signal.signal(signal.SIGALRM, lambda *a: (_ for _ in ()).throw(TimeoutError("blocked on a FIFO")))
    signal.alarm(30)
    yield
    signal.alarm(0)


@pytest.mark.parametrize("command", ["compare", "combine", "export", "solve", "calibrate-intrinsics"])
def test_a_fifo_input_is_refused_without_blocking(work, tmp_path, capsys, alarm, command):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    key = {"compare": "a", "combine": "b", "export": "a", "solve": "sess", "calibrate-intrinsics": "img"}[command]
    argv = _argv(command, dict(work, **{key: fifo}), tmp=tmp_path)
    assert main(argv) == 2
    assert "is a FIFO (named pipe), not a regular file" in capsys.readouterr().err


# ---------------------------------------------------------------------------------- --force and the marker

def test_replacing_folder_is_atomic_and_keeps_the_users_files(tmp_path):
    out = tmp_path / "o"
    with replacing_folder(out, command="simulate", force=False) as t:
        (t / "session.toml").write_text("1")
    assert read_marker(out)["command"] == "simulate" and read_marker(out)["entries"] == ["session.toml"]
    (out / "notes.txt").write_text("mine")
    with pytest.raises(RuntimeError), replacing_folder(out, command="simulate", force=True) as t:
        (t / "session.toml").write_text("2")
        raise RuntimeError("disk full")
    assert (out / "session.toml").read_text() == "1" and (out / "notes.txt").read_text() == "mine"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]          # no temporary sibling left
    with replacing_folder(out, command="simulate", force=True) as t:
        (t / "ahrs.csv").write_text("3")
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "ahrs.csv", "notes.txt"]   # old session.toml gone
    assert (out / "notes.txt").read_text() == "mine" and sorted(p.name for p in tmp_path.iterdir()) == ["o"]


@pytest.mark.parametrize("marker, force, match", [
    (None, False, "exists and is not empty"),
    ({"command": "simulate"}, True, "written by boresight simulate, not by boresight import-rosbag"),
    ({"command": "export"}, True, "written by boresight export"),
    (None, True, "holds session.toml, which boresight import-rosbag did not write"),
])
def test_import_rosbag_force_replaces_only_its_own_folder(work, tmp_path, capsys, marker, force, match):
    out = tmp_path / "out"
    out.mkdir()
    (out / "session.toml").write_text("name = 'hangar'\n")
    if marker:
        (out / MARKER).write_text(json.dumps(dict(marker, entries=["session.toml"])))
    before = _tree(tmp_path)
    argv = _argv("import-rosbag", work, "OUT", out, tmp_path) + (["--force"] if force else [])
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert match in err and "OUT" in err and err.count("\n") == 1
    assert _tree(tmp_path) == before


def test_simulate_force_refuses_a_folder_another_command_wrote(tmp_path, capsys):
    out = tmp_path / "s"
    out.mkdir()
    (out / "boresight.urdf").write_text("<robot/>")
    (out / MARKER).write_text(json.dumps({"command": "export", "entries": ["boresight.urdf"]}))
    assert main(["simulate", str(out), "--force"]) == 2
    assert "written by boresight export, not by boresight simulate" in capsys.readouterr().err
    assert (out / "boresight.urdf").read_text() == "<robot/>"


def test_a_refused_export_leaves_no_out_folder(work, tmp_path, capsys):
    out = tmp_path / "exp"
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(dict(_result("x"), cameras=[{"yaw_deg": 1.0}])))   # a camera without id
    assert main(["export", str(bad), "--format", "urdf", "--out", str(out)]) == 2
    assert "cameras[0].id" in capsys.readouterr().err and not out.exists()
    # refused inside the writer (kalibr needs intrinsics): still nothing, no temporary sibling either
    assert main(["export", str(work["a"]), "--format", "kalibr", "--out", str(out)]) == 2
    assert "kalibr" in capsys.readouterr().err
    assert not out.exists() and not [p for p in tmp_path.iterdir() if p.name.startswith(".exp")]
    assert main(["export", str(work["a"]), "--format", "urdf", "--out", str(out)]) == 0
    assert (out / "boresight.urdf").is_file() and read_marker(out)["command"] == "export"
    assert main(["export", str(work["a"]), "--format", "ros-tf", "--out", str(out)]) == 0   # its own: replaced
    assert read_marker(out)["command"] == "export" and not (out / "boresight.urdf").exists()


WRITE_CASES = [(cmd, opt) for cmd in ARGV for opt in [t[5:-1] for t in ARGV[cmd] if t.startswith("{OUT:")]]


@pytest.mark.parametrize("command, option", WRITE_CASES)
def test_an_output_below_a_regular_file_is_refused_before_any_work(work, tmp_path, capsys, command, option):
    # `solve S --json FILE/r.json` once solved the whole session and then failed on "File exists"
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    value = blocker / "sub" / "out"
    before = _tree(tmp_path)
    assert main(_argv(command, work, option, value, tmp_path)) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{option}: " in err and f"{blocker} is a file, not a folder" in err, err
    assert _tree(tmp_path) == before


def test_an_output_in_a_folder_without_write_permission_is_refused(work, tmp_path, capsys):
    if os.geteuid() == 0:
        pytest.skip("root may write anywhere")
    ro = tmp_path / "ro"
    ro.mkdir(mode=0o500)
    assert main(_argv("solve", work, "--json", ro / "r.json", tmp_path)) == 2
    assert f"no permission to write in {ro}" in capsys.readouterr().err
