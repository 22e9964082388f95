"""Exports read back with independent readers (yourdfpy / xml.etree, PyYAML, cv2.FileStorage): a vector or
point of the body frame mapped through each export lands where M_cam_body (built here with scipy) puts it."""

import argparse
import json
import shlex
import xml.etree.ElementTree as ET

import cv2
import numpy as np
import pytest
import yaml
import yourdfpy
from scipy.spatial.transform import Rotation

from boresight.errors import InputError
from boresight.formats.exports import ExportWarning, export
from boresight.geometry.camera import Intrinsics, cam_to_pixel

# hand-made conventions, written out here rather than imported
CV_FROM_CAM = np.array([[0, 1, 0], [0, 0, 1], [1, 0, 0]], float)  # cv x = cam y (right), y = cam z (down), z = cam x
FLU_FROM_FRD = np.diag([1.0, -1.0, -1.0])


def M_cam_body(yaw, pitch, roll):
    """Body vectors -> cam vectors for a camera turned from the body by yaw, pitch, roll (z, new y, new x)."""
    return Rotation.from_euler("ZYX", [yaw, pitch, roll], degrees=True).as_matrix().T


CAMS = {"pan": ((-3.94, 0.06, -1.06), (2.0, -0.15, -0.6)),
        "side": ((95.0, -30.0, 10.0), None)}  # a large rotation to catch axis mix-ups; position unknown
INTR = {"pan": Intrinsics(1280, 960, np.array([[1400.0, 0, 643.2], [0, 1395.0, 477.4], [0, 0, 1]]),
                          np.array([-0.32, 0.62, 2e-4, -1.5e-4, 0.0])),
        "side": Intrinsics(320, 240, np.array([[750.0, 0, 160.3], [0, 752.0, 118.9], [0, 0, 1]]),
                           np.array([-0.12, 0.10, 1e-4, 1e-4, 0.0]))}
COV = np.array([[4e-4, 1e-5, 0.0], [1e-5, 1e-4, -2e-5], [0.0, -2e-5, 9e-4]])


@pytest.fixture
def result():
    return {"schema": "boresight.result/1",
            "cameras": [{"id": cid, "M_cam_body": M_cam_body(*ypr).tolist(), "yaw_deg": ypr[0], "pitch_deg": ypr[1],
                         "roll_deg": ypr[2], "covariance_deg2": COV.tolist()} for cid, (ypr, _) in CAMS.items()]}


def _positions():
    return {cid: pos for cid, (_, pos) in CAMS.items() if pos is not None}


def _expected_cv(cid, p_body):
    """Where a body point lands in the camera's optical frame (relative to its projection centre)."""
    ypr, pos = CAMS[cid]
    c = np.zeros(3) if pos is None else np.asarray(pos)
    return (CV_FROM_CAM @ M_cam_body(*ypr) @ (np.asarray(p_body) - c).T).T


def _points_for(cid):
    """Points in front of the camera: 5 m along its optical axis, spread across the field."""
    ypr, pos = CAMS[cid]
    c = np.zeros(3) if pos is None else np.asarray(pos)
    R_body_cam = M_cam_body(*ypr).T
    offsets = np.array([[5.0, 0.0, 0.0], [5.0, 0.4, -0.2], [4.0, -0.3, 0.25], [6.0, 0.2, 0.3]])  # cam frame
    return c + offsets @ R_body_cam.T


