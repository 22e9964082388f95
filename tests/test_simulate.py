"""Simulated sessions: format, truth geometry (checked by an independent projection), noise as declared."""

import json
from pathlib import Path

import cv2
import numpy as np
import pymap3d
import pytest
from scipy.spatial.transform import Rotation

from boresight.errors import InputError
from boresight.formats.rtklib import read_pos
from boresight.geometry.attitude import circular_mean, euler321_from_matrix
from boresight.simulate import make_config, simulate_session

TABLE3 = {"pan": (-3.94, 0.06, -1.06), "colour": (3.89, -1.48, -1.48), "ir": (0.85, 0.29, -1.27)}
SMALL = dict(grid=(2, 1), survey_s=20.0)  # 6 acquisitions: fast


@pytest.fixture(scope="module")
def paper(tmp_path_factory):
    out = tmp_path_factory.mktemp("sim") / "paper"
    truth = simulate_session(out, preset="paper", seed=3)
    return out, truth


def _images(truth):
    for a in truth["acquisitions"]:
        for cam, im in a["images"].items():
            yield a, cam, im


@pytest.mark.slow
def test_paper_session_loads_and_matches_truth(paper):
    from boresight.formats.session import load_session
    out, truth = paper
    s = load_session(out)
    assert [c.id for c in s.cameras] == ["pan", "colour", "ir"]
    assert s.heading_reference == "magnetic" and s.declination_setting == truth["declination_stated_deg"]
    assert s.declination.deg == truth["declination_stated_deg"]
    assert len(s.acquisitions) == 15 + 15 + 8
    for cam in TABLE3:
        listed = s.acquisitions[cam].astype(bool).sum()
        assert listed == truth["cameras"][cam]["n_images"] == sum(1 for _, c, _ in _images(truth) if c == cam)
    assert truth["cameras"]["pan"]["n_images"] >= 15 and truth["cameras"]["ir"]["n_images"] >= 8
    assert tuple(s.errors.ahrs_bias_sigma_deg) == (0.1, 0.05, 0.05)
    assert s.errors.declination_sigma_deg == 0.05 and s.errors.pixel_sigma_px == 0.1
    assert json.loads((out / "truth.json").read_text()) == truth


@pytest.mark.slow
def test_truth_angles_are_table3_and_nominal_is_rounded(paper):
    _, truth = paper
    for cam, ypr in TABLE3.items():
        t = truth["cameras"][cam]
        assert (t["yaw_deg"], t["pitch_deg"], t["roll_deg"]) == ypr
        M = np.array(t["M_cam_body"])
        np.testing.assert_allclose(np.degrees(euler321_from_matrix(M)), ypr, atol=1e-12)
        # independent: the paper's 3-2-1 passive DCM is the transpose of scipy's intrinsic ZYX rotation
        np.testing.assert_allclose(Rotation.from_euler("ZYX", ypr, degrees=True).as_matrix().T, M, atol=1e-15)
        np.testing.assert_allclose(Rotation.from_quat(t["quaternion_wxyz"], scalar_first=True).as_matrix(), M,
                                   atol=1e-12)
        assert t["nominal_ypr_deg"] == [float(round(a)) for a in ypr]


@pytest.mark.slow
def test_true_pixels_inside_and_covering_the_fov(paper):
    _, truth = paper
    for cam, t in truth["cameras"].items():
        w, h = t["intrinsics"]["width"], t["intrinsics"]["height"]
        uv = np.array([[im["u_px"], im["v_px"]] for _, c, im in _images(truth) if c == cam])
        r = np.array([im["radius_px"] for _, c, im in _images(truth) if c == cam])
        assert np.all(uv - r[:, None] > 0) and np.all(uv[:, 0] + r < w - 1) and np.all(uv[:, 1] + r < h - 1)
        span = np.ptp(uv, axis=0) / [w, h]
        assert np.all(span > 0.7), (cam, span)
        # antenna 0.15 m at ~4-5 m
        fx = t["intrinsics"]["K"][0][0]
        assert np.all((r > fx * 0.075 / 5.5) & (r < fx * 0.075 / 3.9))


