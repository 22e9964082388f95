"""The top-level command line: the --help description whole, --version, a mistyped option answered with the
sub-command's usage, and no heavy library imported to build the parser."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

import boresight
from boresight.cli import build_parser, main
from boresight.cli import export as cli_export
from boresight.cli import import_rosbag as cli_rosbag
from boresight.cli import simulate as cli_simulate

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("numpy", "scipy", "pandas", "matplotlib", "cv2", "papermill", "rosbags", "yaml", "emcee")


def _run(*argv: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "COLUMNS": "80"}
    return subprocess.run([sys.executable, "-m", "boresight", *argv], capture_output=True, text=True, env=env,
                          timeout=60)


def test_help_description_is_whole_words():
    out = _run("--help")
    assert out.returncode == 0
    # no line of the help wrapped inside a word (argparse breaks at hyphens: "import-\nrosbag")
    assert not [line for line in out.stdout.splitlines() if line.rstrip().endswith("-")]
    text = " ".join(out.stdout.split())
    assert "rotated with respect to its AHRS" in text
    for name in ("simulate", "solve", "report", "calibrate-intrinsics", "import-rosbag", "export"):
        assert f" {name} " in text


def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"boresight {boresight.__version__}"


def test_mistyped_option_prints_the_subcommands_usage(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["solve", str(tmp_path), "--jsn", "x"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: boresight solve ")
    assert "--json FILE" in err                       # the sub-command's options, not the list of commands
    assert err.strip().splitlines()[-1] == "boresight solve: error: unrecognized arguments: --jsn x"


def test_mistyped_top_level_option_keeps_the_top_level_usage(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--verbose", "solve", "x"])
    assert exc.value.code == 2
    assert capsys.readouterr().err.startswith("usage: boresight [-h]")


def test_parsers_import_no_heavy_library():
    code = ("import sys; from boresight.cli import build_parser; build_parser(); "
            f"print(','.join(m for m in {HEAVY!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                         env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == ""


def test_every_subcommand_help_exits_0():
    for name in build_parser().commands:
        out = _run(name, "--help")
        assert out.returncode == 0, (name, out.stderr)
        assert out.stdout.startswith(f"usage: boresight {name}")


def test_constants_written_out_in_the_cli_match_the_library():
    from boresight.formats.exports import FORMATS
    from boresight.formats.rosbag import IMU_FRAMES
    from boresight.simulate.config import PRESET_HELP, PRESETS
    assert cli_export.FORMATS == FORMATS
    assert cli_rosbag.IMU_FRAMES == IMU_FRAMES
    assert cli_simulate.PRESET_HELP == PRESET_HELP
    assert set(cli_simulate.PRESET_HELP) == set(PRESETS)