def test_urdf_round_trip(result, tmp_path):
    (path,) = export(result, "urdf", tmp_path, positions=_positions())
    assert path.name == "boresight.urdf"
    root = ET.parse(path).getroot()
    assert root.tag == "robot"
    assert {link.get("name") for link in root.iter("link")} == {"base_link", "pan_optical", "side_optical"}
    assert "side: projection centre not known" in path.read_text()
    robot = yourdfpy.URDF.load(str(path), load_meshes=False, build_collision_scene_graph=False)
    for cid in CAMS:
        joint = robot.joint_map[f"base_link_to_{cid}_optical"]
        assert joint.type == "fixed" and joint.parent == "base_link" and joint.child == f"{cid}_optical"
        T = joint.origin  # p_parent = T @ p_child, parsed from xyz/rpy by yourdfpy
        np.testing.assert_allclose(robot.get_transform(f"{cid}_optical", "base_link"), T, atol=1e-12)
        pts = _points_for(cid)
        p_flu = pts @ FLU_FROM_FRD.T
        p_child = (np.linalg.inv(T) @ np.column_stack([p_flu, np.ones(len(pts))]).T).T[:, :3]
        np.testing.assert_allclose(p_child, _expected_cv(cid, pts), atol=1e-9)
    # rpy about fixed axes, by hand for one joint: R = Rz(y) Ry(p) Rx(r)
    r, p, y = (float(v) for v in root.find("joint/origin").get("rpy").split())
    Rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
    Ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
    Rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
    np.testing.assert_allclose(Rz @ Ry @ Rx, robot.joint_map["base_link_to_pan_optical"].origin[:3, :3], atol=1e-12)
    # pan's optical axis (child z) in FLU: yawed 3.94 deg to the left (+y) and pitched 0.06 deg up (+z)
    yaw, pitch = np.radians(-3.94), np.radians(0.06)
    np.testing.assert_allclose((Rz @ Ry @ Rx)[:, 2], [np.cos(yaw) * np.cos(pitch), -np.sin(yaw) * np.cos(pitch),
                                                     np.sin(pitch)], atol=1e-12)


def test_ros_tf_yaml_and_script(result, tmp_path):
    ypath, shpath = export(result, "ros-tf", tmp_path, parent="airframe", positions=_positions())
    entries = yaml.safe_load(ypath.read_text())
    lines = [ln.strip() for ln in shpath.read_text().splitlines()
             if ln.strip().startswith("ros2 run") and "--frame-id" in ln]  # the Humble-on form
    assert len(entries) == len(lines) == 2
    for e, line in zip(entries, lines):
        cid = e["child"].removesuffix("_optical")
        assert e["parent"] == "airframe" and set(e) == {"parent", "child", "translation", "rotation"}
        R = Rotation.from_quat([e["rotation"][k] for k in "xyzw"]).as_matrix()  # child -> parent
        t = np.array([e["translation"][k] for k in "xyz"])
        pts = _points_for(cid)
        p_child = (pts @ FLU_FROM_FRD.T - t) @ R  # R.T @ (p - t)
        np.testing.assert_allclose(p_child, _expected_cv(cid, pts), atol=1e-9)
        args = shlex.split(line.rstrip(" &"))
        assert args[:4] == ["ros2", "run", "tf2_ros", "static_transform_publisher"]
        flags = dict(zip(args[4::2], args[5::2]))
        assert flags["--frame-id"] == "airframe" and flags["--child-frame-id"] == e["child"]
        np.testing.assert_allclose([float(flags[f"--{k}"]) for k in ("x", "y", "z")], t, rtol=0, atol=1e-15)
        np.testing.assert_allclose([float(flags[f"--q{k}"]) for k in "xyzw"], [e["rotation"][k] for k in "xyzw"])
    pan = next(e for e in entries if e["child"] == "pan_optical")
    np.testing.assert_allclose([pan["translation"][k] for k in "xyz"], [2.0, 0.15, 0.6])  # FRD -> FLU


