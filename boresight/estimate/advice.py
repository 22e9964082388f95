"""What would pass a failed check: actions, each with its predicted value (result.json
``verdict.checks[].advice``: ``[{"action", "predicted_deg"}]``).

For a failed 1-sigma check of one angle the session's own observations are propagated through the error
model with one input changed (:func:`boresight.estimate.predict.predicted_sigma_deg`, the planner's: the
solve's estimator linearised):

- the dominant source and its share of the angle's variance; ``predicted_deg``: the 1-sigma without it (the
  floor the other sources leave);
- for each source by share, the size it would need to pass (e.g. the camera survey 1-sigma in mm; the source's
  :class:`~boresight.estimate.error_model.Size`), when reducing it alone can pass; ``predicted_deg``: the
  1-sigma with that size;
- how many more points, spread over the frame (corners first, then edge midpoints,
  :func:`~boresight.estimate.predict.with_frame_points`) at the session's median target distance, the
  smallest number (up to :data:`MAX_EXTRA_POINTS`) that passes;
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

from ..geometry.attitude import ANGLES
from . import error_model as em
from .predict import FRAME_FILL, predicted_sigma_deg, weights_of, with_frame_points

__all__ = ["MAX_EXTRA_POINTS", "DISTANCE_FACTORS", "MAX_HEADINGS", "MARK_BASELINES_M", "MARK_BODY_SIGMA_M",
           "at_distance", "check_advice"]

MAX_EXTRA_POINTS = 40
DISTANCE_FACTORS = (1.25, 1.5, 2.0, 2.5, 3.0)
#: the most sessions on different headings advised
MAX_HEADINGS = 12
#: the reference marks' baselines assumed when advising them (m): nose-tail, wing tips
MARK_BASELINES_M = (10.0, 8.0)
#: the 1-sigma of a mark's body coordinates assumed (m: a drawing's tolerance, session.toml's default)
MARK_BODY_SIGMA_M = 0.001
_MARGIN = 0.999          # a size found to pass is chosen a little below the exact limit


def _distances_m(obs) -> np.ndarray:
    return np.linalg.norm(obs.target_ecef_m - obs.camera_ecef_m, axis=-1)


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
    obs, M, unc = cam.observations, cam.M_cam_body, cam.uncertainty
    j = ANGLES.index(angle)
    budget = {s: float(v[angle]) ** 2 for s, v in unc.error_budget_deg.items()}
    total = sum(budget.values())
    sources = {s.name: s for s in em.SOURCES}
    ranked = sorted(budget, key=budget.get, reverse=True)
    top = ranked[0]
    label = sources[top].label if top in sources else top
    out = [{"action": f"dominant source: {label} ({budget[top] / total:.0%} of the variance of {angle}); without it "
                      "the 1-sigma would be",
            "predicted_deg": float(np.sqrt(total - budget[top]))}]
    for name in ranked[:3]:
        rest = total - budget[name]
        if budget[name] / total < 0.1 or rest >= limit ** 2 or name not in sources or sources[name].size is None:
            continue
        size = sources[name].size
        now = size.of(obs)
        if now <= 0:
            continue
        new = _nice_below(_MARGIN * now * np.sqrt((limit ** 2 - rest) / budget[name]) * size.show) / size.show
        if new <= 0:
            continue
        pred = float(predicted_sigma_deg(sources[name].scaled(obs, new / now), M, weights_of(obs))[j])
        out.append({"action": f"{size.words} {now * size.show:.3g} -> {new * size.show:.3g} {size.unit}",
                    "predicted_deg": pred})
    out += _points_advice(obs, M, j, limit, weights_of(obs)) + _distance_advice(obs, M, j, limit)
    now_deg = float(predicted_sigma_deg(obs, M, weights_of(obs))[j])   # the session's, by the same linearisation
    out += _headings_advice(obs, M, j, limit, now_deg) + _marks_advice(obs, M, j, limit, now_deg)
    return out + _nothing_passes(out, limit)


def _headings_advice(obs, M, j: int, limit: float, now_deg: float) -> list[dict]:
    """Sessions on k different headings combined (``boresight combine``): the AHRS heading bias's part of the
    angle's variance (its heading column: the bias with its pitch and roll parts kept, heading set to 0,
    taken off) averages like 1 / k, the rest does not; the smallest k up to :data:`MAX_HEADINGS` that passes."""
    bias = np.asarray(obs.ahrs_bias_sigma_deg, float)
    if bias[0] <= 0:
        return []
    v = now_deg ** 2
    no_heading = replace(obs, ahrs_bias_sigma_deg=(0.0, bias[1], bias[2]))
    rest = float(predicted_sigma_deg(no_heading, M, weights_of(obs))[j]) ** 2
    v_h = max(v - rest, 0.0)
    if v_h < 0.1 * v:                              # the heading bias is not what holds this angle back
        return []
    if rest >= limit ** 2:
        return [{"action": "sessions on different headings combined (boresight combine) average the AHRS heading "
                           "bias, but not the rest: even many give", "predicted_deg": float(np.sqrt(rest))}]
    k = max(2, int(np.ceil(v_h / (limit ** 2 - rest) - 1e-9)))
    if k > MAX_HEADINGS:
        return [{"action": f"even {MAX_HEADINGS} sessions on different headings combined (boresight combine) do "
                           "not pass", "predicted_deg": float(np.sqrt(v_h / MAX_HEADINGS + rest))}]
    return [{"action": f"{k} sessions on different headings (spread over 360 deg), combined with boresight combine "
                       "(plan --required-yaw-sigma-deg plans them): the AHRS heading bias averages", "predicted_deg":
             float(np.sqrt(v_h / k + rest))}]


def _marks_advice(obs, M, j: int, limit: float, now_deg: float) -> list[dict]:
    """Reference marks surveyed on the airframe (session.toml ``[[marks]]``): the camera in the aircraft's own
    axes (result.json ``cameras[].datum``) carries the marks' attitude error instead of the AHRS bias, ~ sqrt(2)
    x the marks' RTK 1-sigma (the target's, with :data:`MARK_BODY_SIGMA_M`) over their baselines
    (:data:`MARK_BASELINES_M`: nose-tail for heading and pitch, wing tips for roll)."""
    if max(obs.ahrs_bias_sigma_deg) <= 0:
        return []
    rtk = em.source("target_gps").size.of(obs)             # the target's RTK 1-sigma (rms per axis), m
    s = np.hypot(rtk, MARK_BODY_SIGMA_M) * np.sqrt(2.0)
    long_m, wing_m = MARK_BASELINES_M
    marks = tuple(float(np.degrees(x)) for x in (s / long_m, s / long_m, s / wing_m))
    pred = float(predicted_sigma_deg(replace(obs, ahrs_bias_sigma_deg=marks), M, weights_of(obs))[j])
    if pred >= now_deg * 0.97:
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
    pred = {MAX_EXTRA_POINTS: float(predicted_sigma_deg(with_frame_points(obs, M, MAX_EXTRA_POINTS), M, weights)[j])}
    if pred[MAX_EXTRA_POINTS] > limit:
        return [{"action": f"even {MAX_EXTRA_POINTS} more points spread over the frame at {d:.1f} m do not pass",
                 "predicted_deg": pred[MAX_EXTRA_POINTS]}]
    lo, hi = 0, MAX_EXTRA_POINTS                          # lo fails (the session itself), hi passes
    while hi - lo > 1:
        mid = (lo + hi) // 2
        pred[mid] = float(predicted_sigma_deg(with_frame_points(obs, M, mid), M, weights)[j])
        lo, hi = (lo, mid) if pred[mid] <= limit else (mid, hi)
    return [{"action": f"{hi} more point{'s' if hi > 1 else ''} spread over the frame (corners first, then edge "
                       f"midpoints, {FRAME_FILL * 100:.0f} % of the frame) at {d:.1f} m", "predicted_deg": pred[hi]}]


def _distance_advice(obs, M, j: int, limit: float) -> list[dict]:
    d = float(np.median(_distances_m(obs)))
    preds = []
    for f in DISTANCE_FACTORS:
        preds.append(float(predicted_sigma_deg(at_distance(obs, f), M, weights_of(obs))[j]))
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
