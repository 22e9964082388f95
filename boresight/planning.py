"""Pre-test planning: the paper's Table 2, the recommended target distance and the predicted 1-sigma.

**Table 2.** At a target distance ``d`` (m, along the optical axis) a camera of field of view H x V (deg)
and instantaneous field of view IFOV (deg) covers ``width_m = 2 d tan(H/2)``, ``height_m = 2 d tan(V/2)``
and one pixel spans ``ifov_m = d * IFOV_rad``.

**Recommended distance** (paper, Section 2): where the RTK rms equals the IFOV linear dimension,
``d* = sigma_gps_m / IFOV_rad``, with ``sigma_gps_m = A_mm / 1000 + B_ppm * 1e-6 * baseline_m`` (the ppm
term is of the baseline from the RTK base to the target). 3 mm + 1 ppm and 0.041 deg give 4.2 m. With a
vertical RTK sigma different from the horizontal one, ``sigma_gps_m`` is their rms across a horizontal
line of sight, ``sqrt((H^2 + V^2) / 2)``.

**Predicted sigma.** The planned layout is turned into the observations of a session
(:func:`layout_observations`: N target directions on a regular nx x ny grid over a fraction ``spread``
of the image, on the plane at ``d`` along the optical axis of a camera at its nominal mounting, the
aircraft level at a mid-latitude site) and propagated through the same error model as a solved session
(:mod:`boresight.estimate.error_model`: one vocabulary of sources, the same chain, the same q-method),
so the prediction holds for any mounting (nadir included) and anisotropic RTK errors. The per-point
sources shrink like 1/sqrt(N) (target GPS also like 1/d); the common-mode ones (camera survey ~ 1/d, AHRS
bias, declination) do not. Angles in the output are degrees; the Jacobians of each layout are computed
once and reused for every error size.
"""

from __future__ import annotations

from dataclasses import replace
from functools import lru_cache

import numpy as np

from .errors import InputError
from .estimate.error_model import common_sources, jacobians, source_covariances, source_names
from .estimate.observations import CameraObservations
from .formats.session_spec import QualitySpec
from .geometry.attitude import ANGLES, M321
from .geometry.camera import Intrinsics, cam_to_pixel, pixel_to_cam
from .geometry.geodesy import M_ned_ecef, enu_cov_to_ecef, geodetic_to_ecef

__all__ = ["common_mode_names", "SWEEP_POINTS", "LIMITS", "fov_table", "gps_sigma_m",
           "recommended_distance_m", "grid_shape", "grid_directions", "layout_observations", "predict_sigma",
           "plan", "format_plan", "planning_inputs", "sweep", "variance_shares", "dominance_map",
           "common_mode_split", "target_layout"]

#: point counts of the sweeps and the dominance map (counts with a near-rectangular grid)
SWEEP_POINTS = (4, 6, 8, 9, 12, 15, 20, 24, 30, 40, 60, 100)
#: the site and parked attitude of a planned layout (they barely matter: level aircraft, mid-latitude)
_SITE = (np.radians(45.0), 0.0, 100.0)
_ATTITUDE_RAD = np.zeros(3)


def common_mode_names() -> tuple[str, ...]:
    """The error model's sources common to every point (camera or session scope)."""
    return tuple(s.name for s in common_sources())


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


def _pair(x) -> tuple[float, float]:
    """(horizontal, vertical) of a scalar or a pair."""
    a = np.atleast_1d(np.asarray(x, float))
    return (float(a[0]), float(a[-1]))


def _cov_enu_to_ecef(sigma_hv, lat, lon) -> np.ndarray:
    h, v = _pair(sigma_hv)
    return enu_cov_to_ecef(np.diag([h * h, h * h, v * v]), lat, lon)


