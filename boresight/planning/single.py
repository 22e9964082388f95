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
(:mod:`boresight.estimate.error_model`: one vocabulary of sources, the same chain) and the same estimator
(``weights``: "error-model", a solve's default, or "equal", the paper's q-method; :mod:`boresight.estimate.predict`),
so the prediction holds for any mounting (nadir included) and anisotropic RTK errors, and matches the analytic
sigma of a solved session of the same set-up (tests/test_planning.py: within 1 % per angle). The per-point
sources shrink like 1/sqrt(N) (target GPS also like 1/d); the common-mode ones (camera survey ~ 1/d, AHRS
bias, declination) do not. Angles in the output are degrees; the weighting and the Jacobians of each layout
are computed once per per-point error sizes and reused for every common-mode size.

The pod (several cameras, one layout) and the headings: :mod:`boresight.planning.pod`; the Monte Carlo and
posterior checks of the sweeps: :mod:`boresight.planning.checks`.
"""

from __future__ import annotations

from dataclasses import fields, replace
from functools import lru_cache

import numpy as np

from ..errors import InputError, quoted
from ..estimate.error_model import common_sources, source_names
from ..estimate.predict import FRAME_FILL, WEIGHTS, contributions, linearised
from ..formats.session_spec import ErrorSpec, QualitySpec
from ..geometry.attitude import ANGLES, M321
from ..geometry.camera import cam_to_pixel, pixel_to_cam
from .cameras import cameras_from_dicts
from .layout import grid_directions
from .model import hv_pair, planned_intrinsics, site_observations, three, with_errors
from .pod import headings_to_reach, plan_pod

__all__ = ["common_mode_names", "SWEEP_POINTS", "SWEEPS", "LIMITS", "fov_table", "rtk_sigma_m",
           "recommended_distance_m", "layout_observations", "predict_sigma",
           "plan", "planning_inputs", "varied", "sweep", "variance_shares", "dominance_map",
           "common_mode_split"]

#: the session's error sizes (``[errors]``): their defaults and bounds are the planner's
_E = ErrorSpec()
#: point counts of the sweeps and the dominance map (counts with a near-rectangular grid)
SWEEP_POINTS = (4, 6, 8, 9, 12, 15, 20, 24, 30, 40, 60, 100)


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


def rtk_sigma_m(gps_sigma_mm, gps_ppm, baseline_m=10.0) -> float:
    """RTK rms (m) of a position ``baseline_m`` from the base: ``A mm + B ppm * baseline``."""
    return gps_sigma_mm * 1e-3 + gps_ppm * 1e-6 * baseline_m


def recommended_distance_m(rtk_sigma_m_, ifov_deg) -> float:
    """Distance (m) where the GPS rms equals the linear size of one IFOV: ``sigma / IFOV_rad``."""
    return rtk_sigma_m_ / np.radians(ifov_deg)


@lru_cache(maxsize=64)
def _geometry(hfov_deg, vfov_deg, ifov_deg, distance_m, n_points, spread, nominal_ypr_deg):
    """(error-free observations, M_cam_body) of a planned layout (cached)."""
    intr = planned_intrinsics(hfov_deg, vfov_deg, ifov_deg)
    uv = cam_to_pixel(grid_directions(n_points, hfov_deg, vfov_deg, spread), intr)
    b = pixel_to_cam(uv, intr)                                  # the measured directions, as a session's
    M = M321(*np.radians(nominal_ypr_deg))
    r_body = (distance_m * b / b[:, :1]) @ M                    # on the plane x_cam = distance
    return site_observations("plan", [str(i) for i in range(len(b))], uv, intr, r_body), M


@lru_cache(maxsize=512)
def _layout(geometry, target_sigma_hv_m, ahrs_noise_sigma_deg, pixel_sigma_px, weights, sources):
    """(observations with the per-point errors and the estimator's weighting, M_cam_body, Jacobians) of a
    planned layout (cached: the weighting and the Jacobians depend on the geometry and the per-point error
    sizes only; ``sources``, the names of the error model's sources, is part of the key)."""
    obs, M = _geometry(*geometry)
    obs = with_errors(obs, target_sigma_m=target_sigma_hv_m, camera_sigma_m=0.0, pixel_sigma_px=pixel_sigma_px,
                      ahrs_noise_sigma_deg=ahrs_noise_sigma_deg)
    obs, J, _ = linearised(obs, M, weights)
    return obs, M, J


def layout_observations(*, hfov_deg, vfov_deg, ifov_deg, distance_m, points, target_sigma_m,
                        pixel_sigma_px=_E.pixel_sigma_px, camera_sigma_m=None,
                        ahrs_bias_sigma_deg=_E.ahrs_bias_sigma_deg, ahrs_noise_sigma_deg=(0.0, 0.0, 0.0),
                        declination_sigma_deg=0.0, spread=FRAME_FILL, nominal_ypr_deg=(0.0, 0.0, 0.0),
                        weights="error-model"):
    """(CameraObservations, M_cam_body, Jacobians) of a planned layout with the given error sizes (see
    :func:`boresight.planning.model.with_errors`), weighted as a session solved with ``weights`` is
    (:func:`boresight.estimate.predict.weighted`; the Jacobians are that estimator's,
    :func:`boresight.estimate.predict.linear_jacobians`)."""
    geometry = (float(hfov_deg), float(vfov_deg), float(ifov_deg), float(distance_m), int(points), float(spread),
                tuple(float(a) for a in nominal_ypr_deg))
    common = with_errors(_geometry(*geometry)[0], target_sigma_m=target_sigma_m, camera_sigma_m=camera_sigma_m,
                         ahrs_bias_sigma_deg=ahrs_bias_sigma_deg, declination_sigma_deg=declination_sigma_deg)
    obs, M, J = _layout(geometry, hv_pair(target_sigma_m), tuple(three(ahrs_noise_sigma_deg).tolist()),
                        float(pixel_sigma_px), weights, source_names())
    obs = replace(obs, **{k: getattr(common, k) for k in ("camera_cov_ecef_m2", "ahrs_bias_sigma_deg",
                                                          "declination_sigma_deg")})
    return obs, M, J


def predict_sigma(*, hfov_deg, vfov_deg, ifov_deg, distances_m, points=(15,), target_sigma_m,
                  pixel_sigma_px=_E.pixel_sigma_px, camera_sigma_m=None,
                  ahrs_bias_sigma_deg=_E.ahrs_bias_sigma_deg, ahrs_noise_sigma_deg=(0.0, 0.0, 0.0),
                  declination_sigma_deg=0.0, spread=FRAME_FILL, nominal_ypr_deg=(0.0, 0.0, 0.0),
                  weights="error-model") -> list[dict]:
    """Predicted 1-sigma (deg) of yaw, pitch, roll for every (points, distance), points-major, with the
    per-source split (``sigma_by_source_deg``: {source: [yaw, pitch, roll]}, the error model's sources) and
    the dominant source (largest variance summed over the three angles); the estimator of a session solved
    with ``[solve] weights`` = ``weights``."""
    rows = []
    for n in np.atleast_1d(points):
        for dist in np.atleast_1d(distances_m):
            obs, _, J = layout_observations(
                hfov_deg=hfov_deg, vfov_deg=vfov_deg, ifov_deg=ifov_deg, distance_m=dist, points=int(n),
                target_sigma_m=target_sigma_m, pixel_sigma_px=pixel_sigma_px, camera_sigma_m=camera_sigma_m,
                ahrs_bias_sigma_deg=ahrs_bias_sigma_deg, ahrs_noise_sigma_deg=ahrs_noise_sigma_deg,
                declination_sigma_deg=declination_sigma_deg, spread=spread, nominal_ypr_deg=nominal_ypr_deg,
                weights=weights)
            parts = contributions(obs, J)
            var = {k: np.clip(np.diag(parts[k]), 0.0, None) for k in source_names()}
            total = np.degrees(np.sqrt(sum(var.values())))
            rows.append({
                "distance_m": float(dist), "points": int(n),
                **{f"sigma_{a}_deg": float(total[j]) for j, a in enumerate(ANGLES)},
                "dominant_source": max(var, key=lambda k: var[k].sum()),
                "sigma_by_source_deg": {k: np.degrees(np.sqrt(v)).tolist() for k, v in var.items()},
            })
    return rows


def plan(*, hfov_deg, vfov_deg, ifov_deg, gps_sigma_mm, gps_ppm, baseline_m=10.0, distances_m=(2, 4, 5, 10, 20),
         points=(15,), **inputs) -> dict:
    """Everything ``boresight plan`` prints: ``{"hfov_deg", "vfov_deg", "ifov_deg", "rows",
    "recommended_distance_m", "target_sigma_m" (the RTK rms across a level line of sight), "target_sigma_hv_m",
    "weights", "predicted", "pod", "headings"}``. The inputs are checked by
    :func:`planning_inputs` (``gps_sigma_mm`` and ``camera_sigma_mm`` a scalar or (horizontal, vertical); the
    other keywords are its own). ``pod``: with ``cameras``, :func:`boresight.planning.pod.plan_pod` at
    ``layout_distance_m`` (default the recommended distance) with the first of ``points``, else None;
    ``headings``: with ``required_yaw_sigma_deg``, the sessions on different headings that reach it in yaw
    (:func:`boresight.planning.pod.headings_to_reach`; per pod camera, or of this camera's layout), else None."""
    inp = planning_inputs(hfov_deg=hfov_deg, vfov_deg=vfov_deg, ifov_deg=ifov_deg, gps_sigma_mm=gps_sigma_mm,
                          gps_ppm=gps_ppm, baseline_m=baseline_m, distances_m=distances_m, points=points, **inputs)
    out = {
        "hfov_deg": float(hfov_deg), "vfov_deg": float(vfov_deg), "ifov_deg": float(ifov_deg),
        "rows": fov_table(hfov_deg, vfov_deg, ifov_deg, inp["distances_m"]),
        "recommended_distance_m": inp["recommended_distance_m"],
        "target_sigma_m": inp["target_sigma_m"], "target_sigma_hv_m": list(inp["target_sigma_hv_m"]),
        "weights": inp["model"]["weights"],
        "predicted": predict_sigma(**inp["model"], distances_m=inp["distances_m"], points=inp["points"]),
        "pod": None, "headings": None,
    }
    d, n = inp["layout_distance_m"] or inp["recommended_distance_m"], inp["points"][0]
    target = inp["required_yaw_sigma_deg"]
    if inp["cameras"] is None and target is None:
        return out
    if inp["cameras"] is not None:
        if inp["hangar"] is not None:                  # in a hangar the predicted sigma chooses the distance
            d = inp["layout_distance_m"]
            out["hangar"] = inp["hangar"].to_dict()
        out["pod"] = plan_pod(inp["cameras"], inp["model"], distance_m=d, points=n, required_yaw_sigma_deg=target,
                              target_diameter_m=inp["target_diameter_m"], hangar=inp["hangar"],
                              M_ned_body=inp["M_ned_body"])
        if target is not None:
            out["headings"] = [{"id": c["id"], "headings": c["headings"]} for c in out["pod"]["cameras"]]
    else:
        obs, _, J = layout_observations(**inp["model"], distance_m=d, points=n)
        out["headings"] = [{"id": "camera", "distance_m": d, "points": n,
                            "headings": headings_to_reach(obs, J, target)}]
    return out


# ------------------------------------------------------------------------------------------ inputs

def _spec_bounds(key: str, count: int) -> tuple:
    m = next(f for f in fields(ErrorSpec) if f.name == key).metadata
    return (float(m["lo"]), float(m["hi"]), bool(m["lo_open"]), m["unit"], count)


#: bounds of every planning input: name -> (lo, hi, lo_open, unit, max count of values)
LIMITS = {
    "hfov_deg": (0.0, 180.0, True, "deg", 1), "vfov_deg": (0.0, 180.0, True, "deg", 1),
    "ifov_deg": (0.0, 10.0, True, "deg", 1), "gps_sigma_mm": (0.0, 1000.0, False, "mm", 2),
    "gps_ppm": (0.0, 1000.0, False, "ppm", 1), "baseline_m": (0.0, 100_000.0, False, "m", 1),
    **{key: _spec_bounds(key, count) for key, count in (("ahrs_bias_sigma_deg", 3), ("pixel_sigma_px", 1),
                                                         ("declination_sigma_deg", 1))},
    "camera_sigma_mm": (0.0, 1000.0, False, "mm", 2),
    "distances_m": (0.0, 1000.0, True, "m", 100), "points": (QualitySpec().min_points, 1000, False, "", 50),
    "spread": (0.0, 1.0, True, "", 1), "ahrs_noise_sigma_deg": (0.0, 10.0, False, "deg", 3),
    "required_yaw_sigma_deg": (0.0, 90.0, True, "deg", 1), "layout_distance_m": (0.0, 1000.0, True, "m", 1),
    "target_diameter_m": (0.0, 5.0, True, "m", 1),
    "mc_trials": (0, 1_000_000, False, "", 1), "posterior_steps": (0, 1_000_000, False, "", 1),
}
_WHOLE = ("points", "mc_trials", "posterior_steps")       # whole numbers
_TRIPLES = ("ahrs_bias_sigma_deg", "ahrs_noise_sigma_deg")      # one value (every axis) or heading, pitch, roll
_HI_OPEN = ("hfov_deg", "vfov_deg")                         # a FOV of 180 deg has no finite width


def _checked(name, value) -> np.ndarray:
    """``value`` as a flat float array, checked against ``LIMITS[name]`` (``InputError`` naming the input)."""
    lo, hi, lo_open, unit, count = LIMITS[name]
    field = name
    try:
        v = np.atleast_1d(np.asarray(value, dtype=float)).ravel()
    except (TypeError, ValueError):
        raise InputError(f"expected numbers, got {quoted(value)}", field=field) from None
    allowed = (1, 3) if name in _TRIPLES else range(1, count + 1)
    if v.size not in allowed:
        want = "1 or 3" if name in _TRIPLES else f"1 to {count}"
        raise InputError(f"expected {want} values, got {v.size}", field=field)
    bad = ~np.isfinite(v) | (v < lo) | (v > hi) | ((v == lo) if lo_open else False) | (
        (v == hi) if name in _HI_OPEN else False)
    if name in _WHOLE:
        bad |= v != np.round(v)
    if bad.any():
        what = "whole numbers" if name in _WHOLE else "numbers"
        raise InputError(f"{quoted(value)}: expected {what} in {'(' if lo_open else '['}{lo:g}, {hi:g}"
                         f"{')' if name in _HI_OPEN else ']'}"
                         + (f" {unit}" if unit else ""), field=field)
    return v


def planning_inputs(*, hfov_deg, vfov_deg, ifov_deg, gps_sigma_mm, gps_ppm, baseline_m=10.0,
                    ahrs_bias_sigma_deg=_E.ahrs_bias_sigma_deg, pixel_sigma_px=_E.pixel_sigma_px,
                    declination_sigma_deg=0.0, camera_sigma_mm=None,
                    distances_m=(2, 4, 5, 10, 20), points=(15,), spread=FRAME_FILL, ahrs_noise_sigma_deg=0.0,
                    weights="error-model", cameras=None, layout_distance_m=None, required_yaw_sigma_deg=None,
                    target_diameter_m=None, mc_trials=2000, posterior_steps=1000, hangar=None,
                    level_ypr_deg=None) -> dict:
    """The planning inputs checked against :data:`LIMITS` (``InputError`` naming the parameter: the command
    line names its option, :func:`boresight.cli.plan_inputs.option_of`) and turned into ``{"model":
    predict_sigma keywords without distances/points, "distances_m", "points", "target_sigma_m",
    "target_sigma_hv_m", "recommended_distance_m", "ahrs_bias_sigma_deg", "cameras", "layout_distance_m",
    "required_yaw_sigma_deg", "target_diameter_m", "mc_trials", "posterior_steps"}``.
    ``ahrs_bias_sigma_deg`` is the AHRS bias, ``ahrs_noise_sigma_deg`` the noise of a window's mean AHRS angles
    (per-sample sd / sqrt(samples)); ``weights`` the estimator (``[solve] weights``); ``cameras``: the pod
    (dicts of :meth:`boresight.planning.cameras.PlanCamera.to_dict`, or None); ``layout_distance_m``: the pod
    layout's distance (None: the recommended one); ``required_yaw_sigma_deg``: the yaw 1-sigma the headings must
    reach; ``target_diameter_m``: the target disc the pod's cameras must hold in frame (the session's ``[target]
    diameter_m``; None: :data:`boresight.planning.pod.ANTENNA_DIAMETER_M`); ``mc_trials``, ``posterior_steps``:
    the report's Monte Carlo trials and emcee steps (0 = off); ``hangar``: the pod's hangar
    (:meth:`boresight.planning.hangar.Hangar.to_dict`'s keys, None: free space), ``level_ypr_deg``: the parked
    attitude that defines the local level frame (None: level)."""
    given = dict(hfov_deg=hfov_deg, vfov_deg=vfov_deg, ifov_deg=ifov_deg, gps_sigma_mm=gps_sigma_mm, gps_ppm=gps_ppm,
                 baseline_m=baseline_m, ahrs_bias_sigma_deg=ahrs_bias_sigma_deg, pixel_sigma_px=pixel_sigma_px,
                 declination_sigma_deg=declination_sigma_deg, camera_sigma_mm=camera_sigma_mm,
                 distances_m=distances_m, points=points, spread=spread, ahrs_noise_sigma_deg=ahrs_noise_sigma_deg,
                 layout_distance_m=layout_distance_m, required_yaw_sigma_deg=required_yaw_sigma_deg,
                 target_diameter_m=target_diameter_m, mc_trials=mc_trials,
                 posterior_steps=posterior_steps)
    checked = {name: None if value is None else _checked(name, value) for name, value in given.items()}
    if weights not in WEIGHTS:
        raise InputError(f"{quoted(weights)} is not one of {', '.join(WEIGHTS)}", field="weights")
    h_mm, v_mm = hv_pair(checked["gps_sigma_mm"])
    hv = (rtk_sigma_m(h_mm, float(checked["gps_ppm"][0]), float(checked["baseline_m"][0])),
          rtk_sigma_m(v_mm, float(checked["gps_ppm"][0]), float(checked["baseline_m"][0])))
    sigma = float(np.sqrt((hv[0] ** 2 + hv[1] ** 2) / 2))
    if sigma <= 0:
        raise InputError("the GPS rms is zero: give gps_sigma_mm or gps_ppm > 0", field="gps_sigma_mm")
    three = {k: tuple(np.broadcast_to(checked[k], (3,)).astype(float).tolist()) for k in _TRIPLES}
    cam = None if checked["camera_sigma_mm"] is None else tuple(1e-3 * x for x in hv_pair(checked["camera_sigma_mm"]))
    model = dict(hfov_deg=float(hfov_deg), vfov_deg=float(vfov_deg), ifov_deg=float(ifov_deg), target_sigma_m=hv,
                 pixel_sigma_px=float(checked["pixel_sigma_px"][0]), camera_sigma_m=cam,
                 ahrs_bias_sigma_deg=three["ahrs_bias_sigma_deg"], ahrs_noise_sigma_deg=three["ahrs_noise_sigma_deg"],
                 declination_sigma_deg=float(checked["declination_sigma_deg"][0]), spread=float(checked["spread"][0]),
                 weights=weights)
    if cameras is not None:
        cameras = cameras_from_dicts(cameras, field="cameras")
    scalar = {k: None if checked[k] is None else float(checked[k][0])
              for k in ("layout_distance_m", "required_yaw_sigma_deg", "target_diameter_m")}
    from .hangar import Hangar
    room = None if hangar is None else Hangar.from_dict(hangar)
    level = None if level_ypr_deg is None else M321(*np.radians(np.asarray(level_ypr_deg, float))).T
    return {"model": model, "distances_m": checked["distances_m"].tolist(), "hangar": room, "M_ned_body": level,
            "points": [int(p) for p in checked["points"]], "target_sigma_m": sigma, "target_sigma_hv_m": hv,
            "recommended_distance_m": float(recommended_distance_m(sigma, ifov_deg)),
            "ahrs_bias_sigma_deg": three["ahrs_bias_sigma_deg"], "cameras": cameras, **scalar,
            "mc_trials": int(checked["mc_trials"][0]), "posterior_steps": int(checked["posterior_steps"][0])}


# ------------------------------------------------------------------------------------------------
# planning sweeps, dominance, layout (drawn by boresight.reports.planning_report)

def _collect(rows) -> dict:
    """predict_sigma rows -> total (V, 3) and per-source (V, 3) sigma, deg, columns yaw, pitch, roll."""
    return {"total_deg": np.array([[r[f"sigma_{a}_deg"] for a in ANGLES] for r in rows]),
            "by_source_deg": {k: np.array([r["sigma_by_source_deg"][k] for r in rows])
                              for k in rows[0]["sigma_by_source_deg"]},
            "dominant": [r["dominant_source"] for r in rows]}


#: the inputs :func:`sweep` (and the Monte Carlo checks of :mod:`boresight.planning.checks`) can vary
SWEEPS = ("distance_m", "points", "target_sigma_m", "ahrs_bias_sigma_deg", "pixel_sigma_px", "spread")


def varied(model: dict, name: str, value, *, distance_m: float, points: int) -> tuple[dict, float, int]:
    """(model, distance_m, points) with the input ``name`` (one of :data:`SWEEPS`) set to ``value``:
    ``target_sigma_m`` is the horizontal RTK sigma (m; the vertical keeps its ratio, the camera survey follows
    when ``model["camera_sigma_m"]`` is None), ``ahrs_bias_sigma_deg`` the AHRS bias, the same on every axis."""
    if name == "distance_m":
        return model, float(value), int(points)
    if name == "points":
        return model, float(distance_m), int(value)
    if name == "target_sigma_m":
        h, v = hv_pair(model["target_sigma_m"])
        return {**model, name: (float(value), float(value) * v / h)}, float(distance_m), int(points)
    if name in ("ahrs_bias_sigma_deg", "pixel_sigma_px", "spread"):
        return {**model, name: float(value)}, float(distance_m), int(points)
    raise ValueError(f"cannot vary {quoted(name)} (one of {', '.join(SWEEPS)})")


def sweep(model: dict, name: str, values, *, distance_m: float, points: int) -> dict:
    """Predicted 1-sigma when one input varies and the others stay at ``model`` (keywords of
    :func:`predict_sigma` without distances/points), at ``distance_m`` and ``points`` unless the varied
    input is one of them (:func:`varied`). Returns ``{"name", "values", "total_deg" (V, 3), "by_source_deg"
    {source: (V, 3)}, "dominant"}``; columns yaw, pitch, roll."""
    values = list(np.atleast_1d(values))
    if name == "distance_m":
        rows = predict_sigma(**model, distances_m=values, points=(int(points),))
    elif name == "points":
        rows = predict_sigma(**model, distances_m=[distance_m], points=[int(v) for v in values])
    else:
        rows = []
        for x in values:
            m, d, n = varied(model, name, x, distance_m=distance_m, points=points)
            rows.append(predict_sigma(**m, distances_m=[d], points=(n,))[0])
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
