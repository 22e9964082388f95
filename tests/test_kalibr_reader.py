"""The Kalibr camchain read back through an emulation of Kalibr's own reader
(aslam_offline_calibration/kalibr/python/kalibr_common/ConfigReader.py: ``CameraChainParameters`` and
``CameraParameters``, every getter with the checks and types it applies, and ``AslamCamera.fromParameters``'
model dispatch), loaded with ``yaml.safe_load`` as Kalibr does. Also the ros-tf script run under bash with
a stand-in ``ros2`` for Humble (flags) and Foxy (positional form), and the session's ``[ros]`` table
making ``export`` default its parent frame and Kalibr's rostopic."""

import argparse
import os
import subprocess

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from boresight.formats.exports import export
from boresight.geometry.camera import Intrinsics

# ------------------------------------------------------------------ the emulation (Kalibr's checks, not ours)

class KalibrError(RuntimeError):
    pass


def _transformation(T):
    """sm.Transformation(np.array(T)): a 4x4 homogeneous transform with a rotation block."""
    T = np.array(T)
    if T.shape != (4, 4) or T.dtype.kind != "f" or not np.isfinite(T).all():
        raise KalibrError("not a 4x4 float matrix")
    R = T[:3, :3]
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0 or not np.allclose(T[3], [0, 0, 0, 1]):
        raise KalibrError("not a rigid transformation")
    return T


class CameraParameters:
    def __init__(self, data):
        self.data = data

    def getRosTopic(self):
        if not isinstance(self.data["rostopic"], str):
            raise KalibrError("rostopic has to be a string")
        return self.data["rostopic"]

    def getIntrinsics(self):
        model, intr = self.data["camera_model"], self.data["intrinsics"]
        n = {"pinhole": 4, "omni": 5, "eucm": 6, "ds": 6}.get(model)
        if n is None or len(intr) != n:
            raise KalibrError(f"invalid intrinsics for {model}")
        f, c = intr[n - 4:n - 2], intr[n - 2:n]
        if not all(isinstance(v, float) for v in (*f, *c)) or min(*f, *c) < 0:
            raise KalibrError("invalid focalLength / principalPoint (floats >= 0)")
        return model, intr

    def getDistortion(self):
        model, coeffs = self.data["distortion_model"], self.data["distortion_coeffs"]
        n = {"radtan": 4, "equidistant": 4, "fov": 1, "none": 0}.get(model)
        if n is None or len(coeffs) != n:
            raise KalibrError(f"distortion model {model!r} with {len(coeffs)} coefficients")
        return model, coeffs

    def getResolution(self):
        r = self.data["resolution"]
        if len(r) != 2 or not isinstance(r[0], int) or not isinstance(r[1], int):
            raise KalibrError("invalid resolution")
        return r


class CameraChainParameters:
    def __init__(self, path):
        with open(path) as f:
            self.data = yaml.safe_load(f)

    def numCameras(self):
        return len(self.data)

    def getCameraParameters(self, nr):
        if nr >= self.numCameras():
            raise KalibrError("out-of-range: camera index not in camera chain!")
        return CameraParameters(self.data[f"cam{nr}"])

    def getExtrinsicsLastCamToHere(self, nr):
        if nr == 0:
            raise KalibrError("can't get extrinsics for first camera in chain (cam0=base)")
        return _transformation(self.data[f"cam{nr}"]["T_cn_cnm1"])

    def getExtrinsicsImuToCam(self, nr):
        return _transformation(self.data[f"cam{nr}"]["T_cam_imu"])

    def getTimeshiftCamImu(self, nr):
        v = self.data[f"cam{nr}"]["timeshift_cam_imu"]
        if not isinstance(v, float):
            raise KalibrError("invalid timeshift cam-imu")
        return v

    def getCamOverlaps(self, nr):
        v = self.data[f"cam{nr}"]["cam_overlaps"]
        for cam_id in v:
            if cam_id >= self.numCameras():
                raise KalibrError(f"out-of-range: camera id of {cam_id}")
        return v


