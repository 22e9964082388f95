"""Hostile and unlucky inputs: nothing outside the session is read, nothing the user owns is overwritten, no
input exhausts memory, numbers that break the math are input errors, and every refusal is one line.

Each case starts from one good simulated session (pan, 3 x 2, the true pixels picked in pixels.csv) and
makes one change; beside it, the outcome it must have:

* ``refused``: exit 2, exactly one line on stderr naming the file (and line, field where there is one),
  nothing written, every input byte-identical;
* ``solved``: exit 0 with the bad part rejected and its reason in result.json.
"""

from __future__ import annotations

import hashlib
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from boresight.cli import main
from boresight.simulate import simulate_session

BAD = Path(__file__).parent / "data" / "bad"


@pytest.fixture(scope="module")
def good(tmp_path_factory, simulated):
    src, truth = simulated(preset="paper", seed=1, grid=(3, 2), camera_ids=("pan",))   # shared: copied
    out = Path(shutil.copytree(src, tmp_path_factory.mktemp("hostile") / "session"))
    rows = ["acquisition,camera,u_px,v_px"]
    for a in truth["acquisitions"]:
        im = a["images"]["pan"]
        rows.append(f"{a['id']},pan,{im['u_px']:.3f},{im['v_px']:.3f}")
    (out / "pixels.csv").write_text("\n".join(rows) + "\n")
    return out


@pytest.fixture
def sess(tmp_path, good):
    return Path(shutil.copytree(good, tmp_path / "work" / "session"))


