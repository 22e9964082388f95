"""Intrinsic calibration on real pattern images, checked against OpenCV called directly."""

from pathlib import Path

import cv2
import matplotlib
import numpy as np
import pytest

from boresight.cli import main
from boresight.formats.intrinsics import read_intrinsics
from boresight.image.calibrate import (
    SIGMA_NAMES,
    calibrate_intrinsics,
    write_calibration,
)

matplotlib.use("Agg")

DATA = Path(__file__).parent / "data"
CHESS = sorted((DATA / "chessboard-7x5-320x240").glob("*.jpg"))
ACIRC = sorted((DATA / "acircles-4x11-640x512").glob("*.jpg"))


def _reference(result, flags):
    """OpenCV on the same points and flags, written independently of boresight.image.calibrate"""
    size = (result.intrinsics.width, result.intrinsics.height)
    obj = [np.asarray(o, np.float32) for o in result.object_points]
    img = [np.asarray(p, np.float32).reshape(-1, 1, 2) for p in result.image_points]
    rms, K, dist, rvecs, tvecs = cv2.calibrateCamera(obj, img, size, np.eye(3), np.zeros(5), flags=flags)
    ext = cv2.calibrateCameraExtended(obj, img, size, np.eye(3), np.zeros(5), flags=flags)
    sq = [np.sum((cv2.projectPoints(o.astype(float), r, t, K, dist)[0].reshape(-1, 2) - p.reshape(-1, 2)) ** 2)
          for o, p, r, t in zip(obj, img, rvecs, tvecs)]
    rms_recomputed = np.sqrt(np.sum(sq) / sum(len(o) for o in obj))
    return rms, K, dist.ravel(), np.asarray(ext[5]).ravel(), rms_recomputed


def _check_against_opencv(res, flags):
    rms, K, dist, std, rms_recomputed = _reference(res, flags)
    np.testing.assert_allclose(res.intrinsics.K, K, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(res.intrinsics.dist, dist[:5], rtol=1e-6, atol=1e-9)
    assert res.rms_px == pytest.approx(rms, rel=1e-9)
    assert res.rms_px == pytest.approx(rms_recomputed, rel=1e-6)
    np.testing.assert_allclose([res.sigma[n] for n in SIGMA_NAMES], std[:9], rtol=1e-6, atol=1e-12)
    assert len(res.per_view_rms_px) == len(res.used)


def test_chessboard_matches_opencv_and_rejects_non_pattern(tmp_path):
    blank = tmp_path / "not_a_board.png"
    cv2.imwrite(str(blank), np.full((240, 320), 127, np.uint8))
    res = calibrate_intrinsics([*CHESS, blank], "chessboard", 7, 5, 25.0)
    assert len(res.used) == 13 and res.rejected[0][0] == str(blank) and "not found" in res.rejected[0][1]
    i, j = np.mgrid[0:5, 0:7]  # pattern points, independently: row by row, 25 mm squares
    np.testing.assert_allclose(res.object_points[0][:, :2], np.column_stack([j.ravel(), i.ravel()]) * 25.0)
    _check_against_opencv(res, 0)
    assert 0.05 < res.rms_px < 0.5

    out = tmp_path / "intrinsics" / "CAM.yaml"
    write_calibration(out, res)
    back = read_intrinsics(out)
    np.testing.assert_allclose(back.K, res.intrinsics.K, rtol=1e-12)
    np.testing.assert_allclose(back.dist, res.intrinsics.dist, rtol=1e-12)
    assert back.extra["rms_reprojection_error_px"] == pytest.approx(res.rms_px, rel=1e-12)
    np.testing.assert_allclose(back.extra["per_view_rms_px"].ravel(), res.per_view_rms_px, rtol=1e-12)
    np.testing.assert_allclose(back.extra["intrinsics_sigma"].ravel(), [res.sigma[n] for n in SIGMA_NAMES])
    assert "not_a_board.png" in back.extra["images_rejected"] and "left01.jpg" in back.extra["images_used"]


def test_chessboard_with_options():
    flags = (cv2.CALIB_FIX_ASPECT_RATIO | cv2.CALIB_FIX_PRINCIPAL_POINT | cv2.CALIB_ZERO_TANGENT_DIST
             | cv2.CALIB_FIX_K3)
    res = calibrate_intrinsics(CHESS, "chessboard", 7, 5, 25.0, fix_aspect_ratio=True, fix_principal_point=True,
                               zero_tangent=True, fix_k3=True)
    assert res.flags == flags
    _check_against_opencv(res, flags)
    K = res.intrinsics.K
    assert K[0, 0] == pytest.approx(K[1, 1]) and K[0, 2] == pytest.approx(159.5) and K[1, 2] == pytest.approx(119.5)
    assert np.all(res.intrinsics.dist[2:] == 0) and res.sigma["cx"] == 0 and res.sigma["k3"] == 0


def test_acircles_full_set_matches_opencv():
    res = calibrate_intrinsics(ACIRC, "acircles", 4, 11, 20.0)
    assert len(res.used) == 25 and not res.rejected
    assert res.object_points[0][1, 0] == 40.0 and res.object_points[0][4, 0] == 20.0  # (2j + i%2) s
    _check_against_opencv(res, 0)
    assert res.rms_px < 0.2


def test_cli_writes_file(tmp_path, capsys):
    out = tmp_path / "intrinsics" / "IR.yaml"
    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), np.zeros((512, 640), np.uint8))
    rc = main(["calibrate-intrinsics", *map(str, ACIRC[::3]), str(blank), "--pattern", "acircles", "--cols", "4",
               "--rows", "11", "--spacing-mm", "20", "--fix-k3", "--out", str(out)])
    text = capsys.readouterr().out
    assert rc == 0 and out.is_file()
    assert "not used: " + str(blank) in text and "rms reprojection error" in text
    intr = read_intrinsics(out)
    assert (intr.width, intr.height) == (640, 512) and intr.extra["n_views"] == 9 and intr.dist[4] == 0
    assert main(["calibrate-intrinsics", str(blank), "--pattern", "acircles", "--cols", "4", "--rows", "11",
                 "--spacing-mm", "20", "--out", str(tmp_path / "x.yaml")]) == 2


