"""One number parser for every numeric option of every sub-command (issue 30, boresight.cli.numbers): the
options are enumerated from the argparse tree, each is fed nan, inf, -1, 0, 1e308 and 1e-300, and each value
is either refused in one line naming the option (exit 2, before any work) or accepted within the option's
stated bounds."""

from __future__ import annotations

import argparse
import math
import time

import pytest

from boresight.cli import build_parser, main
from boresight.cli.numbers import Number, number_list
from boresight.formats.session_spec import ErrorSpec, QualitySpec

HOSTILE = ("nan", "inf", "-1", "0", "1e308", "1e-300", "1e-320", "NaN", "+inf")   # ("-inf" reads as an option)
#: options whose one value holds several numbers in a text, parsed by Number.parse in the command's run
COMPOSITE = {("simulate", "--move"): "colour:{},0,0", ("plan", "--camera"): None}
#: the options that take text which is not a number (paths, topics, ids, frames)
TEXT = {"--out", "--json", "--report", "--session", "--preset", "--imu", "--target-fix", "--windows", "--errors",
        "--body-frame", "--parent", "--aruco-dict"}


def _number_of(action):
    t = action.type
    return t.number if isinstance(t, number_list) else t


def _valid(action) -> list[str]:
    n = _number_of(action)
    if n is None:
        return ["x"] * (action.nargs if isinstance(action.nargs, int) else 1)
    v = n.lo if not n.lo_open else (n.lo + n.hi) / 2
    text = str(int(v)) if n.kind == "integer" else repr(float(v))
    return [text] * (action.nargs if isinstance(action.nargs, int) else 1)


def _required(parser) -> list[str]:
    """A command line that parses: every positional and required option given a valid value."""
    argv = []
    for a in parser._actions:
        if not a.required:
            continue
        if a.choices:
            values = [next(iter(a.choices))] * (a.nargs if isinstance(a.nargs, int) else 1)
        else:
            values = _valid(a)
        argv += (values if not a.option_strings else [a.option_strings[0], *values])
    return argv


def _numeric_options():
    out = []
    for name, parser in build_parser().commands.items():
        for a in parser._actions:
            if a.option_strings and isinstance(_number_of(a), Number):
                out.append((name, a))
    return out


def test_every_option_is_a_number_or_declared_text():
    """No option of any command reads a number by int/float (or untyped) behind the one parser's back."""
    for name, parser in build_parser().commands.items():
        for a in parser._actions:
            if not a.option_strings or isinstance(a, (argparse._HelpAction, argparse._StoreTrueAction)):
                continue
            assert a.type not in (int, float), (name, a.option_strings)
            if a.type is None and not a.choices and (name, a.option_strings[0]) not in COMPOSITE:
                assert a.option_strings[0] in TEXT or (name, a.option_strings[0]) in {
                    ("import-rosbag", "--camera")}, (name, a.option_strings)
    assert len(_numeric_options()) >= 50      # a hand count: 9 plan error sizes, 4 --require-* x 4 commands, ...


@pytest.mark.slow  # every numeric option x nine values through main (make test-fast deselects it)
@pytest.mark.parametrize("name, action", _numeric_options(), ids=lambda x: x if isinstance(x, str)
                         else x.option_strings[0])
def test_hostile_numbers_refused_in_one_line_or_within_bounds(name, action, capsys):
    parser = build_parser().commands[name]
    option = action.option_strings[0]
    n = _number_of(action)
    count = action.nargs if isinstance(action.nargs, int) else 1
    base = [name] + _required(parser)
    assert build_parser().parse_args(base + [option] + _valid(action))      # the valid value parses
    for text in HOSTILE:
        argv = base + [option] + [text] * count
        try:
            args = build_parser().parse_args(argv)
        except Exception:                     # refused: through main, one line naming the option, exit 2
            capsys.readouterr()               # (a deprecated spelling's warning of the parses above)
            t0 = time.perf_counter()
            assert main(argv) == 2
            err = capsys.readouterr().err
            assert err.count("\n") == 1 and err.startswith(f"boresight {name}: error: {option}: {text}"), err
            assert "Traceback" not in err and time.perf_counter() - t0 < 5
            continue
        values = getattr(args, action.dest)
        values = values if isinstance(values, list) else [values]
        for v in values:
            assert math.isfinite(v) and n.accepts(v), (name, option, text, v)
        assert text not in ("nan", "inf", "-inf", "1e308"), (name, option, text)
        if text in ("1e-300", "1e-320"):     # a tiny positive only where zero is meaningful too
            assert n.accepts(0), (name, option, text)


