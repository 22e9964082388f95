"""The next placements that help most: a grid of candidate target positions inside the cameras' views,
each camera's 1-sigma predicted with each candidate added (the planner's machinery), picked greedily.

This is the one adapter between watch and the prediction (:mod:`boresight.estimate.predict`) and the
planner's view of a camera (:func:`boresight.planning.pod.camera_view`). For each solved camera the
observations of its used points are made error-free at its estimated mounting (its measured pixels replaced
by the ones the rotation predicts, so that :func:`~boresight.estimate.predict.linear_jacobians` applies); a
candidate adds one observation (:func:`~boresight.estimate.predict.points_of`) with the mean RTK covariance,
attitude and window noise of the session's windows, at the camera's surveyed position; the pair is weighted
as the solve weights (:func:`~boresight.estimate.predict.weighted`) and propagated through every source of
the error model (:func:`~boresight.estimate.predict.predicted_sigma_deg`).

Candidates: per camera a ``GRID`` of pixels spanning :data:`~boresight.estimate.predict.FRAME_FILL` of its
frame (:func:`~boresight.estimate.predict.grid_pixels`), at the median range of its
used points, seen (:func:`~boresight.planning.pod.camera_view`) by every camera whose frame holds the
target disc with the planner's margin. A camera the solve refused is placed at its ``nominal_ypr_deg``
(without one it gets no candidates) and counts a point it sees as one it needs. The greedy pick scores a
candidate by how much it lowers, over the cameras that see it and still fail, each camera's worst
``sigma / required`` (``sigma / current sigma`` without a requirement; when every camera passes, all
count, at a twentieth); after the first pick only a short list of the best candidates is scored again;
it stops at ``n_next`` picks or when nothing helps.

Positions: body axes (x nose, y right wing, z down), metres, from the pod's centre (the mean of the
cameras' surveyed projection centres); distance, azimuth (from the nose, positive right) and elevation
(positive up) from each camera's own centre.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..estimate.predict import grid_pixels, joined, points_of, predicted_sigma_deg, weighted
from ..estimate.windows import camera_position, mean_attitude_rad
from ..geometry.attitude import ANGLES, M321, euler321_from_matrix
from ..geometry.camera import cam_to_pixel, pixel_to_cam
from ..geometry.geodesy import M_ned_ecef, ecef_to_geodetic
from ..planning.cameras import PlanCamera
from ..planning.pod import camera_view

__all__ = ["GRID", "next_placements"]

GRID = (3, 3)
_FAILING_WEIGHT, _PASSING_WEIGHT = 1.0, 0.05


def _error_free(obs, M):
    b = obs.r_body() @ M.T
    return replace(obs, b_cam=b, uv_px=cam_to_pixel(b, obs.intrinsics), weights=None, information=None)


class _Camera:
    """One camera of the search: where it is (body, from the pod centre), how it looks, what it has."""

    def __init__(self, cid, intr, M, body_m, obs=None, sigma=None, limit=None):
        self.id, self.intr, self.M, self.body_m, self.obs, self.sigma = cid, intr, M, body_m, obs, sigma
        self.limit = limit
        self.plan = PlanCamera(cid, intr, tuple(float(a) for a in np.degrees(euler321_from_matrix(M))))

    def ratio(self, sigma) -> float:
        return float(np.max(sigma / (self.limit if self.limit is not None else self.sigma)))


def _cameras(session, result, requirement):
    acq = result.acquisitions
    cams, cam_ecef = [], {}
    first = next(iter(session.camera_positions.values())).epochs[["x_m", "y_m", "z_m"]].to_numpy().mean(0)
    lat, lon, _ = ecef_to_geodetic(first)
    M_ecef_body = (M321(*mean_attitude_rad(acq)) @ M_ned_ecef(float(lat), float(lon))).T
    for c in session.cameras:
        cam_ecef[c.id] = camera_position(session, c.id, M_ecef_body)[0]
    origin = np.mean(list(cam_ecef.values()), axis=0)
    for c in session.cameras:
        body = M_ecef_body.T @ (cam_ecef[c.id] - origin)
        if c.id in result.cameras:
            cr = result.cameras[c.id]
            M = cr.alignment.M_cam_body
            obs = _error_free(cr.alignment.observations, M)
            sigma = predicted_sigma_deg(obs, M, session.solve.weights)
            cams.append(_Camera(c.id, session.intrinsics[c.id], M, body, obs, sigma, requirement))
        elif c.nominal_ypr_deg is not None:
            cams.append(_Camera(c.id, session.intrinsics[c.id], M321(*np.radians(c.nominal_ypr_deg)), body))
    return cams, origin, M_ecef_body


def _candidates(cams) -> np.ndarray:
    out = []
    for c in cams:
        b = pixel_to_cam(grid_pixels(c.intr, GRID), c.intr)
        if c.obs is not None:
            rng = float(np.median(np.linalg.norm(c.obs.target_ecef_m - c.obs.camera_ecef_m, axis=-1)))
        else:
            rng = 4.0
        out.append(c.body_m + rng * (b / b[:, :1]) @ c.M)        # on the plane at that range along its axis
    return np.concatenate(out) if out else np.zeros((0, 3))


def next_placements(session, result, *, n_next: int = 3, requirement_deg=None, shortlist: int = 3):
    """({camera id: [placement dict]}, {camera id: [(u, v) px]}) of the greedy picks each camera sees (module
    docstring), each
    ``{"x_m", "y_m", "z_m", "distance_m", "azimuth_deg", "elevation_deg", "seen_by", "sigma_after_deg"}``
    (``sigma_after_deg`` {yaw, pitch, roll}: the camera's predicted 1-sigma with this and the earlier picks
    added, None for a camera not solved yet). ``requirement_deg``: the required (yaw, pitch, roll) 1-sigma
    or None. ``result``: the SessionResult of the solved cameras (or None: nothing is solved yet). After
    the first pick only the ``shortlist`` best-scoring candidates of the round before are scored again."""
    if result is None:
        return {c.id: [] for c in session.cameras}, {c.id: [] for c in session.cameras}
    limit = None if requirement_deg is None else np.asarray(requirement_deg, float)
    weights = session.solve.weights
    cams, origin, M_ecef_body = _cameras(session, result, limit)
    cand = _candidates(cams)
    seen = np.array([camera_view(c.plan, cand - c.body_m, session.target_diameter_m)[1]
                     for c in cams]).reshape(len(cams), -1)
    targets = origin + cand @ M_ecef_body.T
    solved = [c for c in cams if c.obs is not None]
    if solved:
        cov = np.concatenate([c.obs.target_cov_ecef_m2 for c in solved]).mean(0)
        ypr = np.concatenate([c.obs.ypr_body_ned_rad for c in solved]).mean(0)
        noise = np.concatenate([c.obs.ypr_noise_sigma_rad for c in solved]).mean(0)
    for c in solved:
        c.obs = weighted(c.obs, c.M, weights)
        c.new = weighted(points_of(c.obs, c.M, targets, ypr_rad=ypr, target_cov_ecef_m2=cov,
                                   ypr_noise_sigma_rad=noise), c.M, weights)
    picks, pool = [], np.flatnonzero(seen.any(0))
    any_failing = any(c.obs is None or c.ratio(c.sigma) > 1.0 for c in cams) if limit is not None else True
    for _ in range(n_next):
        scored = []
        for j in pool:
            score, after = 0.0, {}
            for k, c in enumerate(cams):
                if not seen[k, j]:
                    continue
                if c.obs is None:
                    score += _FAILING_WEIGHT
                    continue
                failing = c.ratio(c.sigma) > 1.0 if limit is not None else True
                if not failing and any_failing:             # scored by the cameras that still fail
                    continue
                s = predicted_sigma_deg(joined(c.obs, c.new, [j]), c.M)
                score += (_FAILING_WEIGHT if failing else _PASSING_WEIGHT) * max(c.ratio(c.sigma) - c.ratio(s), 0.0)
                after[c.id] = s
            scored.append((score, j, after))
        scored.sort(key=lambda t: -t[0])
        if not scored or scored[0][0] <= 0.0:
            break
        _, best, after = scored[0]
        for k, c in enumerate(cams):
            if c.obs is not None and seen[k, best]:
                grown = joined(c.obs, c.new, [best])
                c.sigma = after[c.id] if c.id in after else predicted_sigma_deg(grown, c.M)
                after[c.id], c.obs = c.sigma, grown
        any_failing = any(c.obs is None or c.ratio(c.sigma) > 1.0 for c in cams) if limit is not None else True
        picks.append((best, after))
        pool = [j for _, j, _ in scored[1:shortlist + 1]]
    out, pixels = {c.id: [] for c in session.cameras}, {c.id: [] for c in session.cameras}
    for k, c in enumerate(cams):
        mine = [(j, after) for j, after in picks if seen[k, j]]
        out[c.id] = [_placement(cand[j], c, [cams[i].id for i in np.flatnonzero(seen[:, j])], after.get(c.id))
                     for j, after in mine]
        if mine:
            uv = camera_view(c.plan, cand[[j for j, _ in mine]] - c.body_m, session.target_diameter_m)[0]
            pixels[c.id] = [tuple(map(float, p)) for p in uv]
    return out, pixels


def _placement(p, cam, seen_by, sigma) -> dict:
    d = p - cam.body_m
    x, y, z = (float(v) + 0.0 for v in p)
    return {"x_m": x, "y_m": y, "z_m": z, "distance_m": float(np.linalg.norm(d)),
            "azimuth_deg": float(np.degrees(np.arctan2(d[1], d[0]))),
            "elevation_deg": float(np.degrees(np.arctan2(-d[2], np.hypot(d[0], d[1])))), "seen_by": seen_by,
            "sigma_after_deg": None if sigma is None else dict(zip(ANGLES, map(float, sigma)))}
