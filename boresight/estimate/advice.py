"""What would pass a failed check: actions, each with its predicted value (result.json
``verdict.checks[].advice``: ``[{"action", "predicted_deg"}]``).

For a failed 1-sigma check of one angle the session's own observations are propagated through the error
model with one input changed (the planner's machinery: :func:`boresight.planning.model.weighted` and
:func:`~boresight.planning.model.linear_jacobians`, the solve's estimator linearised):

- the dominant source and its share of the angle's variance; ``predicted_deg``: the 1-sigma without it (the
  floor the other sources leave);
- for each source by share, the size it would need to pass (e.g. the camera survey 1-sigma in mm), when
  reducing it alone can pass; ``predicted_deg``: the 1-sigma with that size;
- how many more points, spread over the frame (corners first, then edge midpoints) at the session's median
  target distance, the smallest number (up to :data:`MAX_EXTRA_POINTS`) that passes;
- a larger distance: the same targets moved along their lines of sight, the smallest of :data:`DISTANCE_FACTORS`
  that passes;
- sessions on several headings combined: the fewest (up to :data:`MAX_HEADINGS`) over which the AHRS heading
  bias's part averages enough to pass;
- reference marks surveyed on the airframe: the camera in the aircraft's axes, the AHRS bias replaced by the
  marks' attitude error (assumed baselines :data:`MARK_BASELINES_M`);
- and, when no action reaches the limit, "no lever in reach passes" with the best any of them gives.

For ``rms_deg``: the point of the largest residual and the rms without it; for ``n_used`` and
``nominal_distance_deg``: the action, ``predicted_deg`` null. Angles in degrees at the edges.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..geometry.attitude import ANGLES, M321
from ..geometry.camera import pixel_to_cam
from ..geometry.geodesy import M_ned_ecef

__all__ = ["MAX_EXTRA_POINTS", "DISTANCE_FACTORS", "MAX_HEADINGS", "MARK_BASELINES_M", "MARK_BODY_SIGMA_M",
           "weights_of", "predict_sigma_deg", "scaled", "with_extra_points", "at_distance", "check_advice"]

MAX_EXTRA_POINTS = 40
DISTANCE_FACTORS = (1.25, 1.5, 2.0, 2.5, 3.0)
#: the most sessions on different headings advised
MAX_HEADINGS = 12
#: the reference marks' baselines assumed when advising them (m): nose-tail, wing tips
MARK_BASELINES_M = (10.0, 8.0)
#: the 1-sigma of a mark's body coordinates assumed (m: a drawing's tolerance, session.toml's default)
MARK_BODY_SIGMA_M = 0.001
_MARGIN = 0.999          # a size found to pass is chosen a little below the exact limit


def weights_of(obs) -> str:
    """The solve's estimator of ``obs``: ``"error-model"`` (it carries the GLS information) or ``"equal"``."""
    return "equal" if obs.information is None else "error-model"


def predict_sigma_deg(obs, M: np.ndarray, weights: str | None = None) -> np.ndarray:
    """(3,) predicted 1-sigma (deg) of yaw, pitch, roll of the camera solved from ``obs`` at ``M``: the solve's
    weighting (``weights``, default :func:`weights_of` ``obs``) re-derived for these error sizes, the estimator
    linearised (:func:`boresight.planning.model.linear_jacobians`)."""
    from ..planning.model import linear_jacobians, weighted
    from .error_model import source_covariances

    w = weighted(obs, M, weights or weights_of(obs))
    J, _ = linear_jacobians(w, M)
    C = source_covariances(w)
    cov = sum(J[k] @ C[k] @ J[k].T for k in J)
    return np.degrees(np.sqrt(np.diag(cov)))


#: per source: (words, unit, scale of the shown size, the observations' size as one number)
_SIZES = {
    "target_gps": ("target RTK 1-sigma (rms per axis)", "mm", 1e3,
                   lambda o: float(np.sqrt(np.mean(np.trace(o.target_cov_ecef_m2, axis1=1, axis2=2)) / 3))),
    "camera_gps": ("camera survey 1-sigma (rms per axis)", "mm", 1e3,
                   lambda o: float(np.sqrt(np.trace(o.camera_cov_ecef_m2) / 3))),
    "ahrs_bias": ("AHRS bias 1-sigma (largest of heading, pitch, roll)", "deg", 1.0,
                  lambda o: float(max(o.ahrs_bias_sigma_deg))),
    "ahrs_noise": ("AHRS window-mean noise (rms)", "deg", 1.0,
                   lambda o: float(np.degrees(np.sqrt(np.mean(o.ypr_noise_sigma_rad ** 2))))),
    "declination": ("declination 1-sigma", "deg", 1.0, lambda o: float(o.declination_sigma_deg)),
    "pixel": ("pixel extraction 1-sigma", "px", 1.0, lambda o: float(o.pixel_sigma_px)),
    "intrinsics": ("intrinsic calibration 1-sigma (fx)", "px", 1.0, lambda o: float(o.intrinsics_sigma[0])),
    "antenna_offset": ("camera antenna offset 1-sigma (largest axis)", "mm", 1e3,
                       lambda o: float(max(o.antenna_offset_sigma_m))),
    "phase_centre": ("target phase-centre 1-sigma", "mm", 1e3, lambda o: float(o.phase_centre_sigma_m)),
}