def test_kalibr_camchain(result, tmp_path):
    (path,) = export(result, "kalibr", tmp_path, intrinsics=INTR, positions=_positions())
    chain = yaml.safe_load(path.read_text())
    assert list(chain) == ["cam0", "cam1"]  # Kalibr counts cameras by the top-level keys
    for n, cid in enumerate(CAMS):
        cam = chain[f"cam{n}"]
        assert cam["camera_id"] == cid and cam["rostopic"] == f"/{cid}/image_raw"
        assert cam["camera_model"] == "pinhole" and cam["distortion_model"] == "radtan"
        assert all(isinstance(v, float) for v in cam["intrinsics"]) and cam["resolution"] == [INTR[cid].width,
                                                                                            INTR[cid].height]
        fu, fv, pu, pv = cam["intrinsics"]
        T = np.array(cam["T_cam_imu"])
        pts = _points_for(cid)
        p_cam = (T @ np.column_stack([pts, np.ones(len(pts))]).T).T[:, :3]  # imu (body) points -> camera
        np.testing.assert_allclose(p_cam, _expected_cv(cid, pts), atol=1e-9)
        K = np.array([[fu, 0, pu], [0, fv, pv], [0, 0, 1]])
        uv, _ = cv2.projectPoints(p_cam.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), K,
                                  np.array(cam["distortion_coeffs"]))
        ypr, pos = CAMS[cid]
        c = np.zeros(3) if pos is None else np.asarray(pos)
        np.testing.assert_allclose(uv.reshape(-1, 2), cam_to_pixel((pts - c) @ M_cam_body(*ypr).T, INTR[cid]),
                                   atol=1e-6)
        np.testing.assert_allclose(cam["T_cam_imu_covariance_deg2"], COV)
    T0, T1 = np.array(chain["cam0"]["T_cam_imu"]), np.array(chain["cam1"]["T_cam_imu"])
    np.testing.assert_allclose(np.array(chain["cam1"]["T_cn_cnm1"]) @ T0, T1, atol=1e-12)
    assert "T_cn_cnm1" not in chain["cam0"]


def test_opencv_extrinsics_project_body_points(result, tmp_path):
    paths = export(result, "opencv", tmp_path, intrinsics=INTR, positions=_positions())
    assert [p.name for p in paths] == ["pan.yaml", "side.yaml"]
    for p in paths:
        cid = p.stem
        fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_READ)
        R, rvec, tvec = (fs.getNode(k).mat() for k in ("R_cv_body", "rvec", "tvec"))
        K, dist, cov = (fs.getNode(k).mat() for k in ("camera_matrix", "distortion_coefficients",
                                                      "covariance_ypr_deg2"))
        assert fs.getNode("camera_id").string() == cid and int(fs.getNode("image_width").real()) == INTR[cid].width
        fs.release()
        ypr, pos = CAMS[cid]
        np.testing.assert_allclose(R, CV_FROM_CAM @ M_cam_body(*ypr), atol=1e-12)
        np.testing.assert_allclose(cv2.Rodrigues(rvec)[0], R, atol=1e-12)
        np.testing.assert_allclose(cov, COV)
        pts = _points_for(cid)
        uv, _ = cv2.projectPoints(pts.reshape(-1, 1, 3), rvec, tvec, K, dist)
        c = np.zeros(3) if pos is None else np.asarray(pos)
        np.testing.assert_allclose(uv.reshape(-1, 2), cam_to_pixel((pts - c) @ M_cam_body(*ypr).T, INTR[cid]),
                                   atol=1e-6)
        if pos is None:
            np.testing.assert_array_equal(tvec.ravel(), 0)


def test_intrinsics_from_the_result_entries_and_their_absence(result, tmp_path):
    with pytest.raises(InputError, match="camera pan: the result has no intrinsics, which kalibr needs"):
        export(result, "kalibr", tmp_path)
    for e in result["cameras"]:  # the result.json fields that the pipeline is gaining
        i = INTR[e["id"]]
        e["intrinsics"] = {"image_width": i.width, "image_height": i.height, "camera_matrix": i.K.tolist(),
                           "distortion_coefficients": i.dist.tolist()}
        e["position_body_m"] = None if CAMS[e["id"]][1] is None else list(CAMS[e["id"]][1])
    a = export(result, "opencv", tmp_path / "a")
    b = export(result, "opencv", tmp_path / "b", intrinsics=INTR, positions=_positions())
    assert [p.read_text() for p in a] == [p.read_text() for p in b]


