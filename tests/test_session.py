"""Session folder format v1: a hand-built valid session loads; each kind of bad input is an InputError
that names the right file, line and key/column."""

import hashlib
import re
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest

from boresight.errors import InputError
from boresight.formats.intrinsics import write_intrinsics
from boresight.formats.rtklib import write_pos
from boresight.formats.session import QualitySpec, load_session
from boresight.geometry.camera import Intrinsics

T0 = np.datetime64("2024-05-02T10:00:00", "ns")  # GPST
SIZES = {"vis": (64, 48), "ir": (32, 24)}
TOML = """\
name = "tiny"
time_scale = "UTC"

[ahrs]
file = "ahrs.csv"
heading_reference = "magnetic"
declination_deg = 2.5

[target]
file = "gnss/target.pos"

[[cameras]]
id = "vis"
intrinsics = "intrinsics/vis.yaml"
position = "gnss/vis.pos"
nominal_ypr_deg = [1.0, -2.0, 0.5]

[[cameras]]
id = "ir"
intrinsics = "intrinsics/ir.yaml"
position = "gnss/ir.pos"

[errors]
pixel_sigma_px = 0.3

[quality]
min_points = 2
"""


def utc(t_gpst):
    """ISO strings in UTC (2024: GPS-UTC = 18 s) of GPST datetimes."""
    return [str(x) for x in (np.asarray(t_gpst) - np.timedelta64(18, "s")).astype("datetime64[ms]")]


def make_session(root: Path) -> Path:
    """A tiny valid session: 2 cameras, 3 acquisitions of 10 s, AHRS at 10 Hz, RTK at 1 Hz."""
    root.mkdir(parents=True, exist_ok=True)
    (root / "session.toml").write_text(TOML)
    t = T0 + np.arange(0, 60 * 10) * np.timedelta64(100, "ms")
    pd.DataFrame({"time": utc(t), "heading_deg": 123.4, "pitch_deg": 1.5, "roll_deg": -0.7}).to_csv(
        root / "ahrs.csv", index=False)
    te = T0 + np.arange(61) * np.timedelta64(1, "s")
    cov = np.eye(3) * 0.01**2
    write_pos(root / "gnss" / "target.pos", te, np.tile([1113194.9, -4842853.7, 3985333.0], (61, 1)), 1, 12, cov)
    for k, cid in enumerate(SIZES):
        write_pos(root / "gnss" / f"{cid}.pos", te[:10], np.tile([1113150.0 + k, -4842800.0, 3985300.0], (10, 1)),
                  1, 12, cov, layout="xyz", time_format="week", time_scale="UTC")
        w, h = SIZES[cid]
        K = np.array([[100.0, 0, w / 2], [0, 100.0, h / 2], [0, 0, 1]])
        write_intrinsics(root / "intrinsics" / f"{cid}.yaml", Intrinsics(w, h, K, np.zeros(5)))
        (root / "images" / cid).mkdir(parents=True, exist_ok=True)
        for a in ("p1", "p2", "p3"):
            img = np.zeros((h, w), np.uint8 if cid == "vis" else np.uint16)
            cv2.imwrite(str(root / "images" / cid / f"{a}.png"), img)
    starts = T0 + np.array([5, 25, 45]) * np.timedelta64(1, "s")
    rows = ["id,start,end,vis,ir"]
    for a, s in zip(("p1", "p2", "p3"), starts):
        ir = "" if a == "p2" else f"images/ir/{a}.png"
        rows.append(f"{a},{utc([s])[0]},{utc([s + np.timedelta64(10, 's')])[0]},images/vis/{a}.png,{ir}")
    (root / "acquisitions.csv").write_text("\n".join(rows) + "\n")
    (root / "pixels.csv").write_text("acquisition,camera,u_px,v_px\np1,vis,30.5,20.25\np3,ir,10,11\n")
    return root


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    return make_session(tmp_path_factory.mktemp("s") / "tiny")


@pytest.fixture
def sess(tmp_path, good):
    """A fresh copy of the valid session to break."""
    import shutil
    return Path(shutil.copytree(good, tmp_path / "tiny"))