def aslam_camera(params):
    """AslamCamera.fromParameters: the model/distortion pairs Kalibr builds a geometry for."""
    model, intr = params.getIntrinsics()
    dist, coeffs = params.getDistortion()
    params.getResolution()
    ok = {"pinhole": ("radtan", "equidistant", "fov", "none"), "omni": ("radtan", "none"), "eucm": ("none",),
          "ds": ("none",)}
    if dist not in ok[model]:
        raise KalibrError(f"{model} camera model does not support distortion model {dist!r}")
    return model, dist


def read_chain(path):
    """Every getter on every camera, as kalibr_camera_validator / kalibr_calibrate_imu_camera / msf call them."""
    chain = CameraChainParameters(path)
    out = []
    for nr in range(chain.numCameras()):
        cam = chain.getCameraParameters(nr)
        out.append({"topic": cam.getRosTopic(), "geometry": aslam_camera(cam),
                    "T_cam_imu": chain.getExtrinsicsImuToCam(nr),
                    "T_cn_cnm1": chain.getExtrinsicsLastCamToHere(nr) if nr else None,
                    "timeshift": chain.getTimeshiftCamImu(nr), "overlaps": chain.getCamOverlaps(nr)})
    return out


# ------------------------------------------------------------------ a result with three cameras

def _result():
    """a and b saw acquisitions T02, T03 in common; c saw only T09 (no overlap); d has no points."""
    seen = {"a": ["T01", "T02", "T03"], "b": ["T02", "T03", "T04"], "c": ["T09"], "d": []}
    cams = []
    for k, (cid, acqs) in enumerate(seen.items()):
        M = Rotation.from_euler("ZYX", [10 * k, 2 - k, 0.5 * k], degrees=True).as_matrix().T
        pts = [{"acquisition": a, "used": True, "u_px": 100.0, "v_px": 80.0} for a in acqs]
        pts.append({"acquisition": "T05", "used": False, "u_px": None, "v_px": None})  # not seen
        cams.append({"id": cid, "M_cam_body": M.tolist(), "points": pts})
    return {"cameras": cams}


INTR = Intrinsics(640, 512, np.array([[800.0, 0, 320.5], [0, 801.0, 255.5], [0, 0, 1]]),
                  np.array([-0.1, 0.05, 1e-4, -2e-4, 0.0]))


def test_camchain_passes_the_kalibr_reader(tmp_path):
    ids = ("a", "b", "c", "d")
    (path,) = export(_result(), "kalibr", tmp_path, intrinsics={c: INTR for c in ids},
                     image_topics={"a": "/pod/a/image_raw", "b": "/b/image"})
    cams = read_chain(path)
    assert [c["topic"] for c in cams] == ["/pod/a/image_raw", "/b/image", "/c/image_raw", "/d/image_raw"]
    assert [c["overlaps"] for c in cams] == [[1], [0], [], []]
    assert all(c["timeshift"] == 0.0 and c["geometry"] == ("pinhole", "radtan") for c in cams)
    for n in range(1, 4):  # the baselines chain the IMU-to-camera transforms
        np.testing.assert_allclose(cams[n]["T_cn_cnm1"] @ cams[n - 1]["T_cam_imu"], cams[n]["T_cam_imu"], atol=1e-12)


@pytest.mark.parametrize("key, value, text", [
    ("resolution", [640.0, 512.0], "invalid resolution"),
    ("timeshift_cam_imu", 0, "invalid timeshift"),
    ("cam_overlaps", [4], "out-of-range"),
    ("intrinsics", [800, 801, 320, 255], "invalid focalLength"),
    ("rostopic", None, "rostopic has to be a string"),
])
def test_the_emulation_refuses_what_kalibr_refuses(tmp_path, key, value, text):
    (path,) = export(_result(), "kalibr", tmp_path, intrinsics={c: INTR for c in "abcd"})
    chain = yaml.safe_load(path.read_text())
    chain["cam1"][key] = value
    path.write_text(yaml.safe_dump(chain))
    with pytest.raises(KalibrError, match=text):
        read_chain(path)


