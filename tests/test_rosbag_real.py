"""ROS bags as real recordings look: cameras that see the target in only some windows (no frame at all in
the others), the IMU in a rotated ``imu_link`` with a ``/tf_static``, error sizes given to the import, and
hostile content (a header-declared 20000x20000 px frame, a corrupt message, overlapping windows, a 1e9 m
altitude). The reference is always the session folder the bag was made from, solved as it is."""

import tomllib

import cv2
import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation
from test_rosbag import TS2, _enu_cov, _header, _utc_ns, fix_msg, quat_enu_flu, write_bag

from boresight.errors import InputError
from boresight.estimate.pipeline import solve_session
from boresight.formats.rosbag import import_rosbag
from boresight.formats.rtklib import read_pos
from boresight.geometry.timescales import gpst_to_utc
from boresight.simulate import simulate_session

T = TS2.types
# the IMU board: yawed 30 deg on a mount, itself rolled 90 deg in base_link (a real robot's imu_link)
R_BASE_MOUNT = Rotation.from_euler("x", 90, degrees=True)
R_MOUNT_IMU = Rotation.from_euler("z", 30, degrees=True)


def _imu(stamp, q, frame):
    v = T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
    cov = np.diag([1e-6, 1e-6, 4e-6]).ravel()  # rad^2: 0.057, 0.057, 0.115 deg
    return T["sensor_msgs/msg/Imu"](header=_header(TS2, stamp, frame), orientation=T["geometry_msgs/msg/Quaternion"](
        x=q[0], y=q[1], z=q[2], w=q[3]), orientation_covariance=cov, angular_velocity=v,
        angular_velocity_covariance=np.zeros(9), linear_acceleration=v, linear_acceleration_covariance=np.zeros(9))


def _tf(stamp, parent, child, rot):
    q = rot.as_quat()
    tr = T["geometry_msgs/msg/Transform"](translation=T["geometry_msgs/msg/Vector3"](x=0.1, y=0.0, z=0.2),
                                          rotation=T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]))
    return T["geometry_msgs/msg/TransformStamped"](header=_header(TS2, stamp, parent), child_frame_id=child,
                                                   transform=tr)


def _image(stamp, img):
    return T["sensor_msgs/msg/Image"](
        header=_header(TS2, stamp, "cam"), height=img.shape[0], width=img.shape[1],
        encoding="mono16" if img.dtype == np.uint16 else "mono8", is_bigendian=0,
        step=img.shape[1] * img.itemsize, data=np.frombuffer(img.tobytes(), np.uint8))


def recording(folder, *, imu_link=False):
    """The bag of a session folder as recorded in the field: frames only while a camera saw the target
    (one at each seen window's middle, none elsewhere); IMU in base_link, or in imu_link (rotated, with
    /tf_static base_link -> mount -> imu_link)."""
    acq = pd.read_csv(folder / "acquisitions.csv", keep_default_na=False)
    toml = tomllib.loads((folder / "session.toml").read_text())
    ahrs = pd.read_csv(folder / "ahrs.csv")
    first, last = (_utc_ns(acq[c].to_numpy(dtype="datetime64[ns]"))[k] for c, k in (("start", 0), ("end", -1)))
    msgs = []
    R_base_imu = R_BASE_MOUNT * R_MOUNT_IMU
    for stamp, h, p, r in zip(_utc_ns(ahrs["time"].to_numpy(dtype="datetime64[ns]")), ahrs["heading_deg"],
                              ahrs["pitch_deg"], ahrs["roll_deg"]):
        if first - 2 * 10**9 <= stamp <= last + 2 * 10**9:
            R_world_base = Rotation.from_quat(quat_enu_flu(h, p, r))
            q = (R_world_base * R_base_imu).as_quat() if imu_link else R_world_base.as_quat()
            msgs.append(("/imu", "sensor_msgs/msg/Imu", stamp, _imu(stamp, q, "imu_link" if imu_link else "base_link")))
    if imu_link:
        tfs = [_tf(first - 3 * 10**9, "base_link", "mount", R_BASE_MOUNT), _tf(first - 3 * 10**9, "mount", "imu_link",
                                                                                R_MOUNT_IMU)]
        msgs.append(("/tf_static", "tf2_msgs/msg/TFMessage", first - 3 * 10**9, T["tf2_msgs/msg/TFMessage"](
            transforms=tfs)))
    fixes = [("/target/fix", "target.pos")] + [(f"/{c['id']}/fix", f"{c['id']}.pos") for c in toml["cameras"]]
    for topic, pos in fixes:
        e = read_pos(folder / "gnss" / pos).epochs
        for k, (stamp, c) in enumerate(zip(_utc_ns(e["time"].to_numpy()), _enu_cov(e))):
            msgs.append((topic, "sensor_msgs/msg/NavSatFix", stamp, fix_msg(
                TS2, stamp, e["lat_deg"][k], e["lon_deg"][k], e["h_m"][k], c, status=2 if e["Q"][k] == 1 else 0)))
    for row in acq.itertuples(index=False):
        s, t = _utc_ns(np.array([row.start, row.end], dtype="datetime64[ns]"))
        for c in toml["cameras"]:
            if getattr(row, c["id"]):
                img = cv2.imread(str(folder / getattr(row, c["id"])), cv2.IMREAD_UNCHANGED)
                msgs.append((f"/{c['id']}/image", "sensor_msgs/msg/Image", s + (t - s) // 2, _image(s + (t - s) // 2,
                                                                                                   img)))
    return msgs


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """A simulated session where each camera misses some windows: ir misses the near ones (simulated),
    pan is blanked in the first two (as if it had been switched off)."""
    out = tmp_path_factory.mktemp("real") / "session"
    simulate_session(out, preset="paper", seed=3, camera_ids=("pan", "ir"), grid=(3, 2), survey_s=60.0)
    acq = pd.read_csv(out / "acquisitions.csv", keep_default_na=False)
    acq.loc[:1, "pan"] = ""
    acq.to_csv(out / "acquisitions.csv", index=False)
    assert (acq["pan"] == "").sum() == 2 and 0 < (acq["ir"] == "").sum() < len(acq)
    return out