@lru_cache(maxsize=256)
def _layout(hfov_deg, vfov_deg, ifov_deg, distance_m, n_points, spread, nominal_ypr_deg, sources):
    """(observations with no errors, M_cam_body, Jacobians) of a planned layout (cached; ``sources``: the
    names of the error model's sources, part of the key)."""
    f = 1.0 / np.radians(ifov_deg)
    w, h = 2 * f * np.tan(np.radians(hfov_deg) / 2), 2 * f * np.tan(np.radians(vfov_deg) / 2)
    intr = Intrinsics(int(np.ceil(w)), int(np.ceil(h)), np.array([[f, 0, (w - 1) / 2], [0, f, (h - 1) / 2], [0, 0, 1]]),
                      np.zeros(5))
    uv = cam_to_pixel(grid_directions(n_points, hfov_deg, vfov_deg, spread), intr)
    b = pixel_to_cam(uv, intr)                                  # the measured directions, as a session's
    M = M321(*np.radians(nominal_ypr_deg))
    lat, lon, hgt = _SITE
    cam = geodetic_to_ecef(lat, lon, hgt)
    r_cam = distance_m * b / b[:, :1]                           # on the plane x_cam = distance
    M_ecef_body = (M321(*_ATTITUDE_RAD) @ M_ned_ecef(lat, lon)).T
    target = cam + r_cam @ M @ M_ecef_body.T
    n = len(b)
    obs = CameraObservations(
        camera_id="plan", acquisition_ids=tuple(str(i) for i in range(n)), uv_px=uv, b_cam=b, target_ecef_m=target,
        target_cov_ecef_m2=np.zeros((n, 3, 3)), camera_ecef_m=cam, camera_cov_ecef_m2=np.zeros((3, 3)),
        ypr_body_ned_rad=np.tile(_ATTITUDE_RAD, (n, 1)), ypr_noise_sigma_rad=np.zeros((n, 3)), lat_rad=lat,
        lon_rad=lon, intrinsics=intr)
    return obs, M, jacobians(obs, M)


def layout_observations(*, hfov_deg, vfov_deg, ifov_deg, distance_m, points, gps_sigma_m, pixel_sigma_px=0.5,
                        camera_sigma_m=None, ahrs_sigma_deg=(0.1, 0.1, 0.1), ahrs_noise_sigma_deg=(0.0, 0.0, 0.0),
                        declination_sigma_deg=0.0, spread=0.8, nominal_ypr_deg=(0.0, 0.0, 0.0)):
    """(CameraObservations, M_cam_body, Jacobians) of a planned layout with the given error sizes:
    ``gps_sigma_m`` and ``camera_sigma_m`` are a scalar or (horizontal, vertical) 1-sigma per axis (m);
    ``camera_sigma_m`` None = ``gps_sigma_m``; ``ahrs_sigma_deg`` a scalar or (yaw, pitch, roll)."""
    obs, M, J = _layout(float(hfov_deg), float(vfov_deg), float(ifov_deg), float(distance_m), int(points),
                        float(spread), tuple(float(a) for a in nominal_ypr_deg), source_names())
    n = obs.n
    cam = gps_sigma_m if camera_sigma_m is None else camera_sigma_m
    obs = replace(obs, target_cov_ecef_m2=np.broadcast_to(_cov_enu_to_ecef(gps_sigma_m, obs.lat_rad, obs.lon_rad),
                                                          (n, 3, 3)),
                  camera_cov_ecef_m2=_cov_enu_to_ecef(cam, obs.lat_rad, obs.lon_rad),
                  ypr_noise_sigma_rad=np.tile(np.radians(np.broadcast_to(ahrs_noise_sigma_deg, (3,))), (n, 1)),
                  ahrs_bias_sigma_deg=tuple(np.broadcast_to(np.asarray(ahrs_sigma_deg, float), (3,)).tolist()),
                  declination_sigma_deg=float(declination_sigma_deg), pixel_sigma_px=float(pixel_sigma_px))
    return obs, M, J


