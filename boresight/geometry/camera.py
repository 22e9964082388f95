"""Camera model (OpenCV "plumb bob" pinhole) and pixel <-> line of sight in the ``cam`` frame.

The ``cam`` frame is the paper's: x along the optical axis, y right in the image, z down in the image.
OpenCV's ``cv`` frame (x right, y down, z forward) is used only inside this module and the image code:
``v_cv = M_cv_cam @ v_cam``. Pixel coordinates ``(u, v)`` are OpenCV's: origin at the centre of the
top-left pixel, u to the right, v down. Intrinsics files are read and written by
:mod:`boresight.formats.intrinsics`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import cv2
import numpy as np

__all__ = ["M_cv_cam", "Intrinsics", "pixel_to_cam", "cam_to_pixel", "pixel_to_cam_jacobian_intrinsics",
           "outside_frame_px"]

M_cv_cam = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole + plumb-bob distortion. ``K`` (3, 3) in px; ``dist`` = (k1, k2, p1, p2, k3)."""

    width: int
    height: int
    K: np.ndarray
    dist: np.ndarray
    source: str | None = None
    extra: dict = field(default_factory=dict, compare=False)

    @property
    def fov_deg(self) -> tuple[float, float]:
        """Horizontal and vertical field of view (deg) of the undistorted pinhole."""
        fx, fy = self.K[0, 0], self.K[1, 1]
        return (float(np.degrees(2 * np.arctan(self.width / (2 * fx)))),
                float(np.degrees(2 * np.arctan(self.height / (2 * fy)))))

    @property
    def ifov_deg(self) -> float:
        """Instantaneous field of view of one pixel at the centre (deg)."""
        return float(np.degrees(1.0 / self.K[0, 0]))


def pixel_to_cam(uv_px, intr: Intrinsics) -> np.ndarray:
    """Distorted pixel coordinates (..., 2) -> unit line-of-sight vectors (..., 3) in the cam frame."""
    uv = np.asarray(uv_px, dtype=float)
    flat = uv.reshape(-1, 1, 2)
    # OpenCV's default is 5 fixed iterations, visibly short of convergence at strong distortion.
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-12)
    xy = cv2.undistortPoints(flat, intr.K, intr.dist, R=np.eye(3), P=np.eye(3), criteria=criteria).reshape(-1, 2)
    v_cv = np.concatenate([xy, np.ones((xy.shape[0], 1))], axis=1)
    v_cam = v_cv @ M_cv_cam  # rows: v_cam = M_cv_cam.T @ v_cv
    v_cam /= np.linalg.norm(v_cam, axis=1, keepdims=True)
    return v_cam.reshape(uv.shape[:-1] + (3,))


def cam_to_pixel(v_cam, intr: Intrinsics) -> np.ndarray:
    """Line-of-sight vectors (..., 3) in the cam frame (x forward) -> distorted pixels (..., 2).
    Vectors behind the camera (x <= 0) give NaN."""
    v = np.asarray(v_cam, dtype=float)
    v_cv = v.reshape(-1, 3) @ M_cv_cam.T
    behind = v_cv[:, 2] <= 0
    pts = np.where(behind[:, None], np.array([0.0, 0.0, 1.0]), v_cv)
    uv, _ = cv2.projectPoints(pts.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), intr.K, intr.dist)
    uv = uv.reshape(-1, 2)
    uv[behind] = np.nan
    return uv.reshape(v.shape[:-1] + (2,))


def pixel_to_cam_jacobian_intrinsics(uv_px, intr: Intrinsics) -> np.ndarray:
    """(N, 3, 9): d(unit vector in the cam frame) / d(fx, fy, cx, cy, k1, k2, p1, p2, k3) at the distorted
    pixels ``uv_px`` (N, 2), by central differences of the undistortion (steps 1e-3 fx for fx..cy, 1e-3
    for the distortion coefficients)."""
    cols = []
    for k in range(9):
        h = 1e-3 * (intr.K[0, 0] if k < 4 else 1.0)
        b = []
        for sign in (1.0, -1.0):
            K, dist = intr.K.copy(), np.asarray(intr.dist, float).copy()
            if k < 4:
                K[(0, 1, 0, 1)[k], (0, 1, 2, 2)[k]] += sign * h
            else:
                dist[k - 4] += sign * h
            b.append(pixel_to_cam(uv_px, replace(intr, K=K, dist=dist)))
        cols.append((b[0] - b[1]) / (2 * h))
    return np.stack(cols, -1)


def outside_frame_px(uv, radius_px: float, intr) -> float:
    """How far (px) a disc of ``radius_px`` centred at ``uv`` reaches beyond the image frame (its pixels span
    -0.5 to width - 0.5 in u, -0.5 to height - 0.5 in v); 0 when it lies inside, at least ``2 radius_px`` when it
    lies wholly outside."""
    u, v = float(uv[0]), float(uv[1])
    return max(0.0, radius_px - 0.5 - u, u + radius_px - (intr.width - 0.5), radius_px - 0.5 - v,
               v + radius_px - (intr.height - 0.5))
