"""A corpus of bad sessions, each made from ONE good simulated session by one change.

Every case must end with exit code 2 and a single line on stderr that names the offending file (or the
session.toml key) and says what is wrong — never a traceback, never a result. The good session carries
a ``pixels.csv`` with the true target pixels (an engineer's picks), so the cases that reach the solver do
not depend on target extraction; extraction is exercised in tests/test_faults.py.

Also here: the quality gates that *reject* (too few samples, float RTK, a gross outlier) rather than
refuse, inputs are never modified, and outputs are atomic (a failed solve leaves no result.json and an
existing one untouched).
"""

from __future__ import annotations

import hashlib
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from boresight.cli import main

# ------------------------------------------------------------------------------------------ fixtures


@pytest.fixture(scope="module")
def good(tmp_path_factory, simulated):
    """Simulated once per module: paper preset, seed 1, camera pan, 3 x 2 grid (T01..T06), true pixels."""
    src, truth = simulated(preset="paper", seed=1, grid=(3, 2), camera_ids=("pan",))   # shared: copied
    out = Path(shutil.copytree(src, tmp_path_factory.mktemp("good") / "session"))
    rows = ["acquisition,camera,u_px,v_px"]
    for a in truth["acquisitions"]:
        im = a["images"]["pan"]
        rows.append(f"{a['id']},pan,{im['u_px']:.3f},{im['v_px']:.3f}")
    (out / "pixels.csv").write_text("\n".join(rows) + "\n")
    return out


@pytest.fixture
def sess(tmp_path, good):
    return Path(shutil.copytree(good, tmp_path / "session"))


def solve(folder, capsys, *extra):
    rc = main(["solve", str(folder), *extra])
    out, err = capsys.readouterr()
    return rc, out, err


