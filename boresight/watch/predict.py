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
target disc with the planner's margin. A camera the solve refused (or a session none of whose cameras is
solved yet) is placed at its ``nominal_ypr_deg`` (without one it gets no candidates), its candidates at the
median range of the windows' targets it sees, and counts a point it sees as one it needs, the more the
further the point lies off the line (or the bunch) of the targets it has: the rise of the smallest
eigenvalue of their image-plane scatter (the solve's collinear and bunched refusals are what it lacks).
The greedy pick scores a candidate by how much it lowers, over the cameras that see it and still fail, each
camera's worst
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
from ..planning.hangar import fits, heights_above_floor_m
from ..planning.pod import camera_view

__all__ = ["GRID", "UNSOLVED_RANGE_M", "next_placements"]

GRID = (3, 3)
#: the distance of the placements of a camera not solved yet that sees no window's target yet (m; the paper's)
UNSOLVED_RANGE_M = 4.0
_FAILING_WEIGHT, _PASSING_WEIGHT = 1.0, 0.05


class _Nothing:
    """The SessionResult of a session none of whose cameras is solved yet."""

    cameras: dict = {}


_NOTHING = _Nothing()


def _error_free(obs, M):
    b = obs.r_body() @ M.T
    return replace(obs, b_cam=b, uv_px=cam_to_pixel(b, obs.intrinsics), weights=None, information=None)


class _Camera:
    """One camera of the search: where it is (body, from the pod centre), how it looks, what it has. A
    camera not solved yet has ``tangent``: its windows' targets (K, 2) on its image plane at its nominal
    mounting (b_y / b_x, b_z / b_x), and ``range_m``, their median distance."""

    def __init__(self, cid, intr, M, body_m, obs=None, sigma=None, limit=None):
        self.id, self.intr, self.M, self.body_m, self.obs, self.sigma = cid, intr, M, body_m, obs, sigma
        self.limit = limit
        self.plan = PlanCamera(cid, intr, tuple(float(a) for a in np.degrees(euler321_from_matrix(M))))
        self.tangent, self.range_m = np.zeros((0, 2)), None

    def ratio(self, sigma) -> float:
        return float(np.max(sigma / (self.limit if self.limit is not None else self.sigma)))

    def spread_gain(self, rel_body_m) -> float:
        """How much a target at ``rel_body_m`` (from this camera, body axes) widens the narrowest spread of a
        camera not solved yet: the rise of the smallest eigenvalue of its points' image-plane scatter, in
        units of its half field of view squared (0 for a point on the line the others lie on)."""
        return _narrowest(np.vstack([self.tangent, self._tangent(rel_body_m)])) - _narrowest(self.tangent)

    def _tangent(self, rel_body_m) -> np.ndarray:
        b = np.atleast_2d(rel_body_m) @ self.M.T
        half = np.array([self.intr.width / 2 / self.intr.K[0, 0], self.intr.height / 2 / self.intr.K[1, 1]])
        return b[:, 1:] / b[:, :1] / half


def _narrowest(t: np.ndarray) -> float:
    """The smallest eigenvalue of the scatter of points ``t`` (K, 2); 0 for fewer than 3."""
    if len(t) < 3:
        return 0.0
    return float(np.linalg.eigvalsh(np.cov(t.T))[0])


def _targets_seen(cam: _Camera, acq, cam_ecef, M_ecef_body) -> np.ndarray:
    """The used windows' mean target positions (body axes, from ``cam``) inside ``cam``'s frame at its nominal
    (the frame itself: a point the planner's margin would not place may still have been measured)."""
    used = acq[acq["used"].astype(bool)]
    if used.empty:
        return np.zeros((0, 3))
    rel = (used[["target_x_m", "target_y_m", "target_z_m"]].to_numpy(float) - cam_ecef) @ M_ecef_body
    uv = camera_view(cam.plan, rel)[0]
    ahead = (rel @ cam.M.T)[:, 0] > 0
    w, h = cam.intr.width - 1, cam.intr.height - 1
    inside = ahead & (uv[:, 0] >= 0) & (uv[:, 0] <= w) & (uv[:, 1] >= 0) & (uv[:, 1] <= h)
    return rel[inside]


def _cameras(session, result, requirement, acq):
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
            cam = _Camera(c.id, session.intrinsics[c.id], M321(*np.radians(c.nominal_ypr_deg)), body)
            seen = _targets_seen(cam, acq, cam_ecef[c.id], M_ecef_body)
            if len(seen):
                cam.tangent = cam._tangent(seen)
                cam.range_m = float(np.median(np.linalg.norm(seen, axis=-1)))
            cams.append(cam)
    return cams, origin, M_ecef_body


def _candidates(cams) -> np.ndarray:
    out = []
    for c in cams:
        b = pixel_to_cam(grid_pixels(c.intr, GRID), c.intr)
        if c.obs is not None:
            rng = float(np.median(np.linalg.norm(c.obs.target_ecef_m - c.obs.camera_ecef_m, axis=-1)))
        else:
            rng = c.range_m or UNSOLVED_RANGE_M
        out.append(c.body_m + rng * (b / b[:, :1]) @ c.M)        # on the plane at that range along its axis
    return np.concatenate(out) if out else np.zeros((0, 3))


def next_placements(session, result, *, n_next: int = 3, requirement_deg=None, shortlist: int = 3,
                    acquisitions=None, hangar=None):
    """({camera id: [placement dict]}, {camera id: [(u, v) px]}) of the greedy picks each camera sees (module
    docstring), each
    ``{"pick", "x_m", "y_m", "z_m", "distance_m", "azimuth_deg", "elevation_deg", "seen_by", "sigma_after_deg"}``
    (``pick``: 1 for the first pick of the pod, 2 for the next...)
    (``sigma_after_deg`` {yaw, pitch, roll}: the camera's predicted 1-sigma with this and the earlier picks
    added, None for a camera not solved yet). ``requirement_deg``: the required (yaw, pitch, roll) 1-sigma
    or None. ``result``: the SessionResult of the solved cameras (or None: nothing is solved yet);
    ``acquisitions``: the window table (:func:`~boresight.estimate.windows.acquisition_table`; default
    ``result.acquisitions``): with it a session none of whose cameras is solved yet gets placements too.
    After the first pick only the ``shortlist`` best-scoring candidates of the round before are scored again.
    ``hangar`` (:class:`boresight.planning.hangar.Hangar`, None: free space): only candidates inside it (the
    band of reachable heights, the room ahead; the level frame of the windows' mean attitude) are offered,
    each with its ``height_above_floor_m``."""
    acq = acquisitions if acquisitions is not None else (result.acquisitions if result is not None else None)
    if acq is None or not len(acq):
        return {c.id: [] for c in session.cameras}, {c.id: [] for c in session.cameras}
    limit = None if requirement_deg is None else np.asarray(requirement_deg, float)
    weights = session.solve.weights
    cams, origin, M_ecef_body = _cameras(session, result if result is not None else _NOTHING, limit, acq)
    cand = _candidates(cams)
    seen = np.array([camera_view(c.plan, cand - c.body_m, session.target_diameter_m)[1]
                     for c in cams]).reshape(len(cams), -1)
    M_ned_body = M321(*mean_attitude_rad(acq)).T
    if hangar is not None:
        seen &= fits(cand, hangar, M_ned_body)[None, :]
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
                if c.obs is None:                     # not solvable yet: every point counts, off-line most
                    score += _FAILING_WEIGHT * (1.0 + c.spread_gain(cand[j] - c.body_m))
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
            if c.obs is None and seen[k, best]:
                c.tangent = np.vstack([c.tangent, c._tangent(cand[best] - c.body_m)])
            if c.obs is not None and seen[k, best]:
                grown = joined(c.obs, c.new, [best])
                c.sigma = after[c.id] if c.id in after else predicted_sigma_deg(grown, c.M)
                after[c.id], c.obs = c.sigma, grown
        any_failing = any(c.obs is None or c.ratio(c.sigma) > 1.0 for c in cams) if limit is not None else True
        picks.append((best, after))
        pool = [j for _, j, _ in scored[1:shortlist + 1]]
    heights = None if hangar is None else heights_above_floor_m(cand, hangar, M_ned_body)
    return _by_camera(session, cams, cand, seen, picks, heights)


def _by_camera(session, cams, cand, seen, picks, heights):
    """The picks each camera sees, as placements (:func:`_placement`, with the height above the floor when
    ``heights`` are given) and pixels."""
    out, pixels = {c.id: [] for c in session.cameras}, {c.id: [] for c in session.cameras}
    for k, c in enumerate(cams):
        mine = [(n, j, after) for n, (j, after) in enumerate(picks, 1) if seen[k, j]]
        out[c.id] = [_placement(cand[j], c, [cams[i].id for i in np.flatnonzero(seen[:, j])], after.get(c.id), n)
                     for n, j, after in mine]
        if heights is not None:
            for p, (_, j, _) in zip(out[c.id], mine):
                p["height_above_floor_m"] = float(heights[j])
        if mine:
            uv = camera_view(c.plan, cand[[j for _, j, _ in mine]] - c.body_m, session.target_diameter_m)[0]
            pixels[c.id] = [tuple(map(float, p)) for p in uv]
    return out, pixels


def _placement(p, cam, seen_by, sigma, pick: int) -> dict:
    d = p - cam.body_m
    x, y, z = (float(v) + 0.0 for v in p)
    return {"pick": pick, "x_m": x, "y_m": y, "z_m": z, "distance_m": float(np.linalg.norm(d)),
            "azimuth_deg": float(np.degrees(np.arctan2(d[1], d[0]))),
            "elevation_deg": float(np.degrees(np.arctan2(-d[2], np.hypot(d[0], d[1])))), "seen_by": seen_by,
            "sigma_after_deg": None if sigma is None else dict(zip(ANGLES, map(float, sigma)))}