def test_valid_session_loads(good):
    before = {p: p.read_bytes() for p in good.rglob("*") if p.is_file()}
    s = load_session(good)
    assert s.name == "tiny" and s.time_scale == "UTC" and s.heading_reference == "magnetic"
    assert s.declination_setting == 2.5 and s.declination.deg == 2.5 and [c.id for c in s.cameras] == ["vis", "ir"]
    assert s.cameras[0].nominal_ypr_deg == (1.0, -2.0, 0.5) and s.cameras[1].nominal_ypr_deg is None   # not stated
    assert s.errors.pixel_sigma_px == 0.3 and s.errors.ahrs_bias_sigma_deg == (0.1, 0.1, 0.1)
    assert s.errors.declination_sigma_deg == 0.0 and s.errors.target_sigma_m is None
    assert s.quality == QualitySpec(min_points=2)
    # times converted from UTC back to GPST
    assert s.ahrs.time[0] == T0 and s.ahrs.line[0] == 2 and len(s.ahrs) == 600
    assert s.acquisitions.start[0] == T0 + np.timedelta64(5, "s")
    assert list(s.acquisitions.id) == ["p1", "p2", "p3"] and list(s.acquisitions.line) == [2, 3, 4]
    assert s.acquisitions.ir[1] == "" and s.acquisitions.vis[1] == "images/vis/p2.png"
    assert s.camera_positions["ir"].epochs.time[0] == T0 and s.camera_positions["ir"].layout == "xyz"
    assert s.intrinsics["ir"].width == 32
    assert s.pixels.u_px.tolist() == [30.5, 10.0] and s.pixels.line.tolist() == [2, 3]
    assert s.files["gnss/target.pos"] == hashlib.sha256((good / "gnss/target.pos").read_bytes()).hexdigest()
    assert len(s.files) == 1 + 1 + 1 + 2 * 2 + 1 + 5 + 1  # toml, ahrs, target, pos+yaml, acq, images, pixels
    assert before == {p: p.read_bytes() for p in good.rglob("*") if p.is_file()}  # inputs untouched


def edit(path: Path, old: str, new: str, count=1):
    text = path.read_text()
    assert old in text, old
    path.write_text(text.replace(old, new, count))


def expect(root, file, line, field, match):
    with pytest.raises(InputError) as e:
        load_session(root)
    err = e.value
    assert err.file == str(root / file), str(err)
    assert err.line == line, str(err)
    assert err.field == field, str(err)
    assert re.search(match, str(err)), str(err)
    assert "\n" not in str(err)


