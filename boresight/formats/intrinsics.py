"""Intrinsics files: OpenCV FileStorage YAML with ``image_width``, ``image_height``, ``camera_matrix`` (3x3)
and ``distortion_coefficients`` (k1 k2 p1 p2 k3); further keys (calibration diagnostics) are kept in
``Intrinsics.extra``."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from ..errors import InputError
from ..geometry.camera import Intrinsics

__all__ = ["read_intrinsics", "write_intrinsics"]


def _matrix(fs, key, shape, path):
    node = fs.getNode(key)
    if node.empty():
        raise InputError("missing", file=path, field=key)
    m = node.mat()
    if m is None:
        raise InputError("is not an OpenCV matrix (!!opencv-matrix)", file=path, field=key)
    m = np.asarray(m, dtype=float)
    if m.size not in (int(np.prod(shape)),) and not (key == "distortion_coefficients" and m.size in (4, 5, 8)):
        raise InputError(f"has {m.size} values, expected {int(np.prod(shape))}", file=path, field=key)
    if not np.all(np.isfinite(m)):
        raise InputError("contains NaN or infinite values", file=path, field=key)
    return m


def read_intrinsics(path: str | Path) -> Intrinsics:
    """Read an OpenCV FileStorage YAML intrinsics file, validating every field. Any bytes give either the
    intrinsics or an ``InputError`` (OpenCV's parser errors, ``cv2.error`` or ``SystemError``, included)."""
    path = Path(path)
    if not path.is_file():
        raise InputError("intrinsics file not found", file=path)
    try:
        return _read_intrinsics(path)
    except InputError:
        raise
    except (cv2.error, SystemError, ValueError, TypeError, OverflowError) as e:
        lines = str(e).strip().splitlines() or [type(e).__name__]
        detail = lines[-1].strip()
        if isinstance(e, SystemError) or not detail:
            detail = "OpenCV's parser failed"
        raise InputError(f"not a readable OpenCV FileStorage YAML file ({detail})", file=path) from None


def _read_intrinsics(path: Path) -> Intrinsics:
    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ | cv2.FILE_STORAGE_FORMAT_YAML)
    except cv2.error as e:
        raise InputError(f"not a readable OpenCV FileStorage YAML file ({str(e).strip().splitlines()[-1]})",
                         file=path) from None
    if not fs.isOpened():
        raise InputError("not a readable OpenCV FileStorage YAML file", file=path)
    try:
        size = {}
        for key in ("image_width", "image_height"):
            node = fs.getNode(key)
            if node.empty() or not node.isReal() and not node.isInt():
                raise InputError("missing or not a number", file=path, field=key)
            value = node.real()
            if not (np.isfinite(value) and value == int(value) and 0 < value <= 100_000):
                raise InputError(f"{value} is not a positive whole number of pixels", file=path, field=key)
            size[key] = int(value)
        K = _matrix(fs, "camera_matrix", (3, 3), path).reshape(3, 3)
        dist = _matrix(fs, "distortion_coefficients", (5,), path).ravel()
        dist = np.concatenate([dist, np.zeros(max(0, 5 - dist.size))])[:5] if dist.size <= 5 else dist
        if not (K[0, 0] > 0 and K[1, 1] > 0 and K[2, 2] == 1.0 and K[1, 0] == 0 and K[2, 0] == 0 and K[2, 1] == 0):
            raise InputError("must be [[fx, s, cx], [0, fy, cy], [0, 0, 1]] with fx, fy > 0",
                             file=path, field="camera_matrix")
        extra = {}
        root = fs.root()
        for key in root.keys():
            if key in ("image_width", "image_height", "camera_matrix", "distortion_coefficients"):
                continue
            node = fs.getNode(key)
            if node.isReal() or node.isInt():
                extra[key] = node.real()
            elif node.isString():
                extra[key] = node.string()
            elif node.isMap() or node.isSeq():
                m = node.mat()
                extra[key] = None if m is None else np.asarray(m)
    finally:
        fs.release()
    return Intrinsics(size["image_width"], size["image_height"], K, dist, str(path), extra)


def write_intrinsics(path: str | Path, intr: Intrinsics, extra: dict | None = None) -> None:
    """Write ``intr`` as OpenCV FileStorage YAML; ``extra`` maps names to numbers, strings or arrays."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp.yaml")
    fs = cv2.FileStorage(str(tmp), cv2.FILE_STORAGE_WRITE | cv2.FILE_STORAGE_FORMAT_YAML)
    fs.write("image_width", int(intr.width))
    fs.write("image_height", int(intr.height))
    fs.write("camera_matrix", np.asarray(intr.K, dtype=float))
    fs.write("distortion_coefficients", np.asarray(intr.dist, dtype=float).reshape(1, -1))
    for key, value in (extra or {}).items():
        if isinstance(value, str):
            fs.write(key, value)
        elif np.ndim(value) == 0:
            fs.write(key, float(value))
        else:
            fs.write(key, np.atleast_2d(np.asarray(value, dtype=float)))
    fs.release()
    tmp.replace(path)


