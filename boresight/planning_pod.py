"""Planning for the pod: one set of target positions for every camera, every camera's and every camera
pair's predicted 1-sigma, and how many headings reach a yaw 1-sigma.

**Cameras** (:class:`PlanCamera`): id, intrinsics (a session's intrinsics files, or a pinhole of the given
FOV and IFOV), nominal mounting ``M_cam_body = M321(nominal_ypr_deg)`` and ``[quality] min_points``. Every
projection centre is taken at one point, the body origin: session.toml v1 does not give the cameras'
positions, and their separation (decimetres) moves a target at 4 m by a degree or two in a neighbour's view,
which the frame margin absorbs.

**Layout** (:func:`pod_layout`). The cameras are taken widest first (FOV area ``tan(H/2) tan(V/2)``). The
widest, the *reference*, gets the single-camera layout: a regular grid of ``points`` positions over
``spread`` of its field of view on the plane at ``distance_m`` along its optical axis
(:func:`boresight.planning.grid_directions`). Each further camera keeps the positions it already sees
(inside its frame by the target disc plus :data:`MARGIN_PX`) when they are at least its ``min_points`` and
spread over its field of view (extent at least ``spread / 2`` of the frame each way, not on a line, the
solve's ``[quality]`` spread gates); otherwise its own grid of ``aim`` points at the same distance along its
axis is added, less the positions within :data:`DUPLICATE_STEP` grid steps of one it already sees. The
aim is ``max(min_points, 4, ceil(points sqrt(area / area_ref)))``: 8 for the paper's 24 x 18 deg IR camera
next to 15 points of its 48.6 x 37.6 deg visible ones. A narrow camera thus sees a subset, the widest
camera at least ``points``. Positions are numbered in the order one carries the target: each grid's image
rows top to bottom, walked as a snake.

**Prediction** (:func:`predict_pod`). Each camera's observations of the positions it sees (its pixels
through its intrinsics at the nominal mounting, the aircraft level at the planner's site) with the
planner's error sizes, weighted as a solve weights them, propagated together by
:func:`boresight.estimate.pod.pod_uncertainty`: a position is one acquisition for every camera that sees
it (its target GPS and AHRS window noise are one draw for all of them), the session's sources are shared
by all cameras, each camera has its own survey and pixel errors.

**Headings** (:func:`headings_to_reach`): sessions on k different headings, combined, reach a yaw 1-sigma
``sqrt(v_heading / k + v_rest)`` if the AHRS heading bias averages down like 1/sqrt(k) across headings
and nothing else does (a conservative reading: a constant bias in the body frame repeats in every session).
Angles in degrees at the edges, positions in metres (body frame: x nose, y right, z down).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .errors import InputError
from .estimate.align import point_spread_deg
from .estimate.error_model import source_covariances
from .estimate.pod import PodCamera, pod_uncertainty
from .formats.session_spec import ErrorSpec, QualitySpec, parse_table
from .geometry.attitude import ANGLES, M321
from .geometry.camera import Intrinsics, cam_to_pixel, pixel_to_cam
from .planning import grid_directions, grid_shape
from .planning_model import linear_jacobians, planned_intrinsics, site_observations, weighted, with_errors

__all__ = ["MARGIN_PX", "ANTENNA_DIAMETER_M", "DUPLICATE_STEP", "PlanCamera", "camera_from_fov",
           "cameras_from_dicts", "cameras_from_session", "plan_parameters", "camera_view", "pod_layout",
           "pod_cameras", "predict_pod", "plan_pod",
           "headings_to_reach", "format_pod", "format_headings"]

#: a target is seen when its disc (``ANTENNA_DIAMETER_M`` at its range) plus this margin is inside the frame
MARGIN_PX = 8.0
ANTENNA_DIAMETER_M = 0.15
#: a camera's grid position this close (in grid steps, both ways) to a position it already sees is not added
DUPLICATE_STEP = 0.4
_ID = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")
_YPR_BOUNDS = ((-180.0, 360.0, True), (-90.0, 90.0, False), (-180.0, 180.0, False))


@dataclass(frozen=True)
class PlanCamera:
    """One camera of the pod to plan for: ``intrinsics``, nominal mounting (deg), ``min_points`` and the
    1-sigma (m, body axes) of its antenna offset (``[[cameras]] antenna_offset_sigma_m``)."""

    id: str
    intrinsics: Intrinsics
    nominal_ypr_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    min_points: int = 3
    antenna_offset_sigma_m: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def M_cam_body(self) -> np.ndarray:
        return M321(*np.radians(self.nominal_ypr_deg))

    @property
    def area(self) -> float:
        """``tan(H/2) tan(V/2)`` of the undistorted pinhole (the FOV's size on a plane at unit distance / 4)."""
        i = self.intrinsics
        return float(i.width / (2 * i.K[0, 0]) * i.height / (2 * i.K[1, 1]))

    def to_dict(self) -> dict:
        """JSON-able form (the planning notebook's ``cameras`` parameter); :func:`cameras_from_dicts` reads it."""
        i = self.intrinsics
        return {"id": self.id, "width": int(i.width), "height": int(i.height), "K": np.asarray(i.K, float).tolist(),
                "dist": np.asarray(i.dist, float).tolist(), "nominal_ypr_deg": [float(a) for a in self.nominal_ypr_deg],
                "min_points": int(self.min_points),
                "antenna_offset_sigma_m": [float(s) for s in self.antenna_offset_sigma_m]}


def camera_from_fov(camera_id, hfov_deg, vfov_deg, ifov_deg, nominal_ypr_deg=(0.0, 0.0, 0.0),
                    min_points: int = 3) -> PlanCamera:
    """A distortion-free camera of the given FOV (deg) and IFOV (deg per pixel), principal point centred."""
    return PlanCamera(str(camera_id), planned_intrinsics(float(hfov_deg), float(vfov_deg), float(ifov_deg)),
                      tuple(float(a) for a in nominal_ypr_deg), int(min_points))


def _camera_id(cid, seen, fail) -> str:
    if not isinstance(cid, str) or not _ID.fullmatch(cid) or cid in ("id", "start", "end"):
        raise fail(f"{cid!r}: a camera id is letters, digits, '_', '.', '-' (and not id/start/end)")
    if cid in seen:
        raise fail(f"camera id {cid!r} used twice")
    return cid


def _ypr(v, fail) -> tuple[float, float, float]:
    a = np.asarray(v, float).ravel()
    if a.size != 3 or not np.all(np.isfinite(a)) or any(
            x < lo or x > hi or (lo_open and x == lo) for x, (lo, hi, lo_open) in zip(a, _YPR_BOUNDS)):
        raise fail(f"nominal_ypr_deg {list(np.ravel(v))!r}: expected yaw in (-180, 360], pitch in [-90, 90], "
                   "roll in [-180, 180] deg")
    return tuple(float(x) for x in a)


def cameras_from_dicts(items, field: str = "cameras") -> tuple[PlanCamera, ...]:
    """Cameras from dicts: :meth:`PlanCamera.to_dict`'s form (``width``, ``height``, ``K``, ``dist``) or
    ``{"id", "hfov_deg", "vfov_deg", "ifov_deg"}``, with optional ``nominal_ypr_deg`` (deg), ``min_points``,
    ``antenna_offset_sigma_m``. Anything wrong: ``InputError`` naming ``field`` and the camera."""
    if not isinstance(items, (list, tuple)) or not items:
        raise InputError("expected one or more cameras", field=field)
    out = []
    for k, d in enumerate(items):
        def fail(msg, k=k):
            return InputError(msg, field=f"{field}[{k}]")
        if isinstance(d, PlanCamera):
            d = d.to_dict()
        if not isinstance(d, dict):
            raise fail("expected a camera (a dict)")
        cid = _camera_id(d.get("id"), [c.id for c in out], fail)
        ypr = _ypr(d.get("nominal_ypr_deg", (0.0, 0.0, 0.0)), fail)
        mp = d.get("min_points", QualitySpec().min_points)
        if isinstance(mp, bool) or not isinstance(mp, (int, np.integer)) or not 2 <= mp <= 1_000_000:
            raise fail(f"min_points {mp!r}: expected a whole number in [2, 1000000]")
        try:
            sig = np.broadcast_to(np.asarray(d.get("antenna_offset_sigma_m", 0.0), float), (3,))
            if "hfov_deg" in d:
                h, v, i = (float(d[key]) for key in ("hfov_deg", "vfov_deg", "ifov_deg"))
                if not (0 < h < 180 and 0 < v < 180 and 0 < i <= 10):
                    raise ValueError
                intr = planned_intrinsics(h, v, i)
            else:
                K, dist = np.asarray(d["K"], float), np.asarray(d["dist"], float).ravel()
                w, ht = d["width"], d["height"]
                sizes_ok = all(isinstance(x, int) and 0 < x <= 100_000 for x in (w, ht))
                if (K.shape != (3, 3) or dist.shape != (5,) or not np.all(np.isfinite(K))
                        or not np.all(np.isfinite(dist)) or K[0, 0] <= 0 or K[1, 1] <= 0 or not sizes_ok):
                    raise ValueError
                intr = Intrinsics(w, ht, K, dist)
        except (KeyError, TypeError, ValueError):
            raise fail("expected width, height (px), K (3x3, fx, fy > 0), dist (5 numbers) or hfov_deg, vfov_deg in "
                       "(0, 180) and ifov_deg in (0, 10]") from None
        if not np.all(np.isfinite(sig)) or np.any(sig < 0) or np.any(sig > 1):
            raise fail("antenna_offset_sigma_m: expected numbers in [0, 1] m")
        out.append(PlanCamera(cid, intr, ypr, int(mp), tuple(float(s) for s in sig)))
    return tuple(out)


def cameras_from_session(path) -> tuple[tuple[PlanCamera, ...], dict]:
    """(cameras, error sizes) of a session folder or a session.toml, before the test: every ``[[cameras]]``
    ``id``, ``intrinsics`` (the file must exist), ``nominal_ypr_deg`` (required here: the layout depends on
    where each camera looks), ``antenna_offset_sigma_m`` and
    ``[quality] min_points``; the error sizes of ``[errors]`` as a solve reads them (its defaults for keys
    not given): ``{"ahrs_sigma_deg", "pixel_sigma_px", "declination_sigma_deg" (None: not given),
    "target_sigma_m", "camera_sigma_m" (None: not given)}``. Other tables and files are not read."""
    from .formats.intrinsics import read_intrinsics
    from .formats.paths import resolve_inside
    from .formats.textfile import read_regular_file
    from .formats.toml import parse_toml

    p = Path(path)
    toml_path = p / "session.toml" if p.is_dir() else p
    if not toml_path.is_file():
        raise InputError("neither a session folder (with session.toml) nor a session.toml", file=p)
    doc, T = parse_toml(toml_path, read_regular_file(toml_path, max_bytes=1_000_000, what="session.toml"))
    root = toml_path.parent
    cams_t = doc.get("cameras")
    if not isinstance(cams_t, list) or not cams_t or not all(isinstance(c, dict) for c in cams_t):
        raise T.error("must be one or more [[cameras]] tables", None, "cameras")
    quality = parse_table(T, T.table(doc, "quality", False), QualitySpec, "quality")
    errors = parse_table(T, T.table(doc, "errors", False), ErrorSpec, "errors")
    cameras = []
    for i, c in enumerate(cams_t):
        T.check_keys(c, ("id", "intrinsics", "position", "nominal_ypr_deg", "nominal_sigma_deg",
                         "antenna_offset_body_m", "antenna_offset_sigma_m"), ("id", "intrinsics"), "cameras", i)
        cid = _camera_id(T.string(c, "id", "cameras", index=i), [k.id for k in cameras],
                         lambda msg, i=i: T.error(msg, "cameras", "id", i))
        rel = T.string(c, "intrinsics", "cameras", index=i)
        full = resolve_inside(root, rel, file=toml_path, line=T.line_of("cameras", "intrinsics", i),
                              field=f"cameras[{i}].intrinsics")
        if not full.is_file():
            raise T.error(f"file {rel!r} not found in the session folder", "cameras", "intrinsics", i)
        ypr = T.triple(c, "nominal_ypr_deg", "cameras", _YPR_BOUNDS, None, i)
        if ypr is None:
            raise T.error("planning needs where the camera looks: give its nominal_ypr_deg", "cameras", None, i)
        one = c.get("antenna_offset_sigma_m")
        if isinstance(one, (int, float)) and not isinstance(one, bool):
            sigma = (T.number(c, "antenna_offset_sigma_m", "cameras", 0.0, 1.0, index=i),) * 3
        else:
            sigma = T.triple(c, "antenna_offset_sigma_m", "cameras", ((0, 1, False),) * 3, (0.0, 0.0, 0.0), i)
        cameras.append(PlanCamera(cid, read_intrinsics(full), ypr, quality.min_points, tuple(sigma)))
    return tuple(cameras), {"ahrs_sigma_deg": tuple(errors.ahrs_bias_sigma_deg),
                            "pixel_sigma_px": errors.pixel_sigma_px,
                            "declination_sigma_deg": errors.declination_sigma_deg,
                            "target_sigma_m": errors.target_sigma_m, "camera_sigma_m": errors.camera_sigma_m}


_DEFAULTS = {"ahrs_sigma_deg": [0.1], "pixel_sigma_px": 0.5, "declination_sigma_deg": 0.0, "camera_sigma_mm": None}


def _camera_option(values, k) -> PlanCamera:
    """``--camera ID H V IFOV [YAW PITCH ROLL]`` -> a pinhole camera."""
    if len(values) not in (4, 7):
        raise InputError(f"expected ID H V IFOV [YAW PITCH ROLL], got {' '.join(values)!r}", field="--camera")
    try:
        nums = [float(v) for v in values[1:]]
    except ValueError:
        raise InputError(f"expected numbers after the id, got {' '.join(values[1:])!r}", field="--camera") from None
    d = {"id": values[0], "hfov_deg": nums[0], "vfov_deg": nums[1], "ifov_deg": nums[2],
         "nominal_ypr_deg": nums[3:] or [0.0, 0.0, 0.0]}
    return cameras_from_dicts([d], field="--camera")[0]


def plan_parameters(*, fov_deg=None, ifov_deg=None, session=None, cameras=None, min_points=None, gps_sigma_mm=None,
                    gps_ppm=0.0, ahrs_sigma_deg=None, pixel_sigma_px=None, declination_sigma_deg=None,
                    camera_sigma_mm=None, **rest) -> dict:
    """The keywords of :func:`boresight.planning.plan` (and the planning notebook's parameters) from the
    command line's: one camera (``fov_deg`` (H, V), ``ifov_deg``) or a pod (``session``: a session folder or
    session.toml, :func:`cameras_from_session`; or ``cameras``: ``--camera`` value lists ``[ID, H, V, IFOV,
    (YAW, PITCH, ROLL)]``). An error size given here wins over the session's ``[errors]``, which wins over
    the planner's default; ``gps_sigma_mm`` may be omitted when ``[errors] target_sigma_m`` gives it;
    ``min_points`` overrides ``[quality] min_points``. The widest camera's FOV and IFOV are the plan's.
    ``rest`` (distances, points, ...) passes through."""
    given = {"ahrs_sigma_deg": ahrs_sigma_deg, "pixel_sigma_px": pixel_sigma_px,
             "declination_sigma_deg": declination_sigma_deg, "camera_sigma_mm": camera_sigma_mm}
    pod, errors = None, {}
    if session is not None and cameras:
        raise InputError("give --session or --camera, not both", field="--camera")
    if (session is not None or cameras) and (fov_deg is not None or ifov_deg is not None):
        raise InputError("give --fov-deg and --ifov-deg (one camera) or --session / --camera (a pod), not both",
                         field="--fov-deg")
    if session is not None:
        pod, errors = cameras_from_session(session)
    elif cameras:
        pod = tuple(_camera_option(list(v), k) for k, v in enumerate(cameras))
        cameras_from_dicts(pod, field="--camera")                         # ids unique
    elif fov_deg is None or ifov_deg is None:
        raise InputError("give --fov-deg H V and --ifov-deg (one camera), or --session / --camera (a pod)",
                         field="--fov-deg")
    if pod is not None and min_points is not None:
        pod = tuple(replace(c, min_points=int(min_points)) for c in pod)
    session_values = {"ahrs_sigma_deg": list(errors["ahrs_sigma_deg"]) if errors else None,
                      "pixel_sigma_px": errors.get("pixel_sigma_px"),
                      "declination_sigma_deg": errors.get("declination_sigma_deg"),
                      "camera_sigma_mm": (None if errors.get("camera_sigma_m") is None
                                          else 1e3 * errors["camera_sigma_m"])}
    values = {k: given[k] if given[k] is not None else session_values[k] if session_values[k] is not None
              else _DEFAULTS[k] for k in given}
    if gps_sigma_mm is None:
        if errors.get("target_sigma_m") is None:
            raise InputError("required (or [errors] target_sigma_m in the --session)", field="--gps-sigma-mm")
        gps_sigma_mm = [1e3 * errors["target_sigma_m"]]
    if pod is not None:
        widest = max(pod, key=lambda c: c.area)
        (h, v), i = widest.intrinsics.fov_deg, widest.intrinsics.ifov_deg
    else:
        (h, v), i = fov_deg, ifov_deg
    return {"hfov_deg": float(h), "vfov_deg": float(v), "ifov_deg": float(i), "gps_sigma_mm": list(gps_sigma_mm),
            "gps_ppm": float(gps_ppm), **values, **rest,
            "cameras": None if pod is None else [c.to_dict() for c in pod]}


# ----------------------------------------------------------------------------------------------- layout

def camera_view(cam: PlanCamera, target_body_m) -> tuple[np.ndarray, np.ndarray]:
    """(pixels (N, 2), seen (N,)) of body-frame positions (N, 3, m, from the projection centre) in ``cam``
    at its nominal mounting: seen = in front, within the undistorted FOV (x 1.05, no fold-back of the
    distortion far outside) and inside the frame by the target disc plus :data:`MARGIN_PX`."""
    intr = cam.intrinsics
    v = np.asarray(target_body_m, float).reshape(-1, 3) @ cam.M_cam_body.T
    rng = np.linalg.norm(v, axis=-1)
    b = v / rng[:, None]
    uv = cam_to_pixel(b, intr)
    with np.errstate(divide="ignore", invalid="ignore"):
        in_fov = ((b[:, 0] > 0) & (np.abs(b[:, 1] / b[:, 0]) < 1.05 * intr.width / 2 / intr.K[0, 0])
                  & (np.abs(b[:, 2] / b[:, 0]) < 1.05 * intr.height / 2 / intr.K[1, 1]))
        margin = MARGIN_PX + intr.K[0, 0] * ANTENNA_DIAMETER_M / 2 / rng
        inside = ((uv[:, 0] >= margin) & (uv[:, 0] <= intr.width - 1 - margin)
                  & (uv[:, 1] >= margin) & (uv[:, 1] <= intr.height - 1 - margin))
    return uv, in_fov & inside


def _spread_over(cam: PlanCamera, uv: np.ndarray, spread: float) -> bool:
    """The seen pixels cover ``spread / 2`` of the frame each way and pass the solve's spread gates."""
    if len(uv) < max(cam.min_points, 3):
        return False
    ext = (uv.max(0) - uv.min(0)) / np.array([cam.intrinsics.width, cam.intrinsics.height])
    along, across = point_spread_deg(pixel_to_cam(uv, cam.intrinsics))
    q = QualitySpec()
    return bool(np.all(ext >= spread / 2) and along >= q.min_point_spread_deg
                and across >= q.min_spread_ratio * along)


def _grid(cam: PlanCamera, n: int, distance_m: float, spread: float):
    """(body positions (n, 3) in the carrying order, tan coordinates (n, 2) in the cam frame, grid steps (2,))."""
    hfov, vfov = cam.intrinsics.fov_deg
    nx, ny = grid_shape(n, hfov, vfov)
    b = grid_directions(n, hfov, vfov, spread)                               # index ix * ny + iz
    order = [ix * ny + iz for iz in range(ny) for ix in (range(nx) if iz % 2 == 0 else range(nx - 1, -1, -1))]
    b = b[order]
    steps = np.array([2 * spread * np.tan(np.radians(hfov) / 2) / (nx - 1) if nx > 1 else np.inf,
                      2 * spread * np.tan(np.radians(vfov) / 2) / (ny - 1) if ny > 1 else np.inf])
    return (distance_m * b / b[:, :1]) @ cam.M_cam_body, b[:, 1:] / b[:, :1], steps


def _aim(cam: PlanCamera, ref: PlanCamera, points: int) -> int:
    return max(cam.min_points, 4, math.ceil(points * math.sqrt(cam.area / ref.area) - 1e-9))


def pod_layout(cameras, *, distance_m: float, points: int, spread: float = 0.8, aims: dict | None = None) -> dict:
    """One set of target positions for every camera (module docstring). ``aims``: {camera id: points of its
    grid} instead of the default aim. Returns ``{"reference_camera", "distance_m", "spread", "targets":
    [{"point", "designed_for", "distance_m", "azimuth_deg", "elevation_deg", "x_m", "y_m", "z_m",
    "seen_by"}], "cameras": [{"id", "aim", "added", "min_points", "width", "height", "points", "u_px",
    "v_px"}]}``; positions in the body frame from the (common) projection centre, azimuth from the nose
    (positive right), elevation positive up. ``InputError`` when a camera cannot see ``min_points``."""
    cams = list(cameras)
    order = sorted(range(len(cams)), key=lambda k: -cams[k].area)
    ref = cams[order[0]]
    pos, designed, added, aim_of = np.zeros((0, 3)), [], {}, {}
    for rank, k in enumerate(order):
        cam = cams[k]
        aim = points if rank == 0 else int((aims or {}).get(cam.id, _aim(cam, ref, points)))
        aim_of[cam.id] = aim
        uv, seen = camera_view(cam, pos) if len(pos) else (np.zeros((0, 2)), np.zeros(0, bool))
        if rank > 0 and seen.sum() >= cam.min_points and _spread_over(cam, uv[seen], spread):
            added[cam.id] = False
            continue
        body, tan, steps = _grid(cam, aim, distance_m, spread)
        if seen.any():
            v = pos[seen] @ cam.M_cam_body.T
            have = v[:, 1:] / v[:, :1]
            near = np.all(np.abs(tan[:, None, :] - have[None, :, :]) < DUPLICATE_STEP * steps, axis=-1).any(axis=1)
            body = body[~near]
        pos = np.concatenate([pos, body])
        designed += [cam.id] * len(body)
        added[cam.id] = True
    views = [camera_view(c, pos) for c in cams]
    for c, (_, seen) in zip(cams, views):
        if seen.sum() < c.min_points:
            raise InputError(f"camera {c.id} sees {int(seen.sum())} of the planned positions, fewer than its "
                             f"min_points {c.min_points}: a smaller spread keeps its grid inside the frame",
                             field="spread")
    targets = []
    for i, (x, y, z) in enumerate(pos):
        targets.append({"point": i + 1, "designed_for": designed[i], "distance_m": float(np.linalg.norm(pos[i])),
                        "azimuth_deg": float(np.degrees(np.arctan2(y, x))) + 0.0,
                        "elevation_deg": float(np.degrees(np.arctan2(-z, np.hypot(x, y)))) + 0.0,
                        "x_m": float(x) + 0.0, "y_m": float(y) + 0.0, "z_m": float(z) + 0.0,
                        "seen_by": [c.id for c, (_, s) in zip(cams, views) if s[i]]})
    out_cams = [{"id": c.id, "aim": aim_of[c.id], "added": added[c.id], "min_points": c.min_points,
                 "width": int(c.intrinsics.width), "height": int(c.intrinsics.height),
                 "points": [int(i) + 1 for i in np.flatnonzero(s)], "u_px": uv[s, 0].tolist(),
                 "v_px": uv[s, 1].tolist()}
                for c, (uv, s) in zip(cams, views)]
    return {"reference_camera": ref.id, "distance_m": float(distance_m), "spread": float(spread), "targets": targets,
            "cameras": out_cams}


# ------------------------------------------------------------------------------------------- prediction

_ERRORS = ("gps_sigma_m", "camera_sigma_m", "pixel_sigma_px", "ahrs_sigma_deg", "ahrs_noise_sigma_deg",
           "declination_sigma_deg")


def pod_cameras(cameras, layout: dict, model: dict) -> list[PodCamera]:
    """Each camera's :class:`~boresight.estimate.pod.PodCamera` of the positions it sees in ``layout``, with
    the error sizes of ``model`` (:func:`boresight.planning.planning_inputs`' model), weighted as ``model
    ["weights"]``; a position is acquisition ``P<point>`` for every camera."""
    body = np.array([[t["x_m"], t["y_m"], t["z_m"]] for t in layout["targets"]])
    out = []
    for cam, view in zip(cameras, layout["cameras"]):
        idx = np.array(view["points"], int) - 1
        uv = np.stack([view["u_px"], view["v_px"]], -1)
        obs = site_observations(cam.id, [f"P{i + 1:02d}" for i in idx], uv, cam.intrinsics, body[idx])
        obs = replace(with_errors(obs, **{k: model[k] for k in _ERRORS if k in model}),
                      antenna_offset_sigma_m=tuple(cam.antenna_offset_sigma_m))
        M = cam.M_cam_body
        obs = weighted(obs, M, model.get("weights", "error-model"))
        J, Ja = linear_jacobians(obs, M)
        out.append(PodCamera(cam.id, obs, M, J, Ja))
    return out


def predict_pod(pods: list[PodCamera]) -> dict:
    """``{"cameras": [{"id", "n_points", "sigma_deg", "covariance_deg2", "sigma_axes_deg"}], "relative":
    [{"from", "to", "ypr_deg", "sigma_deg", "sigma_axes_deg"}]}`` (deg) of :func:`pod_uncertainty`."""
    u = pod_uncertainty(pods)
    cams = []
    for k, p in enumerate(pods):
        C = u.covariance_deg2[3 * k:3 * k + 3, 3 * k:3 * k + 3]
        Ca = u.covariance_axes_deg2[3 * k:3 * k + 3, 3 * k:3 * k + 3]
        cams.append({"id": p.camera_id, "n_points": p.observations.n,
                     "sigma_deg": dict(zip(ANGLES, np.sqrt(np.diag(C)).tolist())), "covariance_deg2": C.tolist(),
                     "sigma_axes_deg": dict(zip("xyz", np.sqrt(np.diag(Ca)).tolist()))})
    rel = [{"from": r.from_id, "to": r.to_id, "ypr_deg": list(r.ypr_deg),
            "sigma_deg": dict(zip(ANGLES, np.sqrt(np.diag(r.covariance_deg2)).tolist())),
            "sigma_axes_deg": dict(zip("xyz", np.sqrt(np.diag(r.covariance_axes_deg2)).tolist()))} for r in u.relative]
    return {"cameras": cams, "relative": rel}


def headings_to_reach(obs, J: dict, target_sigma_deg: float, *, listed: int = 12) -> dict:
    """How many sessions on different headings bring the yaw 1-sigma of their combined estimate to
    ``target_sigma_deg``: of one session's yaw variance ``v`` the AHRS heading bias's part ``v_h`` (its
    heading column of the Jacobian) averages like 1/k over k headings, the rest ``v - v_h`` does not.
    ``{"sigma_yaw_deg" (k = 1), "heading_part_deg", "floor_deg" (k -> infinity), "headings" (the smallest
    k, None when the floor is above the target), "sigma_yaw_by_headings_deg" (k = 1 .. listed)}``."""
    C = source_covariances(obs)
    v = float(sum(J[k] @ C[k] @ J[k].T for k in J)[0, 0])
    v_h = float(J["ahrs_bias"][0, 0] * np.radians(obs.ahrs_bias_sigma_deg[0])) ** 2
    rest = max(v - v_h, 0.0)
    x = np.radians(target_sigma_deg) ** 2
    if v <= x:
        k = 1
    elif rest < x:
        k = math.ceil(v_h / (x - rest) - 1e-9)
    else:
        k = None
    ks = np.arange(1, listed + 1)
    return {"target_sigma_deg": float(target_sigma_deg), "sigma_yaw_deg": float(np.degrees(np.sqrt(v))),
            "heading_part_deg": float(np.degrees(np.sqrt(v_h))), "floor_deg": float(np.degrees(np.sqrt(rest))),
            "headings": k, "sigma_yaw_by_headings_deg": np.degrees(np.sqrt(v_h / ks + rest)).tolist()}


def plan_pod(cameras, model: dict, *, distance_m: float, points: int, target_sigma_deg: float | None = None) -> dict:
    """The pod plan: :func:`pod_layout` at ``distance_m`` with ``points`` for the widest camera (spread
    ``model["spread"]``), each camera's and pair's predicted 1-sigma (:func:`predict_pod`) and, with
    ``target_sigma_deg``, each camera's :func:`headings_to_reach` (``cameras[].headings``)."""
    cameras = cameras_from_dicts(cameras)
    layout = pod_layout(cameras, distance_m=distance_m, points=points, spread=model.get("spread", 0.8))
    pods = pod_cameras(cameras, layout, model)
    pred = predict_pod(pods)
    for c, p, pc in zip(layout["cameras"], pred["cameras"], pods):
        c.update({k: p[k] for k in ("n_points", "sigma_deg", "covariance_deg2", "sigma_axes_deg")})
        c["nominal_ypr_deg"] = list(next(k.nominal_ypr_deg for k in cameras if k.id == c["id"]))
        if target_sigma_deg is not None:
            c["headings"] = headings_to_reach(pc.observations, pc.J_euler, target_sigma_deg)
    return {**layout, "relative": pred["relative"]}


# ------------------------------------------------------------------------------------------------ text

def format_pod(pod: dict) -> str:
    """The pod plan as ``boresight plan`` prints it: the positions to mark, each camera's view and 1-sigma,
    each pair's relative 1-sigma."""
    lines = [f"target positions for the pod (reference camera {pod['reference_camera']}, body frame from the "
             "projection centres: x nose, y right, z down; azimuth from the nose, positive right)",
             "point  for        distance [m]  azimuth [deg]  elevation [deg]   x [m]    y [m]    z [m]  seen by"]
    for t in pod["targets"]:
        lines.append(f"{t['point']:5d}  {t['designed_for']:<10} {t['distance_m']:12.3f}  {t['azimuth_deg']:+13.2f}  "
                     f"{t['elevation_deg']:+15.2f}  {t['x_m']:+7.3f}  {t['y_m']:+7.3f}  {t['z_m']:+7.3f}  "
                     f"{' '.join(t['seen_by'])}")
    lines += ["", "camera or pair        points  sigma yaw [deg]  sigma pitch [deg]  sigma roll [deg]"]
    for c in pod["cameras"]:
        s = c["sigma_deg"]
        lines.append(f"{c['id']:<20} {c['n_points']:7d}  {s['yaw']:15.4f}  {s['pitch']:17.4f}  {s['roll']:16.4f}")
    for r in pod["relative"]:
        s = r["sigma_deg"]
        lines.append(f"{r['to'] + ' from ' + r['from']:<20} {'':>7}  {s['yaw']:15.4f}  {s['pitch']:17.4f}  "
                     f"{s['roll']:16.4f}  (relative rotation)")
    return "\n".join(lines)


def format_headings(cameras: list[dict]) -> str:
    """One line per camera: the headings (sessions) that reach the target yaw 1-sigma."""
    lines = []
    for c in cameras:
        h = c["headings"]
        if h["headings"] is None:
            lines.append(f"{c['id']}: yaw 1-sigma {h['sigma_yaw_deg']:.4f} deg cannot reach "
                         f"{h['target_sigma_deg']:g} deg by more headings: what does not average "
                         f"({h['floor_deg']:.4f} deg) is above it")
        else:
            lines.append(f"{c['id']}: {h['headings']} session(s) on different headings reach yaw 1-sigma "
                         f"{h['target_sigma_deg']:g} deg (one: {h['sigma_yaw_deg']:.4f} deg, heading bias part "
                         f"{h['heading_part_deg']:.4f} deg averaging like 1/sqrt(k), floor {h['floor_deg']:.4f} deg)")
    return "\n".join(lines + ["(assumes the AHRS heading bias changes with the heading; a constant bias in the body "
                              "frame repeats unless the aircraft is re-levelled and re-headed)"])