def hashes(folder: Path) -> dict:
    return {p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


# ------------------------------------------------------------------------------------------ editing helpers

def edit(path: Path, old: str, new: str, count: int = 1):
    text = path.read_text()
    assert old in text, (path, old)
    path.write_text(text.replace(old, new, count))


def edit_line(path: Path, number: int, fn):
    """Replace 1-based line ``number`` by ``fn(line)``."""
    lines = path.read_text().splitlines(keepends=True)
    lines[number - 1] = fn(lines[number - 1])
    path.write_text("".join(lines))


def csv_rows(path: Path):
    lines = path.read_text().splitlines()
    return lines[0], [r.split(",") for r in lines[1:]]


def write_rows(path: Path, header, rows):
    path.write_text("\n".join([header] + [",".join(r) for r in rows]) + "\n")


def window(sess: Path, acq: str):
    _, rows = csv_rows(sess / "acquisitions.csv")
    r = next(r for r in rows if r[0] == acq)
    return np.datetime64(r[1]), np.datetime64(r[2])


def map_ahrs(sess: Path, fn):
    """fn(time, [heading, pitch, roll] strings) -> new list of fields, or None to drop the row."""
    header, rows = csv_rows(sess / "ahrs.csv")
    new = [f for f in (fn(np.datetime64(r[0]), r) for r in rows) if f is not None]
    write_rows(sess / "ahrs.csv", header, new)


def map_pos(path: Path, fn):
    """fn(time, tokens) -> tokens for each data row of a .pos file (date form)."""
    out = []
    for line in path.read_text().splitlines():
        if line.startswith("%") or not line.strip():
            out.append(line)
            continue
        tok = line.split()
        t = np.datetime64(tok[0].replace("/", "-") + "T" + tok[1])
        out.append(" ".join(fn(t, tok)))
    path.write_text("\n".join(out) + "\n")


def in_window(sess, acq):
    s, e = window(sess, acq)
    return lambda t: s <= t <= e


def png(w, h, depth=np.uint8) -> bytes:
    return cv2.imencode(".png", np.zeros((h, w), depth))[1].tobytes()


# ------------------------------------------------------------------------------------------ the corpus
# Each mutation takes the session folder; the case gives the file named in the message and key words.

def _radians(sess):
    map_ahrs(sess, lambda t, r: [r[0], f"{np.radians(float(r[1])):.6f}", r[2], r[3]])


def _swap_heading_pitch_values(sess):
    map_ahrs(sess, lambda t, r: [r[0], r[2], r[1], r[3]])


def _ahrs_unsorted(sess):
    header, rows = csv_rows(sess / "ahrs.csv")
    rows[100], rows[101] = rows[101], rows[100]
    write_rows(sess / "ahrs.csv", header, rows)


def _ahrs_duplicate(sess):
    header, rows = csv_rows(sess / "ahrs.csv")
    rows.insert(50, list(rows[50]))
    write_rows(sess / "ahrs.csv", header, rows)


def _ahrs_local_time(sess):  # logged in local time (UTC+2): no sample in any window
    map_ahrs(sess, lambda t, r: [str(t + np.timedelta64(2, "h")), *r[1:]])


def _no_ahrs_in_window(sess):
    w = in_window(sess, "T04")
    map_ahrs(sess, lambda t, r: None if w(t) else r)


def _no_rtk_in_window(sess):
    w = in_window(sess, "T04")
    path = sess / "gnss/target.pos"
    lines = [ln for ln in path.read_text().splitlines()
             if ln.startswith("%") or not w(np.datetime64(ln.split()[0].replace("/", "-") + "T" + ln.split()[1]))]
    path.write_text("\n".join(lines) + "\n")


def _window_before_rtk(sess):  # a window during the camera surveys: AHRS samples but no target epoch
    edit(sess / "acquisitions.csv", "T02,2026-06-15T08:34:30.000,2026-06-15T08:34:50.000",
         "T02,2026-06-15T08:31:00.000,2026-06-15T08:31:20.000")


def _all_float(sess):
    map_pos(sess / "gnss/target.pos", lambda t, tok: tok[:5] + ["2"] + tok[6:])


def _camera_survey_float(sess):
    map_pos(sess / "gnss/pan.pos", lambda t, tok: tok[:5] + ["5"] + tok[6:])


def _pos_line(n, fn, name="target.pos"):
    return lambda sess: edit_line(sess / "gnss" / name, n, fn)


def _pos_unsorted(sess):
    path = sess / "gnss/target.pos"
    lines = path.read_text().splitlines(keepends=True)
    lines[20], lines[21] = lines[21], lines[20]
    path.write_text("".join(lines))


def _pos_no_header(sess):
    path = sess / "gnss/target.pos"
    path.write_text("".join(ln for ln in path.read_text().splitlines(keepends=True) if not ln.startswith("%")))


def _acq(old, new):
    return lambda sess: edit(sess / "acquisitions.csv", old, new)


def _image(name, data):
    return lambda sess: (sess / "images/pan" / name).write_bytes(data if isinstance(data, bytes) else data(sess))


def _toml(old, new):
    return lambda sess: edit(sess / "session.toml", old, new)


def _append_toml(text):
    return lambda sess: (sess / "session.toml").write_text((sess / "session.toml").read_text() + text)


def _all_images_empty(sess):
    header, rows = csv_rows(sess / "acquisitions.csv")
    write_rows(sess / "acquisitions.csv", header, [r[:3] + [""] for r in rows])
    (sess / "pixels.csv").unlink()


def _pixels(old, new):
    return lambda sess: edit(sess / "pixels.csv", old, new)


def _utc_label(sess):  # the files are GPST but session.toml says UTC: every window 18 s late
    edit(sess / "session.toml", 'time_scale = "GPST"', 'time_scale = "UTC"')


def _shift_declination(sess):
    edit(sess / "session.toml", "declination_deg = 4.317", "declination_deg = -4.317")


def _collinear(sess):  # keep the top row of the grid only: three points on one image line
    for name in ("acquisitions.csv", "pixels.csv"):
        header, rows = csv_rows(sess / name)
        write_rows(sess / name, header, [r for r in rows if r[0] in ("T01", "T02", "T03")])


def _yaml(sess):
    p = sess / "intrinsics/pan.yaml"
    p.write_bytes(p.read_bytes()[:60] + b"\x00\xff]]{{: -\n")


CASES = [
    # session.toml
    pytest.param(_toml('name = "sim', 'name = "sim\n[ahrs'), "session.toml", ["TOML syntax error"], id="toml-syntax"),
    pytest.param(_toml("[target]", "colour = 3\n[target]"), "session.toml", ["unknown key", "colour"],
                 id="toml-unknown-key"),
    pytest.param(_append_toml("\n[quality]\nmax_rtk_sd = 0.1\n"), "session.toml", ["unknown key", "max_rtk_sd"],
                 id="toml-unknown-quality-key"),
    pytest.param(_toml("declination_deg = 4.317", "declination_deg = 250"), "session.toml",
                 ["ahrs.declination_deg", "outside"], id="declination-out-of-range"),
    pytest.param(_shift_declination, "session.toml", ["ahrs.declination_deg", "World Magnetic Model", "sign"],
                 id="declination-wrong-sign"),
    pytest.param(_toml('time_scale = "GPST"', 'time_scale = "TAI"'), "session.toml", ["time_scale", "not one of"],
                 id="time-scale-unknown"),
    pytest.param(_toml('file = "ahrs.csv"', 'file = "ahrs_log.csv"'), "session.toml", ["ahrs.file", "not found"],
                 id="ahrs-file-missing"),
    pytest.param(_append_toml("\n[quality]\nmin_points = 1\n"), "session.toml", ["quality.min_points", "outside"],
                 id="quality-out-of-range"),
    pytest.param(_toml("    -4.0,\n    0.0,\n    -1.0,", "    30.0,\n    0.0,\n    -1.0,"), "nominal_ypr_deg",
                 ["camera pan", "from session.toml nominal_ypr_deg", "unit, declination or frame mistake"],
                 id="nominal-far-from-estimate"),
    # ahrs.csv
    pytest.param(_radians, "ahrs.csv",
                 ["heading_deg", "values all lie in 2.08 .. 2.09", "radians instead of degrees", "nominal_ypr_deg"],
                 id="ahrs-heading-in-radians"),
    pytest.param(_swap_heading_pitch_values, "ahrs.csv", ["pitch_deg", "outside [-90, 90]"],
                 id="ahrs-swapped-columns"),
    pytest.param(lambda s: edit(s / "ahrs.csv", "time,heading_deg,pitch_deg,roll_deg",
                                "time,pitch_deg,heading_deg,roll_deg"), "ahrs.csv", ["header must be exactly"],
                 id="ahrs-swapped-header"),
    pytest.param(lambda s: edit_line(s / "ahrs.csv", 40, lambda ln: ln.split(",")[0] + ",nan,0.8,-0.4\n"),
                 "ahrs.csv:40", ["heading_deg", "not a number"], id="ahrs-nan"),
    pytest.param(lambda s: edit_line(s / "ahrs.csv", 41, lambda ln: ln.rsplit(",", 1)[0] + "\n"), "ahrs.csv:41",
                 ["3 fields", "header has 4"], id="ahrs-truncated-line"),
    pytest.param(lambda s: edit_line(s / "ahrs.csv", 42, lambda ln: ln.replace(",", ";", 1)), "ahrs.csv:42",
                 ["fields"], id="ahrs-garbled-line"),
    pytest.param(lambda s: edit_line(s / "ahrs.csv", 43, lambda ln: ln.replace(",", "Z,", 1)), "ahrs.csv:43",
                 ["time", "naive ISO 8601"], id="ahrs-time-with-zone"),
    pytest.param(_ahrs_unsorted, "ahrs.csv:103", ["time", "out of order"], id="ahrs-non-monotonic"),
    pytest.param(_ahrs_duplicate, "ahrs.csv:53", ["time", "duplicate"], id="ahrs-duplicate-time"),
    pytest.param(lambda s: (s / "ahrs.csv").write_bytes((s / "ahrs.csv").read_bytes()[:500] + b"\xff\xfe\x00"),
                 "ahrs.csv", ["not UTF-8"], id="ahrs-binary-garbage"),
    pytest.param(_ahrs_local_time, "acquisitions.csv:2", ["no AHRS sample", "time scales do not match"],
                 id="ahrs-local-time"),
    pytest.param(_no_ahrs_in_window, "acquisitions.csv:5", ["no AHRS sample in window", "do not match"],
                 id="window-without-ahrs"),
    # acquisitions.csv
    pytest.param(_acq("T02,", "T01,"), "acquisitions.csv:3", ["id", "'T01' already used on line 2"],
                 id="acq-duplicate-id"),
    pytest.param(_acq("T02,", ","), "acquisitions.csv:3", ["empty acquisition id"], id="acq-empty-id"),
    pytest.param(_acq("T02,2026-06-15T08:34:30.000,2026-06-15T08:34:50.000",
                      "T02,2026-06-15T08:34:50.000,2026-06-15T08:34:30.000"), "acquisitions.csv:3",
                 ["end", "start is not before end"], id="acq-start-after-end"),
    pytest.param(_acq("id,start,end,pan", "id,start,end,pan2"), "acquisitions.csv:1",
                 ["pan2", "not a camera id"], id="acq-unknown-camera-column"),
    pytest.param(_acq("2026-06-15T08:34:30.000", "2026-06-15 8:34:30"), "acquisitions.csv:3",
                 ["start", "not a naive ISO 8601"], id="acq-bad-time"),
    pytest.param(_window_before_rtk, "acquisitions.csv:3", ["no target RTK epoch", "target.pos"],
                 id="window-without-rtk-epoch"),
    pytest.param(_no_rtk_in_window, "acquisitions.csv:5", ["no target RTK epoch", "do not match"],
                 id="rtk-gap-over-window"),
    pytest.param(_utc_label, "acquisitions.csv", ["usable points (need 3", "time_scale = 'UTC'", "target moved"],
                 id="time-scale-utc-vs-gpst"),
    pytest.param(_all_images_empty, "acquisitions.csv", ["pan", "has no image in any acquisition"],
                 id="camera-without-points"),
    # images
    pytest.param(lambda s: (s / "images/pan/T02.png").unlink(), "acquisitions.csv:3",
                 ["images/pan/T02.png", "not found"], id="image-missing"),
    # a truncated image is no longer a refusal but that camera's rejected point: tests/test_reading_side.py
    pytest.param(_image("T04.png", png(640, 480)), "images/pan/T04.png", ["640x480", "1280x960", "intrinsics"],
                 id="image-size-not-intrinsics"),
    pytest.param(_image("T05.png", b"this is not an image\n"), "images/pan/T05.png", ["not a readable image"],
                 id="image-not-an-image"),
    pytest.param(_image("T06.png", lambda s: cv2.imencode(".png", np.zeros((960, 1280), bool).astype(np.uint8) * 0,
                                                          [cv2.IMWRITE_PNG_BILEVEL, 1])[1].tobytes()),
                 "images/pan/T06.png", ["bit depth 1"], id="image-1-bit"),
    # intrinsics
    pytest.param(_yaml, "intrinsics/pan.yaml", ["not a readable OpenCV FileStorage YAML"], id="intrinsics-garbled"),
    pytest.param(lambda s: edit(s / "intrinsics/pan.yaml", "image_width: 1280", "image_width: 1280.5"),
                 "intrinsics/pan.yaml", ["image_width", "whole number"], id="intrinsics-bad-width"),
    # .pos files
    pytest.param(_pos_line(30, lambda ln: ln[:60] + "\n"), "target.pos:30", ["fields", "column header announces"],
                 id="pos-truncated-line"),
    pytest.param(_pos_line(31, lambda ln: ln.replace("41.1", "4l.1", 1)), "target.pos:31",
                 ["latitude(deg)", "not a number"], id="pos-garbled-number"),
    pytest.param(_pos_line(32, lambda ln: re.sub(r" \d+\.\d{4} ", " nan ", ln, count=1)), "target.pos:32",
                 ["height(m)", "'nan' is not a number"], id="pos-nan"),
    pytest.param(_pos_line(33, lambda ln: ln.replace("   1  1", "   7  1", 1)), "target.pos:33",
                 ["Q", "quality 1..6"], id="pos-q-out-of-range"),
    pytest.param(_pos_unsorted, "target.pos:22", ["time", "out of order"], id="pos-non-monotonic"),
    pytest.param(_pos_no_header, "target.pos", ["no RTKLIB column-header line"], id="pos-no-header"),
    pytest.param(_pos_line(12, lambda ln: ln.replace("0.0040", "-0.0040", 1), "pan.pos"), "pan.pos:12",
                 ["sdn(m)", "negative standard deviation"], id="pos-negative-sd"),
    pytest.param(_pos_line(8, lambda ln: ln.replace("latitude(deg)", "latitude(dms)"), "target.pos"),
                 "target.pos:8", ["unsupported solution layout", "latitude(dms)"], id="pos-dms-layout"),
    pytest.param(_camera_survey_float, "pan.pos", ["camera pan", "no fixed (Q=1) epoch"], id="camera-survey-not-fixed"),
    pytest.param(_all_float, "target.pos", ["only 0 usable points", "no fixed RTK epoch in window"],
                 id="target-never-fixed"),
    # pixels.csv
    pytest.param(_pixels("T03,pan", "T99,pan"), "pixels.csv:4", ["acquisition", "'T99' is not an acquisition id"],
                 id="pixels-unknown-acquisition"),
    pytest.param(_pixels("T03,pan", "T02,pan"), "pixels.csv:4", ["(T02, pan) already given"],
                 id="pixels-duplicate"),
    pytest.param(_pixels("T03,pan,", "T03,pan,-9"), "pixels.csv:4", ["u_px", "outside the image"],
                 id="pixels-outside-image"),
    # geometry
    pytest.param(_collinear, "acquisitions.csv", ["degenerate geometry", "nearly collinear", "min_spread_ratio"],
                 id="points-collinear"),
]


@pytest.mark.parametrize("mutate, where, words", CASES)
def test_bad_session_exits_2_with_one_clear_line(sess, capsys, mutate, where, words):
    mutate(sess)
    before = hashes(sess)
    rc, out, err = solve(sess, capsys, "--json", str(sess.parent / "result.json"))   # (inside the session: refused)
    assert rc == 2, (out, err)
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert err.startswith("boresight solve: error: ")
    assert where in err, err
    for w in words:
        assert w.lower() in err.lower(), (w, err)
    assert not (sess.parent / "result.json").exists()
    assert hashes(sess) == before  # inputs never modified, nothing written into the session


@pytest.mark.parametrize("mutate, words", [
    (_radians, ["radians"]),
    (_pos_line(30, lambda ln: ln[:60] + "\n"), ["target.pos:30"]),
    (_toml('name = "sim', 'name = "sim\n[ahrs'), ["session.toml:1", "TOML syntax error"]),
], ids=["radians", "pos-truncated", "toml-syntax"])
@pytest.mark.slow
def test_real_cli_process_prints_one_line_and_exits_2(sess, mutate, words):
    mutate(sess)
    p = subprocess.run([sys.executable, "-m", "boresight", "solve", str(sess)], capture_output=True, text=True)
    assert p.returncode == 2, p.stderr
    assert len(p.stderr.strip().splitlines()) == 1 and "Traceback" not in p.stderr, p.stderr
    for w in words:
        assert w in p.stderr


# ------------------------------------------------------------------------------------------ gates that reject


def _acq_result(d, acq):
    return next(a for a in d["acquisitions"] if a["id"] == acq)


def _point(d, acq, cam="pan"):
    c = next(c for c in d["cameras"] if c["id"] == cam)
    return next(p for p in c["points"] if p["acquisition"] == acq)


def test_good_session_solves_and_writes_json(sess, capsys):
    before = hashes(sess)
    rc, out, err = solve(sess, capsys, "--json", str(sess.parent / "r.json"))
    assert rc == 0, err
    d = json.loads((sess.parent / "r.json").read_text())
    assert all(a["used"] for a in d["acquisitions"]) and d["cameras"][0]["n_used"] == 6
    assert d["quality"]["max_target_spread_m"] == 0.05
    assert hashes(sess) == before


def test_too_few_ahrs_samples_and_no_fixed_epoch_are_rejections(sess, capsys):
    w2, w5 = in_window(sess, "T02"), in_window(sess, "T05")
    kept = []

    def thin(t, r):  # leave 3 samples in T02's window
        if w2(t):
            kept.append(t)
            return r if len(kept) <= 3 else None
        return r
    map_ahrs(sess, thin)
    map_pos(sess / "gnss/target.pos", lambda t, tok: tok[:5] + ["2"] + tok[6:] if w5(t) else tok)
    rc, out, err = solve(sess, capsys, "--json", str(sess.parent / "r.json"))
    assert rc == 0, err
    d = json.loads((sess.parent / "r.json").read_text())
    a2, a5 = _acq_result(d, "T02"), _acq_result(d, "T05")
    assert not a2["used"] and a2["reason"].startswith("3 AHRS samples in window < 10")
    assert not a5["used"] and a5["reason"].startswith("no fixed RTK epoch in window")
    assert [a["id"] for a in d["acquisitions"] if not a["used"]] == ["T02", "T05"]
    # the points of rejected acquisitions stay in the camera's points, not used, with the same reason
    for acq, a in (("T02", a2), ("T05", a5)):
        p = _point(d, acq)
        assert p["used"] is False and p["reason"] == a["reason"]
    assert d["cameras"][0]["n_used"] == 4 and d["cameras"][0]["n_rejected"] == 2
    assert "T02: 3 AHRS samples" in out and "T05: no fixed RTK epoch" in out


def test_ahrs_noise_and_drift_gates(sess, capsys):
    w3, w4 = in_window(sess, "T03"), in_window(sess, "T04")
    rng = np.random.default_rng(0)
    t0 = window(sess, "T04")[0]

    def disturb(t, r):
        h, p, rr = (float(x) for x in r[1:])
        if w3(t):
            h += 0.6 * rng.standard_normal()
        if w4(t):  # a slow 0.5 deg roll drift across the window (std stays small)
            rr += 0.5 * ((t - t0) / np.timedelta64(20, "s"))
        return [r[0], f"{h % 360:.4f}", f"{p:.4f}", f"{rr:.4f}"]
    map_ahrs(sess, disturb)
    rc, out, err = solve(sess, capsys, "--json", str(sess.parent / "r.json"))
    assert rc == 0, err
    d = json.loads((sess.parent / "r.json").read_text())
    assert re.fullmatch(r"AHRS heading std 0\.\d\d deg > 0\.20 deg", _acq_result(d, "T03")["reason"])
    assert "AHRS roll drift 0.50 deg > 0.05 deg" in _acq_result(d, "T04")["reason"]
    assert [a["id"] for a in d["acquisitions"] if not a["used"]] == ["T03", "T04"]


def test_one_gross_point_is_exactly_the_one_rejected(sess, capsys):
    # 40 px on T05 (the error model expects ~4-8 px from the 1-2 cm target RTK error at 4 m)
    header, rows = csv_rows(sess / "pixels.csv")
    for r in rows:
        if r[0] == "T05":
            r[2] = f"{float(r[2]) + 40:.3f}"
    write_rows(sess / "pixels.csv", header, rows)
    rc, out, err = solve(sess, capsys, "--json", str(sess.parent / "r.json"))
    assert rc == 0, err
    d = json.loads((sess.parent / "r.json").read_text())
    pts = d["cameras"][0]["points"]
    assert [p["acquisition"] for p in pts if not p["used"]] == ["T05"]
    assert _point(d, "T05")["reason"].startswith("outlier: normalised residual")
    assert all(a["used"] for a in d["acquisitions"])  # the acquisition itself is fine
    assert "point T05 not used: outlier" in out


def test_outlier_test_refuses_rather_than_keep_an_outlier_at_min_points(sess, capsys):
    for name in ("acquisitions.csv", "pixels.csv"):
        header, rows = csv_rows(sess / name)
        rows = [r for r in rows if r[0] in ("T01", "T03", "T05")]
        if name == "pixels.csv":
            rows[1][3] = f"{float(rows[1][3]) + 80:.3f}"
        write_rows(sess / name, header, rows)
    rc, out, err = solve(sess, capsys)
    assert rc == 2
    assert "only 2 usable points (need 3" in err and "outlier: normalised residual" in err


# ------------------------------------------------------------------------------------------ atomic outputs


def test_failing_solve_leaves_an_existing_result_untouched(sess, tmp_path, capsys):
    result = tmp_path / "result.json"
    rc, _, err = solve(sess, capsys, "--json", str(result))
    assert rc == 0, err
    good_bytes = result.read_bytes()
    _radians(sess)
    rc, _, err = solve(sess, capsys, "--json", str(result))
    assert rc == 2 and "radians" in err
    assert result.read_bytes() == good_bytes
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".result.json")] == []


