"""ROS bag import: a simulated session is written into bags (ROS 2 sqlite3, MCAP, ROS 1) with rosbags'
writers, imported back, and solved: the angles must match the original session's. IMU frame conversions
are checked against attitudes built independently with scipy; every bad bag is a one-line InputError."""

import argparse
import csv
import tomllib

import cv2
import numpy as np
import pandas as pd
import pytest
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import Writer as Writer2
from rosbags.rosbag2.enums import StoragePlugin
from rosbags.typesys import Stores, get_typestore
from scipy.spatial.transform import Rotation

from boresight.errors import InputError
from boresight.formats import rosbag
from boresight.formats.bag_images import decode_frame
from boresight.formats.bag_windows import find_still_windows, format_windows, read_windows_csv
from boresight.formats.rosbag import (
    import_rosbag,
    imu_to_ypr_deg,
)
from boresight.formats.rtklib import read_pos
from boresight.geometry.timescales import gpst_to_utc
from boresight.simulate import simulate_session

TS2, TS1 = get_typestore(Stores.ROS2_HUMBLE), get_typestore(Stores.ROS1_NOETIC)


# ------------------------------------------------------------------ hand-made attitudes (scipy, not the importer)

def quat_ned_frd(h, p, r):
    """Aerospace: the body FRD axes turned from NED by yaw h, pitch p, roll r about z, new y, new x."""
    return Rotation.from_euler("ZYX", [h, p, r], degrees=True).as_quat()  # x, y, z, w


def quat_enu_flu(h, p, r):
    """REP-103: the body FLU axes in ENU: ENU yaw = 90 - heading (0 = nose East, counter-clockwise),
    FLU pitch = -pitch (y points left: nose up is a negative rotation), roll unchanged (same x axis)."""
    return Rotation.from_euler("ZYX", [90.0 - h, -p, r], degrees=True).as_quat()


ATTITUDES = [(0.0, 0.0, 0.0), (90.0, 0.0, 0.0), (359.9, 0.0, 0.0), (30.0, 10.0, 0.0), (30.0, -10.0, 0.0),
             (200.0, 0.0, 15.0), (200.0, 0.0, -15.0), (123.4, 0.8, -0.4), (310.0, -45.0, 170.0)]


@pytest.mark.parametrize("h, p, r", ATTITUDES)
def test_imu_quaternion_to_heading_pitch_roll(h, p, r):
    for frame, q in (("ned-frd", quat_ned_frd(h, p, r)), ("enu-flu", quat_enu_flu(h, p, r))):
        got = imu_to_ypr_deg(q, frame)
        assert got[0] == pytest.approx(h, abs=1e-9) and got[1] == pytest.approx(p, abs=1e-9)
        assert got[2] == pytest.approx(r, abs=1e-9)


def test_imu_frames_by_hand():
    # identity quaternion: REP-103 body x = East -> heading 90; aerospace body x = North -> heading 0
    np.testing.assert_allclose(imu_to_ypr_deg([0, 0, 0, 1], "enu-flu"), [90, 0, 0], atol=1e-12)
    np.testing.assert_allclose(imu_to_ypr_deg([0, 0, 0, 1], "ned-frd"), [0, 0, 0], atol=1e-12)
    # ENU yaw +90 deg about z (up): nose North -> heading 0 (the 359.999.. form is accepted too)
    s = np.sqrt(0.5)
    assert imu_to_ypr_deg([0, 0, s, s], "enu-flu")[0] % 360 == pytest.approx(0.0, abs=1e-9)
    # FLU pitched nose up 10 deg while facing East: rotation of -10 deg about the left (y) axis
    q = Rotation.from_rotvec([0, np.radians(-10), 0]).as_quat()
    np.testing.assert_allclose(imu_to_ypr_deg(q, "enu-flu"), [90, 10, 0], atol=1e-9)
    # the documented matrices
    np.testing.assert_array_equal(rosbag.M_NED_ENU @ [1, 2, 3], [2, 1, -3])   # E, N, U -> N, E, D
    np.testing.assert_array_equal(rosbag.M_FRD_FLU @ [1, 2, 3], [1, -2, -3])  # F, L, U -> F, R, D