def predict_sigma(*, hfov_deg, vfov_deg, ifov_deg, distances_m, points=(15,), gps_sigma_m, pixel_sigma_px=0.5,
                  camera_sigma_m=None, ahrs_sigma_deg=(0.1, 0.1, 0.1), ahrs_noise_sigma_deg=(0.0, 0.0, 0.0),
                  declination_sigma_deg=0.0, spread=0.8, nominal_ypr_deg=(0.0, 0.0, 0.0)) -> list[dict]:
    """Predicted 1-sigma (deg) of yaw, pitch, roll for every (points, distance), points-major, with the
    per-source split (``sigma_by_source_deg``: {source: [yaw, pitch, roll]}, the error model's sources) and
    the dominant source (largest variance summed over the three angles)."""
    rows = []
    for n in np.atleast_1d(points):
        for dist in np.atleast_1d(distances_m):
            obs, _, J = layout_observations(
                hfov_deg=hfov_deg, vfov_deg=vfov_deg, ifov_deg=ifov_deg, distance_m=dist, points=int(n),
                gps_sigma_m=gps_sigma_m, pixel_sigma_px=pixel_sigma_px, camera_sigma_m=camera_sigma_m,
                ahrs_sigma_deg=ahrs_sigma_deg, ahrs_noise_sigma_deg=ahrs_noise_sigma_deg,
                declination_sigma_deg=declination_sigma_deg, spread=spread, nominal_ypr_deg=nominal_ypr_deg)
            C = source_covariances(obs)
            var = {k: np.clip(np.diag(J[k] @ C[k] @ J[k].T), 0.0, None) for k in source_names()}
            total = np.degrees(np.sqrt(sum(var.values())))
            rows.append({
                "distance_m": float(dist), "points": int(n),
                **{f"sigma_{a}_deg": float(total[j]) for j, a in enumerate(ANGLES)},
                "dominant_source": max(var, key=lambda k: var[k].sum()),
                "sigma_by_source_deg": {k: np.degrees(np.sqrt(v)).tolist() for k, v in var.items()},
            })
    return rows


