"""Pre-test planning: the paper's Table 2, the recommended target distance and a predicted 1-sigma.

**Table 2.** At a target distance ``d`` (m, along the optical axis) a camera of field of view H x V (deg)
and instantaneous field of view IFOV (deg) covers ``width_m = 2 d tan(H/2)``, ``height_m = 2 d tan(V/2)``
and one pixel spans ``ifov_m = d * IFOV_rad``.

**Recommended distance** (paper, Section 2): where the RTK rms equals the IFOV linear dimension,
``d* = sigma_gps_m / IFOV_rad``, with ``sigma_gps_m = A_mm / 1000 + B_ppm * 1e-6 * baseline_m`` (the ppm
term is of the baseline from the RTK base to the target). 3 mm + 1 ppm and 0.041 deg give 4.2 m.

**Predicted sigma** (first order, camera nominally aligned with the body so that the small attitude
error vector ``dtheta = (d_roll, d_pitch, d_yaw)`` in the cam frame). The N target directions ``b_i`` lie
on a regular nx x ny grid over a fraction ``spread`` of the image plane, at ranges ``rho_i = d / b_ix``.
A perpendicular error ``eps_i`` of the line of sight ``b_i`` gives the linearised, equal-weight
q-method (Wahba) error ``dtheta = -F^-1 sum_i b_i x eps_i`` with ``F = sum_i (I - b_i b_i^T)``. Hence

* per point (independent between points, isotropic across the line of sight, per axis):
  target GPS ``sigma_gps_m / rho_i`` and pixel ``pixel_sigma_px * IFOV_rad``:
  ``P = F^-1 [sum_i sigma_i^2 (I - b_i b_i^T)] F^-1`` -- shrinks like 1/sqrt(N), the GPS part like 1/d;
* camera survey (one 3-D error ``e`` of the camera position, ``sigma_cam_m`` per axis, shifts every line
  of sight alike, ``eps_i = -(I - b_i b_i^T) e / rho_i``): ``dtheta = F^-1 [c x] e``,
  ``c = sum_i b_i / rho_i``, ``P = sigma_cam^2 F^-1 [c x] [c x]^T F^-1`` -- ~ sigma_cam / d, not shrinking
  with N;
* AHRS absolute attitude error (rotates every body-frame vector alike): adds directly to (yaw, pitch,
  roll); magnetic declination error: adds to yaw (aircraft about level).

The sources are independent; the total variance is their sum. Angles in the output are degrees.
"""

from __future__ import annotations

import numpy as np

from .errors import InputError
from .geometry.attitude import ANGLES

SOURCES = ("target_gps", "pixel", "camera_survey", "ahrs", "declination")


def fov_table(hfov_deg, vfov_deg, ifov_deg, distances_m) -> list[dict]:
    """Paper Table 2: one row ``{distance_m, width_m, height_m, ifov_m}`` per distance."""
    d = np.asarray(distances_m, dtype=float)
    width = 2.0 * d * np.tan(np.radians(hfov_deg) / 2.0)
    height = 2.0 * d * np.tan(np.radians(vfov_deg) / 2.0)
    ifov = d * np.radians(ifov_deg)
    return [{"distance_m": float(a), "width_m": float(b), "height_m": float(c), "ifov_m": float(e)}
            for a, b, c, e in zip(d, width, height, ifov)]


def gps_sigma_m(gps_sigma_mm, gps_ppm, baseline_m=10.0) -> float:
    """RTK rms (m) of a position ``baseline_m`` from the base: ``A mm + B ppm * baseline``."""
    return gps_sigma_mm * 1e-3 + gps_ppm * 1e-6 * baseline_m


def recommended_distance_m(gps_sigma_m_, ifov_deg) -> float:
    """Distance (m) where the GPS rms equals the linear size of one IFOV: ``sigma / IFOV_rad``."""
    return gps_sigma_m_ / np.radians(ifov_deg)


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


def _cross_matrix(c):
    c = np.asarray(c, dtype=float)
    z = np.zeros(c.shape[:-1])
    return np.stack([np.stack([z, -c[..., 2], c[..., 1]], -1),
                     np.stack([c[..., 2], z, -c[..., 0]], -1),
                     np.stack([-c[..., 1], c[..., 0], z], -1)], -2)


