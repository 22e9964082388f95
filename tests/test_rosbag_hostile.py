"""Hostile bags (issue 19's "Bags" class): a CompressedImage whose PNG header declares 20000 x 20000 px, a
frame of another size than the intrinsics after good ones, a corrupt chunk in the middle of an MCAP
(refused naming the topic, or counted with --skip-corrupt), overlapping windows, a target altitude of
1e9 m. Each is a one-line InputError and nothing is written."""

import struct
import tomllib
import zlib

import cv2
import numpy as np
import pytest
from rosbags.rosbag2 import Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin
from test_rosbag import T0, TS2, _header, fix_msg, image_msg, imu_msg, quat_enu_flu, write_bag

from boresight.errors import InputError
from boresight.formats.bag_windows import read_windows_csv
from boresight.formats.rosbag import import_rosbag

COV = np.diag([1e-4, 1e-4, 4e-4])
W = 64, 48  # the intrinsics' size


@pytest.fixture
def intrinsics(tmp_path):
    from boresight.formats.intrinsics import write_intrinsics
    from boresight.geometry.camera import Intrinsics
    p = tmp_path / "cam.yaml"
    write_intrinsics(p, Intrinsics(*W, np.array([[60.0, 0, 31.5], [0, 60.0, 23.5], [0, 0, 1]]), np.zeros(5)))
    return str(p)


def _png(width, height):
    """A PNG whose IHDR declares width x height (8-bit grey) with a tiny IDAT: CRCs computed here."""
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    idat = chunk(b"IDAT", zlib.compress(b"\x00" * 16))
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + idat + chunk(b"IEND", b"")


def messages(*, alt=70.0, frames=((15.0, np.zeros(W[::-1], np.uint8)),), n=300):
    msgs = []
    for k in range(n):
        s = T0 + k * 10**8
        msgs.append(("/imu", "sensor_msgs/msg/Imu", s, imu_msg(TS2, s, quat_enu_flu(120, 1, -1))))
        msgs.append(("/target/fix", "sensor_msgs/msg/NavSatFix", s, fix_msg(TS2, s, 41.1, 14.2, alt, COV)))
        msgs.append(("/cam/fix", "sensor_msgs/msg/NavSatFix", s, fix_msg(TS2, s, 41.1, 14.2, 71.0, COV)))
    for sec, img in frames:
        s = T0 + int(sec * 1e9)
        if isinstance(img, bytes):
            msg = TS2.types["sensor_msgs/msg/CompressedImage"](header=_header(TS2, s, "cam"), format="png",
                                                                data=np.frombuffer(img, np.uint8))
            msgs.append(("/cam/image", "sensor_msgs/msg/CompressedImage", s, msg))
        else:
            msgs.append(("/cam/image", "sensor_msgs/msg/Image", s, image_msg(TS2, s, img, "mono8")))
    return msgs


def _import(bag, out, intr, **kw):
    return import_rosbag(bag, out, imu_topic="/imu", target_fix_topic="/target/fix",
                         cameras=[("cam", "/cam/fix", "/cam/image", intr)], declination_deg=3.0, **kw)


def _refused(bag, tmp_path, intr, text, field, **kw):
    with pytest.raises(InputError) as err:
        _import(bag, tmp_path / "out", intr, **kw)
    assert text in str(err.value) and err.value.field == field and "\n" not in str(err.value)
    assert not (tmp_path / "out").exists()
    return err.value


def test_a_png_header_of_20000_px_is_refused_before_decoding(tmp_path, intrinsics):
    bag = write_bag(tmp_path / "bag", messages(frames=[(15.0, _png(20000, 20000))]), "sqlite3")
    err = _refused(bag, tmp_path, intrinsics, "image of 20000x20000 px is larger than the limit", None)
    assert "/cam/image frame at 2026-06-15T08:30:15.000 UTC" in str(err)