@pytest.mark.slow
def test_true_pixel_equals_an_independent_projection(paper):
    """pymap3d (ECEF -> NED at the camera) + scipy rotations + cv2.projectPoints on the written YAML."""
    out, truth = paper
    att = truth["attitude_true_deg"]
    R_body_ned = Rotation.from_euler("ZYX", [att["heading"], att["pitch"], att["roll"]], degrees=True).as_matrix().T
    n = 0
    for cam, t in truth["cameras"].items():
        fs = cv2.FileStorage(str(out / "intrinsics" / f"{cam}.yaml"), cv2.FILE_STORAGE_READ)
        K, dist = fs.getNode("camera_matrix").mat(), fs.getNode("distortion_coefficients").mat()
        fs.release()
        np.testing.assert_allclose(K, t["intrinsics"]["K"], rtol=1e-15)
        R_cam_body = Rotation.from_euler("ZYX", [t["yaw_deg"], t["pitch_deg"], t["roll_deg"]],
                                         degrees=True).as_matrix().T
        lat, lon, h = pymap3d.ecef2geodetic(*t["position_ecef_m"])
        for a, c, im in _images(truth):
            if c != cam:
                continue
            ned = np.array(pymap3d.ecef2ned(*a["target_ecef_m"], lat, lon, h))
            x, y, z = R_cam_body @ R_body_ned @ ned          # paper cam frame: x optical axis, y right, z down
            uv, _ = cv2.projectPoints(np.array([[y, z, x]]), np.zeros(3), np.zeros(3), K, dist)
            np.testing.assert_allclose(uv.ravel(), [im["u_px"], im["v_px"]], atol=1e-6)
            n += 1
    assert n == sum(1 for _ in _images(truth))


def test_visible_distortion_like_paper_figure4():
    """Mostly radial, 25-30 px at the limits of the FOV (left/right edges ~25, corners ~30)."""
    for cam in make_config().cameras[:2]:
        intr = cam.intrinsics()
        K, d = intr.K, intr.dist
        corners = np.array([[-0.5, K[1, 2]], [intr.width - 0.5, K[1, 2]], [-0.5, -0.5],
                            [intr.width - 0.5, intr.height - 0.5]])
        xy = (corners - K[:2, 2]) / np.diag(K)[:2]
        uv, _ = cv2.projectPoints(np.column_stack([xy, np.ones(len(xy))]), np.zeros(3), np.zeros(3), K, d)
        shift = np.hypot(*(uv.reshape(-1, 2) - corners).T)
        assert np.all((shift > 22) & (shift < 35)), shift
        assert max(abs(d[2]), abs(d[3])) < 1e-3


@pytest.mark.slow
def test_rendered_target_is_at_the_true_pixel(paper):
    out, truth = paper
    for a, cam, im in list(_images(truth))[:: 11]:
        img = cv2.imread(str(out / im["image"]), cv2.IMREAD_UNCHANGED).astype(float)
        img = img.mean(axis=2) if img.ndim == 3 else img
        u0, v0, r = im["u_px"], im["v_px"], im["radius_px"]
        vv, uu = np.mgrid[0:img.shape[0], 0:img.shape[1]]
        d = np.hypot(uu - u0, vv - v0)
        bg = np.median(img[(d > 1.5 * r) & (d < 2.5 * r)])
        wgt = np.where(d < 1.3 * r, np.clip(img - bg, 0, None), 0)
        centroid = np.array([(wgt * uu).sum(), (wgt * vv).sum()]) / wgt.sum()
        assert np.hypot(*(centroid - [u0, v0])) < 0.1, (a["id"], cam)