def test_find_still_windows_on_a_hand_made_track():
    t = np.arange(0, 100, 0.2)
    x = np.interp(t, [0, 20, 30, 55, 60, 75, 100], [0, 0, 1.0, 1.0, 1.5, 1.5 + 0.15, 1.5 + 0.4])  # m
    xyz = np.column_stack([x, np.zeros_like(t), np.zeros_like(t)]) + [4.5e6, 1.1e6, 4.2e6]
    wins, rejected = find_still_windows((t * 1e9).astype(np.int64), xyz)
    # still 0-20 s and 30-55 s; 60-75 s drifts at 1 cm/s: locally still, but 4.3 cm rms over the run
    got = [(w["start_ns"] / 1e9, w["end_ns"] / 1e9) for w in wins]
    assert len(got) == 2
    assert 0 <= got[0][0] <= 0.2 and 19 <= got[0][1] <= 20
    assert 30 <= got[1][0] <= 31 and 54 <= got[1][1] <= 55
    assert len(rejected) == 1 and 60 <= rejected[0]["start_ns"] / 1e9 <= 61 and "drifted" in rejected[0]["reason"]


# ------------------------------------------------------------------ a simulated session -> bags

def _header(ts, stamp, frame="map"):
    T = ts.types
    time = T["builtin_interfaces/msg/Time"](sec=int(stamp // 10**9), nanosec=int(stamp % 10**9))
    if "seq" in T["std_msgs/msg/Header"].__dataclass_fields__:
        return T["std_msgs/msg/Header"](seq=0, stamp=time, frame_id=frame)
    return T["std_msgs/msg/Header"](stamp=time, frame_id=frame)


def imu_msg(ts, stamp, q, cov0=0.0):
    T = ts.types
    v = T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
    return T["sensor_msgs/msg/Imu"](header=_header(ts, stamp), orientation=T["geometry_msgs/msg/Quaternion"](
        x=q[0], y=q[1], z=q[2], w=q[3]), orientation_covariance=np.array([cov0] + [0.0] * 8),
        angular_velocity=v, angular_velocity_covariance=np.zeros(9), linear_acceleration=v,
        linear_acceleration_covariance=np.zeros(9))


def fix_msg(ts, stamp, lat, lon, alt, cov_enu, status=2, cov_type=3):
    T = ts.types
    return T["sensor_msgs/msg/NavSatFix"](header=_header(ts, stamp), status=T["sensor_msgs/msg/NavSatStatus"](
        status=status, service=1), latitude=lat, longitude=lon, altitude=alt,
        position_covariance=np.asarray(cov_enu, float).ravel(), position_covariance_type=cov_type)


def image_msg(ts, stamp, img, encoding):
    return ts.types["sensor_msgs/msg/Image"](
        header=_header(ts, stamp, "cam"), height=img.shape[0], width=img.shape[1], encoding=encoding,
        is_bigendian=0, step=img.shape[1] * img.itemsize * (3 if img.ndim == 3 else 1),
        data=np.frombuffer(img.tobytes(), np.uint8))


def png_msg(ts, stamp, img):
    _, buf = cv2.imencode(".png", img)
    return ts.types["sensor_msgs/msg/CompressedImage"](header=_header(ts, stamp, "cam"), format="png",
                                                       data=np.frombuffer(buf.tobytes(), np.uint8))


def write_bag(path, messages, kind):
    """messages: [(topic, msgtype, stamp_ns, msg)] -> a ROS 2 sqlite3 / MCAP bag folder or a ROS 1 .bag."""
    ts = TS1 if kind == "ros1" else TS2
    messages = sorted(messages, key=lambda m: m[2])
    if kind == "ros1":
        w = Writer1(path)
    else:
        w = Writer2(path, version=9, storage_plugin=StoragePlugin.MCAP if kind == "mcap" else StoragePlugin.SQLITE3)
    with w:
        conns = {}
        for topic, msgtype, stamp, msg in messages:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, msgtype, typestore=ts)
            data = ts.serialize_ros1(msg, msgtype) if kind == "ros1" else ts.serialize_cdr(msg, msgtype)
            w.write(conns[topic], int(stamp), data)
    return path


def _enu_cov(e):
    """ENU covariance (N, 3, 3) from a .pos llh sd columns (off-diagonals: signed square roots)."""
    sq = lambda s: np.sign(s) * s ** 2
    c = np.zeros((len(e), 3, 3))
    c[:, 0, 0], c[:, 1, 1], c[:, 2, 2] = e["sde_m"] ** 2, e["sdn_m"] ** 2, e["sdu_m"] ** 2
    c[:, 0, 1] = c[:, 1, 0] = sq(e["sdne_m"])
    c[:, 1, 2] = c[:, 2, 1] = sq(e["sdun_m"])
    c[:, 0, 2] = c[:, 2, 0] = sq(e["sdeu_m"])
    return c


def _utc_ns(t_gpst):
    return gpst_to_utc(np.asarray(t_gpst, dtype="datetime64[ns]")).astype(np.int64)


def session_messages(folder, ts, *, frame="enu-flu", heading="magnetic", pan_png=False):
    """The bag messages of a simulated session (GPST) with UTC stamps. The target is carried in (moving
    5 cm/s) before the first window and away after the last, as in a real recording; inside the windows
    it is exactly the .pos epochs. Each window has three frames per camera: the session's image at its
    middle, blank frames 2 s after its start and 2 s before its end (and a blank middle frame where the
    camera saw no target)."""
    toml = tomllib.loads((folder / "session.toml").read_text())
    acq = pd.read_csv(folder / "acquisitions.csv", keep_default_na=False)
    ahrs = pd.read_csv(folder / "ahrs.csv")
    msgs = []
    t_first = _utc_ns(acq["start"].to_numpy(dtype="datetime64[ns]"))[0]
    t_last = _utc_ns(acq["end"].to_numpy(dtype="datetime64[ns]"))[-1]
    h = ahrs["heading_deg"].to_numpy() + (toml["ahrs"]["declination_deg"] if heading == "true" else 0.0)
    make_q = quat_enu_flu if frame == "enu-flu" else quat_ned_frd
    for stamp, hh, p, r in zip(_utc_ns(ahrs["time"].to_numpy(dtype="datetime64[ns]")), h, ahrs["pitch_deg"],
                               ahrs["roll_deg"]):
        if t_first - 5 * 10**9 <= stamp <= t_last + 5 * 10**9:  # the recording starts and ends near the windows
            msgs.append(("/ahrs/imu", "sensor_msgs/msg/Imu", stamp, imu_msg(ts, stamp, make_q(hh, p, r))))
    fixes = [("/target/fix", "target.pos")] + [(f"/{c['id']}/fix", f"{c['id']}.pos") for c in toml["cameras"]]
    for topic, pos in fixes:
        e = read_pos(folder / "gnss" / pos).epochs
        stamps = _utc_ns(e["time"].to_numpy())
        carried = np.where(stamps < t_first, (t_first - stamps) / 1e9,
                           np.where(stamps > t_last, (stamps - t_last) / 1e9, 0))
        lon = e["lon_deg"] + (np.degrees(0.05 * carried / (6378137.0 * np.cos(np.radians(e["lat_deg"]))))
                              if topic == "/target/fix" else 0.0)
        for k, (stamp, c) in enumerate(zip(stamps, _enu_cov(e))):
            msgs.append((topic, "sensor_msgs/msg/NavSatFix", stamp, fix_msg(
                ts, stamp, e["lat_deg"][k], lon[k], e["h_m"][k], c, status=2 if e["Q"][k] == 1 else 0)))
    blank = {c["id"]: np.zeros_like(cv2.imread(str(folder / next(p for p in acq[c["id"]] if p)), cv2.IMREAD_UNCHANGED))
             for c in toml["cameras"]}
    for row in acq.itertuples(index=False):
        s, t = _utc_ns(np.array([row.start, row.end], dtype="datetime64[ns]"))
        for c in toml["cameras"]:
            cid = c["id"]
            img = cv2.imread(str(folder / getattr(row, cid)), cv2.IMREAD_UNCHANGED) if getattr(row, cid) else blank[cid]
            for stamp, pix in ((s + 2 * 10**9, blank[cid]), (s + (t - s) // 2, img), (t - 2 * 10**9, blank[cid])):
                if cid == "pan" and pan_png:
                    msgs.append(("/pan/image", "sensor_msgs/msg/CompressedImage", stamp, png_msg(ts, stamp, pix)))
                else:
                    enc = "mono16" if pix.dtype == np.uint16 else "mono8"
                    msgs.append((f"/{cid}/image", "sensor_msgs/msg/Image", stamp, image_msg(ts, stamp, pix, enc)))
    return msgs


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    out = tmp_path_factory.mktemp("rosbag") / "session"
    simulate_session(out, preset="paper", seed=3, camera_ids=("pan", "ir"), grid=(3, 2), survey_s=60.0)
    return out


@pytest.fixture(scope="module")
def ros2_messages(session):
    return session_messages(session, TS2)


@pytest.fixture(scope="module")
def original(session):
    from boresight.estimate.pipeline import solve_session
    return solve_session(session, uncertainty=False)


def _cameras(session):
    return [(c, f"/{c}/fix", f"/{c}/image", str(session / "intrinsics" / f"{c}.yaml")) for c in ("pan", "ir")]


def _windows_csv(session, path):
    acq = pd.read_csv(session / "acquisitions.csv")
    utc = lambda col: np.datetime_as_string(gpst_to_utc(acq[col].to_numpy(dtype="datetime64[ns]")), unit="ms")
    pd.DataFrame({"id": acq["id"], "start": utc("start"), "end": utc("end")}).to_csv(path, index=False)
    return path


@pytest.fixture(scope="module")
def sqlite_import(session, ros2_messages, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("sqlite")
    bag = write_bag(tmp / "hangar_2026", ros2_messages, "sqlite3")
    decl = tomllib.loads((session / "session.toml").read_text())["ahrs"]["declination_deg"]
    summary = import_rosbag(bag, tmp / "imported", imu_topic="/ahrs/imu", target_fix_topic="/target/fix",
                            cameras=_cameras(session), declination_deg=decl,
                            windows=_windows_csv(session, tmp / "windows.csv"))
    return tmp / "imported", summary


@pytest.mark.slow
def test_sqlite3_bag_imports_and_solves_like_the_original(session, original, sqlite_import):
    from boresight.estimate.pipeline import solve_session
    out, summary = sqlite_import
    toml = tomllib.loads((out / "session.toml").read_text())
    assert toml["name"] == "hangar_2026" and toml["time_scale"] == "UTC"
    assert toml["ahrs"]["heading_reference"] == "magnetic"
    assert [w["id"] for w in summary["windows"]] == list(original.acquisitions["id"])
    # the frame nearest each window's middle was taken (the others are blank)
    acq = pd.read_csv(session / "acquisitions.csv", keep_default_na=False)
    for row in acq.itertuples(index=False):
        if row.pan:
            a = cv2.imread(str(session / row.pan), cv2.IMREAD_UNCHANGED)
            b = cv2.imread(str(out / "images" / "pan" / f"{row.id}.png"), cv2.IMREAD_UNCHANGED)
            np.testing.assert_array_equal(a, b)
    solved = solve_session(out, uncertainty=False)
    for cid, cam in original.cameras.items():
        # measured (22 Dec 2026): 7.6e-4 deg at worst (sqlite3, ir), 3.5e-4 (MCAP, windows found); 2e-3 = 2.6x that
        np.testing.assert_allclose(solved.cameras[cid].ypr_deg, cam.ypr_deg, atol=0.002)
        assert solved.cameras[cid].n_used == cam.n_used
    # the AHRS angles are the session's to the written precision
    a = pd.read_csv(session / "ahrs.csv")
    a["time"] = gpst_to_utc(a["time"].to_numpy(dtype="datetime64[ns]"))
    b = pd.read_csv(out / "ahrs.csv")
    b["time"] = b["time"].to_numpy(dtype="datetime64[ns]")
    m = a.merge(b, on="time", suffixes=("_a", "_b"))
    assert len(m) == len(b) > 7000
    for angle in ("pitch_deg", "roll_deg"):
        np.testing.assert_allclose(m[angle + "_b"], m[angle + "_a"], atol=1e-6)
    np.testing.assert_allclose(((m["heading_deg_b"] - m["heading_deg_a"] + 180) % 360) - 180, 0, atol=1e-6)


@pytest.mark.slow
def test_ros1_bag_ned_frd_true_heading_png_images(session, sqlite_import, tmp_path):
    toml = tomllib.loads((session / "session.toml").read_text())
    decl = toml["ahrs"]["declination_deg"]
    bag = write_bag(tmp_path / "flight.bag", session_messages(session, TS1, frame="ned-frd", heading="true",
                                                              pan_png=True), "ros1")
    out = tmp_path / "imported"
    import_rosbag(bag, out, imu_topic="/ahrs/imu", target_fix_topic="/target/fix", cameras=_cameras(session),
                  imu_frame="ned-frd", heading_reference="true", windows=_windows_csv(session, tmp_path / "w.csv"))
    ref = sqlite_import[0]
    assert tomllib.loads((out / "session.toml").read_text())["ahrs"] == {"file": "ahrs.csv",
                                                                         "heading_reference": "true"}
    a, b = pd.read_csv(ref / "ahrs.csv"), pd.read_csv(out / "ahrs.csv")
    assert (a["time"] == b["time"]).all()
    np.testing.assert_allclose(((b["heading_deg"] - a["heading_deg"] - decl + 180) % 360) - 180, 0, atol=2e-6)
    for name in ("target.pos", "pan.pos", "ir.pos"):
        assert (out / "gnss" / name).read_text() == (ref / "gnss" / name).read_text()
    assert (out / "acquisitions.csv").read_text() == (ref / "acquisitions.csv").read_text()
    for p in (ref / "images").rglob("*.png"):
        np.testing.assert_array_equal(cv2.imread(str(p), cv2.IMREAD_UNCHANGED),
                                      cv2.imread(str(out / p.relative_to(ref)), cv2.IMREAD_UNCHANGED))


@pytest.mark.slow
def test_mcap_bag_with_windows_from_still_periods(session, ros2_messages, original, tmp_path, capsys):
    from boresight.estimate.pipeline import solve_session
    bag = write_bag(tmp_path / "still", ros2_messages, "mcap")
    decl = tomllib.loads((session / "session.toml").read_text())["ahrs"]["declination_deg"]
    parser = argparse.ArgumentParser()
    from boresight.cli import import_rosbag
    import_rosbag.add_parser(parser.add_subparsers(dest="command"))
    cams = [a for c in _cameras(session) for a in ("--camera", *c)]
    args = parser.parse_args(["import-rosbag", str(bag), str(tmp_path / "imported"), "--imu", "/ahrs/imu",
                              "--target-fix", "/target/fix", *cams, "--declination-deg", str(decl)])
    args.func(args)
    printed = capsys.readouterr().out
    assert printed.strip().endswith(f"wrote session {tmp_path / 'imported'}")
    found = pd.read_csv(tmp_path / "imported" / "acquisitions.csv")
    assert list(found["id"]) == [f"W{k + 1:02d}" for k in range(len(original.acquisitions))]
    assert all(w in printed for w in found["id"])
    true_start = gpst_to_utc(original.acquisitions["start"].to_numpy()).astype(np.int64)
    true_end = gpst_to_utc(original.acquisitions["end"].to_numpy()).astype(np.int64)
    start = found["start"].to_numpy(dtype="datetime64[ns]").astype(np.int64)
    end = found["end"].to_numpy(dtype="datetime64[ns]").astype(np.int64)
    # each found window lies inside its true window (to the ms) and covers most of it
    assert (start >= true_start - 10**6).all() and (end <= true_end + 10**6).all()
    assert ((end - start) / (true_end - true_start) > 0.85).all()
    solved = solve_session(tmp_path / "imported", uncertainty=False)
    for cid, cam in original.cameras.items():
        # measured (22 Dec 2026): 7.6e-4 deg at worst (sqlite3, ir), 3.5e-4 (MCAP, windows found); 2e-3 = 2.6x that
        np.testing.assert_allclose(solved.cameras[cid].ypr_deg, cam.ypr_deg, atol=0.002)


# ------------------------------------------------------------------ one-line errors on small bags

T0 = 1_781_512_200 * 10**9  # 2026-06-15 08:30 UTC


def tiny_bag(path, *, cov_type=3, image_at=(15.0,), imu_type="sensor_msgs/msg/Imu", status=2,
             cov=np.diag([1e-4, 1e-4, 4e-4])):
    ts = TS2
    msgs = []
    for k in range(300):
        s = T0 + k * 10**8
        if imu_type == "sensor_msgs/msg/Imu":
            msgs.append(("/imu", imu_type, s, imu_msg(ts, s, quat_enu_flu(120, 1, -1))))
        else:
            msgs.append(("/imu", imu_type, s, fix_msg(ts, s, 41.1, 14.2, 70.0, cov)))
        msgs.append(("/target/fix", "sensor_msgs/msg/NavSatFix", s,
                     fix_msg(ts, s, 41.1, 14.2, 70.0, cov, cov_type=cov_type, status=status)))
        msgs.append(("/cam/fix", "sensor_msgs/msg/NavSatFix", s, fix_msg(ts, s, 41.1, 14.2, 71.0, cov)))
    for sec in image_at:
        s = T0 + int(sec * 1e9)
        msgs.append(("/cam/image", "sensor_msgs/msg/Image", s, image_msg(ts, s, np.zeros((6, 8), np.uint8), "mono8")))
    return write_bag(path, msgs, "sqlite3")


@pytest.fixture
def tiny_intrinsics(tmp_path):
    from boresight.formats.intrinsics import write_intrinsics
    from boresight.geometry.camera import Intrinsics
    p = tmp_path / "cam.yaml"
    write_intrinsics(p, Intrinsics(8, 6, np.array([[10.0, 0, 3.5], [0, 10.0, 2.5], [0, 0, 1]]), np.zeros(5)))
    return str(p)


def _import(bag, out, intr, **kw):
    args = dict(imu_topic="/imu", target_fix_topic="/target/fix", cameras=[("cam", "/cam/fix", "/cam/image", intr)],
                declination_deg=3.0)
    args.update(kw)
    return import_rosbag(bag, out, **args)


@pytest.mark.parametrize("bag_kw, import_kw, text, field", [
    ({}, {"imu_topic": "/nope"},
     "topic '/nope' is not in the bag (its topics: /cam/fix, /cam/image, /imu, /target/fix)", "--imu"),
    ({"imu_type": "sensor_msgs/msg/NavSatFix"}, {},
     "topic '/imu' is sensor_msgs/msg/NavSatFix, expected sensor_msgs/msg/Imu", "--imu"),
    ({}, {"target_fix_topic": "/cam/image"}, "is sensor_msgs/msg/Image, expected", "--target-fix"),
    ({"image_at": (40.0,)}, {}, "no frame on '/cam/image' in any of the 1 windows (1 frames on the topic)",
     "--camera cam"),
    ({"cov_type": 0}, {}, "position_covariance_type 0 (unknown) at 2026-06-15T08:30:00.000 UTC: no RTK sigma",
     "/target/fix"),
    ({"cov_type": 1}, {}, "position_covariance_type 1 (approximated)", "/target/fix"),
    ({"cov": [[1e-4, 2e-4, 0], [2e-4, 1e-4, 0], [0, 0, 4e-4]]}, {}, "not a covariance (not positive semi-definite)",
     "/target/fix"),
    ({}, {"declination_deg": None}, "a magnetic heading needs the declination", "--declination-deg"),
])
def test_bad_bags_are_one_line_input_errors(tmp_path, tiny_intrinsics, bag_kw, import_kw, text, field):
    bag = tiny_bag(tmp_path / "bag", **bag_kw)
    with pytest.raises(InputError) as err:
        _import(bag, tmp_path / "out", tiny_intrinsics, **import_kw)
    assert text in str(err.value) and err.value.field == field and "\n" not in str(err.value)
    assert not (tmp_path / "out").exists()  # nothing written


def test_windows_out_folder_and_summary(tmp_path, tiny_intrinsics):
    bag = tiny_bag(tmp_path / "bag", image_at=(10.0, 14.9, 15.2, 20.0))
    w = tmp_path / "w.csv"
    w.write_text("id,start,end\nA,2026-06-15T08:30:05,2026-06-15T08:30:25Z\n")
    summary = _import(bag, tmp_path / "out", tiny_intrinsics, windows=w)
    # the frame nearest the middle (08:30:15): 14.9 s
    assert summary["windows"][0]["frames"]["cam"] == "2026-06-15T08:30:14.900000000"
    assert summary["windows"][0]["n_epochs"] == 201 and summary["windows"][0]["spread_m"] == pytest.approx(0, abs=1e-6)
    assert "A" in format_windows(summary)
    with pytest.raises(InputError, match="exists and is not empty"):
        _import(bag, tmp_path / "out", tiny_intrinsics, windows=w)
    (tmp_path / "out" / "notes.txt").write_text("mine")
    _import(bag, tmp_path / "out", tiny_intrinsics, windows=w, force=True)
    assert (tmp_path / "out" / "notes.txt").read_text() == "mine"  # only the session's own files replaced
    rows = list(csv.reader((tmp_path / "out" / "acquisitions.csv").read_text().splitlines()))
    assert rows == [["id", "start", "end", "cam"], ["A", "2026-06-15T08:30:05.000000000",
                                                    "2026-06-15T08:30:25.000000000", "images/cam/A.png"]]
    # status 0/1 fixes are float (Q=2); the default still-period search then finds no window
    bag2 = tiny_bag(tmp_path / "bag2", status=1)
    with pytest.raises(InputError, match="no still period"):
        _import(bag2, tmp_path / "out2", tiny_intrinsics)
    _import(bag2, tmp_path / "out2", tiny_intrinsics, windows=w)
    assert set(read_pos(tmp_path / "out2" / "gnss" / "target.pos").epochs["Q"]) == {2}


@pytest.mark.parametrize("text, line, msg", [
    ("id,begin,end\n", 1, "header must be exactly id,start,end"),
    ("id,start,end\nA,2026-06-15T08:30:05,2026-06-15T08:30:01\n", 2, "start is not before end"),
    ("id,start,end\nA,2026-06-15 08:30:05,2026-06-15T08:30:09\nA,2026-06-15T08:31:05,2026-06-15T08:31:09\n", 3,
     "already used"),
    ("id,start,end\nA,15/06/2026,2026-06-15T08:30:09\n", 2, "not an ISO 8601 UTC time"),
])
def test_windows_csv_errors(tmp_path, text, line, msg):
    p = tmp_path / "w.csv"
    p.write_text(text)
    with pytest.raises(InputError) as err:
        read_windows_csv(p)
    assert err.value.line == line and msg in str(err.value)


def _image(ts, img, encoding, bigendian=False, pad=0):
    data = img.astype(img.dtype.newbyteorder(">" if bigendian else "<")).tobytes()
    h, row = img.shape[0], len(data) // img.shape[0]
    data = b"".join(data[k * row:(k + 1) * row] + b"\x00" * pad for k in range(h))
    return ts.types["sensor_msgs/msg/Image"](header=_header(ts, T0), height=h, width=img.shape[1], encoding=encoding,
                                            is_bigendian=int(bigendian), step=row + pad,
                                            data=np.frombuffer(data, np.uint8))


def test_image_encodings_decode_to_opencv_order():
    rng = np.random.default_rng(0)
    rgb = rng.integers(0, 256, (5, 7, 3), dtype=np.uint8)
    got, _ = decode_frame("sensor_msgs/msg/Image", _image(TS2, rgb, "rgb8", pad=3), "f", "b")
    np.testing.assert_array_equal(got, rgb[..., ::-1])  # BGR
    got, _ = decode_frame("sensor_msgs/msg/Image", _image(TS2, rgb, "bgr8"), "f", "b")
    np.testing.assert_array_equal(got, rgb)
    m16 = rng.integers(0, 65536, (5, 7), dtype=np.uint16)
    for big in (False, True):
        got, _ = decode_frame("sensor_msgs/msg/Image", _image(TS2, m16, "mono16", bigendian=big, pad=2), "f", "b")
        assert got.dtype == np.uint16
        np.testing.assert_array_equal(got, m16)
    _, jpg = cv2.imencode(".jpg", rgb)
    msg = TS2.types["sensor_msgs/msg/CompressedImage"](header=_header(TS2, T0), format="jpeg",
                                                      data=np.frombuffer(jpg.tobytes(), np.uint8))
    got, note = decode_frame("sensor_msgs/msg/CompressedImage", msg, "--camera x", "b")
    assert got.shape == rgb.shape and "JPEG" in note and "moves the target centre" in note
    with pytest.raises(InputError, match="encoding 'yuv422'"):
        decode_frame("sensor_msgs/msg/Image", _image(TS2, m16, "yuv422"), "f", "b")


# ---- mutation testing (docs/testing.md): what --force never replaces, the covariance type's name

@pytest.mark.parametrize("name", ["session.toml", "acquisitions.csv", "ahrs.csv", "gnss", "intrinsics", "images"])
def test_force_never_replaces_a_folder_holding_what_an_import_writes(tmp_path, tiny_intrinsics, name):
    out = tmp_path / "out"                                   # a real session's folder: no marker of import-rosbag
    out.mkdir()
    (out / name).write_text("")
    with pytest.raises(InputError) as err:                  # refused before the bag is opened
        _import(tmp_path / "no.bag", out, tiny_intrinsics, force=True)
    assert (err.value.file, err.value.field) == (str(out), "OUT")
    assert err.value.message == (f"holds {name}, which boresight import-rosbag did not write: never replaced (move "
                                 "it away or choose another folder)")


def test_a_covariance_type_outside_0_to_3_is_named_invalid(tmp_path, tiny_intrinsics):
    with pytest.raises(InputError) as err:
        _import(tiny_bag(tmp_path / "bag", cov_type=4), tmp_path / "out", tiny_intrinsics)
    assert err.value.message.startswith("position_covariance_type 4 (invalid) at 2026-06-15T08:30:00.000 UTC")


def test_the_ros_table_keys_the_image_topics_by_camera(tmp_path, tiny_intrinsics):
    # what `boresight export --format kalibr` writes as each camera's rostopic
    w = tmp_path / "w.csv"
    w.write_text("id,start,end\nA,2026-06-15T08:30:05,2026-06-15T08:30:25Z\n")
    summary = _import(tiny_bag(tmp_path / "bag"), tmp_path / "out", tiny_intrinsics, windows=w)
    assert summary["ros"]["image_topics"] == {"cam": "/cam/image"}