@pytest.mark.parametrize("change, fmt, match", [
    (lambda r: r["cameras"][0].update(M_cam_body=(2 * np.eye(3)).tolist()), "urdf", "not a rotation"),
    (lambda r: r["cameras"][0].update(M_cam_body=[[1, 0], [0, 1]]), "urdf", "finite 3x3"),
    (lambda r: r.pop("cameras"), "urdf", "no 'cameras' list"),
    (lambda r: None, "gltf", "not one of urdf, ros-tf, kalibr, opencv"),
])
def test_bad_inputs(result, tmp_path, change, fmt, match):
    change(result)
    with pytest.raises(InputError, match=match):
        export(result, fmt, tmp_path)


def test_kalibr_warns_about_k3(result, tmp_path):
    intr = dict(INTR, pan=Intrinsics(1280, 960, INTR["pan"].K, np.array([-0.3, 0.6, 0, 0, 0.05])))
    with pytest.warns(ExportWarning, match="k3 = 0.05 dropped"):
        export(result, "kalibr", tmp_path, intrinsics=intr)


def test_cli_exports_a_result_file_and_a_session_folder(result, tmp_path, capsys):
    from boresight.simulate import simulate_session
    parser = argparse.ArgumentParser()
    from boresight.cli import export as export_cli
    export_cli.add_parser(parser.add_subparsers(dest="command"))
    (tmp_path / "result.json").write_text(json.dumps(result))
    args = parser.parse_args(["export", str(tmp_path / "result.json"), "--format", "urdf", "--out",
                              str(tmp_path / "u"), "--parent", "base_link"])
    args.func(args)
    assert f"wrote {tmp_path / 'u' / 'boresight.urdf'}" in capsys.readouterr().out
    session = tmp_path / "session"
    simulate_session(session, preset="paper", seed=3, camera_ids=("ir",), grid=(3, 2))
    args = parser.parse_args(["export", str(session), "--format", "kalibr", "--out", str(tmp_path / "k")])
    args.func(args)
    printed = capsys.readouterr().out
    assert "warning" not in printed and f"wrote {tmp_path / 'k' / 'camchain.yaml'}" in printed
    chain = yaml.safe_load((tmp_path / "k" / "camchain.yaml").read_text())
    truth = json.loads((session / "truth.json").read_text())["cameras"]["ir"]
    R = np.array(chain["cam0"]["T_cam_imu"])[:3, :3]
    # the solved mounting is within 0.5 deg of the simulation's truth
    angle = np.degrees(Rotation.from_matrix(R.T @ CV_FROM_CAM @ np.array(truth["M_cam_body"])).magnitude())
    assert angle < 0.5
    assert np.all(np.diag(chain["cam0"]["T_cam_imu_covariance_deg2"]) > 0)
    K = truth["intrinsics"]["K"]
    assert chain["cam0"]["intrinsics"] == pytest.approx([K[0][0], K[1][1], K[0][2], K[1][2]])


# ---- the fields, files and refusals one at a time (mutation testing, docs/testing.md)

def test_cam_overlaps_are_the_cameras_that_saw_a_common_acquisition():
    from boresight.formats.exports import cam_overlaps

    def pts(*seen):
        return [{"acquisition": a, "u_px": u} for a, u in seen]
    result = {"cameras": [{"id": "a", "points": pts((1, 10.0), (2, 20.0), (3, None))},   # 3: not seen
                          {"id": "b", "points": pts((3, 1.0), (4, 2.0), (None, 3.0)) + ["junk"]},
                          {"id": "c", "points": pts((2, 5.0), (4, 6.0))}, {"id": "d"}]}
    # seen: a {1, 2}, b {3, 4}, c {2, 4}, d {}: a and c share 2, b and c share 4
    assert cam_overlaps(result, ["a", "b", "c", "d"]) == {"a": [2], "b": [2], "c": [0, 1], "d": []}


