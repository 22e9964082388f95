"""The intrinsics YAML reader parses OpenCV FileStorage YAML itself (no cv2.FileStorage when reading).

* regression: garbled files on which cv2.FileStorage corrupts its heap (a matrix without ``cols``; found
  by fuzzing the old reader, saved in tests/data/bad/) -- run in a subprocess, so a regression cannot
  kill pytest;
* files written by OpenCV itself read back the same as OpenCV's own reader reads them (compared in a
  subprocess, the reference being cv2.FileStorage on files it wrote);
* every validation names the key and its line.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import cv2
import numpy as np
import pytest

from boresight.errors import InputError
from boresight.formats import intrinsics as intr_mod
from boresight.formats.intrinsics import load_filestorage_yaml, read_intrinsics, write_intrinsics
from boresight.geometry.camera import Intrinsics

BAD = Path(__file__).parent / "data" / "bad"
ABORTERS = sorted(BAD.glob("intrinsics-*.yaml"))
K = np.array([[1316.0, 0.0, 642.7], [0.0, 1317.0, 477.4], [0.0, 0.0, 1.0]])
DIST = np.array([-0.32, 0.62, 2e-4, -1.5e-4, 0.01])


def run(code: str, *args, timeout=60) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code), *map(str, args)], capture_output=True,
                          text=True, timeout=timeout)


@pytest.fixture
def good(tmp_path) -> Path:
    p = tmp_path / "good.yaml"
    write_intrinsics(p, Intrinsics(1280, 960, K, DIST), {
        "intrinsics_sigma": np.array([[2.0, 2.1, 1.5, 1.6, 0.01, 0.02, 1e-4, 2e-4, 0.03]]),
        "intrinsics_sigma_names": "fx fy cx cy k1 k2 p1 p2 k3", "n_views": 12,
        "images_rejected": "left09.jpg: pattern not found; it's blurred", "per_view_rms_px": np.ones((1, 3))})
    return p


def test_the_saved_samples_are_the_matrix_without_cols_case():
    # what the fuzzer found: in each, one !!opencv-matrix has lost its 'cols:' key
    assert len(ABORTERS) >= 3
    for p in ABORTERS:
        text = p.read_bytes().decode("utf-8", "replace")
        blocks = text.split("!!opencv-matrix")[1:]
        assert any("\n   cols:" not in b.split("data:")[0] for b in blocks), p.name


def test_garbled_then_valid_reads_in_one_process_never_abort(good):
    """The scenario of the issue: a garbled file gives a clean error, later reads in the same process
    must keep working (cv2.FileStorage aborted with 'malloc(): invalid size' here)."""
    code = """
        import sys
        from boresight.errors import InputError
        from boresight.formats.intrinsics import read_intrinsics
        good, bad = sys.argv[1], sys.argv[2:]
        for round_ in range(3):
            for p in bad:
                try:
                    read_intrinsics(p)
                    print("ACCEPTED", p)
                except InputError as e:
                    print("InputError", e)
                print("good", read_intrinsics(good).width)
    """
    r = run(code, good, *ABORTERS)
    assert r.returncode == 0, (r.returncode, r.stderr[-500:])
    assert r.stderr == ""
    lines = r.stdout.splitlines()
    assert len(lines) == 3 * 2 * len(ABORTERS)
    assert sum(ln.startswith("InputError ") for ln in lines) == 3 * len(ABORTERS)
    assert lines.count("good 1280") == 3 * len(ABORTERS)


def test_the_samples_do_abort_opencvs_own_reader(good):
    """Control: the saved samples really trigger the OpenCV bug (else the test above proves nothing)."""
    code = """
        import sys, cv2
        for round_ in range(5):
            for p in [sys.argv[1]] + sys.argv[2:]:
                try:
                    fs = cv2.FileStorage(p, cv2.FILE_STORAGE_READ)
                    m = fs.getNode("camera_matrix").mat()
                    fs.release()
                except Exception:
                    pass
        print("survived")
    """
    r = run(code, ABORTERS[0], good)
    if r.returncode == 0:
        pytest.skip("this OpenCV no longer aborts on a matrix without cols")
    assert r.returncode < 0 or r.returncode == 134  # killed by SIGABRT / SIGSEGV


def test_read_path_never_calls_cv2_filestorage(good, monkeypatch):
    def boom(*a, **k):
        raise AssertionError("cv2.FileStorage used by the reader")
    monkeypatch.setattr(cv2, "FileStorage", boom)
    intr = read_intrinsics(good)
    assert (intr.width, intr.height) == (1280, 960)
    np.testing.assert_array_equal(intr.K, K)
    np.testing.assert_array_equal(intr.dist, DIST)
    assert intr.extra["n_views"] == 12.0 and intr.extra["images_rejected"].endswith("it's blurred")
    assert intr.extra["intrinsics_sigma"].shape == (1, 9) and intr.extra["intrinsics_sigma"][0, 8] == 0.03
    assert intr.extra["intrinsics_sigma_names"] == "fx fy cx cy k1 k2 p1 p2 k3"


OPENCV_CALIBRATION = """
    import sys, cv2, numpy as np
    rng = np.random.default_rng(3)
    fs = cv2.FileStorage(sys.argv[1], cv2.FILE_STORAGE_WRITE | cv2.FILE_STORAGE_FORMAT_YAML)
    fs.write("calibration_time", "Mon 15 Dec 2026 10:00:00 CET")
    fs.write("nr_of_frames", 8)
    fs.write("image_width", 640)
    fs.write("image_height", 480)
    fs.writeComment("flags: +fix_aspectRatio +zero_tangent_dist")
    fs.write("flags", 14)
    fs.write("camera_matrix", np.array([[657.47, 0, 319.5], [0, 657.47, 239.5], [0, 0, 1]]))
    fs.write("distortion_coefficients", np.array([[-0.418], [0.507], [0.0], [0.0], [-0.578]]))
    fs.write("avg_reprojection_error", 0.3844)
    fs.write("per_view_reprojection_errors", rng.random((8, 1)).astype(np.float32))
    fs.write("extrinsic_parameters", rng.normal(size=(8, 6)))
    fs.write("image_points", rng.random((8, 54, 2)).astype(np.float32) * 600)
    fs.write("mask", (rng.random((2, 3)) * 255).astype(np.uint8))
    fs.write("note", "operator's \\"quoted\\" note: ok")
    fs.startWriteStruct("views", cv2.FileNode_SEQ)
    fs.write("", "left01.jpg"); fs.write("", 2)
    fs.endWriteStruct()
    fs.release()
