"""``boresight inspect`` on real receivers' logs (gpsd's regression corpus, tests/data/gpsd/, BSD licence in
its COPYING; pynmeagps's test logs, tests/data/pynmeagps/, BSD licence in its LICENSE) and on the other
formats. The GGA counts are checked against a count made here: every ``$..GGA...*hh`` whose checksum (XOR
of the bytes between '$' and '*'), computed here, is right."""

import json
import time
from collections import Counter
from pathlib import Path

import cv2
import numpy as np
import pytest

from boresight.cli import main
from boresight.errors import InputError
from boresight.formats.inspect import inspect_files
from boresight.formats.nmea import read_nmea

DATA = Path(__file__).parent / "data" / "gpsd"
PYNMEAGPS = Path(__file__).parent / "data" / "pynmeagps"
LOGS = sorted(DATA.glob("*.log")) + sorted(PYNMEAGPS.glob("*.log"))
PRINTABLE = set(range(32, 127)) - {ord("$"), ord("!"), ord("*")}


def checksum_valid_sentences(data: bytes) -> list[bytes]:
    """The bodies (between '$' and '*') of the sentences whose two hex digits equal the XOR of the body."""
    out = []
    for line in data.split(b"\n"):
        start = line.find(b"$")
        while start >= 0:
            star = line.find(b"*", start)
            if star < 0:
                break
            body, hexa = line[start + 1:star], line[star + 1:star + 3]
            nxt = line.find(b"$", start + 1)
            if (nxt < 0 or nxt > star) and len(hexa) == 2 and all(b in PRINTABLE for b in body):
                x = 0
                for b in body:
                    x ^= b
                try:
                    if int(hexa, 16) == x:
                        out.append(body)
                except ValueError:
                    pass
            start = nxt
    return out


def gga_quality_counts(data: bytes) -> dict:
    c = Counter()
    for body in checksum_valid_sentences(data):
        f = body.decode().split(",")
        if len(f[0]) == 5 and f[0].endswith("GGA"):
            q = f[6] if len(f) > 6 else ""
            c[str(int(q)) if q.isdigit() else q] += 1
    return dict(c)


def test_the_corpus_is_many_receivers_and_small():
    assert len(LOGS) >= 45 and (DATA / "COPYING").is_file() and (PYNMEAGPS / "LICENSE").is_file()
    assert sum(p.stat().st_size for d in (DATA, PYNMEAGPS) for p in d.iterdir()) < 2_000_000


@pytest.mark.parametrize("log", LOGS, ids=[f"{p.parent.name}/{p.name}" for p in LOGS])
def test_every_log_is_read_or_refused_in_one_line(log, tmp_path, capsys):
    out = tmp_path / "inspect.json"
    rc = main(["inspect", str(log), "--json", str(out)])
    captured = capsys.readouterr()
    data = log.read_bytes()
    if rc == 2:   # only a log without any sentence (binary protocols) is no known format
        assert captured.err.count("\n") == 1 and str(log) in captured.err and "not a known format" in captured.err
        assert b"GGA" not in data or not gga_quality_counts(data)
        assert not out.exists()
        return
    assert rc == 0 and "Traceback" not in captured.err
    doc = json.loads(out.read_text())
    assert doc["schema"] == "boresight.inspect/1" and [f["path"] for f in doc["files"]] == [str(log)]
    entry = doc["files"][0]
    assert entry["format"] == "nmea"
    expected = gga_quality_counts(data)
    assert entry["fix_quality_counts"] == expected
    assert entry["epochs"] == sum(expected.values())
    assert entry["skipped_lines"] >= len(entry["skipped"]) and isinstance(entry["why"], str) and entry["why"]
    assert entry["usable_as_rtk"] == (entry["rtk_epochs"]["fixed"] > 0)
    assert entry["rtk_epochs"]["fixed"] <= expected.get("4", 0)
    assert entry["sigma"] in ("GST", None)


def test_the_trimble_rtk_log_has_18_fixed_epochs_usable_with_a_stated_sigma():
    log = DATA / "nmea-rtk.log"
    entry = inspect_files([log])["files"][0]
    assert gga_quality_counts(log.read_bytes())["4"] == 18 == entry["fix_quality_counts"]["4"]
    assert entry["usable_as_rtk"] and entry["needs_stated_sigma"] and entry["sigma"] is None
    assert entry["rtk_epochs"] == {"fixed": 18, "float": 0}
    assert "[errors] target_sigma_m" in entry["why"] and "camera_sigma_m" in entry["why"]
    assert entry["first_time"] == "2020-03-18T13:28:19.600" and entry["time_scale"] == "UTC"
    with pytest.raises(InputError, match=r"\[errors\] target_sigma_m for the target"):
        read_nmea(log)
    sol = read_nmea(log, sigma_stated=True)
    assert (sol.epochs["Q"] == 1).sum() == 18 and sol.sigma is None