def source_covariances(b_cam, distances_m, *, gps_sigma_m, pixel_sigma_rad, camera_sigma_m,
                       ahrs_sigma_rad=(0.0, 0.0, 0.0), declination_sigma_rad=0.0) -> dict:
    """Covariance (D, 3, 3) of ``dtheta = (roll, pitch, yaw)`` (rad^2) per source, for the grid ``b_cam``
    (N, 3) at each of the D distances (see the module docstring for the formulas).
    ``ahrs_sigma_rad`` is (yaw, pitch, roll)."""
    b = np.asarray(b_cam, dtype=float)
    d = np.atleast_1d(np.asarray(distances_m, dtype=float))
    rho = d[:, None] / b[None, :, 0]                                      # (D, N) ranges
    proj = np.eye(3) - b[:, :, None] * b[:, None, :]                      # (N, 3, 3) I - b b^T
    Finv = np.linalg.inv(proj.sum(0))

    def per_point(sigma_dn):                                             # sigma (D, N) rad per axis
        inner = np.einsum("dn,nij->dij", sigma_dn ** 2, proj)
        return Finv @ inner @ Finv

    G = Finv @ _cross_matrix(np.einsum("dn,ni->di", 1.0 / rho, b))       # (D, 3, 3)
    yaw, pitch, roll = (float(s) for s in ahrs_sigma_rad)
    one = np.ones((len(d), 1, 1))
    return {
        "target_gps": per_point(gps_sigma_m / rho),
        "pixel": per_point(np.full(rho.shape, float(pixel_sigma_rad))),
        "camera_survey": camera_sigma_m ** 2 * G @ np.swapaxes(G, -1, -2),
        "ahrs": np.diag([roll ** 2, pitch ** 2, yaw ** 2]) * one,
        "declination": np.diag([0.0, 0.0, declination_sigma_rad ** 2]) * one,
    }


def predict_sigma(*, hfov_deg, vfov_deg, ifov_deg, distances_m, points=(15,), gps_sigma_m,
                  pixel_sigma_px=0.5, camera_sigma_m=None, ahrs_sigma_deg=(0.1, 0.1, 0.1),
                  declination_sigma_deg=0.0, spread=0.8) -> list[dict]:
    """Predicted 1-sigma (deg) of yaw, pitch, roll for every (distance, point count), with the per-source
    split and the dominant source. ``camera_sigma_m`` defaults to ``gps_sigma_m`` (the cameras are surveyed
    with the same RTK); ``ahrs_sigma_deg`` is a scalar or (yaw, pitch, roll)."""
    ahrs = np.radians(np.broadcast_to(np.asarray(ahrs_sigma_deg, dtype=float), (3,)))
    cam = gps_sigma_m if camera_sigma_m is None else camera_sigma_m
    rows = []
    for n in np.atleast_1d(points):
        b = grid_directions(int(n), hfov_deg, vfov_deg, spread)
        cov = source_covariances(b, distances_m, gps_sigma_m=gps_sigma_m,
                                 pixel_sigma_rad=pixel_sigma_px * np.radians(ifov_deg), camera_sigma_m=cam,
                                 ahrs_sigma_rad=ahrs, declination_sigma_rad=np.radians(declination_sigma_deg))
        var = {k: np.diagonal(v, axis1=-2, axis2=-1) for k, v in cov.items()}     # (D, 3) roll pitch yaw
        total = np.sqrt(sum(var.values()))
        for i, dist in enumerate(np.atleast_1d(distances_m)):
            by_source = {k: np.degrees(np.sqrt(v[i][::-1])).tolist() for k, v in var.items()}  # yaw pitch roll
            rows.append({
                "distance_m": float(dist), "points": int(n),
                "sigma_yaw_deg": float(np.degrees(total[i, 2])),
                "sigma_pitch_deg": float(np.degrees(total[i, 1])),
                "sigma_roll_deg": float(np.degrees(total[i, 0])),
                "dominant_source": max(SOURCES, key=lambda k: var[k][i].sum()),
                "sigma_by_source_deg": by_source,
            })
    return rows


def plan(*, hfov_deg, vfov_deg, ifov_deg, gps_sigma_mm, gps_ppm, baseline_m=10.0,
         distances_m=(2, 4, 5, 10, 20), points=(15,), **error_model) -> dict:
    """Everything ``boresight plan`` prints: ``{"rows", "recommended_distance_m", "gps_sigma_m",
    "predicted"}``; ``error_model`` goes to :func:`predict_sigma`."""
    sigma = gps_sigma_m(gps_sigma_mm, gps_ppm, baseline_m)
    return {
        "rows": fov_table(hfov_deg, vfov_deg, ifov_deg, distances_m),
        "recommended_distance_m": float(recommended_distance_m(sigma, ifov_deg)),
        "gps_sigma_m": sigma,
        "predicted": predict_sigma(hfov_deg=hfov_deg, vfov_deg=vfov_deg, ifov_deg=ifov_deg,
                                   distances_m=distances_m, points=points, gps_sigma_m=sigma, **error_model),
    }


