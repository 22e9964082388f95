"""Hostile result JSON files (RESULT of export, compare, combine): each class several cases, each refused by
every one of the three commands in one line (exit 2) naming the file and the JSON path, writing nothing and
leaving the input byte-identical (formats.result_json)."""

from __future__ import annotations

import copy
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from boresight.cli import main
from boresight.errors import QUOTE_CHARS
from boresight.formats.result_json import MAX_RESULT_BYTES, read_result_json
from boresight.geometry.attitude import M321

YPR = (10.0, -2.0, 1.0)


def good(name="s", cid="cam"):
    return {"schema": "boresight.result/1", "session": name,
            "cameras": [{"id": cid, "yaw_deg": YPR[0], "pitch_deg": YPR[1], "roll_deg": YPR[2],
                         "M_cam_body": M321(*np.radians(YPR)).tolist(),
                         "sigma_deg": {"yaw": 0.1, "pitch": 0.1, "roll": 0.2},
                         "covariance_deg2": np.diag([0.01, 0.01, 0.04]).tolist(), "position_body_m": None,
                         "intrinsics": {"image_width": 640, "image_height": 512,
                                        "camera_matrix": [[800.0, 0, 320], [0, 800, 256], [0, 0, 1]],
                                        "distortion_coefficients": [0.0, 0, 0, 0, 0]}}]}


def cam0(**kw):
    def change(r):
        r["cameras"][0].update(kw)
    return change


def edit(fn):
    def change(r):
        fn(r)
    return change


def text(s):
    return s       # the file's whole text


