"""Intrinsic camera calibration from images of a planar pattern (OpenCV), written as the session format's
intrinsics YAML (``boresight.camera.write_intrinsics``) with calibration diagnostics.

Patterns and the meaning of ``cols, rows, spacing_mm``:

* ``chessboard``: ``cols x rows`` *inner* corners, ``spacing_mm`` the square size;
* ``charuco``: ``cols x rows`` *squares*, ``spacing_mm`` the square size, ``marker_mm`` the ArUco marker
  size (default 0.75 of the square), ``aruco_dict`` an OpenCV predefined dictionary name;
* ``circles``: symmetric grid of ``cols x rows`` circles, ``spacing_mm`` centre to centre;
* ``acircles``: asymmetric grid, ``cols`` circles per row, ``rows`` rows, OpenCV's convention:
  circle ``(i row, j col)`` at ``((2 j + i mod 2) s, i s, 0)`` with ``s = spacing_mm`` (so circles in one
  row are ``2 s`` apart).

The model is OpenCV's pinhole + (k1 k2 p1 p2 k3) plumb bob; pixel coordinates are OpenCV's (origin at the
centre of the top-left pixel). Pattern points are in mm in the pattern plane (z = 0).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from ..errors import InputError, quoted
from ..formats.intrinsics import write_intrinsics
from ..formats.textfile import input_refusal
from ..geometry.camera import Intrinsics

__all__ = ["PATTERNS", "SIGMA_NAMES", "CalibrationResult", "calibration_flags", "pattern_object_points", "find_pattern",
           "calibrate_intrinsics", "flag_names", "write_calibration"]

PATTERNS = ("chessboard", "charuco", "circles", "acircles")
SIGMA_NAMES = ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3")  # order of stdDeviationsIntrinsics
_MIN_CHARUCO_CORNERS = 6


@dataclass(frozen=True)
class CalibrationResult:
    """``rms_px``: OpenCV's overall rms reprojection error (px); ``per_view_rms_px``: per used image;
    ``sigma``: 1-sigma of each intrinsic parameter (px or unitless; 0 for a fixed one); ``used``: image
    paths that showed the pattern; ``rejected``: (path, reason); ``image_points`` (N_i, 2) px and
    ``object_points`` (N_i, 3) mm per used image; ``rvecs, tvecs`` the pattern poses (cv frame, mm)."""

    intrinsics: Intrinsics
    rms_px: float
    per_view_rms_px: np.ndarray
    sigma: dict
    used: list
    rejected: list
    image_points: list
    object_points: list
    flags: int
    pattern: str
    rvecs: list = field(default_factory=list, repr=False)
    tvecs: list = field(default_factory=list, repr=False)


def calibration_flags(*, fix_aspect_ratio=False, fix_principal_point=False, zero_tangent=False,
                      fix_k3=False) -> int:
    """OpenCV calibrateCamera flags for the CLI options."""
    return ((cv2.CALIB_FIX_ASPECT_RATIO if fix_aspect_ratio else 0)
            | (cv2.CALIB_FIX_PRINCIPAL_POINT if fix_principal_point else 0)
            | (cv2.CALIB_ZERO_TANGENT_DIST if zero_tangent else 0)
            | (cv2.CALIB_FIX_K3 if fix_k3 else 0))


def pattern_object_points(pattern: str, cols: int, rows: int, spacing_mm: float) -> np.ndarray:
    """(N, 3) float32 pattern points in mm, in OpenCV's detection order (row by row)."""
    if pattern == "charuco":  # inner chessboard corners of a cols x rows squares board
        cols, rows = cols - 1, rows - 1
    i, j = np.mgrid[0:rows, 0:cols]
    i, j = i.ravel().astype(float), j.ravel().astype(float)
    x = (2 * j + i % 2) if pattern == "acircles" else j
    return (np.column_stack([x, i, np.zeros_like(i)]) * spacing_mm).astype(np.float32)


def _charuco(cols, rows, spacing_mm, marker_mm, aruco_dict):
    name = aruco_dict if aruco_dict.startswith("DICT_") else "DICT_" + aruco_dict
    if not hasattr(cv2.aruco, name):
        raise InputError(f"unknown ArUco dictionary {quoted(aruco_dict)}", field="aruco_dict")
    board = cv2.aruco.CharucoBoard((cols, rows), float(spacing_mm), float(marker_mm or 0.75 * spacing_mm),
                                   cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, name)))
    return board, cv2.aruco.CharucoDetector(board)


def find_pattern(grey: np.ndarray, pattern: str, cols: int, rows: int, spacing_mm: float, *, detector=None):
    """Detect the pattern in an 8-bit grey image. Returns (image_points (N, 2), object_points (N, 3))
    or a string saying why not."""
    if pattern == "chessboard":
        found, corners = cv2.findChessboardCorners(
            grey, (cols, rows), flags=cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE)
        if not found:
            return f"chessboard with {cols}x{rows} inner corners not found"
        win = max(3, min(11, int(0.4 * _min_spacing_px(corners.reshape(-1, 2), cols))))
        corners = cv2.cornerSubPix(grey, corners, (win, win), (-1, -1),
                                   (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 100, 1e-4))
        return corners.reshape(-1, 2), pattern_object_points(pattern, cols, rows, spacing_mm)
    if pattern in ("circles", "acircles"):
        flags = cv2.CALIB_CB_ASYMMETRIC_GRID if pattern == "acircles" else cv2.CALIB_CB_SYMMETRIC_GRID
        found, centres = cv2.findCirclesGrid(grey, (cols, rows), flags=flags)
        if not found:
            return f"{'asymmetric ' if pattern == 'acircles' else ''}circle grid {cols}x{rows} not found"
        return centres.reshape(-1, 2), pattern_object_points(pattern, cols, rows, spacing_mm)
    if pattern == "charuco":
        corners, ids, _, marker_ids = detector.detectBoard(grey)
        n = 0 if ids is None else len(ids)
        if n < _MIN_CHARUCO_CORNERS:
            markers = 0 if marker_ids is None else len(marker_ids)
            return f"ChArUco board: {markers} markers and {n} corners found (need >= {_MIN_CHARUCO_CORNERS} corners)"
        obj = detector.getBoard().getChessboardCorners()[ids.ravel()]
        return corners.reshape(-1, 2), np.asarray(obj, np.float32).reshape(-1, 3)
    raise InputError(f"unknown pattern {quoted(pattern)} (one of {', '.join(PATTERNS)})", field="pattern")