def test_kalibr_overlaps_topics_and_fixed_fields(result, tmp_path):
    for e, seen in zip(result["cameras"], ((1, 2), (2, 3))):
        e["points"] = [{"acquisition": a, "u_px": 1.0} for a in seen]
    (path,) = export(result, "kalibr", tmp_path, intrinsics=INTR, image_topics={"pan": "/cam/pan/image"})
    chain = yaml.safe_load(path.read_text())
    assert [chain[k]["cam_overlaps"] for k in ("cam0", "cam1")] == [[1], [0]]
    assert [chain[k]["rostopic"] for k in ("cam0", "cam1")] == ["/cam/pan/image", "/side/image_raw"]
    for n, cid in enumerate(CAMS):
        assert chain[f"cam{n}"]["timeshift_cam_imu"] == 0.0
        assert chain[f"cam{n}"]["distortion_coeffs"] == INTR[cid].dist[:4].tolist()   # radtan: k1 k2 p1 p2


def test_kalibr_warns_about_skew_and_k3_at_the_caller(result, tmp_path):
    K = INTR["pan"].K.copy()
    K[0, 1] = 2.5
    intr = dict(INTR, pan=Intrinsics(1280, 960, K, np.array([-0.3, 0.6, 0, 0, 0.05])))
    with pytest.warns(ExportWarning) as caught:
        export(result, "kalibr", tmp_path, intrinsics=intr)
    assert [str(w.message) for w in caught] == [
        "camera pan: k3 = 0.05 dropped: Kalibr's radtan model has k1 k2 p1 p2 only",
        "camera pan: camera matrix skew 2.5 dropped: Kalibr's pinhole has none"]
    assert {w.filename for w in caught} == {__file__}


def test_ros_tf_script_runs_in_both_forms(result, tmp_path):
    import os
    import subprocess
    paths = export(result, "ros-tf", tmp_path / "tf", parent="airframe", positions=_positions())
    assert [p.name for p in paths] == ["static_transforms.yaml", "static_transforms.sh"]
    entries = {e["child"]: e for e in yaml.safe_load(paths[0].read_text())}
    assert all(e["rotation"]["w"] >= 0 for e in entries.values())   # of q and -q, the one with w >= 0
    assert paths[1].stat().st_mode & 0o111 == 0o111
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    (bin_dir / "ros2").write_text('#!/bin/sh\necho "$@" >> "$ROS2_LOG"\n')   # a stand-in that logs its arguments
    (bin_dir / "ros2").chmod(0o755)
    for distro, positional in (("foxy", True), ("humble", False), ("", False)):
        log = tmp_path / f"ros2-{distro}.log"
        env = dict(os.environ, PATH=f"{bin_dir}{os.pathsep}{os.environ['PATH']}", ROS_DISTRO=distro, ROS2_LOG=str(log))
        run = subprocess.run([str(paths[1])], env=env, capture_output=True, text=True, timeout=30)
        assert (run.returncode, run.stdout, run.stderr) == (0, "", "")
        calls = sorted(shlex.split(line) for line in log.read_text().splitlines())
        assert len(calls) == 2
        for args in calls:
            assert args[:3] == ["run", "tf2_ros", "static_transform_publisher"]
            if positional:   # x y z qx qy qz qw frame_id child_frame_id
                assert len(args) == 12 and args[10] == "airframe"
                child, values = args[11], [float(v) for v in args[3:10]]
            else:
                flags = dict(zip(args[3::2], args[4::2]))
                assert len(args) == 21 and flags["--frame-id"] == "airframe"
                child = flags["--child-frame-id"]
                values = [float(flags[f"--{k}"]) for k in ("x", "y", "z", "qx", "qy", "qz", "qw")]
            e = entries[child]
            assert values == [e["translation"][k] for k in "xyz"] + [e["rotation"][k] for k in "xyzw"]