@pytest.mark.slow
def test_target_rtk_window_means_match_truth_within_declared_sd(paper):
    out, truth = paper
    pos = read_pos(out / "gnss" / "target.pos")
    t, Q = pos.epochs["time"].to_numpy(), pos.epochs["Q"].to_numpy()
    xyz = pos.epochs[["x_m", "y_m", "z_m"]].to_numpy()
    d2 = []
    starts = np.array([a["start"] for a in truth["acquisitions"]], "datetime64[ns]")
    assert np.all(Q[t < starts[0]][:10] == 2) and np.all(Q[t >= starts[0]] == 1)
    for a in truth["acquisitions"]:
        w = (t >= np.datetime64(a["start"])) & (t <= np.datetime64(a["end"])) & (Q == 1)
        assert w.sum() == 101  # 20 s at 5 Hz
        cov = pos.cov_ecef_m2[w][0]
        lat, lon, _ = pymap3d.ecef2geodetic(*a["target_ecef_m"])
        M_enu = np.array(pymap3d.ecef2enuv(*np.eye(3), lat, lon))  # rows E, N, U in ECEF axes
        np.testing.assert_allclose(np.sqrt(np.diag(M_enu @ cov @ M_enu.T)), [0.01, 0.01, 0.02], atol=1e-4)
        err = xyz[w].mean(axis=0) - a["target_ecef_m"]
        np.testing.assert_allclose(err, a["target_window_error_ecef_m"], atol=1e-3)  # white noise averages out
        d2.append(err @ np.linalg.solve(cov, err))
    d2 = np.array(d2)
    assert np.all(d2 < 25) and 1.0 < d2.mean() < 6.0  # chi-square(3): mean 3


@pytest.mark.slow
def test_camera_surveys_match_truth_within_declared_sd(paper):
    out, truth = paper
    for cam, t in truth["cameras"].items():
        pos = read_pos(out / "gnss" / f"{cam}.pos")
        assert np.all(pos.epochs["Q"] == 1) and len(pos.epochs) == 180
        np.testing.assert_allclose(pos.epochs[["sdn_m", "sde_m", "sdu_m"]].to_numpy(), 0.004, atol=1e-9)
        err = pos.epochs[["x_m", "y_m", "z_m"]].to_numpy().mean(axis=0) - t["position_ecef_m"]
        np.testing.assert_allclose(err, t["survey_error_ecef_m"], atol=5e-4)
        assert np.all(np.abs(err) < 4 * 0.004)


@pytest.mark.slow
def test_ahrs_log_is_magnetic_with_the_declared_bias_and_noise(paper):
    out, truth = paper
    import pandas as pd
    ahrs = pd.read_csv(out / "ahrs.csv", parse_dates=["time"])
    assert ahrs["time"].diff().dropna().dt.total_seconds().round(6).eq(0.05).all()
    assert ahrs["heading_deg"].between(0, 360, inclusive="left").all()
    att, b = truth["attitude_true_deg"], truth["ahrs_bias_deg"]
    expected = [att["heading"] - truth["declination_true_deg"] + b["heading"], att["pitch"] + b["pitch"],
                att["roll"] + b["roll"]]
    np.testing.assert_allclose(ahrs[["heading_deg", "pitch_deg", "roll_deg"]].mean(), expected, atol=2e-3)
    np.testing.assert_allclose(ahrs[["heading_deg", "pitch_deg", "roll_deg"]].std(), [0.05, 0.01, 0.01], rtol=0.05)
    assert abs(truth["declination_true_deg"] - 4.2) < 0.5   # WMM2025 at Capua, mid 2026
    assert abs(truth["declination_stated_deg"] - truth["declination_true_deg"]) < 4 * 0.05