def test_write_result_is_atomic_when_interrupted(tmp_path, monkeypatch):
    from boresight.formats import output
    target = tmp_path / "result.json"
    target.write_text('{"old": true}\n')

    def boom(*a, **k):
        raise KeyboardInterrupt
    monkeypatch.setattr(output.os, "replace", boom)
    with pytest.raises(KeyboardInterrupt):
        output.atomic_write_text(target, '{"new": true}\n')
    assert target.read_text() == '{"old": true}\n'
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result.json"]  # no temporary left behind


def test_point_spread_along_and_across_the_best_fit_line():
    from boresight.estimate.align import point_spread_deg

    def unit(az_el_deg):
        az, el = np.radians(np.asarray(az_el_deg, float)).T
        return np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), -np.sin(el)], -1)
    grid = unit([(a, e) for a in (-10, 0, 10) for e in (-8, 8)])
    along, across = point_spread_deg(grid)
    assert along == pytest.approx(np.degrees(np.arctan(np.tan(np.radians(10)) * np.sqrt(2 / 3))), rel=0.05)
    assert across / along > 0.7
    line = unit([(a, 0.3 * a + 2) for a in (-10, -3, 4, 10)])
    along, across = point_spread_deg(line)
    assert along > 5 and across < 0.05 * along
    along, across = point_spread_deg(unit([(5, 5), (5.01, 5), (5, 5.01)]))
    assert along < 0.01