def hashes(folder: Path) -> dict:
    return {p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def edit(path: Path, old: str, new: str):
    text = path.read_text()
    assert old in text, (path, old)
    path.write_text(text.replace(old, new, 1))


def refused(capsys, argv, *, names, before=None, folder=None):
    rc = main(argv)
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert rc == 2, (rc, out, err)
    assert len(lines) == 1 and "Traceback" not in err, err
    for n in names:
        assert n in lines[0], (n, lines[0])
    if before is not None:
        assert hashes(folder) == before, "an input changed"
    return lines[0]


# ---------------------------------------------------------------------------------- paths out of the session

def _outside(sess: Path) -> Path:
    o = sess.parent / "outside"
    o.mkdir(exist_ok=True)
    return o


_ARMED, _OPENED = [False], []


def _audit(event, args):
    if _ARMED[0] and event == "open" and isinstance(args[0], str) and ("outside" in args[0]
                                                                      or args[0].startswith("/etc/")):
        _OPENED.append(args[0])


sys.addaudithook(_audit)

PATH_CASES = [  # (id, file to edit, old, new, names in the message)
    ("image-dotdot", "acquisitions.csv", "images/pan/T05.png", "../outside/T05.png", ["acquisitions.csv:6", "pan"]),
    ("image-deep-dotdot", "acquisitions.csv", "images/pan/T02.png", "images/../../../outside/T02.png",
     ["acquisitions.csv:3", "pan"]),
    ("image-absolute", "acquisitions.csv", "images/pan/T03.png", "/etc/hostname", ["acquisitions.csv:4", "pan"]),
    ("ahrs-passwd", "session.toml", 'file = "ahrs.csv"', 'file = "../../../../etc/passwd"',
     ["session.toml", "ahrs.file"]),
    ("target-dotdot", "session.toml", 'file = "gnss/target.pos"', 'file = "gnss/../../outside/target.pos"',
     ["session.toml", "target.file"]),
    ("intrinsics-dotdot", "session.toml", 'intrinsics = "intrinsics/pan.yaml"', 'intrinsics = "../outside/pan.yaml"',
     ["session.toml", "cameras[0].intrinsics"]),
    ("position-backslash", "session.toml", 'position = "gnss/pan.pos"', 'position = "gnss\\\\pan.pos"',
     ["session.toml", "cameras[0].position"]),
]


@pytest.mark.parametrize("case", PATH_CASES, ids=[c[0] for c in PATH_CASES])
def test_paths_out_of_the_session_are_refused_without_opening_them(sess, capsys, case):
    _, name, old, new, names = case
    out = _outside(sess)
    for f in ("T05.png", "T02.png", "target.pos", "pan.yaml"):      # real files out there: they must not be read
        src = {"T05.png": "images/pan/T05.png", "T02.png": "images/pan/T02.png", "target.pos": "gnss/target.pos",
               "pan.yaml": "intrinsics/pan.yaml"}[f]
        shutil.copy(sess / src, out / f)
    edit(sess / name, old, new)
    before = hashes(sess)
    _OPENED.clear()
    _ARMED[0] = True
    try:
        line = refused(capsys, ["solve", str(sess), "--json", str(sess.parent / "r.json")], names=names,
                       before=before, folder=sess)
    finally:
        _ARMED[0] = False                                         # audit hooks cannot be removed: disarm it
    assert _OPENED == [], _OPENED
    assert not (sess.parent / "r.json").exists()
    assert "root:" not in line                                    # nothing of /etc/passwd is quoted


@pytest.mark.slow
def test_a_solve_opens_nothing_outside_the_session_the_venv_and_the_system(good, tmp_path):
    # audit every open() of a whole solve in a fresh process
    script = f"""
import sys, os
allowed = [{str(good)!r}, sys.prefix, sys.base_prefix, "/usr", "/lib", "/etc/ld.so", "/proc", "/sys", "/dev",
           {str(tmp_path)!r}, os.path.realpath(sys.prefix), os.path.realpath(sys.base_prefix), "/root/.pyenv",
           {str(Path(__file__).parents[1])!r}, "/tmp/"]
bad = []
def audit(event, args):
    if event == "open" and isinstance(args[0], (str, bytes)):
        p = os.path.abspath(os.fsdecode(args[0]))
        if not any(p.startswith(a) for a in allowed):
            bad.append(p)
sys.addaudithook(audit)
from boresight.cli import main
rc = main(["solve", {str(good)!r}, "--json", {str(tmp_path / "r.json")!r}, "--no-progress"])
print("BAD", bad)
sys.exit(rc)
"""
    p = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    bad = [b for b in eval(p.stdout.strip().splitlines()[-1][4:]) if not b.startswith(str(good))]
    assert bad == [], bad


# --------------------------------------------------------------------------------- outputs that destroy inputs

def test_an_output_that_is_an_input_is_refused(sess, capsys):
    before = hashes(sess)
    for target in ("session.toml", "images/pan/T01.png", "ahrs.csv"):
        refused(capsys, ["solve", str(sess), "--json", str(sess / target)], names=[target], before=before, folder=sess)


def test_calibration_never_writes_over_its_images(tmp_path, capsys):
    images = sorted((Path(__file__).parent / "data" / "chessboard-7x5-320x240").glob("*.jpg"))[:4]
    work = tmp_path / "imgs"
    work.mkdir()
    copies = [Path(shutil.copy(p, work / p.name)) for p in images]
    before = hashes(work)
    refused(capsys, ["calibrate-intrinsics", *map(str, copies), "--pattern", "chessboard", "--cols", "7", "--rows", "5",
                     "--spacing-mm", "25", "--out", str(copies[0])], names=["--out", copies[0].name],
            before=before, folder=work)


# ------------------------------------------------------------------------------------------ decompression bombs

# the peak resident memory of this process (KiB): /proc's VmHWM, not getrusage's ru_maxrss, which Linux keeps
# across execve (a child of a large pytest process would report the parent's size)
PEAK = """
import sys
def peak_kib():
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1])
"""

@pytest.mark.slow
@pytest.mark.parametrize("sample", ["image-bomb-20000x20000.bmp", "image-huge-ihdr-100000x100000.png",
                                    "image-truncated.png", "image-corrupt-zlib-valid-crc.png", "image-text.png"])
def test_bomb_and_corrupt_images_are_one_line_with_bounded_memory(good, tmp_path, sample):
    sess = Path(shutil.copytree(good, tmp_path / "s"))
    shutil.copy(BAD / sample, sess / "images" / "pan" / "T04.png")
    p = subprocess.run([sys.executable, "-c", PEAK + f"""
from boresight.cli import main
rc = main(["solve", {str(sess)!r}, "--no-progress"])
sys.stdout.write(" " + str(peak_kib()))
sys.exit(rc)"""], capture_output=True, text=True)
    if sample == "image-truncated.png":      # an accident of a test day: that point rejected, the session solved
        assert p.returncode == 0, p.stderr
        assert "point T04 not used: image images/pan/T04.png is damaged: truncated" in p.stdout, p.stdout
    else:
        assert p.returncode == 2, p.stderr
        assert len(p.stderr.strip().splitlines()) == 1 and "T04.png" in p.stderr, p.stderr
    assert int(p.stdout.split()[-1]) < 400_000, p.stdout    # KiB: the imports alone are ~200 MB; no image decoded


@pytest.mark.slow
def test_peak_memory_of_a_paper_sized_solve_is_bounded(tmp_path):
    # the stated bound (docs/session-format.md): a solve holds one decoded image at a time (plus those awaiting
    # a second look); a paper-sized session (45 images, 1280 x 960 and 320 x 240) stays under 400 MB
    folder = tmp_path / "paper"
    simulate_session(folder, preset="paper", seed=2)
    p = subprocess.run([sys.executable, "-c", PEAK + f"""
from boresight.estimate.pipeline import solve_session
solve_session({str(folder)!r}, uncertainty=False)
print(peak_kib())"""], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert int(p.stdout.strip()) < 400_000, p.stdout


# ------------------------------------------------------------------------------- numbers that break the math

@pytest.mark.parametrize("key,value", [("ahrs_bias_sigma_deg", [1e308, 0.1, 0.1]), ("pixel_sigma_px", 1e9),
                                       ("pixel_sigma_px", float("nan")), ("target_sigma_m", 1e6),
                                       ("declination_sigma_deg", float("inf")), ("camera_sigma_m", -0.01)])
def test_sigmas_beyond_physics_are_input_errors(sess, capsys, key, value):
    import tomllib

    import tomli_w
    doc = tomllib.loads((sess / "session.toml").read_text())
    doc["errors"][key] = value
    (sess / "session.toml").write_text(tomli_w.dumps(doc))
    line = refused(capsys, ["solve", str(sess)], names=["session.toml", f"errors.{key}", "outside"])
    assert "inf" not in line.split(":")[-1] or "inf" in str(value)


def test_a_covariance_with_correlation_above_one_is_an_input_error(sess, capsys):
    lines = (sess / "gnss" / "target.pos").read_text().splitlines()
    k = next(i for i, line in enumerate(lines) if not line.startswith("%"))
    fields = lines[k].split()
    # llh layout: date time lat lon h Q ns sdn sde sdu sdne ...: sdne 10 x sdn > sqrt(sdn sde)
    fields[10] = f"{10 * float(fields[7]):.4f}"
    lines[k] = "  ".join(fields)
    (sess / "gnss" / "target.pos").write_text("\n".join(lines) + "\n")
    refused(capsys, ["solve", str(sess)], names=["target.pos", f":{k + 1}"])


@pytest.mark.parametrize("argv,option", [
    (["--points", "100000000"], "--points"), (["--gps-sigma-mm", "nan"], "--gps-sigma-mm"),
    (["--ifov-deg", "-1"], "--ifov-deg"), (["--points", "2"], "--points"), (["--distances", "0,4"], "--distances"),
    (["--spread", "1.5"], "--spread"), (["--ahrs-bias-sigma-deg", "1", "2"], "--ahrs-bias-sigma-deg"),
])
def test_plan_options_are_bounded_and_named(capsys, argv, option):
    base = {"--fov-deg": ["48.6", "37.6"], "--ifov-deg": ["0.041"], "--gps-sigma-mm": ["3"], "--gps-ppm": ["1"]}
    base[argv[0]] = argv[1:]
    refused(capsys, ["plan"] + [x for k, v in base.items() for x in (k, *v)], names=[option])


# ----------------------------------------------------------------------------------------- one line, the user's words

def test_unwritable_output_names_the_path_given(sess, capsys, tmp_path):
    target = tmp_path / "a_folder"
    target.mkdir()
    line = refused(capsys, ["solve", str(sess), "--json", str(target)], names=[str(target)])
    assert ".tmp" not in line


def test_utf16_pos_is_named_and_a_bom_in_session_toml_is_accepted(sess, capsys):
    toml = sess / "session.toml"
    toml.write_bytes(b"\xef\xbb\xbf" + toml.read_bytes())
    pos = sess / "gnss" / "pan.pos"
    pos.write_bytes(pos.read_text().encode("utf-16"))
    line = refused(capsys, ["solve", str(sess)], names=["pan.pos", "UTF-16"])
    assert "column-header" not in line


@pytest.mark.slow
def test_no_numerical_warning_reaches_the_terminal(good, tmp_path):
    p = subprocess.run([sys.executable, "-W", "default", "-m", "boresight", "solve", str(good), "--no-progress"],
                       capture_output=True, text=True)
    assert p.returncode == 0 and "RuntimeWarning" not in p.stderr, p.stderr


def test_leap_second_in_a_utc_csv_is_the_leap_second():
    # IERS Bulletin C 52: GPS-UTC = 17 s until 2016-12-31T23:59:60 UTC, 18 s from 2017-01-01T00:00:00 UTC
    from boresight.formats.csvfile import parse_times

    t = parse_times(["2016-12-31T23:59:59.500", "2016-12-31T23:59:60.500", "2017-01-01T00:00:00.500"], [2, 3, 4],
                    Path("ahrs.csv"), "time", "UTC")
    assert [str(x) for x in t.astype("datetime64[ms]")] == ["2017-01-01T00:00:16.500", "2017-01-01T00:00:17.500",
                                                          "2017-01-01T00:00:18.500"]
    assert np.all(np.diff(t.astype(np.int64)) == 10**9)


def test_report_and_batch_outputs_never_overlap_a_session(sess, capsys):
    before = hashes(sess)
    refused(capsys, ["report", str(sess), "--out", str(sess / "report")], names=["--out"], before=before, folder=sess)
    refused(capsys, ["batch", str(sess), "--out", str(sess.parent)], names=["--out"], before=before, folder=sess)


@pytest.fixture
def seconds(request):
    """Fail the test, rather than hang the suite, when its body runs past ``limit_s`` (SIGALRM)."""
    import signal

    def alarm(limit_s):
        def boom(*_):
            raise AssertionError(f"still running after {limit_s} s (catastrophic regex backtracking?)")
        signal.signal(signal.SIGALRM, boom)
        signal.alarm(limit_s)
    yield alarm
    signal.alarm(0)


def _last_row_field(path: Path, sep: str | None, k: int, new: str, integers: bool = False):
    """Replace field ``k`` of the file's last row with ``new``; ``integers``: every other row's angles written
    as integers first (a logger at 1 deg resolution), the input that made the column check backtrack."""
    lines = path.read_text().splitlines()
    body = [i for i, t in enumerate(lines) if t.strip() and not t.startswith(("%", "time"))]
    for i in body:
        f = lines[i].split(sep)
        if integers:
            f[1:4] = [str(int(round(float(x)))) for x in f[1:4]]
        lines[i] = (sep or "  ").join(f)
    f = lines[body[-1]].split(sep)
    f[k] = new
    lines[body[-1]] = (sep or "  ").join(f)
    path.write_text("\n".join(lines) + "\n")
    return body[-1] + 1


def test_a_bad_value_after_thousands_of_integer_angles_is_refused_at_once(sess, capsys, seconds):
    # an ahrs.csv of whole degrees with one bad heading on its last line: the one-pass column check once
    # backtracked through 3**n splits of the integers before it (16 rows took 30 s; this file has ~36000)
    line = _last_row_field(sess / "ahrs.csv", ",", 1, "x", integers=True)
    before = hashes(sess)
    seconds(20)
    refused(capsys, ["solve", str(sess), "--no-progress"], names=[f"ahrs.csv:{line}", "heading_deg", "'x'"],
            before=before, folder=sess)


def test_a_bad_satellite_count_on_the_last_epoch_is_refused_at_once(sess, capsys, seconds):
    line = _last_row_field(sess / "gnss" / "target.pos", None, 6, "1x")   # ns: integers on every row
    before = hashes(sess)
    seconds(20)
    refused(capsys, ["solve", str(sess), "--no-progress"], names=[f"target.pos:{line}", "'1x'"],
            before=before, folder=sess)