def test_charuco_synthetic_pinhole(tmp_path):
    """A ChArUco board rendered through a known pinhole (homography K [r1 r2 t] A): K is recovered."""
    board = cv2.aruco.CharucoBoard((7, 5), 30.0, 22.0, cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_5X5_100))
    board_img = board.generateImage((7 * 60 + 60, 5 * 60 + 60), marginSize=30)  # 2 px/mm, origin at 30 px
    A = np.array([[0.5, 0, (0.5 - 30) / 2], [0, 0.5, (0.5 - 30) / 2], [0, 0, 1]])  # board px -> mm
    K = np.array([[800.0, 0, 322.0], [0, 800.0, 236.0], [0, 0, 1]])
    rng = np.random.default_rng(2)
    paths = []
    for k in range(8):
        R, _ = cv2.Rodrigues(rng.uniform(-0.4, 0.4, 3))
        t = np.array([-105.0, -75.0, 600.0]) + rng.uniform(-30, 30, 3)
        H = K @ np.column_stack([R[:, 0], R[:, 1], t]) @ A
        img = cv2.warpPerspective(board_img, H, (640, 480), flags=cv2.INTER_LINEAR, borderValue=160)
        paths.append(tmp_path / f"c{k}.png")
        cv2.imwrite(str(paths[-1]), img)
    res = calibrate_intrinsics(paths, "charuco", 7, 5, 30.0, marker_mm=22.0, zero_tangent=True, fix_k3=True)
    assert len(res.used) >= 6
    np.testing.assert_allclose(res.intrinsics.K, K, rtol=0.02, atol=3.0)
    assert res.rms_px < 0.5


def test_plots(tmp_path):
    from boresight.reports.camera_figures import plot_coverage, plot_distortion
    res = calibrate_intrinsics(CHESS[:6], "chessboard", 7, 5, 25.0)
    ax = plot_distortion(res.intrinsics, step_px=40)
    ax2 = plot_coverage(res)
    ax.figure.savefig(tmp_path / "d.png")
    ax2.figure.savefig(tmp_path / "c.png")
    assert (tmp_path / "d.png").stat().st_size > 1000 and len(ax2.lines) == 6