def scaled(obs, name: str, k: float):
    """``obs`` with source ``name``'s 1-sigma multiplied by ``k``."""
    if name == "target_gps":
        return replace(obs, target_cov_ecef_m2=obs.target_cov_ecef_m2 * k * k)
    if name == "camera_gps":
        return replace(obs, camera_cov_ecef_m2=obs.camera_cov_ecef_m2 * k * k)
    if name == "ahrs_bias":
        return replace(obs, ahrs_bias_sigma_deg=tuple(k * np.asarray(obs.ahrs_bias_sigma_deg, float)))
    if name == "ahrs_noise":
        return replace(obs, ypr_noise_sigma_rad=obs.ypr_noise_sigma_rad * k)
    if name == "declination":
        return replace(obs, declination_sigma_deg=obs.declination_sigma_deg * k)
    if name == "pixel":
        return replace(obs, pixel_sigma_px=obs.pixel_sigma_px * k)
    if name == "intrinsics":
        return replace(obs, intrinsics_sigma=np.asarray(obs.intrinsics_sigma, float) * k)
    if name == "antenna_offset":
        return replace(obs, antenna_offset_sigma_m=tuple(k * np.asarray(obs.antenna_offset_sigma_m, float)))
    if name == "phase_centre":
        return replace(obs, phase_centre_sigma_m=obs.phase_centre_sigma_m * k)
    raise KeyError(name)