TOML_CASES = [
    ('name = "tiny"', 'name = "tiny"\ncolour = 3', 2, "colour", "unknown key"),
    ("pixel_sigma_px = 0.3", "pixel_sigma_px = 0.3\nbogus = 1", 25, "errors.bogus", "unknown key"),
    ('time_scale = "UTC"', 'time_scale = "TAI"', 2, "time_scale", "not one of"),
    ("declination_deg = 2.5", "declination_deg = 200", 7, "ahrs.declination_deg", "outside"),
    ("declination_deg = 2.5", 'declination_deg = "igrf"', 7, "ahrs.declination_deg", "not one of"),
    ("declination_deg = 2.5\n", "", 4, "ahrs", "needs declination_deg"),
    ('heading_reference = "magnetic"', 'heading_reference = "grid"', 6, "ahrs.heading_reference", "not one of"),
    ('file = "ahrs.csv"', 'file = "nope.csv"', 5, "ahrs.file", "not found"),
    ("nominal_ypr_deg = [1.0, -2.0, 0.5]", "nominal_ypr_deg = [1.0, 95.0, 0.5]", 16, "cameras[0].nominal_ypr_deg",
     "second value 95.0 is outside"),
    ("nominal_ypr_deg = [1.0, -2.0, 0.5]", "nominal_ypr_deg = [1.0, 2.0]", 16, "cameras[0].nominal_ypr_deg",
     "3 numbers"),
    ('id = "ir"', 'id = "vis"', 19, "cameras[1].id", "used twice"),
    ('position = "gnss/ir.pos"\n', "", 18, "cameras[1].position", "missing"),
    ("min_points = 2", "min_points = 2.5", 27, "quality.min_points", "integer"),
    ("min_points = 2", "min_detection_confidence = 1.5", 27, "quality.min_detection_confidence", "outside"),
    ("min_points = 2", "max_rtk_sd_m = -0.01", 27, "quality.max_rtk_sd_m", "outside"),
    ("min_points = 2", "ahrs_max_std_deg = [0.2, true, 0.1]", 27, "quality.ahrs_max_std_deg", "3 numbers"),
    ("pixel_sigma_px = 0.3", "target_sigma_m = -1", 24, "errors.target_sigma_m", "outside"),
    ("min_points = 2", "max_target_spread_m = 0", 27, "quality.max_target_spread_m", r"outside \(0, 100\] m"),
    ("min_points = 2", "min_spread_ratio = 1.5", 27, "quality.min_spread_ratio", "outside"),
    ("min_points = 2", "min_point_spread_deg = -1", 27, "quality.min_point_spread_deg", "outside"),
    ("min_points = 2", "max_declination_deviation_deg = 0", 27, "quality.max_declination_deviation_deg", "outside"),
    ('name = "tiny"', 'name = "tiny', 1, None, "TOML syntax error"),
    ("[target]", "[target", 9, None, "TOML syntax error"),
    ('file = "gnss/target.pos"', 'file = "gnss/target.pos"\ndiameter_m = 0', 11, "target.diameter_m",
     r"outside \(0, 5\]"),
    ('file = "gnss/target.pos"', 'file = "gnss/target.pos"\ndiameter_m = "15 cm"', 11, "target.diameter_m", "number"),
    ('file = "gnss/target.pos"', 'file = "gnss/target.pos"\ndiameter_mm = 150', 11, "target.diameter_mm", "unknown"),
]


def test_a_stated_target_diameter_loads(sess):
    assert load_session(sess).target_diameter_m is None
    edit(sess / "session.toml", 'file = "gnss/target.pos"', 'file = "gnss/target.pos"\ndiameter_m = 0.15')
    assert load_session(sess).target_diameter_m == 0.15


def test_new_quality_keys_load(sess):
    edit(sess / "session.toml", "min_points = 2", "min_points = 2\nmax_target_spread_m = 0.1\nmin_spread_ratio = 0\n"
         "min_point_spread_deg = 0.25\nmax_declination_deviation_deg = 180")
    q = load_session(sess).quality
    assert (q.max_target_spread_m, q.min_spread_ratio, q.min_point_spread_deg, q.max_declination_deviation_deg) == \
        (0.1, 0.0, 0.25, 180.0)


@pytest.mark.parametrize("old,new,line,field,match", TOML_CASES)
def test_toml_errors(sess, old, new, line, field, match):
    edit(sess / "session.toml", old, new)
    expect(sess, "session.toml", line, field, match)


def test_true_heading_needs_no_declination(sess):
    edit(sess / "session.toml", 'heading_reference = "magnetic"\ndeclination_deg = 2.5',
         'heading_reference = "true"')
    s = load_session(sess)
    assert s.declination_setting == 0.0 and s.errors.declination_sigma_deg == 0.0


def test_wmm_declination_is_resolved_when_loading(sess):
    # "wmm" is resolved at load time: this session is dated 2024-05, before WMM2025's validity (2025.0):
    # a one-line refusal naming the key, not a number from an extrapolated model
    edit(sess / "session.toml", "declination_deg = 2.5", 'declination_deg = "wmm"')
    with pytest.raises(InputError, match="outside WMM2025's validity") as e:
        load_session(sess)
    assert e.value.field == "ahrs.declination_deg"