def plan(*, hfov_deg, vfov_deg, ifov_deg, gps_sigma_mm, gps_ppm, baseline_m=10.0, distances_m=(2, 4, 5, 10, 20),
         points=(15,), option_names: bool = False, **error_model) -> dict:
    """Everything ``boresight plan`` prints: ``{"rows", "recommended_distance_m", "gps_sigma_m",
    "gps_sigma_hv_m", "predicted"}``. The inputs are checked by :func:`planning_inputs` (``gps_sigma_mm``
    and ``camera_sigma_mm`` a scalar or (horizontal, vertical); the other keywords are its own)."""
    inp = planning_inputs(hfov_deg=hfov_deg, vfov_deg=vfov_deg, ifov_deg=ifov_deg, gps_sigma_mm=gps_sigma_mm,
                          gps_ppm=gps_ppm, baseline_m=baseline_m, distances_m=distances_m, points=points,
                          option_names=option_names, **error_model)
    return {
        "rows": fov_table(hfov_deg, vfov_deg, ifov_deg, inp["distances_m"]),
        "recommended_distance_m": inp["recommended_distance_m"],
        "gps_sigma_m": inp["gps_sigma_m"], "gps_sigma_hv_m": list(inp["gps_sigma_hv_m"]),
        "predicted": predict_sigma(**inp["model"], distances_m=inp["distances_m"], points=inp["points"]),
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


# ------------------------------------------------------------------------------------------ inputs

#: bounds of every planning input: name -> (lo, hi, lo_open, unit, max count of values)
LIMITS = {
    "hfov_deg": (0.0, 180.0, True, "deg", 1), "vfov_deg": (0.0, 180.0, True, "deg", 1),
    "ifov_deg": (0.0, 10.0, True, "deg", 1), "gps_sigma_mm": (0.0, 1000.0, False, "mm", 2),
    "gps_ppm": (0.0, 1000.0, False, "ppm", 1), "baseline_m": (0.0, 100_000.0, False, "m", 1),
    "ahrs_sigma_deg": (0.0, 10.0, False, "deg", 3), "pixel_sigma_px": (0.0, 100.0, False, "px", 1),
    "declination_sigma_deg": (0.0, 30.0, False, "deg", 1), "camera_sigma_mm": (0.0, 1000.0, False, "mm", 2),
    "distances_m": (0.0, 1000.0, True, "m", 100), "points": (QualitySpec().min_points, 1000, False, "", 50),
    "spread": (0.0, 1.0, True, "", 1),
}


def planning_inputs(*, hfov_deg, vfov_deg, ifov_deg, gps_sigma_mm, gps_ppm, baseline_m=10.0,
                    ahrs_sigma_deg=0.1, pixel_sigma_px=0.5, declination_sigma_deg=0.0, camera_sigma_mm=None,
                    distances_m=(2, 4, 5, 10, 20), points=(15,), spread=0.8, option_names: bool = False) -> dict:
    """The planning inputs checked against :data:`LIMITS` (``InputError`` naming the parameter, or the
    command-line option when ``option_names``) and turned into ``{"model": predict_sigma keywords without
    distances/points, "distances_m", "points", "gps_sigma_m", "recommended_distance_m", "ahrs_sigma_deg"}``."""
    given = dict(hfov_deg=hfov_deg, vfov_deg=vfov_deg, ifov_deg=ifov_deg, gps_sigma_mm=gps_sigma_mm, gps_ppm=gps_ppm,
                 baseline_m=baseline_m, ahrs_sigma_deg=ahrs_sigma_deg, pixel_sigma_px=pixel_sigma_px,
                 declination_sigma_deg=declination_sigma_deg, camera_sigma_mm=camera_sigma_mm,
                 distances_m=distances_m, points=points, spread=spread)
    checked = {}
    for name, value in given.items():
        if value is None:
            checked[name] = None
            continue
        lo, hi, lo_open, unit, count = LIMITS[name]
        field = "--" + name.replace("_", "-") if option_names else name
        try:
            v = np.atleast_1d(np.asarray(value, dtype=float)).ravel()
        except (TypeError, ValueError):
            raise InputError(f"expected numbers, got {value!r}", field=field) from None
        allowed = (1, 3) if name == "ahrs_sigma_deg" else range(1, count + 1)
        if v.size not in allowed:
            want = "1 or 3" if name == "ahrs_sigma_deg" else f"1 to {count}"
            raise InputError(f"expected {want} values, got {v.size}", field=field)
        bad = ~np.isfinite(v) | (v < lo) | (v > hi) | ((v == lo) if lo_open else False)
        if name == "points":
            bad |= v != np.round(v)
        if bad.any():
            what = "whole numbers" if name == "points" else "numbers"
            raise InputError(f"{value!r}: expected {what} in {'(' if lo_open else '['}{lo:g}, {hi:g}]"
                             + (f" {unit}" if unit else ""), field=field)
        checked[name] = v
    h_mm, v_mm = _pair(checked["gps_sigma_mm"])
    hv = (gps_sigma_m(h_mm, float(checked["gps_ppm"][0]), float(checked["baseline_m"][0])),
          gps_sigma_m(v_mm, float(checked["gps_ppm"][0]), float(checked["baseline_m"][0])))
    sigma = float(np.sqrt((hv[0] ** 2 + hv[1] ** 2) / 2))
    if sigma <= 0:
        raise InputError("the GPS rms is zero: give gps_sigma_mm or gps_ppm > 0",
                         field="--gps-sigma-mm" if option_names else "gps_sigma_mm")
    ahrs3 = tuple(np.broadcast_to(checked["ahrs_sigma_deg"], (3,)).astype(float).tolist())
    cam = None if checked["camera_sigma_mm"] is None else tuple(1e-3 * x for x in _pair(checked["camera_sigma_mm"]))
    model = dict(hfov_deg=float(hfov_deg), vfov_deg=float(vfov_deg), ifov_deg=float(ifov_deg), gps_sigma_m=hv,
                 pixel_sigma_px=float(checked["pixel_sigma_px"][0]), camera_sigma_m=cam, ahrs_sigma_deg=ahrs3,
                 declination_sigma_deg=float(checked["declination_sigma_deg"][0]), spread=float(checked["spread"][0]))
    return {"model": model, "distances_m": checked["distances_m"].tolist(),
            "points": [int(p) for p in checked["points"]], "gps_sigma_m": sigma, "gps_sigma_hv_m": hv,
            "recommended_distance_m": float(recommended_distance_m(sigma, ifov_deg)), "ahrs_sigma_deg": ahrs3}


# ------------------------------------------------------------------------------------------------
# planning sweeps, dominance, layout (drawn by boresight.reports.planning_report)

def _collect(rows) -> dict:
    """predict_sigma rows -> total (V, 3) and per-source (V, 3) sigma, deg, columns yaw, pitch, roll."""
    return {"total_deg": np.array([[r[f"sigma_{a}_deg"] for a in ANGLES] for r in rows]),
            "by_source_deg": {k: np.array([r["sigma_by_source_deg"][k] for r in rows])
                              for k in rows[0]["sigma_by_source_deg"]},
            "dominant": [r["dominant_source"] for r in rows]}


def sweep(model: dict, name: str, values, *, distance_m: float, points: int) -> dict:
    """Predicted 1-sigma when one input varies and the others stay at ``model`` (keywords of
    :func:`predict_sigma` without distances/points), at ``distance_m`` and ``points`` unless the varied
    input is one of them. ``name``: ``distance_m``, ``points``, ``gps_sigma_m`` (m, horizontal; the vertical
    keeps its ratio and the camera survey follows when ``model["camera_sigma_m"]`` is None),
    ``ahrs_sigma_deg`` (same on every axis), ``pixel_sigma_px`` or ``spread``. Returns ``{"name", "values",
    "total_deg" (V, 3), "by_source_deg" {source: (V, 3)}, "dominant"}``; columns yaw, pitch, roll."""
    values = list(np.atleast_1d(values))
    if name == "distance_m":
        rows = predict_sigma(**model, distances_m=values, points=(int(points),))
    elif name == "points":
        rows = predict_sigma(**model, distances_m=[distance_m], points=[int(v) for v in values])
    elif name in ("gps_sigma_m", "ahrs_sigma_deg", "pixel_sigma_px", "spread"):
        h, v = _pair(model["gps_sigma_m"])
        scale = (lambda x: (x, x * v / h)) if name == "gps_sigma_m" else float
        rows = [predict_sigma(**{**model, name: scale(float(x))}, distances_m=[distance_m], points=(int(points),))[0]
                for x in values]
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
    ``{"distances_m" (D,), "points" (P,), "dominant" (P, D) index into ``source_names()``, "total_deg" (P, D, 3)}``."""
    dist = np.asarray(distances_m, float)
    pts = [int(p) for p in points]
    c = _collect(predict_sigma(**model, distances_m=dist, points=pts))              # points-major
    names = source_names()
    dom = np.array([names.index(s) for s in c["dominant"]]).reshape(len(pts), len(dist))
    return {"distances_m": dist, "points": np.array(pts), "dominant": dom,
            "total_deg": c["total_deg"].reshape(len(pts), len(dist), 3)}


def common_mode_split(model: dict, distance_m: float, points) -> list[dict]:
    """Per point count: 1-sigma (deg, yaw pitch roll) of the per-point sources (target GPS, pixel, AHRS
    in-window noise: shrink like 1/sqrt(N)) and of the common-mode sources (camera survey, AHRS bias,
    declination, intrinsics: do not)."""
    out = []
    for n in points:
        by = _collect(predict_sigma(**model, distances_m=[distance_m], points=(int(n),)))["by_source_deg"]
        common = common_mode_names()
        per = np.sqrt(sum(v[0] ** 2 for k, v in by.items() if k not in common))
        com = np.sqrt(sum(v[0] ** 2 for k, v in by.items() if k in common))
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
