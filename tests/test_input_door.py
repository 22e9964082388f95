"""The one input door (formats.textfile.check_input): every file or folder a command reads -- its path
arguments, enumerated from the argparse tree of boresight.cli.build_parser(), and the files a session names
-- is refused in one line (exit 2, no traceback, no hang) when it is a symbolic link loop, a FIFO, a folder
where a file is meant, a dangling link or a device (/dev/zero). A new path argument that INPUT_ARGS does not
know fails test_every_path_argument_is_enumerated."""

from __future__ import annotations

import argparse
import os
import shutil
import signal
from pathlib import Path

import pytest
from test_output_guard import ARGV, _argv, _option_name, _outputs, _subcommands, work  # noqa: F401 (fixture)

from boresight.cli import build_parser, main
from boresight.errors import InputError
from boresight.formats.textfile import check_input, input_problem

# the path arguments of every sub-command (option as typed, or the positional's metavar / DEST) and the
# input of test_output_guard.work that ARGV puts there; None: not in ARGV (appended as "--errors PATH")
INPUT_ARGS = {
    "simulate": {},
    "solve": {"SESSION": "sess"},
    "plan": {"--session": "sess"},
    "report": {"SESSION": "sess"},
    "batch": {"SESSIONS": "sess"},
    "compare": {"OLD": "a", "NEW": "b"},
    "combine": {"S": "a"},
    "calibrate-intrinsics": {"IMAGES": "img"},
    "import-rosbag": {"BAG": "bag", "--camera": "yaml", "--windows": "win", "--errors": None},
    "export": {"RESULT": "a"},
    "watch": {"SESSION": "sess"},
    "inspect": {"FILE": "yaml"},
}
# options whose help names a file or folder but whose value is not a path
NOT_PATHS = {("export", "--parent")}                     # a ROS frame name
_PATH_WORDS = ("folder", "file", "bag", "yaml", "result.json", "images")
HOSTILE = ("loop", "fifo", "folder", "dangling", "device")


def _looks_like_a_path(action) -> bool:
    if getattr(action, "boresight_output", None) or action.choices is not None or action.type is not None:
        return False
    if isinstance(action, (argparse._StoreTrueAction, argparse._HelpAction, argparse._StoreConstAction)):
        return False
    text = f"{action.help or ''} {action.metavar or ''}".lower()
    return any(w in text for w in _PATH_WORDS)


def test_every_path_argument_is_enumerated():
    subs = _subcommands(build_parser())
    assert set(subs) == set(INPUT_ARGS), "a sub-command without a row in INPUT_ARGS"
    for name, p in subs.items():
        found = {_option_name(a) for a in p._actions if _looks_like_a_path(a)} - {o for c, o in NOT_PATHS if c == name}
        assert found == set(INPUT_ARGS[name]), f"{name}: path arguments of the parser != INPUT_ARGS"
        assert not found & set(_outputs(p)), name


def _make_hostile(p: Path, kind: str, tmp: Path) -> Path:
    """Make at the free path ``p`` a hostile input of ``kind`` (one of HOSTILE); "device" is a link to /dev/zero."""
    if kind == "loop":
        p.symlink_to(p.name)                                 # a link to itself
    elif kind == "fifo":
        os.mkfifo(p)
    elif kind == "folder":
        p.mkdir()
    elif kind == "dangling":
        p.symlink_to(tmp / "nothing-here")
    else:
        p.symlink_to("/dev/zero")
    return p


def _hostile(kind: str, tmp: Path) -> Path:
    """A hostile path argument: made in ``tmp``, or /dev/zero itself for "device"."""
    if kind == "device":
        return Path("/dev/zero")
    return _make_hostile(tmp / f"hostile-{kind}", kind, tmp)


@pytest.fixture
def alarm():
    def ring(*_):
        raise TimeoutError("the command hung on a hostile input")
    old = signal.signal(signal.SIGALRM, ring)
    signal.alarm(20)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, old)


@pytest.fixture(scope="module")
def small(simulated):
    return simulated(preset="paper", seed=3, grid=(2, 2), camera_ids=("pan",))[0]


# a folder that is not a session, given to report or batch, starts their report machinery (~15 s) to say so:
# tests/test_report.py checks that refusal ("session folder not found"); given to watch, it is a session folder
# whose session.toml is waited for (watch is started with the loggers: tests/test_guidance_teeth.py)
CASES = [(cmd, arg, kind) for cmd, args in INPUT_ARGS.items() for arg in args for kind in HOSTILE
         if not (kind == "folder" and cmd in ("report", "batch", "watch"))]