"""

OPENCV_DUMP = """
    import sys, json, cv2
    fs = cv2.FileStorage(sys.argv[1], cv2.FILE_STORAGE_READ)
    out = {}
    for key in fs.root().keys():
        n = fs.getNode(key)
        if n.isString():
            out[key] = ["str", n.string()]
        elif n.isInt() or n.isReal():
            out[key] = ["num", n.real()]
        elif n.isMap():
            m = n.mat()
            out[key] = ["mat", str(m.dtype), list(m.shape), m.ravel().tolist()]
        elif n.isSeq():
            out[key] = ["seq", n.size()]
        else:
            out[key] = ["none"]
    fs.release()
    print(json.dumps(out))
"""


def _compare_with_opencv(path: Path):
    r = run(OPENCV_DUMP, path)
    assert r.returncode == 0, r.stderr
    ref = json.loads(r.stdout)
    mine, _ = load_filestorage_yaml(path.read_text(encoding="utf-8"), path)
    assert list(mine) == list(ref)
    for key, (kind, *rest) in ref.items():
        value = mine[key]
        if kind == "str":
            assert value == rest[0], key
        elif kind == "num":
            assert isinstance(value, float) and value == rest[0], key
        elif kind == "mat":
            dtype, shape, flat = rest
            assert str(value.dtype) == dtype and list(value.shape) == shape, key
            np.testing.assert_array_equal(value.ravel(), np.array(flat, dtype=dtype), err_msg=key)
        else:
            assert isinstance(value, list) and len(value) == rest[0], key
    return mine


def test_a_file_written_by_opencv_reads_as_opencv_reads_it(tmp_path):
    p = tmp_path / "opencv.yaml"
    r = run(OPENCV_CALIBRATION, p)
    assert r.returncode == 0, r.stderr
    mine = _compare_with_opencv(p)
    assert mine["image_points"].shape == (8, 54, 2) and mine["image_points"].dtype == np.float32
    assert mine["views"] == ["left01.jpg", 2.0]
    intr = read_intrinsics(p)
    assert (intr.width, intr.height) == (640, 480) and intr.K[0, 2] == 319.5
    np.testing.assert_array_equal(intr.dist, [-0.418, 0.507, 0.0, 0.0, -0.578])  # 5x1 accepted
    assert intr.extra["flags"] == 14.0 and intr.extra["note"] == 'operator\'s "quoted" note: ok'


OPENCV4_STYLE = """\
%YAML:1.0
calibration_Time: "08/19/11 20:44:38"
image_width: 640
image_height: 480
square_Size: 50.
# flags:  +fix_aspectRatio +fix_principal_point +zero_tangent_dist
flagValue: 14
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 6.5746697810243404e+002, 0., 3.1950000000000000e+002, 0.,
       6.5746697810243404e+002, 2.3950000000000000e+002, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ -4.1802327018241026e-001, 5.0715243805833121e-001, 0., 0.,
       -5.7843596847939704e-001 ]