AHRS_CASES = [
    (3, "2024-05-02T09:59:42.100,400,1.5,-0.7", "heading_deg", "outside"),
    (3, "2024-05-02T09:59:42.100,-180,1.5,-0.7", "heading_deg", "outside"),
    (3, "2024-05-02T09:59:42.100,123,91,-0.7", "pitch_deg", "outside"),
    (3, "2024-05-02T09:59:42.100,123,1,-181", "roll_deg", "outside"),
    (3, "2024-05-02T09:59:42.100,nan,1.5,-0.7", "heading_deg", "not a number"),
    (3, "2024-05-02T09:59:42.100,abc,1.5,-0.7", "heading_deg", "not a number"),
    (3, "2024-05-02T09:59:42.000,123,1.5,-0.7", "time", "not after"),         # duplicate time
    (3, "2024-05-02T09:59:41.000,123,1.5,-0.7", "time", "not after"),         # goes back
    (3, "2024-05-02T09:59:42.100Z,123,1.5,-0.7", "time", "naive ISO 8601"),
    (3, "2024-02-30T09:59:42.100,123,1.5,-0.7", "time", "naive ISO 8601"),
    (3, "2024-05-02T09:59:42.100,123,1.5", None, "fields"),
    (1, "time,heading_deg,roll_deg,pitch_deg", None, "header must be exactly"),
]


@pytest.mark.parametrize("line,text,field,match", AHRS_CASES)
def test_ahrs_errors(sess, line, text, field, match):
    lines = (sess / "ahrs.csv").read_text().splitlines()
    lines[line - 1] = text
    (sess / "ahrs.csv").write_text("\n".join(lines) + "\n")
    expect(sess, "ahrs.csv", line, field, match)


ACQ_CASES = [
    ("p2,", "p1,", 3, "id", "already used"),
    ("p2,", ",", 3, "id", "empty"),
    ("id,start,end,vis,ir", "id,end,start,vis,ir", 1, None, "id,start,end"),
    ("id,start,end,vis,ir", "id,start,end,vis,ir,uv", 1, "uv", "not a camera id"),
    ("id,start,end,vis,ir", "id,start,end,vis", 1, "ir", "no column"),
    ("2024-05-02T10:00:17.000,images/vis/p2", "2024-05-02T10:00:06.000,images/vis/p2", 3, "end", "not before"),
    ("images/vis/p2.png", "images/vis/p9.png", 3, "vis", "not found"),
    ("2024-05-02T10:00:17.000,images/vis/p2", "2024-05-02T10:00:17.000Z,images/vis/p2", 3, "end", "naive"),
]


@pytest.mark.parametrize("old,new,line,field,match", ACQ_CASES)
def test_acquisition_errors(sess, old, new, line, field, match):
    edit(sess / "acquisitions.csv", old, new)
    expect(sess, "acquisitions.csv", line, field, match)


def test_camera_without_column_or_images(sess):
    text = (sess / "acquisitions.csv").read_text()
    (sess / "acquisitions.csv").write_text("\n".join(r.rsplit(",", 1)[0] for r in text.splitlines()) + "\n")
    expect(sess, "acquisitions.csv", 1, "ir", "no column")
    (sess / "acquisitions.csv").write_text("\n".join(r.rsplit(",", 1)[0] + "," for r in text.splitlines()) + "\n")
    edit(sess / "acquisitions.csv", "vis,", "vis,ir")
    (sess / "pixels.csv").unlink()
    expect(sess, "acquisitions.csv", None, "ir", "no image in any")


def test_window_without_ahrs_or_rtk(sess):
    # UTC written but declared GPST: AHRS and windows move 18 s earlier, the first one precedes the RTK file
    edit(sess / "session.toml", 'time_scale = "UTC"', 'time_scale = "GPST"')
    expect(sess, "acquisitions.csv", 2, "start",
           r"no target RTK epoch in window 2024-05-02T09:59:47.000 .. 2024-05-02T09:59:57.000 GPST "
           r"\(gnss/target.pos\): the files or time scales do not match")


def test_window_without_ahrs(sess):
    lines = (sess / "ahrs.csv").read_text().splitlines()
    (sess / "ahrs.csv").write_text("\n".join(lines[:201]) + "\n")  # 20 s of AHRS: p2 (25..35 s) has none
    expect(sess, "acquisitions.csv", 3, "start", "no AHRS sample in window .*time scales do not match")