def test_every_frame_is_checked_against_the_intrinsics_size(tmp_path, intrinsics):
    frames = [(10.0, np.zeros(W[::-1], np.uint8)), (15.0, np.zeros(W[::-1], np.uint8)),
              (40.0, np.zeros((48, 80), np.uint8))]  # outside the window, after two good frames
    bag = write_bag(tmp_path / "bag", messages(frames=frames), "sqlite3")
    _refused(bag, tmp_path, intrinsics, "the frame on '/cam/image' at 2026-06-15T08:30:40.000 UTC is 80x48 px but "
             "the intrinsics are for 64x48", "--camera cam")
    good = cv2.imencode(".png", np.zeros(W[::-1], np.uint8))[1].tobytes()
    frames = [(10.0, good), (12.0, _png(80, 48))]  # CompressedImage: the size from the PNG header
    bag = write_bag(tmp_path / "bag2", messages(frames=frames), "sqlite3")
    _refused(bag, tmp_path, intrinsics, "is 80x48 px but the intrinsics are for 64x48", "--camera cam")


def test_a_target_altitude_the_solve_would_refuse_is_refused(tmp_path, intrinsics):
    bag = write_bag(tmp_path / "bag", messages(alt=1e9), "sqlite3")
    _refused(bag, tmp_path, intrinsics, "altitude 1e+09 m at 2026-06-15T08:30:00.000 UTC is outside [-1000, 100000] m",
             "/target/fix")


def _mcap_zstd(path, msgs):
    w = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    w.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    with w:
        conns = {}
        for topic, msgtype, stamp, msg in sorted(msgs, key=lambda m: m[2]):
            if topic not in conns:
                conns[topic] = w.add_connection(topic, msgtype, typestore=TS2)
            w.write(conns[topic], int(stamp), TS2.serialize_cdr(msg, msgtype))
    return path


def _corrupt_chunk(mcap_file, index):
    """Zero 32 bytes near the start of the compressed data of the ``index``-th chunk record (op 0x06): the
    zstd frame's first block, the small messages (noise frames are stored raw, where damage goes unseen)."""
    data = bytearray(mcap_file.read_bytes())
    pos, chunks = 8, []
    while pos < len(data) - 9:
        op, length = data[pos], struct.unpack_from("<Q", data, pos + 1)[0]
        if op == 0x06:
            chunks.append((pos, length))
        if op == 0x0F:  # data end
            break
        pos += 9 + length
    start, length = chunks[index]
    at = start + 9 + 44 + 64  # record header, then start/end time, sizes, crc, "zstd", compressed size
    data[at:at + 32] = bytes(32)
    mcap_file.write_bytes(bytes(data))
    return len(chunks)


def test_a_corrupt_mcap_chunk_refuses_or_is_counted(tmp_path, intrinsics):
    rng = np.random.default_rng(1)
    # frames of noise fill 1 MiB chunks: the first window (5-25 s) lies in the first chunk, the second
    # chunk (from ~40 s) is broken
    noise = lambda: rng.integers(0, 256, (480, 640), np.uint8)  # noqa: E731
    frames = [(15.0, np.zeros(W[::-1], np.uint8))] + [(40.0 + k, noise()) for k in range(6)]
    msgs = [m for m in messages(frames=frames, n=700) if m[0] != "/cam/image" or m[2] < T0 + 20 * 10**9]
    msgs += [("/big", "sensor_msgs/msg/Image", T0 + int(s * 1e9), image_msg(TS2, T0 + int(s * 1e9), img, "mono8"))
             for s, img in frames[1:]]
    bag = _mcap_zstd(tmp_path / "bag", msgs)
    assert _corrupt_chunk(next(bag.glob("*.mcap")), 1) == 3  # the middle one of three
    w = tmp_path / "w.csv"
    w.write_text("id,start,end\nA,2026-06-15T08:30:05,2026-06-15T08:30:25\n")
    # rosbags skips the broken chunk without a word: the count against the bag's index finds it
    err = _refused(bag, tmp_path, intrinsics, "of the 700 messages the bag's index lists could not be read, after "
                   "message", "/imu", windows=w)
    assert "a corrupt chunk (--skip-corrupt skips and counts such messages)" in str(err)


