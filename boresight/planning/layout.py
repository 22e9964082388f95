"""The geometry of a planned layout: the grid of target directions over a camera's field of view and the
target positions it gives on the plane at a distance along the optical axis (the carrying order).

Cam frame: x optical axis, y right, z down; angles in degrees at the edges, distances in metres.
"""

from __future__ import annotations

import numpy as np

__all__ = ["grid_shape", "grid_directions", "carrying_order", "target_layout"]


def grid_shape(n_points, hfov_deg, vfov_deg) -> tuple[int, int]:
    """(nx, ny) with nx * ny = n_points and nx / ny closest to the image aspect ratio (15 -> 5 x 3)."""
    aspect = np.tan(np.radians(hfov_deg) / 2) / np.tan(np.radians(vfov_deg) / 2)
    pairs = [(n_points // ny, ny) for ny in range(1, n_points + 1) if n_points % ny == 0]
    return min(pairs, key=lambda p: abs(np.log(p[0] / p[1] / aspect)))


def grid_directions(n_points, hfov_deg, vfov_deg, spread=0.8) -> np.ndarray:
    """Unit vectors (N, 3) in the cam frame (x optical axis, y right, z down) on a regular grid covering
    the fraction ``spread`` of the image plane (pinhole: equal steps in tan(angle))."""
    nx, ny = grid_shape(n_points, hfov_deg, vfov_deg)
    ty = spread * np.tan(np.radians(hfov_deg) / 2) * np.linspace(-1, 1, nx) if nx > 1 else np.zeros(1)
    tz = spread * np.tan(np.radians(vfov_deg) / 2) * np.linspace(-1, 1, ny) if ny > 1 else np.zeros(1)
    Y, Z = np.meshgrid(ty, tz, indexing="ij")
    v = np.stack([np.ones(Y.size), Y.ravel(), Z.ravel()], -1)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def carrying_order(nx: int, ny: int) -> list[int]:
    """Indices ``ix * ny + iz`` of an nx x ny grid in the order one carries the target: the top image row
    left to right, the next right to left, ... (a snake)."""
    return [ix * ny + iz for iz in range(ny) for ix in (range(nx) if iz % 2 == 0 else range(nx - 1, -1, -1))]


def target_layout(n_points, hfov_deg, vfov_deg, ifov_deg, distance_m, spread=0.8) -> list[dict]:
    """The grid of :func:`grid_directions` as target positions on the plane perpendicular to the optical
    axis at ``distance_m``, numbered in the order one carries the target: the top image row left to right,
    the next right to left, ... (a snake). Per point: ``point`` (1..N), ``right_m``, ``down_m`` (offsets
    from the optical axis, cam frame y and z), ``range_m`` (from the projection centre), ``az_deg``,
    ``el_deg`` (paper convention: positive right / up) and ``u_px``, ``v_px`` (pinhole image position
    relative to the principal point, focal length 1 / IFOV_rad pixels)."""
    nx, ny = grid_shape(int(n_points), hfov_deg, vfov_deg)
    b = grid_directions(int(n_points), hfov_deg, vfov_deg, spread)           # index ix * ny + iz
    f_px = 1.0 / np.radians(ifov_deg)
    order = carrying_order(nx, ny)
    rows = []
    for k, i in enumerate(order, start=1):
        tx, tz = b[i, 1] / b[i, 0], b[i, 2] / b[i, 0]
        rows.append({"point": k, "right_m": float(distance_m * tx) + 0.0, "down_m": float(distance_m * tz) + 0.0,
                     "range_m": float(distance_m / b[i, 0]),
                     "az_deg": float(np.degrees(np.arctan2(b[i, 1], b[i, 0]))) + 0.0,
                     "el_deg": float(np.degrees(np.arctan2(-b[i, 2], np.hypot(b[i, 0], b[i, 1])))) + 0.0,
                     "u_px": float(f_px * tx) + 0.0, "v_px": float(f_px * tz) + 0.0})
    return rows