@pytest.mark.parametrize("argv, option", [
    (["simulate", "{tmp}/s", "--move", "colour:nan,0,0"], "--move"),
    (["simulate", "{tmp}/s", "--move", "colour:1e308,0,0"], "--move"),
    (["simulate", "{tmp}/s", "--live", "--rate", "1e6", "--move", "nosuch:1,0,0"], "--move"),
    (["plan", "--camera", "a", "30", "nan", "0.02", "--gps-sigma-mm", "10"], "--camera"),
    (["plan", "--camera", "a", "30", "20", "1e-300", "--gps-sigma-mm", "10"], "--camera"),
    (["plan", "--camera", "a", "30", "20", "0.02", "inf", "0", "0", "--gps-sigma-mm", "10"], "--camera"),
])
def test_numbers_inside_an_option_text(tmp_path, capsys, argv, option):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"error: {option}: " in err, err
    assert not (tmp_path / "s").exists()


@pytest.fixture
def sess(tmp_path):
    s = tmp_path / "sess"
    s.mkdir()
    (s / "session.toml").write_text("this is not read")
    return s


@pytest.mark.parametrize("extra, option", [
    (["--poll-s", "nan"], "--poll-s"), (["--timeout", "nan"], "--timeout"), (["--poll-s", "1e308"], "--poll-s"),
    (["--poll-s", "1e-300"], "--poll-s"), (["--timeout", "-1"], "--timeout"), (["--grace-s", "inf"], "--grace-s")])
def test_watch_refuses_before_writing_status(sess, tmp_path, capsys, extra, option):
    """Before: --poll-s nan wrote status.json and then raised ValueError; --timeout nan never stopped."""
    out = tmp_path / "w"
    t0 = time.perf_counter()
    assert main(["watch", str(sess), "--out", str(out)] + extra) == 2
    assert time.perf_counter() - t0 < 5
    assert f"boresight watch: error: {option}: " in capsys.readouterr().err
    assert not out.exists()


def test_simulate_live_tiny_rate_refused_without_leaving_out(tmp_path, capsys):
    """Before: OverflowError in the first sleep, a partial OUT left behind."""
    out = tmp_path / "live"
    assert main(["simulate", str(out), "--live", "--rate", "1e-300"]) == 2
    assert capsys.readouterr().err == ("boresight simulate: error: --rate: 1e-300: expected a number in "
                                       "[0.01, 1000000]\n")
    assert not out.exists()


def test_a_long_value_is_cut_in_the_message(capsys):
    assert main(["watch", "s", "--out", "o", "--poll-s", "9" * 200_000]) == 2
    err = capsys.readouterr().err
    assert len(err) < 300 and "(200000 characters)" in err


def test_plan_bounds_within_the_planners_limits():
    """The plan options' numbers (written out: the parser imports no numpy) lie inside LIMITS."""
    from boresight.planning.single import LIMITS
    parser = build_parser().commands["plan"]
    keys = {"--fov-deg": "hfov_deg", "--ifov-deg": "ifov_deg", "--gps-sigma-mm": "gps_sigma_mm",
            "--gps-ppm": "gps_ppm", "--baseline-m": "baseline_m", "--ahrs-bias-sigma-deg": "ahrs_bias_sigma_deg",
            "--ahrs-sigma-deg": "ahrs_bias_sigma_deg",
            "--pixel-sigma-px": "pixel_sigma_px", "--declination-sigma-deg": "declination_sigma_deg",
            "--camera-sigma-mm": "camera_sigma_mm", "--distances": "distances_m", "--points": "points",
            "--spread": "spread", "--ahrs-noise-sigma-deg": "ahrs_noise_sigma_deg",
            "--required-yaw-sigma-deg": "required_yaw_sigma_deg", "--target-sigma-deg": "required_yaw_sigma_deg",
            "--layout-distance-m": "layout_distance_m"}
    for a in parser._actions:
        if a.option_strings and a.option_strings[0] in keys:
            n = _number_of(a)
            lo, hi, lo_open = LIMITS[keys[a.option_strings[0]]][:3]
            assert (n.lo > lo or (n.lo == lo and n.lo_open >= lo_open)) and n.hi <= hi, a.option_strings
    assert LIMITS["points"][0] == QualitySpec().min_points == 3
    from boresight.planning.hangar import MIN_DISTANCE_M
    room = next(a for a in parser._actions if a.option_strings == ["--room-m"])
    assert room.type.lo == MIN_DISTANCE_M
    assert ErrorSpec().pixel_sigma_px == 0.2