CASES = {
    # class: not an object
    "list": (text("[1, 2]"), None, "top level is a JSON list"),
    "string": (text('"boresight"'), None, "top level is a JSON str"),
    "number": (text("42"), None, "top level is a JSON int"),
    "null": (text("null"), None, "top level is a JSON NoneType"),
    # class: deeply nested
    "deep lists": (text("[" * 100_000 + "]" * 100_000), None, "nested more than 32 levels"),
    "deep objects": (text('{"a":' * 5000 + "1" + "}" * 5000), None, "nested more than 32 levels"),
    "deep inside a camera": (edit(lambda r: r["cameras"][0].update(extra=json.loads("[" * 40 + "]" * 40))),
                             "cameras[0].extra" + "[0]" * 30, "nested more than 32 levels"),
    # class: a camera without a (good) id
    "no id": (edit(lambda r: r["cameras"][0].pop("id")), "cameras[0].id", "camera id None"),
    "id a number": (cam0(id=7), "cameras[0].id", "camera id 7"),
    "id a path": (cam0(id="../../etc"), "cameras[0].id", "is not 1 to 100 letters"),
    "id empty": (cam0(id=""), "cameras[0].id", "is not 1 to 100 letters"),
    # class: cameras not a list
    "cameras an object": (edit(lambda r: r.update(cameras={"cam": {}})), "cameras", "non-empty list"),
    "cameras a string": (edit(lambda r: r.update(cameras="cam")), "cameras", "non-empty list"),
    "cameras empty": (edit(lambda r: r.update(cameras=[])), "cameras", "non-empty list"),
    "cameras missing": (edit(lambda r: r.pop("cameras")), "cameras", "non-empty list"),
    "camera a number": (edit(lambda r: r.update(cameras=[3])), "cameras[0]", "a camera must be an object"),
    # class: duplicates
    "duplicate camera ids": (edit(lambda r: r["cameras"].append(copy.deepcopy(r["cameras"][0]))),
                             "cameras[1].id", "repeats cameras[0]"),
    "duplicate key": (text(json.dumps(good())[:-1] + ', "cameras": []}'), None, "duplicate key 'cameras'"),
    "duplicate key in a camera": (text(json.dumps(good()).replace('"yaw_deg": 10.0', '"yaw_deg": 10.0, "yaw_deg": 99')),
                                  "cameras[0]", "duplicate key 'yaw_deg'"),
    # class: NaN / inf
    "NaN angle": (text(json.dumps(good()).replace('"yaw_deg": 10.0', '"yaw_deg": NaN')), "cameras[0].yaw_deg",
                  "NaN is not a JSON number"),
    "Infinity sigma": (text(json.dumps(good()).replace('"roll": 0.2', '"roll": Infinity')),
                       "cameras[0].sigma_deg.roll", "Infinity is not a JSON number"),
    "-Infinity covariance": (text(json.dumps(good()).replace('[0.01, 0.0, 0.0]', '[-Infinity, 0.0, 0.0]')),
                             "cameras[0].covariance_deg2[0][0]", "-Infinity is not a JSON number"),
    "1e999 in M_cam_body": (text(json.dumps(good()).replace('"M_cam_body": [[', '"M_cam_body": [[1e999, ')),
                            "cameras[0].M_cam_body[0][0]", "inf: every number must be finite"),
    # class: zero or non-PSD covariance
    "zero covariance": (cam0(covariance_deg2=np.zeros((3, 3)).tolist()), "cameras[0].covariance_deg2",
                        "not positive definite"),
    "negative definite": (cam0(covariance_deg2=(-np.eye(3)).tolist()), "cameras[0].covariance_deg2",
                          "not positive definite"),
    "indefinite": (cam0(covariance_deg2=[[0.01, 0.02, 0], [0.02, 0.01, 0], [0, 0, 0.04]]),
                   "cameras[0].covariance_deg2", "not positive definite"),
    "asymmetric": (cam0(covariance_deg2=[[0.01, 0.005, 0], [0, 0.01, 0], [0, 0, 0.04]]),
                   "cameras[0].covariance_deg2", "not symmetric"),
    "2x2 covariance": (cam0(covariance_deg2=[[0.01, 0], [0, 0.01]]), "cameras[0].covariance_deg2", "3x3 array"),
    # class: a non-orthonormal M_cam_body
    "scaled": (cam0(M_cam_body=(2 * np.eye(3)).tolist()), "cameras[0].M_cam_body[0][0]", "is outside [-1.5, 1.5]"),
    "sheared": (cam0(M_cam_body=[[1, 0.1, 0], [0, 1, 0], [0, 0, 1]]), "cameras[0].M_cam_body",
                "not a rotation matrix"),
    "reflection": (cam0(M_cam_body=np.diag([1.0, 1, -1]).tolist()), "cameras[0].M_cam_body", "not a rotation matrix"),
    "disagrees with the angles": (cam0(M_cam_body=np.eye(3).tolist()), "cameras[0].M_cam_body",
                                  "disagrees with yaw_deg"),
    # class: huge numbers, booleans for numbers
    "image_width true": (edit(lambda r: r["cameras"][0]["intrinsics"].update(image_width=True)),
                         "cameras[0].intrinsics.image_width", "True is not a whole number"),
    "301-digit resolution": (text(json.dumps(good()).replace('"image_width": 640', '"image_width": ' + "9" * 301)),
                             "cameras[0].intrinsics.image_width", "an integer of 301 digits: every number must be"),
    "5000-digit integer": (text(json.dumps(good()).replace('"image_width": 640', '"image_width": ' + "9" * 5000)),
                           None, "a number with more than 4300 digits"),
    "huge width": (edit(lambda r: r["cameras"][0]["intrinsics"].update(image_height=10**9)),
                   "cameras[0].intrinsics.image_height", "outside [1, 100000]"),
    "1e300 focal length": (edit(lambda r: r["cameras"][0]["intrinsics"]["camera_matrix"][0].__setitem__(0, 1e300)),
                           "cameras[0].intrinsics.camera_matrix[0][0]", "every number must be finite and within"),
    "yaw 1e6": (cam0(yaw_deg=1e6), "cameras[0].yaw_deg", "outside [-360, 360]"),
    "pitch 91": (cam0(pitch_deg=91.0), "cameras[0].pitch_deg", "outside [-90"),
    "angle a string": (cam0(roll_deg="1.0"), "cameras[0].roll_deg", "is not a number"),
    "sigma negative": (edit(lambda r: r["cameras"][0]["sigma_deg"].update(yaw=-0.1)), "cameras[0].sigma_deg.yaw",
                       "outside [0, 180]"),
    "position 1e9 m": (cam0(position_body_m=[0.0, 0.0, 1e9]), "cameras[0].position_body_m[2]", "outside [-1000"),
    # class: not a result file at all
    "wrong schema": (edit(lambda r: r.update(schema="boresight.compare/1")), "schema", "is not boresight.result/1"),
    "UTF-16": (b"\xff\xfe" + json.dumps(good()).encode("utf-16-le"), None, "not UTF-8 text"),
    "binary": (b"\x89PNG\r\n\x1a\n\x00\x00", None, "not UTF-8 text"),
    "truncated": (text(json.dumps(good())[:200]), None, "invalid JSON"),
    "a million empty objects": (text('{"schema": "boresight.result/1", "x": [' + "{}," * 1_000_000 + "{}]}"), None,
                                "more than the 500000 limit"),
}


def _write(path: Path, case) -> None:
    content = case[0]
    if callable(content):
        r = good()
        content(r)
        content = json.dumps(r)
    path.write_bytes(content if isinstance(content, bytes) else content.encode())