Image_points: !!opencv-matrix
   rows: 1
   cols: 2
   dt: "2f"
   data: [ 5.58494690e+002, 3.55650085e+002, 5.13314697e+002,
       3.59107666e+002 ]
"""


def test_opencv4_header_without_document_marker(tmp_path):
    """The layout OpenCV 3/4 write (%YAML:1.0, no '---', 3-digit exponents, quoted dt), hand-written."""
    p = tmp_path / "cv4.yaml"
    p.write_text(OPENCV4_STYLE)
    _compare_with_opencv(p)
    intr = read_intrinsics(p)
    assert intr.K[0, 0] == 657.46697810243404 and intr.dist[4] == -0.57843596847939704


def test_any_string_reads_back_as_opencv_reads_it(tmp_path):
    rng = np.random.default_rng(11)
    alphabet = [chr(c) for c in range(32, 127)] + ["é", "°", "\t", "\n", "µ"]
    strings = ["".join(rng.choice(alphabet, rng.integers(0, 14))) for _ in range(300)]
    strings += ["12", "1.5e3", "yes", "no", "null", "~", ".nan", "- x", "a: b", "#c", "[x]", "{y}", "it's", ""]
    p = tmp_path / "s.yaml"
    write_intrinsics(p, Intrinsics(640, 480, K, DIST), {f"s{i}": s for i, s in enumerate(strings)})
    r = run(OPENCV_DUMP, p)
    assert r.returncode == 0, r.stderr
    ref = json.loads(r.stdout)
    extra = read_intrinsics(p).extra
    for i, s in enumerate(strings):
        assert extra[f"s{i}"] == s, (s, extra[f"s{i}"])
        # OpenCV writes the string 'null' unquoted and its own reader then sees no value: ours keeps it
        assert ref[f"s{i}"] == (["none"] if s == "null" else ["str", s])


def edited(tmp_path, edits) -> Path:
    p = tmp_path / "cam.yaml"
    write_intrinsics(p, Intrinsics(1280, 960, K, DIST),
                     {"intrinsics_sigma": np.ones((1, 9)), "intrinsics_sigma_names": "fx fy cx cy k1 k2 p1 p2 k3"})
    text = p.read_text()
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new, 1)
    q = tmp_path / "edited.yaml"
    q.write_text(text)
    return q


W, H = "image_width: 1280", "image_height: 960"
CM, DC = "camera_matrix: !!opencv-matrix", "distortion_coefficients: !!opencv-matrix"
SIG = "intrinsics_sigma: !!opencv-matrix"
RC3 = "   rows: 3\n   cols: 3"
D15 = "   rows: 1\n   cols: 5"

# (edits, field, words in the message, text of the line the error must name (None: no line))
INVALID = [
    ([(W, "image_width: 0")], "image_width", "whole number", "image_width:"),
    ([(W, "image_width: 100001")], "image_width", "1..100000", "image_width:"),
    ([(W, "image_width: 1280.5")], "image_width", "whole number", "image_width:"),
    ([(W, 'image_width: "1280"')], "image_width", "not a number", "image_width:"),
    ([(W, "image_width: .Nan")], "image_width", "whole number", "image_width:"),
    ([(H, "image_heigth: 960")], "image_height", "missing", None),
    ([(RC3, "   rows: 3\n   cols: 2")], "camera_matrix", "9 values, its sizes and dt announce 6", CM),
    ([(RC3, "   rows: 3\n   cols: 4")], "camera_matrix", "announce 12", CM),
    ([(RC3, "   rows: -3\n   cols: -3")], "camera_matrix", "whole number", CM),
    ([(RC3, "   rows: 1\n   cols: 9")], "camera_matrix", "1x9, expected 3x3", CM),
    ([("642.70000000000005", ".Inf")], "camera_matrix", "NaN or infinite", CM),
    ([("1316., 0., 642.7", "-1316., 0., 642.7")], "camera_matrix", "fx, fy > 0", CM),
    ([("0., 0., 1. ]", "0., 0., 2. ]")], "camera_matrix", "[0, 0, 1]", CM),
    ([("   dt: d\n   data: [ 1316.", "   dt: x\n   data: [ 1316.")], "camera_matrix", "element type", CM),
    ([("   dt: d\n   data: [ 1316.", "   dt: 600d\n   data: [ 1316.")], "camera_matrix", "element type", CM),
    ([("   dt: d\n   data: [ 1316.", "   dt: u\n   data: [ 1316.")], "camera_matrix", "integers of type", CM),
    ([("   dt: d\n   data: [ 1316.", "   dt: d\n   extra: 1\n   data: [ 1316.")], "camera_matrix",
     "exactly rows, cols, dt, data", CM),
    ([("0.62, ", "0.62, 0.1, ")], "distortion_coefficients", "6 values", DC),
    ([(D15, "   rows: 1\n   cols: 6"), ("0.62, ", "0.62, 0.1, ")], "distortion_coefficients", "1x6, expected", DC),
    ([(D15, "   rows: 5\n   cols: 1"), ("0.62, ", "zero, ")], "distortion_coefficients", "must be numbers", DC),
    ([(CM, "camera_matrix: !!python/object:os.system")], None, "unsupported YAML tag", "camera_matrix:"),
    ([(CM, "camera_matrix: !!binary")], None, "unsupported YAML tag", "camera_matrix:"),
    ([(W, W + "\n" + W)], "image_width", "given twice", None),
    ([(W, "image_width: &a 1280")], None, "anchors and aliases", "image_width:"),
    ([("names: fx fy", "names: fy fx")], "intrinsics_sigma_names", "order", "intrinsics_sigma_names:"),
    ([("   rows: 1\n   cols: 9", RC3)], "intrinsics_sigma", "1x9", SIG),
    ([("data: [ 1., 1., 1.", "data: [ -1., 1., 1.")], "intrinsics_sigma", ">= 0", SIG),
    ([(W, W + "\n---\nimage_width: 3")], None, "more than one YAML document", "---\nimage_width: 3"),
    ([(W, "image width: 1280")], None, "not a valid key", "image width"),
]


@pytest.mark.parametrize("edits,field,words,where", INVALID)
def test_invalid_content_names_the_key_and_line(tmp_path, edits, field, words, where):
    p = edited(tmp_path, edits)
    with pytest.raises(InputError) as e:
        read_intrinsics(p)
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith(str(p) + ":"), msg
    assert words in msg, msg
    assert e.value.field == field
    text = p.read_text()
    if words == "given twice":  # the second occurrence
        assert e.value.line == text.splitlines().index(W, text.splitlines().index(W) + 1) + 1
    elif where is None:
        assert e.value.line is None
    else:
        assert e.value.line == text[:text.index(where)].count("\n") + 1


def test_billion_laughs_and_deep_nesting_are_refused_fast(tmp_path):
    p = tmp_path / "x.yaml"
    p.write_text("%YAML:1.0\n---\na: &a [1, 1, 1, 1, 1, 1, 1, 1, 1]\nb: &b [*a, *a, *a, *a, *a, *a, *a, *a]\n"
                 "c: [*b, *b, *b, *b, *b, *b, *b, *b]\n")
    with pytest.raises(InputError, match="anchors and aliases"):
        read_intrinsics(p)
    p.write_text("%YAML:1.0\n---\na: " + "[" * 200_000 + "]" * 200_000 + "\n")
    with pytest.raises(InputError, match="nested more than 16 levels"):
        read_intrinsics(p)


def test_file_level_refusals(tmp_path, good, monkeypatch):
    with pytest.raises(InputError, match="intrinsics file not found"):
        read_intrinsics(tmp_path / "missing.yaml")
    with pytest.raises(InputError, match="is a folder"):
        read_intrinsics(tmp_path)
    utf16 = tmp_path / "u16.yaml"
    utf16.write_bytes(good.read_text().encode("utf-16"))
    with pytest.raises(InputError, match="UTF-16 little-endian, byte-order mark FF FE"):
        read_intrinsics(utf16)
    bom = tmp_path / "bom.yaml"
    bom.write_bytes(b"\xef\xbb\xbf" + good.read_bytes())
    assert read_intrinsics(bom).K[0, 0] == 1316.0
    xml = tmp_path / "cam.xml"
    xml.write_text('<?xml version="1.0"?>\n<opencv_storage>\n</opencv_storage>\n')
    with pytest.raises(InputError, match="XML"):
        read_intrinsics(xml)
    monkeypatch.setattr(intr_mod, "MAX_INTRINSICS_BYTES", good.stat().st_size - 1)
    with pytest.raises(InputError, match="more than the .* limit"):
        read_intrinsics(good)