def test_window_without_target_epoch(sess):
    text = (sess / "gnss/target.pos").read_text().splitlines()
    keep = [r for r in text if r.startswith("%") or not ("10:00:0" in r or "10:00:1" in r)]
    (sess / "gnss/target.pos").write_text("\n".join(keep) + "\n")
    expect(sess, "acquisitions.csv", 2, "start", "no target RTK epoch")


def test_image_problems(sess):
    cv2.imwrite(str(sess / "images/vis/p3.png"), np.zeros((48, 63), np.uint8))
    with pytest.raises(InputError, match=r"63x48 px but the intrinsics .* 64x48") as e:
        load_session(sess)
    assert e.value.file == str(sess / "images/vis/p3.png") and e.value.field == "vis"
    data = (sess / "images/vis/p1.png").read_bytes()
    (sess / "images/vis/p3.png").write_bytes(data[: len(data) // 2])
    damaged = load_session(sess).damaged_images      # half a frame: that point is rejected, the session loads
    assert list(damaged) == ["images/vis/p3.png"] and damaged["images/vis/p3.png"].startswith("truncated")
    (sess / "images/vis/p3.png").write_bytes(b"garbage")
    with pytest.raises(InputError, match="not a readable image"):
        load_session(sess)


PIXEL_CASES = [
    ("p1,vis,30.5", "p7,vis,30.5", "acquisition", "not an acquisition"),
    ("p1,vis,30.5", "p1,uv,30.5", "camera", "not a camera"),
    ("p1,vis,30.5", "p2,ir,30.5", "camera", "no image in acquisition"),
    ("p1,vis,30.5", "p1,vis,64.0", "u_px", "outside the image"),
    ("20.25", "inf", "v_px", "not a number"),
]


@pytest.mark.parametrize("old,new,field,match", PIXEL_CASES)
def test_pixel_errors(sess, old, new, field, match):
    edit(sess / "pixels.csv", old, new)
    expect(sess, "pixels.csv", 2, field, match)


def test_missing_files(sess, tmp_path):
    (sess / "gnss/ir.pos").unlink()
    expect(sess, "session.toml", 21, "cameras[1].position", "not found")
    with pytest.raises(InputError, match="session folder not found"):
        load_session(tmp_path / "nowhere")
    (sess / "session.toml").unlink()
    with pytest.raises(InputError, match="session.toml not found"):
        load_session(sess)


def test_bad_pos_file_is_reported_with_its_line(sess):
    edit(sess / "gnss/target.pos", "   1  12", "   9  12")
    with pytest.raises(InputError, match=r"target\.pos:\d+: Q: ") as e:
        load_session(sess)
    assert e.value.line == 9  # first data row after the 8 header lines


def test_docs_tables_of_errors_and_quality_are_the_declared_keys():
    # one declaration per key (bounds, default, meaning): validation and docs/session-format.md both come from
    # it, so the documented bounds cannot drift from the enforced ones
    from pathlib import Path

    from boresight.formats.session_spec import ErrorSpec, QualitySpec, RequirementsSpec, markdown_table

    doc = (Path(__file__).parents[1] / "docs" / "session-format.md").read_text()
    for spec in (ErrorSpec, QualitySpec, RequirementsSpec):
        for row in markdown_table(spec).splitlines():
            assert row in doc, row


@pytest.mark.parametrize("key,value", [("ahrs_bias_sigma_deg", "[1e308, 0.1, 0.1]"), ("pixel_sigma_px", "1e9"),
                                       ("target_sigma_m", "11"), ("declination_sigma_deg", "nan")])
def test_error_sigmas_have_physical_bounds(sess, key, value):
    # a sigma of 1e308 degrees is an input error, not a number to propagate (issue: inf sigmas, JSON traceback)
    edit(sess / "session.toml", "pixel_sigma_px = 0.3", f"pixel_sigma_px = 0.3\n{key} = {value}"
         if key != "pixel_sigma_px" else f"pixel_sigma_px = {value}")
    with pytest.raises(InputError, match="outside") as e:
        load_session(sess)
    assert e.value.field == f"errors.{key}" and e.value.line is not None