@pytest.mark.slow  # every path argument x five hostile kinds through main (make test-fast deselects it)
@pytest.mark.parametrize("command, arg, kind", CASES)
def test_a_hostile_path_argument_is_refused_in_one_line(work, small, tmp_path, capsys, alarm, command, arg, kind):  # noqa: F811
    bad = _hostile(kind, tmp_path)
    shutil.copyfile(small / "intrinsics" / "pan.yaml", work["yaml"])    # import-rosbag reads it before the bag
    key = INPUT_ARGS[command][arg]
    argv = _argv(command, dict(work, **{key: bad}) if key else work, tmp=tmp_path)
    if key is None:
        argv += [arg, str(bad)]
    try:
        rc = main(argv)
    except SystemExit as e:                            # batch exits by SystemExit
        rc = e.code
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert bad.name in err, err
    words = {"loop": "symlink loop", "fifo": "FIFO", "dangling": "dangling link", "device": "character device"}
    if kind in words:                                  # a folder: each command says what it expected instead
        assert words[kind] in err, err


# ------------------------------------------------------------------------------ files a session names

SESSION_FILES = ("ahrs.csv", "acquisitions.csv", "gnss/target.pos", "gnss/pan.pos", "intrinsics/pan.yaml",
                 "pixels.csv", "image")


def _replace(sess: Path, name: str, kind: str, tmp: Path) -> Path:
    if name == "image":
        name = next(iter(sorted((sess / "images" / "pan").iterdir()))).relative_to(sess).as_posix()
    if name == "pixels.csv":
        (sess / name).write_text("acquisition,camera,u_px,v_px\n")
    p = sess / name
    p.unlink()
    return _make_hostile(p, kind, tmp)


@pytest.mark.parametrize("name", SESSION_FILES)
@pytest.mark.parametrize("kind", HOSTILE)
def test_a_hostile_file_named_by_the_session_is_refused_in_one_line(small, tmp_path, capsys, alarm, name, kind):
    sess = Path(shutil.copytree(small, tmp_path / "s"))
    p = _replace(sess, name, kind, tmp_path)
    rc = main(["solve", str(sess), "--json", str(tmp_path / "r.json")])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert p.name in err, err
    words = {"loop": "symlink loop", "fifo": "FIFO", "folder": "folder", "dangling": "dangling link",
             "device": "character device"}
    assert words[kind] in err, err
    assert not (tmp_path / "r.json").exists()


@pytest.mark.slow  # every path argument x five hostile kinds through main (make test-fast deselects it)
@pytest.mark.parametrize("name", ["ahrs.csv", "gnss/target.pos"])
@pytest.mark.parametrize("kind", ["loop", "fifo", "device"])
def test_watch_refuses_a_hostile_log_in_one_line(small, tmp_path, capsys, alarm, name, kind):
    sess = Path(shutil.copytree(small, tmp_path / "s"))
    _replace(sess, name, kind, tmp_path)
    rc = main(["watch", str(sess), "--out", str(tmp_path / "w"), "--timeout", "3", "--poll-s", "0.2"])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err, err


# ------------------------------------------------------------------------------------------ the door

def test_the_door_names_each_kind(tmp_path):
    f = tmp_path / "f.txt"
    f.write_text("x" * 10)
    assert check_input(f, max_bytes=10).st_size == 10
    assert check_input(tmp_path, kind="folder") and check_input(tmp_path, kind="any") and check_input(f, kind="any")
    cases = [(_hostile(k, tmp_path), k) for k in HOSTILE]
    expect = {"loop": "is a symlink loop, not a regular file", "fifo": "is a FIFO (named pipe), not a regular file",
              "folder": "is a folder, not a regular file", "dangling": "is a dangling link (to ",
              "device": "is a character device, not a regular file"}
    for p, k in cases:
        with pytest.raises(InputError) as e:
            check_input(p)
        assert expect[k] in str(e.value) and str(e.value).startswith(f"{p}: ")
        assert (input_problem(p) is None) == (k == "folder")
    with pytest.raises(InputError, match="is a file, not a folder"):
        check_input(f, kind="folder")
    with pytest.raises(InputError, match="more than the 9 bytes limit"):
        check_input(f, max_bytes=9)
    with pytest.raises(InputError, match="file not found"):
        check_input(tmp_path / "none")
    # a loop of two links, and a path through a loop
    (tmp_path / "a").symlink_to("b")
    (tmp_path / "b").symlink_to("a")
    for p in (tmp_path / "a", tmp_path / "a" / "x.png"):
        with pytest.raises(InputError, match="symlink loop"):
            check_input(p)