def format_plan(result) -> str:
    """Human-readable tables of :func:`plan`'s result."""
    lines = ["distance [m]   FOV width [m]  FOV height [m]  IFOV length [m]"]
    for r in result["rows"]:
        lines.append(f"{r['distance_m']:12.3g}   {r['width_m']:13.3g}  {r['height_m']:14.3g}  {r['ifov_m']:15.2e}")
    lines.append(f"GPS rms {result['gps_sigma_m'] * 1e3:.2f} mm = IFOV length at "
                 f"{result['recommended_distance_m']:.2f} m (recommended target distance)")
    lines.append("")
    lines.append("distance [m]  points  sigma yaw [deg]  sigma pitch [deg]  sigma roll [deg]  dominant")
    for p in result["predicted"]:
        lines.append(f"{p['distance_m']:12.3g}  {p['points']:6d}  {p['sigma_yaw_deg']:15.3f}  "
                     f"{p['sigma_pitch_deg']:17.3f}  {p['sigma_roll_deg']:16.3f}  {p['dominant_source']}")
    return "\n".join(lines)


# ------------------------------------------------------------------------------------------------
# planning sweeps, dominance, layout (drawn by boresight.reports.planning_report)

COMMON_MODE_SOURCES = ("camera_survey", "ahrs", "declination")
SWEEP_POINTS = (4, 6, 8, 9, 12, 15, 20, 24, 30, 40, 60, 100)


def planning_inputs(*, hfov_deg, vfov_deg, ifov_deg, gps_sigma_mm, gps_ppm, baseline_m=10.0,
                    ahrs_sigma_deg=0.1, pixel_sigma_px=0.5, declination_sigma_deg=0.0, camera_sigma_mm=None,
                    distances_m=(2, 4, 5, 10, 20), points=(15,), spread=0.8) -> dict:
    """The planning report's parameters checked (``InputError`` naming the parameter) and turned into
    ``{"model": predict_sigma keywords without distances/points, "distances_m", "points",
    "gps_sigma_m", "recommended_distance_m", "ahrs_sigma_deg" (yaw, pitch, roll)}``."""
    def positive(name, value, allow_zero=False):
        v = np.atleast_1d(np.asarray(value, dtype=float))
        if v.size == 0 or not np.all(np.isfinite(v)) or np.any(v < 0) or (not allow_zero and np.any(v == 0)):
            raise InputError(f"expected {'non-negative' if allow_zero else 'positive'} numbers, got {value!r}",
                             field=name)
        return v

    for name, v in (("hfov_deg", hfov_deg), ("vfov_deg", vfov_deg)):
        if not 0 < float(positive(name, v)[0]) < 180:
            raise InputError(f"expected 0 < FOV < 180 deg, got {v!r}", field=name)
    positive("ifov_deg", ifov_deg)
    positive("gps_sigma_mm", gps_sigma_mm, allow_zero=True)
    positive("gps_ppm", gps_ppm, allow_zero=True)
    positive("baseline_m", baseline_m, allow_zero=True)
    ahrs = positive("ahrs_sigma_deg", ahrs_sigma_deg, allow_zero=True)
    if ahrs.size not in (1, 3):
        raise InputError("give one value or three (yaw pitch roll)", field="ahrs_sigma_deg")
    positive("pixel_sigma_px", pixel_sigma_px, allow_zero=True)
    positive("declination_sigma_deg", declination_sigma_deg, allow_zero=True)
    if camera_sigma_mm is not None:
        positive("camera_sigma_mm", camera_sigma_mm, allow_zero=True)
    dist = positive("distances_m", distances_m)
    pts = positive("points", points)
    if np.any(pts < 2) or np.any(pts != np.round(pts)):
        raise InputError(f"expected whole numbers >= 2, got {points!r}", field="points")
    if not 0 < float(spread) <= 1:
        raise InputError(f"expected 0 < spread <= 1, got {spread!r}", field="spread")
    sigma = gps_sigma_m(float(gps_sigma_mm), float(gps_ppm), float(baseline_m))
    if sigma <= 0:
        raise InputError("the GPS rms is zero: give gps_sigma_mm or gps_ppm > 0", field="gps_sigma_mm")
    ahrs3 = np.broadcast_to(ahrs, (3,)).astype(float)
    model = dict(hfov_deg=float(hfov_deg), vfov_deg=float(vfov_deg), ifov_deg=float(ifov_deg),
                 gps_sigma_m=sigma, pixel_sigma_px=float(pixel_sigma_px),
                 camera_sigma_m=None if camera_sigma_mm is None else float(camera_sigma_mm) * 1e-3,
                 ahrs_sigma_deg=tuple(ahrs3.tolist()), declination_sigma_deg=float(declination_sigma_deg),
                 spread=float(spread))
    return {"model": model, "distances_m": dist.tolist(), "points": [int(p) for p in pts],
            "gps_sigma_m": sigma, "recommended_distance_m": float(recommended_distance_m(sigma, ifov_deg)),
            "ahrs_sigma_deg": tuple(ahrs3.tolist())}