def _min_spacing_px(pts, cols):
    d = np.linalg.norm(np.diff(pts.reshape(-1, cols, 2), axis=1), axis=2)
    return float(d.min()) if d.size else 11.0


def calibrate_intrinsics(image_paths: Sequence, pattern: str, cols: int, rows: int, spacing_mm: float, *,
                         fix_aspect_ratio=False, fix_principal_point=False, zero_tangent=False, fix_k3=False,
                         marker_mm: float | None = None, aruco_dict: str = "DICT_5X5_100",
                         min_views: int = 3) -> CalibrationResult:
    """Detect the pattern in every image and calibrate with ``cv2.calibrateCameraExtended``.

    Images that cannot be read, have another size than the first usable one, or do not show the pattern
    are listed in ``rejected`` with the reason. InputError if fewer than ``min_views`` images are usable.
    """
    if pattern not in PATTERNS:
        raise InputError(f"unknown pattern {quoted(pattern)} (one of {', '.join(PATTERNS)})", field="pattern")
    if cols < 2 or rows < 2 or not spacing_mm > 0:
        raise InputError("cols and rows must be >= 2 and spacing_mm > 0", field="pattern")
    detector = _charuco(cols, rows, spacing_mm, marker_mm, aruco_dict)[1] if pattern == "charuco" else None
    used, rejected, img_pts, obj_pts, size = [], [], [], [], None
    for path in map(str, image_paths):
        _, why = input_refusal(path, what="image")       # the input door: never a FIFO, a loop, a folder
        img = None if why else cv2.imread(path, cv2.IMREAD_GRAYSCALE)
        if img is None or img.size == 0:
            rejected.append((path, why or "not a readable image"))
            continue
        if size is not None and (img.shape[1], img.shape[0]) != size:
            rejected.append((path, f"size {img.shape[1]}x{img.shape[0]} differs from {size[0]}x{size[1]}"))
            continue
        found = find_pattern(img, pattern, cols, rows, spacing_mm, detector=detector)
        if isinstance(found, str):
            rejected.append((path, found))
            continue
        size = (img.shape[1], img.shape[0])
        used.append(path)
        img_pts.append(found[0].astype(np.float32))
        obj_pts.append(found[1].astype(np.float32))
    if len(used) < min_views:
        why = "; ".join(f"{Path(p).name}: {r}" for p, r in rejected[:5])
        raise InputError(f"only {len(used)} of {len(image_paths)} images show the {pattern} pattern "
                         f"(need >= {min_views}){': ' + why if why else ''}", field="images")
    flags = calibration_flags(fix_aspect_ratio=fix_aspect_ratio, fix_principal_point=fix_principal_point,
                              zero_tangent=zero_tangent, fix_k3=fix_k3)
    rms, K, dist, rvecs, tvecs, std_intr, _, per_view = cv2.calibrateCameraExtended(
        obj_pts, img_pts, size, np.eye(3), np.zeros(5), flags=flags)
    std_intr = np.asarray(std_intr, float).ravel()
    sigma = {name: float(std_intr[i]) for i, name in enumerate(SIGMA_NAMES)}
    intr = Intrinsics(size[0], size[1], np.asarray(K, float), np.asarray(dist, float).ravel()[:5], None)
    return CalibrationResult(intr, float(rms), np.asarray(per_view, float).ravel(), sigma, used, rejected,
                             [p.reshape(-1, 2) for p in img_pts], obj_pts, flags, pattern, list(rvecs),
                             list(tvecs))


def flag_names(flags: int) -> str:
    names = [n for n in ("CALIB_FIX_ASPECT_RATIO", "CALIB_FIX_PRINCIPAL_POINT", "CALIB_ZERO_TANGENT_DIST",
                         "CALIB_FIX_K3") if flags & getattr(cv2, n)]
    return " ".join(names) or "none"


def write_calibration(path, result: CalibrationResult, *, description: str = "") -> None:
    """Write the intrinsics YAML with the calibration diagnostics as extra keys. File lists are single
    strings joined by ``"; "`` (a FileStorage matrix cannot hold strings)."""
    extra = {
        "rms_reprojection_error_px": result.rms_px,
        "per_view_rms_px": result.per_view_rms_px.reshape(1, -1),
        "intrinsics_sigma": np.array([[result.sigma[n] for n in SIGMA_NAMES]]),
        "intrinsics_sigma_names": " ".join(SIGMA_NAMES),
        "calibration_pattern": description or result.pattern,
        "calibration_flags": flag_names(result.flags),
        "n_views": len(result.used),
        "images_used": "; ".join(result.used),
        "images_rejected": "; ".join(f"{p}: {r}" for p, r in result.rejected) or "none",
    }
    write_intrinsics(path, result.intrinsics, extra)