@pytest.mark.parametrize("name", list(CASES))
def test_read_result_json_refuses(tmp_path, name):
    from boresight.errors import InputError
    p = tmp_path / "r.json"
    _write(p, CASES[name])
    with pytest.raises(InputError) as err:
        read_result_json(p)
    e = err.value
    assert e.file == str(p) and e.field == CASES[name][1] and CASES[name][2] in e.message, str(e)
    assert "\n" not in str(e)


@pytest.mark.parametrize("command", ["compare", "combine", "export"])
def test_every_command_refuses_every_case_writing_nothing(tmp_path, capsys, command):
    ok = tmp_path / "ok.json"
    ok.write_text(json.dumps(good()))
    for k, name in enumerate(CASES):
        bad = tmp_path / f"bad{k}.json"
        _write(bad, CASES[name])
        before = bad.read_bytes()
        out = tmp_path / f"out{k}"
        argv = {"compare": ["compare", str(ok), str(bad), "--json", str(out)],
                "combine": ["combine", str(bad), str(ok), "--json", str(out)],
                "export": ["export", str(bad), "--format", "urdf", "--out", str(out)]}[command]
        assert main(argv) == 2, name
        err = capsys.readouterr().err
        field = CASES[name][1]
        if field is not None and len(field) > QUOTE_CHARS:   # a JSON path this long is cut, its length said
            field = f"{field[:QUOTE_CHARS - 3]}... ({len(field)} characters)"
        assert err.count("\n") == 1 and str(bad) in err and (field is None or f": {field}: " in err), (name, err)
        assert not out.exists() and bad.read_bytes() == before, name
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(("out", "."))) == []


def test_a_good_result_passes_every_command(tmp_path, capsys):
    # the schema check refuses the hostile, not the honest: the same file, unchanged, goes through
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    a.write_text(json.dumps(good("a")))
    b.write_text(json.dumps(good("b")))
    assert main(["compare", str(a), str(b), "--json", str(tmp_path / "c.json")]) == 0
    assert json.loads((tmp_path / "c.json").read_text())["cameras"][0]["diff_deg"] == {"yaw": 0, "pitch": 0, "roll": 0}
    assert main(["combine", str(a), str(b)]) == 0
    assert main(["export", str(a), "--format", "opencv", "--out", str(tmp_path / "e")]) == 0


def test_a_file_over_the_size_limit_is_refused_unread(tmp_path):
    from boresight.errors import InputError
    p = tmp_path / "big.json"
    with open(p, "wb") as f:
        f.truncate(MAX_RESULT_BYTES + 1)    # sparse: the size is refused from stat, nothing is read
    with pytest.raises(InputError, match=f"more than the {MAX_RESULT_BYTES // 1_000_000} MB limit"):
        read_result_json(p)


# the child's peak resident memory (KiB) from /proc's VmHWM: getrusage's ru_maxrss is kept across execve, so a
# child of a pytest worker grown to 800 MB by earlier tests reported 823 MB for this ~200 MB run
_PEAK = """
import sys
from boresight.cli import main
rc = main(sys.argv[1:])
peak = next(int(line.split()[1]) for line in open("/proc/self/status") if line.startswith("VmHWM:"))
print(rc, peak)
"""


def worst_file(path: Path, item: str = "0.5,") -> None:
    """The largest file accepted for reading, nearly all of it ``item`` repeated in one list inside a camera
    (many Python objects per byte), refused only at the end (its yaw_deg)."""
    r = good()
    r["cameras"][0]["extra"] = None
    body = item * ((MAX_RESULT_BYTES - 2000) // len(item))
    path.write_text(json.dumps(r).replace('"extra": null', '"extra": [' + body + "0]")
                    .replace('"yaw_deg": 10.0', '"yaw_deg": 1000.0'))
    assert path.stat().st_size <= MAX_RESULT_BYTES


def test_peak_memory_of_the_worst_hostile_file_is_bounded(tmp_path):
    # through the command (its imports included): refused under 400 MB (benchmarks/bench_hostile_inputs.py
    # measures every case and other fillings)
    p, ok = tmp_path / "worst.json", tmp_path / "ok.json"
    worst_file(p)
    ok.write_text(json.dumps(good()))
    run = subprocess.run([sys.executable, "-c", _PEAK, "compare", str(ok), str(p)], capture_output=True, text=True,
                         timeout=300, env={"PYTHONPATH": str(Path(__file__).resolve().parents[1])})
    rc, peak_kb = run.stdout.split()[-2:]
    assert rc == "2" and "cameras[0].yaw_deg: 1000.0 is outside" in run.stderr
    assert int(peak_kb) < 400_000, f"peak {int(peak_kb) / 1000:.0f} MB"