def _collect(rows) -> dict:
    """predict_sigma rows -> total (V, 3) and per-source (V, 3) sigma, deg, columns yaw, pitch, roll."""
    return {"total_deg": np.array([[r[f"sigma_{a}_deg"] for a in ANGLES] for r in rows]),
            "by_source_deg": {k: np.array([r["sigma_by_source_deg"][k] for r in rows]) for k in SOURCES},
            "dominant": [r["dominant_source"] for r in rows]}


def sweep(model: dict, name: str, values, *, distance_m: float, points: int) -> dict:
    """Predicted 1-sigma when one input varies and the others stay at ``model`` (keywords of
    :func:`predict_sigma` without distances/points), at ``distance_m`` and ``points`` unless the varied
    input is one of them. ``name``: ``distance_m``, ``points``, ``gps_sigma_m`` (m; the camera survey
    follows when ``model["camera_sigma_m"]`` is None), ``ahrs_sigma_deg`` (same on every axis),
    ``pixel_sigma_px`` or ``spread``. Returns ``{"name", "values", "total_deg" (V, 3),
    "by_source_deg" {source: (V, 3)}, "dominant"}``; columns yaw, pitch, roll."""
    values = list(np.atleast_1d(values))
    if name == "distance_m":
        rows = predict_sigma(**model, distances_m=values, points=(int(points),))
    elif name == "points":
        rows = predict_sigma(**model, distances_m=[distance_m], points=[int(v) for v in values])
    elif name in ("gps_sigma_m", "ahrs_sigma_deg", "pixel_sigma_px", "spread"):
        rows = [predict_sigma(**{**model, name: float(v)}, distances_m=[distance_m], points=(int(points),))[0]
                for v in values]
    else:
        raise ValueError(f"cannot sweep {name!r}")
    return {"name": name, "values": np.asarray(values, float), **_collect(rows)}


def variance_shares(model: dict, distances_m, points: int) -> dict:
    """Share (0..1) of each source in the variance of yaw, pitch and roll: {source: (D, 3)}."""
    by = _collect(predict_sigma(**model, distances_m=list(distances_m), points=(int(points),)))["by_source_deg"]
    total = sum(v ** 2 for v in by.values())
    return {k: np.divide(v ** 2, total, out=np.zeros_like(v), where=total > 0) for k, v in by.items()}


def dominance_map(model: dict, distances_m, points) -> dict:
    """Dominant source (largest variance summed over yaw, pitch, roll) on a distance x points grid:
    ``{"distances_m" (D,), "points" (P,), "dominant" (P, D) index into SOURCES, "total_deg" (P, D, 3)}``."""
    dist = np.asarray(distances_m, float)
    pts = [int(p) for p in points]
    rows = predict_sigma(**model, distances_m=dist, points=pts)               # points-major
    c = _collect(rows)
    dom = np.array([SOURCES.index(s) for s in c["dominant"]]).reshape(len(pts), len(dist))
    return {"distances_m": dist, "points": np.array(pts), "dominant": dom,
            "total_deg": c["total_deg"].reshape(len(pts), len(dist), 3)}


def common_mode_split(model: dict, distance_m: float, points) -> list[dict]:
    """Per point count: 1-sigma (deg, yaw pitch roll) of the per-point sources (target GPS, pixel: shrink
    like 1/sqrt(N)) and of the common-mode sources (camera survey, AHRS, declination: do not)."""
    out = []
    for n in points:
        by = _collect(predict_sigma(**model, distances_m=[distance_m], points=(int(n),)))["by_source_deg"]
        per = np.sqrt(sum(by[k][0] ** 2 for k in SOURCES if k not in COMMON_MODE_SOURCES))
        com = np.sqrt(sum(by[k][0] ** 2 for k in COMMON_MODE_SOURCES))
        out.append({"points": int(n), "per_point_deg": per.tolist(), "common_mode_deg": com.tolist(),
                    "total_deg": np.hypot(per, com).tolist()})
    return out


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
    order = [ix * ny + iz for iz in range(ny) for ix in (range(nx) if iz % 2 == 0 else range(nx - 1, -1, -1))]
    rows = []
    for k, i in enumerate(order, start=1):
        tx, tz = b[i, 1] / b[i, 0], b[i, 2] / b[i, 0]
        rows.append({"point": k, "right_m": float(distance_m * tx) + 0.0, "down_m": float(distance_m * tz) + 0.0,
                     "range_m": float(distance_m / b[i, 0]),
                     "az_deg": float(np.degrees(np.arctan2(b[i, 1], b[i, 0]))) + 0.0,
                     "el_deg": float(np.degrees(np.arctan2(-b[i, 2], np.hypot(b[i, 0], b[i, 1])))) + 0.0,
                     "u_px": float(f_px * tx) + 0.0, "v_px": float(f_px * tz) + 0.0})
    return rows