def test_the_ublox_log_with_binary_is_read_fast():
    log = DATA / "ublox-zed-f9r.log"
    assert log.stat().st_size > 150_000
    inspect_files([log])                          # imports done
    t = time.perf_counter()
    entry = inspect_files([log])["files"][0]
    assert time.perf_counter() - t < 1.0
    data = log.read_bytes()
    assert entry["fix_quality_counts"] == gga_quality_counts(data) == {"5": 30}
    assert entry["skipped_lines"] > 100 and entry["skipped_bytes"] > 50_000 and entry["bad_checksums"] == 0
    assert entry["sentences"]["GST"] == 30 and entry["sigma"] == "GST"
    assert entry["first_time"] == "2025-04-11T23:14:08.000" and entry["last_time"] == "2025-04-11T23:14:37.000"
    assert not entry["usable_as_rtk"] and "float" in entry["why"]   # RTK float only: no fixed epoch


def test_an_unknown_file_exits_2_with_one_line_naming_it(tmp_path, capsys):
    junk = tmp_path / "notes.txt"
    junk.write_text("a flight-test note, no sentence\n")
    assert main(["inspect", str(DATA / "quectel-L70.log"), str(junk)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(junk) in err and "not a known format" in err


def test_the_other_formats(tmp_path):
    from boresight.formats.intrinsics import write_intrinsics
    from boresight.geometry.camera import Intrinsics
    ahrs = tmp_path / "ahrs.csv"
    t = np.datetime64("2026-06-15T12:00:00", "ms") + np.r_[np.arange(0, 1000, 100), np.arange(1500, 2000, 100)]
    rows = [f"{np.datetime_as_string(x, unit='ms')},{340.0 + k},{-1.0 + 0.1 * k},{0.5}" for k, x in enumerate(t)]
    ahrs.write_text("time,heading_deg,pitch_deg,roll_deg\n" + "\n".join(rows) + "\n")
    intr = tmp_path / "cam.yaml"
    write_intrinsics(intr, Intrinsics(640, 512, np.array([[800.0, 0, 320], [0, 800.0, 256], [0, 0, 1]]), np.zeros(5)))
    img = tmp_path / "ir.png"
    cv2.imwrite(str(img), np.zeros((48, 64), np.uint16))
    ahrs_e, intr_e, img_e = inspect_files([ahrs, intr, img])["files"]
    assert ahrs_e["format"] == "ahrs-csv" and ahrs_e["samples"] == 15 and ahrs_e["rate_hz"] == pytest.approx(10.0)
    assert ahrs_e["gaps"] == 1 and ahrs_e["largest_gap_s"] == pytest.approx(0.6)
    assert ahrs_e["angle_ranges_deg"] == {"heading": [340.0, 354.0], "pitch": [-1.0, pytest.approx(0.4)],
                                          "roll": [0.5, 0.5]}
    assert intr_e["format"] == "intrinsics-yaml" and intr_e["size_px"] == [640, 512]
    assert intr_e["fov_deg"][0] == pytest.approx(np.degrees(2 * np.arctan(320 / 800)), abs=1e-6)
    assert img_e["format"] == "image" and img_e["size_px"] == [64, 48] and img_e["bit_depth"] == 16
    assert img_e["channels"] == 1


def test_a_bag_lists_its_topics_types_and_counts(tmp_path):
    from test_rosbag import TS2, imu_msg, write_bag
    msgs = [("/imu", "sensor_msgs/msg/Imu", 10**18 + k * 10**8, imu_msg(TS2, 10**18 + k * 10**8, (0, 0, 0, 1)))
            for k in range(7)]
    bag = write_bag(tmp_path / "bag", msgs, "sqlite3")
    entry = inspect_files([bag])["files"][0]
    assert entry["format"] == "ros-bag" and entry["usable"]
    assert entry["topics"] == [{"topic": "/imu", "type": "sensor_msgs/msg/Imu", "messages": 7}]
    assert entry["duration_s"] == pytest.approx(0.6)


def test_a_pos_file_counts_its_q_values(tmp_path):
    from boresight.formats.rtklib import write_pos
    from boresight.geometry.geodesy import geodetic_to_ecef
    q = np.array([2, 1, 1, 5, 1, 2])
    t = np.datetime64("2026-06-15T08:00:00", "ns") + np.arange(len(q)) * np.timedelta64(1, "s")
    xyz = np.tile(geodetic_to_ecef(np.radians(41.1), np.radians(14.2), 70.0), (len(q), 1))
    pos = tmp_path / "target.pos"
    write_pos(pos, t, xyz, q, 12, np.tile(np.eye(3) * 1e-4, (len(q), 1, 1)))
    entry = inspect_files([pos])["files"][0]
    assert entry["format"] == "rtklib-pos" and entry["fix_quality_counts"] == {"1": 3, "2": 2, "5": 1}
    assert entry["epochs"] == 6 and entry["sigma"] == "sd columns" and entry["usable_as_rtk"]
    assert entry["first_time"] == "2026-06-15T08:00:00.000" and entry["time_scale"] == "GPST"