def _frame_pixels(intr, n: int, spread: float = 0.9) -> np.ndarray:
    """(n, 2) pixels spread over the frame: the four corners, the four edge midpoints, the centre, repeated."""
    cx, cy = (intr.width - 1) / 2, (intr.height - 1) / 2
    hx, hy = spread * intr.width / 2, spread * intr.height / 2
    ring = [(-1, -1), (1, 1), (1, -1), (-1, 1), (0, -1), (0, 1), (-1, 0), (1, 0), (0, 0)]
    return np.array([(cx + a * hx, cy + b * hy) for a, b in (ring * (n // len(ring) + 1))[:n]], float)


def _distances_m(obs) -> np.ndarray:
    return np.linalg.norm(obs.target_ecef_m - obs.camera_ecef_m, axis=-1)


def with_extra_points(obs, M: np.ndarray, n: int):
    """``obs`` with ``n`` more points (:func:`_frame_pixels`) at the median target distance, each with the
    session's mean target covariance, attitude and window noise."""
    if n <= 0:
        return obs
    uv = _frame_pixels(obs.intrinsics, n)
    b = pixel_to_cam(uv, obs.intrinsics)
    ypr = np.mean(obs.ypr_body_ned_rad, axis=0)
    M_body_ecef = M321(*ypr) @ M_ned_ecef(obs.lat_rad, obs.lon_rad)
    r_body = (b @ M) * float(np.median(_distances_m(obs)))           # M^T b: the cam frame into the body frame
    target = obs.camera_ecef_m + r_body @ M_body_ecef
    return replace(obs, acquisition_ids=obs.acquisition_ids + tuple(f"+{k + 1}" for k in range(n)),
                   uv_px=np.concatenate([obs.uv_px, uv]), b_cam=np.concatenate([obs.b_cam, b]),
                   target_ecef_m=np.concatenate([obs.target_ecef_m, target]),
                   target_cov_ecef_m2=np.concatenate([obs.target_cov_ecef_m2,
                                                      np.tile(obs.target_cov_ecef_m2.mean(0), (n, 1, 1))]),
                   ypr_body_ned_rad=np.concatenate([obs.ypr_body_ned_rad, np.tile(ypr, (n, 1))]),
                   ypr_noise_sigma_rad=np.concatenate([obs.ypr_noise_sigma_rad,
                                                       np.tile(obs.ypr_noise_sigma_rad.mean(0), (n, 1))]),
                   weights=None, information=None)


def at_distance(obs, factor: float):
    """``obs`` with every target moved along its line of sight to ``factor`` times its distance."""
    return replace(obs, target_ecef_m=obs.camera_ecef_m + factor * (obs.target_ecef_m - obs.camera_ecef_m))


def _nice_below(x: float) -> float:
    """A round number <= x (two significant digits)."""
    if x <= 0:
        return 0.0
    step = 10 ** (np.floor(np.log10(x)) - 1)
    return float(np.floor(x / step) * step)


def _sigma_advice(cam, angle: str, limit: float) -> list[dict]:
    from .error_model import SOURCES

    obs, M, unc = cam.observations, cam.M_cam_body, cam.uncertainty
    j = ANGLES.index(angle)
    budget = {s: float(v[angle]) ** 2 for s, v in unc.error_budget_deg.items()}
    total = sum(budget.values())
    labels = {s.name: s.label for s in SOURCES}
    ranked = sorted(budget, key=budget.get, reverse=True)
    top = ranked[0]
    out = [{"action": f"dominant source: {labels.get(top, top)} ({budget[top] / total:.0%} of the variance of "
                      f"{angle}); without it the 1-sigma would be",
            "predicted_deg": float(np.sqrt(total - budget[top]))}]
    for name in ranked[:3]:
        rest = total - budget[name]
        if budget[name] / total < 0.1 or rest >= limit ** 2 or name not in _SIZES:
            continue
        words, unit, show, size = _SIZES[name]
        now = size(obs)
        if now <= 0:
            continue
        new = _nice_below(_MARGIN * now * np.sqrt((limit ** 2 - rest) / budget[name]) * show) / show
        if new <= 0:
            continue
        pred = float(predict_sigma_deg(scaled(obs, name, new / now), M)[j])
        out.append({"action": f"{words} {now * show:.3g} -> {new * show:.3g} {unit}", "predicted_deg": pred})
    out += _points_advice(obs, M, j, limit, weights_of(obs)) + _distance_advice(obs, M, j, limit)
    out += _headings_advice(obs, M, j, limit) + _marks_advice(obs, M, j, limit)
    return out + _nothing_passes(out, limit)


def _headings_advice(obs, M, j: int, limit: float) -> list[dict]:
    """Sessions on k different headings combined (``boresight combine``): the AHRS heading bias's part of the
    angle's variance (its heading column: the bias with its pitch and roll parts kept, heading set to 0,
    taken off) averages like 1 / k, the rest does not; the smallest k up to :data:`MAX_HEADINGS` that passes."""
    bias = np.asarray(obs.ahrs_bias_sigma_deg, float)
    if bias[0] <= 0:
        return []
    v = float(predict_sigma_deg(obs, M)[j]) ** 2
    rest = float(predict_sigma_deg(replace(obs, ahrs_bias_sigma_deg=(0.0, bias[1], bias[2])), M)[j]) ** 2
    v_h = max(v - rest, 0.0)
    if v_h < 0.1 * v:                              # the heading bias is not what holds this angle back
        return []
    if rest >= limit ** 2:
        return [{"action": f"sessions on different headings combined (boresight combine) average the AHRS heading "
                           f"bias, but not the rest: even many give", "predicted_deg": float(np.sqrt(rest))}]
    k = max(2, int(np.ceil(v_h / (limit ** 2 - rest) - 1e-9)))
    if k > MAX_HEADINGS:
        return [{"action": f"even {MAX_HEADINGS} sessions on different headings combined (boresight combine) do "
                           "not pass", "predicted_deg": float(np.sqrt(v_h / MAX_HEADINGS + rest))}]
    return [{"action": f"{k} sessions on different headings (spread over 360 deg), combined with boresight combine "
                       "(plan --target-sigma-deg plans them): the AHRS heading bias averages", "predicted_deg":
             float(np.sqrt(v_h / k + rest))}]


def _marks_advice(obs, M, j: int, limit: float) -> list[dict]:
    """Reference marks surveyed on the airframe (session.toml ``[[marks]]``): the camera in the aircraft's own
    axes (result.json ``cameras[].datum``) carries the marks' attitude error instead of the AHRS bias, ~ sqrt(2)
    x the marks' RTK 1-sigma (the target's, with :data:`MARK_BODY_SIGMA_M`) over their baselines
    (:data:`MARK_BASELINES_M`: nose-tail for heading and pitch, wing tips for roll)."""
    if max(obs.ahrs_bias_sigma_deg) <= 0:
        return []
    rtk = float(np.sqrt(np.mean(np.trace(obs.target_cov_ecef_m2, axis1=1, axis2=2)) / 3))
    s = np.hypot(rtk, MARK_BODY_SIGMA_M) * np.sqrt(2.0)
    long_m, wing_m = MARK_BASELINES_M
    marks = tuple(float(np.degrees(x)) for x in (s / long_m, s / long_m, s / wing_m))
    pred = float(predict_sigma_deg(replace(obs, ahrs_bias_sigma_deg=marks), M)[j])
    if pred >= float(predict_sigma_deg(obs, M)[j]) * 0.97:
        return []
    return [{"action": f"reference marks surveyed on the airframe (4 marks, {long_m:g} m nose-tail and {wing_m:g} m "
                       f"wing-tip baselines at RTK {rtk * 1e3:.1f} mm; session.toml [[marks]]): the camera in the "
                       "aircraft's axes, free of the AHRS bias", "predicted_deg": pred}]


def _nothing_passes(actions: list[dict], limit: float) -> list[dict]:
    """When no action offered reaches ``limit``: say so, with the best any of them reaches."""
    got = [a["predicted_deg"] for a in actions[1:] if a["predicted_deg"] is not None]
    if not got or min(got) <= limit:
        return []
    return [{"action": f"no lever in reach passes (limit {limit:g} deg): the floor is", "predicted_deg": min(got)}]


def _points_advice(obs, M, j: int, limit: float, weights: str) -> list[dict]:
    """The fewest extra points (up to MAX_EXTRA_POINTS, by bisection: more points never raise the 1-sigma)."""
    d = float(np.median(_distances_m(obs)))
    pred = {MAX_EXTRA_POINTS: float(predict_sigma_deg(with_extra_points(obs, M, MAX_EXTRA_POINTS), M, weights)[j])}
    if pred[MAX_EXTRA_POINTS] > limit:
        return [{"action": f"even {MAX_EXTRA_POINTS} more points spread over the frame at {d:.1f} m do not pass",
                 "predicted_deg": pred[MAX_EXTRA_POINTS]}]
    lo, hi = 0, MAX_EXTRA_POINTS                          # lo fails (the session itself), hi passes
    while hi - lo > 1:
        mid = (lo + hi) // 2
        pred[mid] = float(predict_sigma_deg(with_extra_points(obs, M, mid), M, weights)[j])
        lo, hi = (lo, mid) if pred[mid] <= limit else (mid, hi)
    return [{"action": f"{hi} more point{'s' if hi > 1 else ''} spread over the frame (corners first, then edge "
                       f"midpoints, 90 % of the frame) at {d:.1f} m", "predicted_deg": pred[hi]}]


def _distance_advice(obs, M, j: int, limit: float) -> list[dict]:
    d = float(np.median(_distances_m(obs)))
    preds = []
    for f in DISTANCE_FACTORS:
        preds.append(float(predict_sigma_deg(at_distance(obs, f), M)[j]))
        if preds[-1] <= limit:
            return [{"action": f"the targets at {f * d:.1f} m instead of {d:.1f} m (the same directions)",
                     "predicted_deg": preds[-1]}]
    f = DISTANCE_FACTORS[-1]
    return [{"action": f"a larger distance alone does not pass: at {f * d:.1f} m instead of {d:.1f} m",
             "predicted_deg": preds[-1]}]


def _rms_advice(cam) -> list[dict]:
    pts = cam.points[cam.points["used"].astype(bool)]
    if len(pts) < 2:
        return []
    r = pts["residual_deg"].to_numpy(float)
    worst = int(np.argmax(r))
    rest = np.delete(r, worst)
    return [{"action": f"re-check point {pts['acquisition'].iloc[worst]} (the largest residual, {r[worst]:.3f} deg): "
                       "the rms of the others", "predicted_deg": float(np.sqrt(np.mean(rest ** 2)))}]


def check_advice(check: dict, cam) -> list[dict]:
    """The advice for one failed check of camera ``cam`` (a :class:`~boresight.estimate.result.CameraResult`):
    ``[{"action", "predicted_deg"}]`` (module docstring); empty for a passed check."""
    if check["pass"]:
        return []
    name = check["name"]
    if name.startswith("sigma_") and cam.uncertainty is not None and check["value"] is not None:
        if cam.observations.estimate_position:
            return [{"action": "the camera position is estimated (6-DoF): no prediction for the rotation-only "
                               "planner", "predicted_deg": None}]
        return _sigma_advice(cam, name[len("sigma_"):-len("_deg")], float(check["limit"]))
    if name.startswith("sigma_"):
        return [{"action": "solve with the uncertainty (no 1-sigma was computed)", "predicted_deg": None}]
    if name == "rms_deg":
        return _rms_advice(cam)
    if name == "n_used":
        short = int(check["limit"]) - int(check["value"] or 0)
        return [{"action": f"{short} more usable point{'s' if short != 1 else ''} spread over the frame (see the "
                           "points not used and why)", "predicted_deg": None}]
    if name == "nominal_distance_deg":
        return [{"action": "check nominal_ypr_deg against the installation drawing, or the camera was re-mounted "
                           "(boresight compare with an earlier session)", "predicted_deg": None}]
    return []