def test_opencv_file_says_whether_the_position_is_known(result, tmp_path):
    for p in export(result, "opencv", tmp_path, intrinsics=INTR, positions=_positions()):
        fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_READ)
        known, height = int(fs.getNode("position_known").real()), int(fs.getNode("image_height").real())
        fs.release()
        assert (known, height) == (int(CAMS[p.stem][1] is not None), INTR[p.stem].height)


def test_urdf_has_no_stray_text_and_its_folder_is_made(result, tmp_path):
    (path,) = export(result, "urdf", tmp_path / "a" / "b", positions=_positions())
    root = ET.parse(path).getroot()
    assert [(el.tag, (el.text or "").strip(), (el.tail or "").strip()) for el in root.iter()] == \
        [(el.tag, "", "") for el in root.iter()]
    assert [el.tag for el in root] == ["link"] + ["link", "joint"] * 2


def test_session_ros_reads_the_ros_table(tmp_path):
    from boresight.formats.exports import session_ros
    folder = tmp_path / "session"
    folder.mkdir()
    assert session_ros(folder) == {}                                            # no session.toml
    (folder / "session.toml").write_text('[ros]\nbody_frame = "base_link"\nimage_topics = { pan = "/pan/image" }\n')
    assert session_ros(folder) == {"body_frame": "base_link", "image_topics": {"pan": "/pan/image"}}
    assert session_ros(folder / "session.toml") == {}                           # a result file, not a folder
    (folder / "session.toml").write_text("ros = 3\n")
    assert session_ros(folder) == {}
    (folder / "session.toml").write_text("[ros\n")
    assert session_ros(folder) == {}


@pytest.mark.parametrize("change, fmt, kw, field, message", [
    (lambda r: r["cameras"][0].update(M_cam_body="abc"), "urdf", {}, "cameras[0].M_cam_body",
     "must be a finite 3x3 array"),
    (lambda r: r.update(cameras=[]), "urdf", {}, "cameras", "not a result: no 'cameras' list"),
    (lambda r: r["cameras"][0].update(id="a b"), "urdf", {}, "cameras[0].id",
     "camera id 'a b' is not letters, digits, '_', '.', '-'"),
    (lambda r: r["cameras"][0].update(M_cam_body=(2 * np.eye(3)).tolist()), "urdf", {}, "cameras[0].M_cam_body",
     "is not a rotation matrix"),
    (lambda r: r["cameras"][0].update(position_body_m=[1.0, 2.0]), "urdf", {}, "cameras[0].position_body_m",
     "must be a finite 3 array"),
    (lambda r: r["cameras"][1].update(covariance_deg2=[[1.0]]), "urdf", {}, "cameras[1].covariance_deg2",
     "must be a finite 3x3 array"),
    (lambda r: r["cameras"][0].update(intrinsics={"image_width": 10}), "urdf", {}, "cameras[0].intrinsics",
     "needs image_width, image_height, camera_matrix, distortion_coefficients ('image_height')"),
    (lambda r: r["cameras"][0].update(intrinsics={"image_width": 10, "image_height": 8, "camera_matrix": [[1.0]],
                                                  "distortion_coefficients": []}), "urdf", {},
     "cameras[0].intrinsics.camera_matrix", "must be a finite 3x3 array"),
    (lambda r: None, "opencv", {}, "cameras.pan.intrinsics",
     "camera pan: the result has no intrinsics, which opencv needs (export from the session folder, or pass "
     "intrinsics=)"),
    (lambda r: None, "gltf", {}, "--format", "'gltf' is not one of urdf, ros-tf, kalibr, opencv"),
    (lambda r: None, "urdf", {"parent": ""}, "--parent", "'' is not a ROS frame name"),
])
def test_each_refusal_names_its_field(result, tmp_path, change, fmt, kw, field, message):
    change(result)
    with pytest.raises(InputError) as err:
        export(result, fmt, tmp_path, **kw)
    assert (err.value.field, err.value.message) == (field, message)