def _run_script(sh, tmp_path, distro):
    """Run static_transforms.sh with a stand-in ros2 that records its arguments."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir(exist_ok=True)
    log = tmp_path / f"{distro}.log"
    (bin_dir / "ros2").write_text(f'#!/usr/bin/env bash\necho "$*" >> {log}\n')
    (bin_dir / "ros2").chmod(0o755)
    env = dict(os.environ, PATH=f"{bin_dir}:{os.environ['PATH']}", ROS_DISTRO=distro)
    subprocess.run(["bash", str(sh)], env=env, check=True, timeout=20)
    return sorted(log.read_text().splitlines())


def test_ros_tf_script_flags_from_humble_and_positional_before(tmp_path):
    y, sh = export(_result(), "ros-tf", tmp_path, parent="airframe")
    assert subprocess.run(["bash", "-n", str(sh)]).returncode == 0
    text = sh.read_text()
    assert "exist from ROS 2 Humble on" in text and "positional form" in text
    entries = {e["child"]: e for e in yaml.safe_load(y.read_text())}
    humble, foxy = _run_script(sh, tmp_path, "humble"), _run_script(sh, tmp_path, "foxy")
    assert len(humble) == len(foxy) == 4
    for h, f in zip(humble, foxy):
        h, f = h.split(), f.split()
        assert h[:3] == f[:3] == ["run", "tf2_ros", "static_transform_publisher"]
        flags = dict(zip(h[3::2], h[4::2]))
        e = entries[f[-1]]
        assert f[-2] == flags["--frame-id"] == "airframe" and flags["--child-frame-id"] == f[-1]
        want = [e["translation"][k] for k in "xyz"] + [e["rotation"][k] for k in "xyzw"]
        np.testing.assert_allclose([float(v) for v in f[3:10]], want, rtol=0, atol=0)  # x y z qx qy qz qw
        np.testing.assert_allclose([float(flags[f"--{k}"]) for k in ("x", "y", "z", "qx", "qy", "qz", "qw")], want)


def test_session_ros_table_sets_export_parent_and_rostopic(tmp_path, capsys):
    from boresight.cli import export as export_cli
    from boresight.simulate import simulate_session
    session = tmp_path / "session"
    simulate_session(session, preset="paper", seed=3, camera_ids=("ir",), grid=(3, 2))
    with open(session / "session.toml", "a") as f:
        f.write('\n[ros]\nbag = "flight.mcap"\nbody_frame = "airframe"\nimu_frame = "imu_link"\n'
                'imu_transform = "by hand"\n\n[ros.image_topics]\nir = "/pod/ir/image_raw"\n')
    parser = argparse.ArgumentParser()
    export_cli.add_parser(parser.add_subparsers(dest="command"))
    for fmt in ("kalibr", "ros-tf"):
        args = parser.parse_args(["export", str(session), "--format", fmt, "--out", str(tmp_path / fmt)])
        args.func(args)
    (cam,) = read_chain(tmp_path / "kalibr" / "camchain.yaml")
    assert cam["topic"] == "/pod/ir/image_raw" and cam["overlaps"] == []
    (entry,) = yaml.safe_load((tmp_path / "ros-tf" / "static_transforms.yaml").read_text())
    assert entry["parent"] == "airframe"
    args = parser.parse_args(["export", str(session), "--format", "ros-tf", "--out", str(tmp_path / "p"),
                              "--parent", "base_link"])
    args.func(args)
    assert yaml.safe_load((tmp_path / "p" / "static_transforms.yaml").read_text())[0]["parent"] == "base_link"
    # the loader checks the table like every other: an unknown key is refused with its line
    from boresight.errors import InputError
    from boresight.formats.session import load_session
    text = (session / "session.toml").read_text()
    (session / "session.toml").write_text(text.replace('imu_transform = "by hand"', 'imu_transform = "by hand"\n'
                                                                                    'frame = "x"'))
    with pytest.raises(InputError, match=r"ros\.frame: unknown key 'frame'"):
        load_session(session)
    (session / "session.toml").write_text(text.replace('ir = "/pod/ir/image_raw"', 'ir = 3'))
    with pytest.raises(InputError, match="ros.image_topics: must be a table of camera id"):
        load_session(session)