@pytest.fixture(scope="module")
def reference(folder):
    return solve_session(folder)


def _windows_csv(folder, path):
    acq = pd.read_csv(folder / "acquisitions.csv")
    utc = lambda col: np.datetime_as_string(gpst_to_utc(acq[col].to_numpy(dtype="datetime64[ns]")), unit="ms")
    pd.DataFrame({"id": acq["id"], "start": utc("start"), "end": utc("end")}).to_csv(path, index=False)
    return path


def _do_import(folder, bag, out, **kw):
    decl = tomllib.loads((folder / "session.toml").read_text())["ahrs"]["declination_deg"]
    cams = [(c, f"/{c}/fix", f"/{c}/image", str(folder / "intrinsics" / f"{c}.yaml")) for c in ("pan", "ir")]
    return import_rosbag(bag, out, imu_topic="/imu", target_fix_topic="/target/fix", cameras=cams,
                         declination_deg=decl, windows=_windows_csv(folder, out.parent / "w.csv"), **kw)


@pytest.fixture(scope="module")
def imported(folder, tmp_path_factory):
    """The base_link and the imu_link recordings, imported with the folder's own [errors] (--errors)."""
    out = {}
    for kind in ("base_link", "imu_link"):
        tmp = tmp_path_factory.mktemp(kind)
        bag = write_bag(tmp / "bag", recording(folder, imu_link=kind == "imu_link"), "sqlite3")
        summary = _do_import(folder, bag, tmp / "session", errors_file=folder / "session.toml")
        out[kind] = (tmp / "session", summary)
    return out


@pytest.mark.slow  # end to end: several solves (make test-fast deselects it)
def test_cameras_missing_windows_import_and_solve_like_the_folder(folder, reference, imported):
    out, summary = imported["base_link"]
    acq = pd.read_csv(folder / "acquisitions.csv", keep_default_na=False)
    got = pd.read_csv(out / "acquisitions.csv", keep_default_na=False)
    for cid in ("pan", "ir"):
        assert list(got[cid] == "") == list(acq[cid] == "")  # the same cells left empty
        n_missing = int((acq[cid] == "").sum())
        assert sum(f"--camera {cid}: no frame on '/{cid}/image' in {n_missing} of {len(acq)} windows" in w
                   for w in summary["warnings"]) == 1  # said once per camera
    assert [w["frames"]["pan"] is None for w in summary["windows"]] == list(acq["pan"] == "")
    solved = solve_session(out)
    for cid, cam in reference.cameras.items():
        np.testing.assert_allclose(solved.cameras[cid].ypr_deg, cam.ypr_deg, atol=0.005)
        assert solved.cameras[cid].n_used == cam.n_used
        # the same error sizes given (--errors): the same 1-sigma
        for k, s in cam.uncertainty.sigma_deg.items():
            assert solved.cameras[cid].uncertainty.sigma_deg[k] == pytest.approx(s, rel=0.02), (cid, k)


def test_imu_in_a_rotated_imu_link_with_tf_static_gives_the_base_link_angles(imported):
    (a, sa), (b, sb) = imported["base_link"], imported["imu_link"]
    ahrs_a, ahrs_b = pd.read_csv(a / "ahrs.csv"), pd.read_csv(b / "ahrs.csv")
    assert (ahrs_a["time"] == ahrs_b["time"]).all()
    for col in ("heading_deg", "pitch_deg", "roll_deg"):
        np.testing.assert_allclose(((ahrs_b[col] - ahrs_a[col] + 180) % 360) - 180, 0, atol=2e-6)
    ros_a = tomllib.loads((a / "session.toml").read_text())["ros"]
    ros_b = tomllib.loads((b / "session.toml").read_text())["ros"]
    assert ros_a["body_frame"] == ros_b["body_frame"] == "base_link"
    assert (ros_a["imu_frame"], ros_b["imu_frame"]) == ("base_link", "imu_link")
    assert ros_b["image_topics"] == {"pan": "/pan/image", "ir": "/ir/image"}
    assert "base_link -> mount -> imu_link" in sb["notes"][0] and "no transform needed" in sa["notes"][0]
    ra, rb = solve_session(a, uncertainty=False), solve_session(b, uncertainty=False)
    for cid in ra.cameras:
        np.testing.assert_allclose(rb.cameras[cid].ypr_deg, ra.cameras[cid].ypr_deg, atol=1e-4)


def test_errors_written_with_their_sources(folder, imported, tmp_path):
    errors = tomllib.loads((imported["base_link"][0] / "session.toml").read_text())["errors"]
    assert errors == tomllib.loads((folder / "session.toml").read_text())["errors"]
    bag = imported["base_link"][0].parent / "bag"  # refused before the bag is read
    with pytest.raises(InputError) as err:
        _do_import(folder, bag, tmp_path / "s", ahrs_bias_sigma_deg=[0.1, 11.0, 0.1])
    assert err.value.field == "--ahrs-bias-sigma-deg" and "outside [0, 10]" in str(err.value)
    bad = tmp_path / "e.toml"
    bad.write_text("[errors]\npixel_sigma_px = -1\n")
    with pytest.raises(InputError, match="errors.pixel_sigma_px: -1 is outside"):
        _do_import(folder, bag, tmp_path / "s", errors_file=bad)
    assert not (tmp_path / "s").exists()