def test_parked_heading_that_wraps(tmp_path):
    truth = simulate_session(tmp_path / "s", seed=1, camera_ids=("ir",), declination_deg=4.0, heading_deg=3.95,
                             ahrs_bias_sigma_deg=(0.0, 0.0, 0.0), **SMALL)
    import pandas as pd
    h = pd.read_csv(tmp_path / "s" / "ahrs.csv")["heading_deg"].to_numpy()
    assert np.all((h >= 0) & (h < 360))
    assert (h > 359.8).mean() > 0.3 and (h < 0.2).mean() > 0.1   # both sides of north
    assert np.degrees(circular_mean(np.radians(h))) == pytest.approx(-0.05, abs=2e-3)
    assert truth["declination_true_deg"] == 4.0


def test_utc_time_scale(tmp_path):
    from boresight.formats.session import load_session
    simulate_session(tmp_path / "g", seed=2, camera_ids=("ir",), **SMALL)
    simulate_session(tmp_path / "u", seed=2, camera_ids=("ir",), time_scale="UTC", **SMALL)
    g, u = load_session(tmp_path / "g"), load_session(tmp_path / "u")
    assert u.time_scale == "UTC"
    assert (u.acquisitions["start"] == g.acquisitions["start"]).all()  # both GPST after loading
    first = {k: np.datetime64((tmp_path / k / "acquisitions.csv").read_text().splitlines()[1].split(",")[1])
             for k in "gu"}
    assert first["g"] - first["u"] == np.timedelta64(18, "s")  # GPS - UTC since 2017
    np.testing.assert_array_equal(u.target.epochs["time"], g.target.epochs["time"])
    assert "UTC" in (tmp_path / "u" / "gnss" / "target.pos").read_text().splitlines()[7]


def _files(root: Path):
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.mark.slow
def test_same_seed_is_byte_identical_and_different_seeds_differ(tmp_path):
    for name, seed in (("a", 5), ("b", 5), ("c", 6)):
        simulate_session(tmp_path / name, seed=seed, **SMALL)
    a, b, c = (_files(tmp_path / name) for name in "abc")
    assert a == b
    assert sorted(a) == sorted(c)
    for name in a:  # everything random differs; intrinsics and the time line are fixed
        if not name.startswith("intrinsics/") and name not in ("acquisitions.csv", ".boresight-output"):
            assert a[name] != c[name], name


def test_refuses_a_non_empty_folder_and_bad_parameters(tmp_path):
    (tmp_path / "x").mkdir()
    (tmp_path / "x" / "keep.txt").write_text("mine")
    with pytest.raises(InputError, match="not empty"):
        simulate_session(tmp_path / "x")
    simulate_session(tmp_path / "x", overwrite=True, camera_ids=("ir",), **SMALL)
    assert (tmp_path / "x" / "keep.txt").read_text() == "mine" and (tmp_path / "x" / "session.toml").is_file()
    with pytest.raises(InputError, match="distance_mm"):
        make_config(distance_mm=4.0)
    with pytest.raises(InputError, match="camera_ids"):
        make_config(camera_ids=("tv",))
    with pytest.raises(InputError, match="preset"):
        make_config("nope")


@pytest.mark.slow
def test_hard_preset_images(tmp_path):
    truth = simulate_session(tmp_path / "h", preset="hard", seed=0, camera_ids=("pan", "ir"), grid=(3, 2),
                             survey_s=20.0)
    ims = [im for _, _, im in _images(truth)]
    assert {im["background"] for im in ims} <= {"gradient", "clutter"}
    assert all(len(im["distractors"]) == 3 for im in ims)
    assert any(im["saturated"] for im in ims)
    assert truth["noise_model"]["pixel"]["blur_sigma_px"] == 2.0


def test_force_never_replaces_a_real_sessions_files(tmp_path):
    # a session folder that the simulator did not write (no truth.json of its own) keeps its files
    real = tmp_path / "real"
    (real / "images").mkdir(parents=True)
    (real / "session.toml").write_text("name = 'hangar'\n")
    with pytest.raises(InputError, match="session.toml, which boresight simulate did not write"):
        simulate_session(real, overwrite=True, camera_ids=("ir",), **SMALL)
    assert (real / "session.toml").read_text() == "name = 'hangar'\n" and (real / "images").is_dir()