def test_an_exception_inside_the_bag_library_is_one_line(tmp_path, intrinsics):
    bag = _mcap_zstd(tmp_path / "bag", messages())
    assert _corrupt_chunk(next(bag.glob("*.mcap")), 0) == 1  # the only chunk: zstd itself fails on it
    err = _refused(bag, tmp_path, intrinsics, "the bag library failed after message 0 (", "/imu")
    assert "a corrupt chunk (--skip-corrupt" in str(err)


def test_an_undecodable_message_refuses_naming_it_or_is_counted(tmp_path, intrinsics):
    msgs = messages()
    w = Writer(tmp_path / "bag", version=9, storage_plugin=StoragePlugin.MCAP)
    with w:
        conns = {}
        for k, (topic, msgtype, stamp, msg) in enumerate(sorted(msgs, key=lambda m: m[2])):
            if topic not in conns:
                conns[topic] = w.add_connection(topic, msgtype, typestore=TS2)
            data = TS2.serialize_cdr(msg, msgtype)
            w.write(conns[topic], int(stamp), data[:30] if topic == "/cam/fix" and k // 3 in (100, 200) else data)
    bag = tmp_path / "bag"
    _refused(bag, tmp_path, intrinsics, "cannot decode message 101 (log time 2026-06-15T08:30:10.000 UTC, 30 bytes) as "
             "sensor_msgs/msg/NavSatFix", "/cam/fix")
    summary = _import(bag, tmp_path / "out", intrinsics, skip_corrupt=True)
    assert summary["skipped_corrupt"] == {"/cam/fix": 2} and summary["counts"]["cam"] == 298
    assert "/cam/fix: 2 corrupt messages skipped (--skip-corrupt)" in summary["warnings"]


def test_overlapping_windows_are_refused(tmp_path):
    p = tmp_path / "w.csv"
    p.write_text("id,start,end\nA,2026-06-15T08:30:05,2026-06-15T08:30:25\nB,2026-06-15T08:31:00,2026-06-15T08:31:20\n"
                 "C,2026-06-15T08:30:20,2026-06-15T08:30:40\n")
    with pytest.raises(InputError) as err:
        read_windows_csv(p)
    assert err.value.line == 4 and "window 'C' overlaps window 'A' (line 2)" in str(err.value)
    p.write_text("id,start,end\nA,2026-06-15T08:30:05,2026-06-15T08:30:25\nB,2026-06-15T08:30:25,2026-06-15T08:30:40\n")
    with pytest.raises(InputError, match="window 'B' overlaps window 'A'"):  # a shared instant belongs to both
        read_windows_csv(p)


def test_a_window_without_imu_messages_is_refused_by_the_import(tmp_path, intrinsics):
    bag = write_bag(tmp_path / "bag", messages(), "sqlite3")
    p = tmp_path / "w.csv"
    p.write_text("id,start,end\nA,2026-06-15T08:30:05,2026-06-15T08:30:25\nB,2026-06-15T08:40:00,2026-06-15T08:40:20\n")
    err = _refused(bag, tmp_path, intrinsics, "window B (2026-06-15T08:40:00.000 .. 2026-06-15T08:40:20.000 UTC) "
                   "holds no IMU message on '/imu'", "--windows", windows=p)
    assert err.line == 3


def test_cli_options(tmp_path, intrinsics, capsys):
    import argparse

    from boresight.cli import import_rosbag as cli
    parser = argparse.ArgumentParser()
    cli.add_parser(parser.add_subparsers(dest="command"))
    bag = write_bag(tmp_path / "bag", messages(), "sqlite3")
    base = ["import-rosbag", str(bag), str(tmp_path / "out"), "--imu", "/imu", "--target-fix", "/target/fix",
            "--camera", "cam", "/cam/fix", "/cam/image", intrinsics, "--declination-deg", "3"]
    errors = tmp_path / "e.toml"
    errors.write_text("[errors]\npixel_sigma_px = 0.5\ntarget_sigma_m = 0.01\n")
    args = parser.parse_args(base + ["--ahrs-bias-sigma-deg", "0.05", "0.02", "0.02", "--errors", str(errors),
                                     "--body-frame", "airframe", "--skip-corrupt"])
    args.func(args)
    printed = capsys.readouterr().out.splitlines()
    assert printed[0].startswith("no transform from 'airframe' to the IMU frame 'map'")
    assert "[errors] ahrs_bias_sigma_deg = [0.05, 0.02, 0.02] (--ahrs-bias-sigma-deg)" in printed
    assert "[errors] pixel_sigma_px = 0.5 (from e.toml)" in printed and "[errors] target_sigma_m = 0.01 (from e.toml)" \
        in printed
    toml = tomllib.loads((tmp_path / "out" / "session.toml").read_text())
    assert toml["errors"] == {"ahrs_bias_sigma_deg": [0.05, 0.02, 0.02], "pixel_sigma_px": 0.5, "target_sigma_m": 0.01}
    assert toml["ros"]["body_frame"] == "airframe" and toml["ros"]["imu_frame"] == "map"
    base[2] = str(tmp_path / "out2")
    args = parser.parse_args(base + ["--ahrs-bias-sigma-deg", "0.1", "0.2"])
    with pytest.raises(InputError, match=r"--ahrs-bias-sigma-deg: \[0.1, 0.2\]: expected 1 or 3 numbers"):
        args.func(args)


def test_imu_in_an_unlinked_frame_and_its_orientation_covariance_are_reported(tmp_path, intrinsics):
    from test_rosbag_real import _imu
    msgs = [m if m[0] != "/imu" else (m[0], m[1], m[2], _imu(m[2], quat_enu_flu(120, 1, -1), "imu_link"))
            for m in messages()]
    summary = _import(write_bag(tmp_path / "bag", msgs, "sqlite3"), tmp_path / "out", intrinsics, pixel_sigma_px=0.3)
    assert summary["notes"][1:3] == ["[errors] pixel_sigma_px = 0.3 (--pixel-sigma-px)",
                                     "[errors] ahrs_bias_sigma_deg = [0.1, 0.1, 0.1] (default)"]
    toml = tomllib.loads((tmp_path / "out" / "session.toml").read_text())
    assert toml["errors"] == {"ahrs_bias_sigma_deg": [0.1, 0.1, 0.1], "pixel_sigma_px": 0.3}
    assert summary["notes"][0] == ("no transform from 'base_link' to the IMU frame 'imu_link' in /tf_static or /tf: "
                                   "the IMU's attitude is taken as the body's")
    # orientation_covariance diag(1e-6, 1e-6, 4e-6) rad^2 -> 1-sigma 1e-3, 1e-3, 2e-3 rad
    np.testing.assert_allclose(summary["imu_orientation_sigma_deg"], np.degrees([1e-3, 1e-3, 2e-3]), rtol=1e-9)


def test_ros1_bag_with_tf_static_rotates_the_imu_into_base_link(tmp_path, intrinsics):
    import pandas as pd
    from rosbags.typesys import get_types_from_msg
    from scipy.spatial.transform import Rotation
    from test_rosbag import TS1
    if "tf2_msgs/msg/TFMessage" not in TS1.types:  # not in rosbags' Noetic store: the bag carries its definition
        TS1.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage"))
    A = Rotation.from_euler("xz", [90, 15], degrees=True)  # imu_link in base_link
    R_body = Rotation.from_quat(quat_enu_flu(120, 1, -1))
    T1 = TS1.types
    q = A.as_quat()
    tf = T1["geometry_msgs/msg/TransformStamped"](
        header=_header(TS1, T0, "base_link"), child_frame_id="imu_link", transform=T1["geometry_msgs/msg/Transform"](
            translation=T1["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
            rotation=T1["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3])))
    msgs = [("/tf_static", "tf2_msgs/msg/TFMessage", T0, T1["tf2_msgs/msg/TFMessage"](transforms=[tf]))]
    for m in messages():
        stamp = m[2]
        if m[0] == "/imu":
            msg = imu_msg(TS1, stamp, (R_body * A).as_quat())
            msg.header.frame_id = "imu_link"
            msgs.append(("/imu", m[1], stamp, msg))
        elif m[0].endswith("/fix"):
            msgs.append((m[0], m[1], stamp, fix_msg(TS1, stamp, 41.1, 14.2, 70.0 + (m[0] == "/cam/fix"), COV)))
        else:
            msgs.append((m[0], m[1], stamp, image_msg(TS1, stamp, np.zeros(W[::-1], np.uint8), "mono8")))
    summary = _import(write_bag(tmp_path / "f.bag", msgs, "ros1"), tmp_path / "out", intrinsics)
    assert "by the transform base_link -> imu_link (/tf_static;" in summary["notes"][0]
    ahrs = pd.read_csv(tmp_path / "out" / "ahrs.csv")
    np.testing.assert_allclose(ahrs[["heading_deg", "pitch_deg", "roll_deg"]].to_numpy(), [[120, 1, -1]] * len(ahrs),
                               atol=1e-9)


def test_the_declination_sigma_option_and_every_error_size_with_its_source(tmp_path, intrinsics):
    bag = write_bag(tmp_path / "bag", messages(), "sqlite3")
    summary = _import(bag, tmp_path / "out", intrinsics, declination_sigma_deg=0.25)
    toml = tomllib.loads((tmp_path / "out" / "session.toml").read_text())
    assert toml["errors"]["declination_sigma_deg"] == 0.25 and toml["ahrs"]["declination_deg"] == 3.0
    notes = summary["notes"]
    assert "[errors] declination_sigma_deg = 0.25 (--declination-sigma-deg)" in notes
    assert "[errors] ahrs_bias_sigma_deg = [0.1, 0.1, 0.1] (default)" in notes
    assert "[errors] pixel_sigma_px = 0.2 (default)" in notes
    # COV = diag(1e-4, 1e-4, 4e-4) m^2 (ENU): sd 0.01, 0.01, 0.02 m, from the bag, for the target and the camera
    for who, key in (("target", "target"), ("camera cam", "cam")):
        assert (f"{who} position sigma: gnss/{key}.pos sd columns from the bag's NavSatFix position_covariance (rms "
                f"sd east 0.01, north 0.01, up 0.02 m) (bag; [errors] "
                f"{'target' if key == 'target' else 'camera'}_sigma_m overrides it)") in notes
    # without the option, a numeric declination's sigma is 0, and the summary says so and how to state it
    summary = _import(bag, tmp_path / "out2", intrinsics)
    assert "declination_sigma_deg" not in tomllib.loads((tmp_path / "out2" / "session.toml").read_text())["errors"]
    assert ("[errors] declination_sigma_deg not written: 0 (default with a numeric --declination-deg; state it with "
            "--declination-sigma-deg)") in summary["notes"]
    with pytest.raises(InputError, match="--declination-sigma-deg: 31 is outside"):
        _import(bag, tmp_path / "out3", intrinsics, declination_sigma_deg=31.0)
    with pytest.raises(InputError, match="--declination-sigma-deg: a true heading takes no declination sigma"):
        import_rosbag(bag, tmp_path / "out4", imu_topic="/imu", target_fix_topic="/target/fix",
                      cameras=[("cam", "/cam/fix", "/cam/image", intrinsics)], heading_reference="true",
                      declination_sigma_deg=0.1)
