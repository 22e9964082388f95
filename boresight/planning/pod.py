"""Planning for the pod: one set of target positions for every camera, every camera's and every camera
pair's predicted 1-sigma, and how many headings reach a yaw 1-sigma.

**Cameras** (:class:`boresight.planning.cameras.PlanCamera`): id, intrinsics (a session's intrinsics files, or
a pinhole of the given FOV and IFOV), nominal mounting ``M_cam_body = M321(nominal_ypr_deg)``, ``[quality]
min_points`` and its own survey sigma (its ``.pos`` sd) when known. Every
projection centre is taken at one point, the body origin: session.toml v1 does not give the cameras'
positions, and their separation (decimetres) moves a target at 4 m by a degree or two in a neighbour's view,
which the frame margin absorbs.

**Layout** (:func:`pod_layout`). The cameras are taken widest first (FOV area ``tan(H/2) tan(V/2)``). The
widest, the *reference*, gets the single-camera layout: a regular grid of ``points`` positions over
``spread`` of its field of view on the plane at ``distance_m`` along its optical axis
(:func:`boresight.planning.layout.grid_directions`). Each further camera keeps the positions it already sees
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
from dataclasses import replace

import numpy as np

from ..errors import InputError
from ..estimate.align import point_spread_deg
from ..estimate.error_model import source_covariances
from ..estimate.pod import PodCamera, pod_uncertainty
from ..estimate.predict import FRAME_FILL, covariance, linearised
from ..formats.session_spec import QualitySpec
from ..geometry.attitude import ANGLES
from ..geometry.camera import cam_to_pixel, pixel_to_cam
from .cameras import PlanCamera, cameras_from_dicts
from .layout import carrying_order, grid_directions, grid_shape
from .model import ERROR_KEYWORDS, site_observations, with_errors

__all__ = ["MARGIN_PX", "ANTENNA_DIAMETER_M", "DUPLICATE_STEP", "PlanCamera", "camera_view", "pod_layout",
           "pod_cameras", "predict_pod", "plan_pod", "headings_to_reach"]

#: a target is seen when its disc (``[target] diameter_m``, else ``ANTENNA_DIAMETER_M``, at its range) plus this
#: margin is inside the frame
MARGIN_PX = 8.0
ANTENNA_DIAMETER_M = 0.15
#: a camera's grid position this close (in grid steps, both ways) to a position it already sees is not added
DUPLICATE_STEP = 0.4


# ----------------------------------------------------------------------------------------------- layout

def camera_view(cam: PlanCamera, target_body_m, target_diameter_m: float | None = None
                ) -> tuple[np.ndarray, np.ndarray]:
    """(pixels (N, 2), seen (N,)) of body-frame positions (N, 3, m, from the projection centre) in ``cam``
    at its nominal mounting: seen = in front, within the undistorted FOV (x 1.05, no fold-back of the
    distortion far outside) and inside the frame by the target disc (``target_diameter_m``, the session's
    ``[target] diameter_m``; None: :data:`ANTENNA_DIAMETER_M`) plus :data:`MARGIN_PX`."""
    diameter_m = ANTENNA_DIAMETER_M if target_diameter_m is None else float(target_diameter_m)
    intr = cam.intrinsics
    v = np.asarray(target_body_m, float).reshape(-1, 3) @ cam.M_cam_body.T
    rng = np.linalg.norm(v, axis=-1)
    b = v / rng[:, None]
    uv = cam_to_pixel(b, intr)
    with np.errstate(divide="ignore", invalid="ignore"):
        in_fov = ((b[:, 0] > 0) & (np.abs(b[:, 1] / b[:, 0]) < 1.05 * intr.width / 2 / intr.K[0, 0])
                  & (np.abs(b[:, 2] / b[:, 0]) < 1.05 * intr.height / 2 / intr.K[1, 1]))
        margin = MARGIN_PX + intr.K[0, 0] * diameter_m / 2 / rng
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
    order = carrying_order(nx, ny)
    b = b[order]
    steps = np.array([2 * spread * np.tan(np.radians(hfov) / 2) / (nx - 1) if nx > 1 else np.inf,
                      2 * spread * np.tan(np.radians(vfov) / 2) / (ny - 1) if ny > 1 else np.inf])
    return (distance_m * b / b[:, :1]) @ cam.M_cam_body, b[:, 1:] / b[:, :1], steps


def _aim(cam: PlanCamera, ref: PlanCamera, points: int) -> int:
    return max(cam.min_points, 4, math.ceil(points * math.sqrt(cam.area / ref.area) - 1e-9))


def pod_layout(cameras, *, distance_m: float, points: int, spread: float = FRAME_FILL, aims: dict | None = None,
               target_diameter_m: float | None = None, grid=None) -> dict:
    """One set of target positions for every camera (module docstring). ``aims``: {camera id: points of its
    grid} instead of the default aim; ``target_diameter_m``: the target disc each camera must hold in its frame
    (:func:`camera_view`); ``grid``: the grid of one camera, ``grid(cam, n, distance_m, spread)`` -> (body
    positions, tan coordinates, steps) (default the grid over its view: in a hangar,
    :func:`boresight.planning.hangar.band_grid`). Returns ``{"reference_camera", "distance_m", "spread", "targets":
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
        uv, seen = camera_view(cam, pos, target_diameter_m) if len(pos) else (np.zeros((0, 2)), np.zeros(0, bool))
        if rank > 0 and seen.sum() >= cam.min_points and _spread_over(cam, uv[seen], spread):
            added[cam.id] = False
            continue
        body, tan, steps = (grid or _grid)(cam, aim, distance_m, spread)
        if seen.any():
            v = pos[seen] @ cam.M_cam_body.T
            have = v[:, 1:] / v[:, :1]
            near = np.all(np.abs(tan[:, None, :] - have[None, :, :]) < DUPLICATE_STEP * steps, axis=-1).any(axis=1)
            body = body[~near]
        pos = np.concatenate([pos, body])
        designed += [cam.id] * len(body)
        added[cam.id] = True
    views = [camera_view(c, pos, target_diameter_m) for c in cams]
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

def pod_cameras(cameras, layout: dict, model: dict) -> list[PodCamera]:
    """Each camera's :class:`~boresight.estimate.pod.PodCamera` of the positions it sees in ``layout``, with
    the error sizes of ``model`` (:func:`boresight.planning.single.planning_inputs`' model), weighted as ``model
    ["weights"]``; a position is acquisition ``P<point>`` for every camera."""
    body = np.array([[t["x_m"], t["y_m"], t["z_m"]] for t in layout["targets"]])
    out = []
    for cam, view in zip(cameras, layout["cameras"]):
        idx = np.array(view["points"], int) - 1
        uv = np.stack([view["u_px"], view["v_px"]], -1)
        obs = site_observations(cam.id, [f"P{i + 1:02d}" for i in idx], uv, cam.intrinsics, body[idx])
        sizes = {k: model[k] for k in ERROR_KEYWORDS if k in model}
        if cam.survey_sigma_m is not None:
            sizes["camera_sigma_m"] = cam.survey_sigma_m
        obs = replace(with_errors(obs, **sizes), antenna_offset_sigma_m=tuple(cam.antenna_offset_sigma_m))
        obs, J, Ja = linearised(obs, cam.M_cam_body, model.get("weights", "error-model"))
        out.append(PodCamera(cam.id, obs, cam.M_cam_body, J, Ja))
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


def headings_to_reach(obs, J: dict, required_yaw_sigma_deg: float, *, listed: int = 12) -> dict:
    """How many sessions on different headings bring the yaw 1-sigma of their combined estimate to
    ``required_yaw_sigma_deg``: of one session's yaw variance ``v`` the AHRS heading bias's part ``v_h`` (its
    heading column of the Jacobian) averages like 1/k over k headings, the rest ``v - v_h`` does not.
    ``{"sigma_yaw_deg" (k = 1), "heading_part_deg", "floor_deg" (k -> infinity), "headings" (the smallest
    k, None when the floor is above the target), "sigma_yaw_by_headings_deg" (k = 1 .. listed)}``."""
    C = source_covariances(obs)
    v = float(covariance(J, C)[0, 0])
    v_h = float(J["ahrs_bias"][0, 0] ** 2 * C["ahrs_bias"][0, 0])          # the heading column's part
    rest = max(v - v_h, 0.0)
    x = np.radians(required_yaw_sigma_deg) ** 2
    if v <= x:
        k = 1
    elif rest < x:
        k = math.ceil(v_h / (x - rest) - 1e-9)
    else:
        k = None
    ks = np.arange(1, listed + 1)
    return {"required_yaw_sigma_deg": float(required_yaw_sigma_deg),
            "target_sigma_deg": float(required_yaw_sigma_deg),            # its old name: deprecated, one release
            "sigma_yaw_deg": float(np.degrees(np.sqrt(v))),
            "heading_part_deg": float(np.degrees(np.sqrt(v_h))), "floor_deg": float(np.degrees(np.sqrt(rest))),
            "headings": k, "sigma_yaw_by_headings_deg": np.degrees(np.sqrt(v_h / ks + rest)).tolist()}


def plan_pod(cameras, model: dict, *, distance_m: float | None, points: int,
             required_yaw_sigma_deg: float | None = None, target_diameter_m: float | None = None, hangar=None,
             M_ned_body=None) -> dict:
    """The pod plan: :func:`pod_layout` at ``distance_m`` with ``points`` for the widest camera (spread
    ``model["spread"]``), each camera's and pair's predicted 1-sigma (:func:`predict_pod`) and, with
    ``required_yaw_sigma_deg``, each camera's :func:`headings_to_reach` (``cameras[].headings``). With ``hangar``
    (:class:`boresight.planning.hangar.Hangar`; ``M_ned_body`` the level frame, default level) every grid lies
    inside it (:func:`~boresight.planning.hangar.band_grid`), each target gets ``height_above_floor_m``, and
    ``distance_m`` None is chosen by the predicted sigma (:func:`~boresight.planning.hangar.choose_distance`:
    ``distance_choice``)."""
    cameras = cameras_from_dicts(cameras)
    spread, grid, choice = model.get("spread", FRAME_FILL), None, None
    if hangar is not None:
        from .hangar import band_grid, choose_distance

        def grid(cam, n, d, s):
            return band_grid(cam, n, d, s, hangar, M_ned_body)

        def predict(d):
            lay = pod_layout(cameras, distance_m=d, points=points, spread=spread, grid=grid,
                             target_diameter_m=target_diameter_m)
            return {c["id"]: [c["sigma_deg"][a] for a in ANGLES]
                    for c in predict_pod(pod_cameras(cameras, lay, model))["cameras"]}
        if distance_m is None:
            choice = choose_distance(predict, hangar)
            distance_m = choice["distance_m"]
    elif distance_m is None:
        raise InputError("a distance is needed without a hangar", field="distance_m")
    layout = pod_layout(cameras, distance_m=distance_m, points=points, spread=spread, grid=grid,
                        target_diameter_m=target_diameter_m)
    if hangar is not None:
        from .hangar import heights_above_floor_m
        body = np.array([[t["x_m"], t["y_m"], t["z_m"]] for t in layout["targets"]])
        for t, h in zip(layout["targets"], heights_above_floor_m(body, hangar, M_ned_body)):
            t["height_above_floor_m"] = float(h) + 0.0
        layout["hangar"] = hangar.to_dict()
        layout["distance_choice"] = choice
    pods = pod_cameras(cameras, layout, model)
    pred = predict_pod(pods)
    for c, p, pc in zip(layout["cameras"], pred["cameras"], pods):
        c.update({k: p[k] for k in ("n_points", "sigma_deg", "covariance_deg2", "sigma_axes_deg")})
        c["nominal_ypr_deg"] = list(next(k.nominal_ypr_deg for k in cameras if k.id == c["id"]))
        if required_yaw_sigma_deg is not None:
            c["headings"] = headings_to_reach(pc.observations, pc.J_euler, required_yaw_sigma_deg)
    return {**layout, "relative": pred["relative"]}
