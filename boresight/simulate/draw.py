"""Drawing a simulated session: the exact geometry, the time line and every random error, as arrays
(:class:`SimulatedSession`); nothing is written here (:mod:`boresight.simulate.write` does that).

Every draw comes from one of eight independent streams spawned from the seed (geometry, AHRS,
declination, target RTK, camera surveys, images, faults, stated offsets), in a fixed order, so the same seed gives the
same session and a faulty session equals the clean one of the same seed outside its faulty windows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError, quoted
from ..estimate.observations import line_of_sight_body
from ..geometry.attitude import M321, quaternion_wxyz_from_matrix
from ..geometry.camera import Intrinsics, cam_to_pixel, pixel_to_cam
from ..geometry.declination import decimal_year, wmm_declination_deg
from ..geometry.geodesy import M_ned_ecef, ecef_to_geodetic, enu_cov_to_ecef, geodetic_to_ecef
from ..geometry.timescales import from_gpst
from .config import SimCamera, SimConfig, noise_model
from .session_toml import session_toml, stated_offsets

__all__ = ["SimulatedSession", "draw_session", "design_geometry", "true_pixel", "inside_frame", "iso_times"]

_SEC = np.timedelta64(1_000_000_000, "ns")


@dataclass(frozen=True)
class SimulatedSession:
    """Everything a simulated session folder holds, as data. ``ahrs``: ``time`` (GPST), ``heading_deg``
    (magnetic, as logged), ``pitch_deg``, ``roll_deg``; ``target`` and each of ``surveys``: ``time, xyz_m,
    Q, ns, cov_ecef_m2, ratio`` (a .pos file); ``images``: (relative path, width, height, drawn centre,
    radius, render keywords) per image; ``acquisitions``: rows of acquisitions.csv; ``session_toml``,
    ``truth``: the dicts written to session.toml and truth.json."""

    cfg: SimConfig
    time_scale: str
    ahrs: dict
    target: dict
    surveys: dict
    intrinsics: dict
    images: tuple
    acquisitions: tuple
    session_toml: dict
    truth: dict


def true_pixel(target_ecef_m, camera_ecef_m, ypr_rad, M_cam_body, intr: Intrinsics) -> np.ndarray:
    """True (distorted) pixel (..., N, 2) of targets (N, 3) seen by a camera at ``camera_ecef_m`` (3,),
    the aircraft at true attitude ``ypr_rad`` (3,) = (true heading, pitch, roll), NED at the camera."""
    lat, lon, _ = ecef_to_geodetic(camera_ecef_m)
    t = np.atleast_2d(target_ecef_m)
    r_body = line_of_sight_body(t, camera_ecef_m, np.broadcast_to(ypr_rad, t.shape), lat, lon)
    return cam_to_pixel(r_body @ np.asarray(M_cam_body).T, intr)


def inside_frame(uv_px, intr: Intrinsics, margin_px) -> np.ndarray:
    """True where the pixel is at least ``margin_px`` inside the image (NaN = outside)."""
    uv = np.asarray(uv_px, float)
    with np.errstate(invalid="ignore"):
        return ((uv[..., 0] >= margin_px) & (uv[..., 0] <= intr.width - 1 - margin_px)
                & (uv[..., 1] >= margin_px) & (uv[..., 1] <= intr.height - 1 - margin_px))


def design_geometry(cfg: SimConfig, rng: np.random.Generator) -> dict:
    """Exact geometry: camera ECEF positions, target ECEF positions (one per acquisition), each target's
    true pixel and radius in every camera and whether that camera sees it. No measurement noise.

    Returns a dict of arrays: ``ahrs_ecef_m`` (3,), ``camera_ecef_m`` (C, 3), ``target_ecef_m`` (N, 3),
    ``designed_for`` (N,) camera index, ``uv_px`` (N, C, 2), ``radius_px`` (N, C), ``seen`` (N, C) bool.
    """
    ypr = np.radians([cfg.heading_deg, cfg.pitch_deg, cfg.roll_deg])
    M_body_ned = M321(*ypr)
    lat0, lon0 = np.radians(cfg.lat_deg), np.radians(cfg.lon_deg)
    ahrs_ecef = geodetic_to_ecef(lat0, lon0, cfg.h_m)
    # camera centres: body -> NED at the AHRS -> ECEF
    r_body = np.array([c.position_body_m for c in cfg.cameras], float).reshape(-1, 3)
    cam_ecef = ahrs_ecef + r_body @ M_body_ned @ M_ned_ecef(lat0, lon0)
    intrs = [c.intrinsics() for c in cfg.cameras]
    Ms = [c.M_cam_body() for c in cfg.cameras]

    targets, designed_for = [], []
    for k, (cam, intr, M) in enumerate(zip(cfg.cameras, intrs, Ms)):
        nx, ny = cam.grid
        if nx * ny == 0:
            continue
        margin = _margin_px(cfg, cam, intr)
        span = lambda n: np.linspace(-1, 1, n) if n > 1 else np.zeros(1)  # noqa: E731
        uu, vv = np.meshgrid((cam.width - 1) / 2 + span(nx) * cfg.grid_fill * cam.width / 2,
                             (cam.height - 1) / 2 + span(ny) * cfg.grid_fill * cam.height / 2)
        uu[1::2] = uu[1::2, ::-1]  # walk the rows as a snake, as one carries the target
        uv = np.stack([uu.ravel(), vv.ravel()], axis=-1)
        uv += rng.uniform(-1, 1, uv.shape) * cfg.grid_jitter * np.array([cam.width, cam.height])
        uv = np.clip(uv, margin + 1, np.array([cam.width, cam.height]) - 2 - margin)
        b_cam = pixel_to_cam(uv, intr)
        dist = (np.resize(np.asarray(cfg.distances_m, float), len(uv)) if cfg.distances_m
                else np.full(len(uv), cfg.distance_m))
        r_cam = dist[:, None] * b_cam / b_cam[:, :1]             # on the plane x_cam = distance
        lat, lon, _ = ecef_to_geodetic(cam_ecef[k])
        # cam -> body -> NED at the camera -> ECEF
        targets.append(cam_ecef[k] + r_cam @ M @ M_body_ned @ M_ned_ecef(lat, lon))
        designed_for += [k] * len(uv)
    target_ecef = np.concatenate(targets) if targets else np.zeros((0, 3))

    n, c = len(target_ecef), len(cfg.cameras)
    uv_px = np.full((n, c, 2), np.nan)
    radius_px = np.zeros((n, c))
    seen = np.zeros((n, c), bool)
    for k, (cam, intr, M) in enumerate(zip(cfg.cameras, intrs, Ms)):
        uv_px[:, k] = true_pixel(target_ecef, cam_ecef[k], ypr, M, intr)
        range_m = np.linalg.norm(target_ecef - cam_ecef[k], axis=-1)
        radius_px[:, k] = intr.K[0, 0] * cfg.antenna_diameter_m / 2 / range_m
        # in the frame with margin, and within the FOV before distortion (no fold-back far outside)
        lat, lon, _ = ecef_to_geodetic(cam_ecef[k])
        b = line_of_sight_body(target_ecef, cam_ecef[k], np.broadcast_to(ypr, target_ecef.shape), lat, lon) @ M.T
        with np.errstate(divide="ignore", invalid="ignore"):
            in_fov = ((b[:, 0] > 0) & (np.abs(b[:, 1] / b[:, 0]) < 1.05 * cam.width / 2 / intr.K[0, 0])
                      & (np.abs(b[:, 2] / b[:, 0]) < 1.05 * cam.height / 2 / intr.K[1, 1]))
        seen[:, k] = in_fov & inside_frame(uv_px[:, k], intr, _margin_px(cfg, cam, intr, radius_px[:, k]))
    return dict(ahrs_ecef_m=ahrs_ecef, camera_ecef_m=cam_ecef, target_ecef_m=target_ecef,
                designed_for=np.array(designed_for, int), uv_px=uv_px, radius_px=radius_px, seen=seen)


def _margin_px(cfg: SimConfig, cam: SimCamera, intr: Intrinsics, radius_px=None):
    """Target disc + blur + a few pixels must be inside the frame."""
    if radius_px is None:
        radius_px = intr.K[0, 0] * cfg.antenna_diameter_m / 2 / min(cfg.distances_m or (cfg.distance_m,))
    return radius_px + 3 * cfg.blur_sigma_px + 4.0


# ----------------------------------------------------------------------------------------- time line

def _timeline(cfg: SimConfig, n_cameras: int, n_acq: int) -> dict:
    """GPST instants: camera survey intervals, acquisition windows, the AHRS and target RTK epochs."""
    t0 = np.datetime64(cfg.start, "ns")
    sec = lambda s: np.round(np.asarray(s, float) * 1e9).astype("timedelta64[ns]")  # noqa: E731
    survey_start = t0 + sec(np.arange(n_cameras) * (cfg.survey_s + cfg.survey_gap_s))
    first = t0 + sec(n_cameras * (cfg.survey_s + cfg.survey_gap_s) + cfg.lead_s)
    win_start = first + sec(np.arange(n_acq) * (cfg.window_s + cfg.gap_s))
    win_end = win_start + sec(cfg.window_s)
    end = win_end[-1] if n_acq else first
    ahrs_t = t0 + sec(np.arange(int(round((end - t0) / _SEC * cfg.ahrs_rate_hz)) + 1) / cfg.ahrs_rate_hz)
    rtk_t = (first - sec(cfg.lead_s)) + sec(
        np.arange(int(round(((end - first) / _SEC + cfg.lead_s + 2.0) * cfg.rtk_rate_hz)) + 1) / cfg.rtk_rate_hz)
    return dict(survey_start=survey_start, win_start=win_start, win_end=win_end, ahrs_t=ahrs_t, rtk_t=rtk_t)


def iso_times(t_gpst, scale: str) -> list[str]:
    """ISO 8601 strings (ms) of GPST instants, in the session's time scale."""
    return [str(s) for s in np.datetime_as_string(from_gpst(np.asarray(t_gpst), scale), unit="ms")]





def _distractors(cfg: SimConfig, cam: SimCamera, uv, radius_px, rng) -> list[tuple[float, float, float, float]]:
    """``n_distractors`` blobs (u, v, radius, amplitude) at least 4 target radii from the target."""
    out = []
    while len(out) < cfg.n_distractors:
        du, dv = rng.uniform(0, cam.width), rng.uniform(0, cam.height)
        if np.hypot(du - uv[0], dv - uv[1]) > 4 * radius_px:
            out.append((du, dv, radius_px * rng.uniform(0.3, 1.0), cfg.contrast * rng.uniform(0.3, 0.9)))
    return out





def _enu_to_ecef_vec(v_enu, lat, lon):
    M = M_ned_ecef(lat, lon)  # rows N, E, D
    return v_enu[..., 0:1] * M[1] + v_enu[..., 1:2] * M[0] - v_enu[..., 2:3] * M[2]


def _faults_by_index(cfg: SimConfig, acq_ids: list[str]) -> dict:
    fault_of = {}  # acquisition index -> fault category
    for category, ids in (cfg.faults or {}).items():
        for a in ids:
            if a not in acq_ids:
                raise InputError(f"fault {quoted(category)}: no acquisition {quoted(a)} in this session "
                                 f"({acq_ids[0]} .. {acq_ids[-1]})" if acq_ids else "the session has no acquisition",
                                 field="faults")
            fault_of[acq_ids.index(a)] = category
    return fault_of


def _draw_ahrs(cfg, tl, fault_of, rng_decl, rng_ahrs, rng_fault, in_window) -> dict:
    """The declination (true, stated) and the AHRS log: constant bias + white noise, heading magnetic."""
    decl_true = cfg.declination_deg
    if decl_true is None:
        decl_true = wmm_declination_deg(cfg.lat_deg, cfg.lon_deg, cfg.h_m, decimal_year(cfg.start))[0]
    decl_true = float(decl_true)
    decl_stated = round(decl_true + cfg.declination_sigma_deg * rng_decl.standard_normal(), 3)
    bias_deg = np.asarray(cfg.ahrs_bias_sigma_deg, float) * rng_ahrs.standard_normal(3)
    if cfg.ahrs_bias_deg is not None:        # the bias as given (the draw still made: the same streams after it)
        bias_deg = np.asarray(cfg.ahrs_bias_deg, float)
    if cfg.ahrs_card_deg is not None:        # the heading error of the card at the heading read (simulate.marks)
        from .marks import card_heading_error_deg
        bias_deg = np.array([card_heading_error_deg(cfg, decl_true, bias_deg[0]), bias_deg[1], bias_deg[2]])
    n_ahrs = len(tl["ahrs_t"])
    noise_deg = np.asarray(cfg.ahrs_noise_sigma_deg, float) * rng_ahrs.standard_normal((n_ahrs, 3))
    for i, category in sorted(fault_of.items()):
        if category == "ahrs_disturbed":
            w = in_window(tl["ahrs_t"], i)
            noise_deg[w] += np.asarray(cfg.fault_ahrs_sigma_deg, float) * rng_fault.standard_normal((int(w.sum()), 3))
    ypr_written = np.array([cfg.heading_deg - decl_true, cfg.pitch_deg, cfg.roll_deg]) + bias_deg + noise_deg
    heading_mag = np.round(np.mod(ypr_written[:, 0], 360.0), 4) % 360.0
    return dict(time=tl["ahrs_t"], heading_deg=heading_mag, pitch_deg=ypr_written[:, 1], roll_deg=ypr_written[:, 2],
                decl_true=decl_true, decl_stated=decl_stated, bias_deg=bias_deg)


def _draw_target(cfg, geo, tl, fault_of, acq_ids, rng_rtk, rng_fault, in_window) -> dict:
    """Target RTK (5 Hz): a constant error per window + white noise; carried between windows."""
    lat0, lon0 = np.radians(cfg.lat_deg), np.radians(cfg.lon_deg)
    n_acq = len(acq_ids)
    C_enu = np.diag(np.asarray(cfg.target_sigma_enu_m, float) ** 2)
    C_ecef = enu_cov_to_ecef(C_enu, lat0, lon0)
    win_err = _enu_to_ecef_vec(np.asarray(cfg.target_sigma_enu_m) * rng_rtk.standard_normal((n_acq, 3)), lat0, lon0)
    t_rtk = tl["rtk_t"]
    tnum = (t_rtk - tl["win_start"][0]) / _SEC
    ws = (tl["win_start"] - tl["win_start"][0]) / _SEC
    we = (tl["win_end"] - tl["win_start"][0]) / _SEC
    # piecewise linear: hold position during each window, move linearly during the gaps
    knots_t = np.ravel(np.column_stack([ws, we]))
    truth_pos = np.stack([np.interp(tnum, knots_t, np.repeat(geo["target_ecef_m"][:, i], 2)) for i in range(3)], -1)
    if cfg.phase_centre_offset_m:            # RTK measures the phase centre, that far above the visual centre
        truth_pos = truth_pos - cfg.phase_centre_offset_m * M_ned_ecef(lat0, lon0)[2]
    err = np.stack([np.interp(tnum, knots_t, np.repeat(win_err[:, i], 2)) for i in range(3)], -1)
    n_rtk = len(t_rtk)
    white = cfg.target_white_sigma_m * rng_rtk.standard_normal((n_rtk, 3))
    Q = np.ones(n_rtk, int)
    cov = np.broadcast_to(C_ecef, (n_rtk, 3, 3)).copy()
    nf = min(cfg.float_epochs, int(np.sum(tnum < 0)))
    Q[:nf] = 2
    white[:nf] += cfg.float_sigma_m * rng_rtk.standard_normal((nf, 3))
    cov[:nf] = np.eye(3) * cfg.float_sigma_m ** 2 + C_ecef
    ns = np.clip(np.round(13 + np.cumsum(rng_rtk.normal(0, 0.05, n_rtk))), 8, 18).astype(int)
    fault_offset = {}
    for i, category in sorted(fault_of.items()):
        if category == "rtk_float":
            w = in_window(t_rtk, i)
            az = rng_fault.uniform(0, 2 * np.pi)
            off = _enu_to_ecef_vec(cfg.fault_rtk_offset_m * np.array([np.sin(az), np.cos(az), 0.0]), lat0, lon0)
            fault_offset[acq_ids[i]] = off.tolist()
            white[w] += off + 0.3 * cfg.fault_rtk_sigma_m * rng_fault.standard_normal((int(w.sum()), 3))
            Q[w] = 2
            cov[w] = np.eye(3) * cfg.fault_rtk_sigma_m ** 2
    return dict(time=t_rtk, xyz_m=truth_pos + err + white, Q=Q, ns=ns, cov_ecef_m2=cov,
                ratio=np.where(Q == 1, 30.0, 1.5), window_error=win_err, fault_offset=fault_offset)


def _M_ecef_body_true(cfg) -> np.ndarray:
    lat0, lon0 = np.radians(cfg.lat_deg), np.radians(cfg.lon_deg)
    return (M321(*np.radians([cfg.heading_deg, cfg.pitch_deg, cfg.roll_deg])) @ M_ned_ecef(lat0, lon0)).T


def _draw_surveys(cfg, geo, tl, rng_survey) -> tuple[dict, np.ndarray]:
    """Camera surveys (1 Hz) of each camera's antenna (``antenna_offset_body_m`` from the projection centre):
    one offset per camera + white noise; sd columns report the offset's sigma."""
    cam_err = cfg.camera_survey_sigma_m * rng_survey.standard_normal((len(cfg.cameras), 3))
    antenna = [np.asarray(geo["camera_ecef_m"][k]) - _M_ecef_body_true(cfg) @ np.asarray(c.antenna_offset_body_m, float)
               if any(c.antenna_offset_body_m) else geo["camera_ecef_m"][k] for k, c in enumerate(cfg.cameras)]
    n_sv = int(round(cfg.survey_s * cfg.survey_rate_hz))
    cov_sv = np.broadcast_to(np.eye(3) * cfg.camera_survey_sigma_m ** 2, (n_sv, 3, 3))
    surveys = {}
    for k, cam in enumerate(cfg.cameras):
        t = tl["survey_start"][k] + np.round(np.arange(n_sv) / cfg.survey_rate_hz * 1e9).astype("timedelta64[ns]")
        xyz = antenna[k] + cam_err[k] + cfg.camera_white_sigma_m * rng_survey.standard_normal((n_sv, 3))
        surveys[cam.id] = dict(time=t, xyz_m=xyz, Q=np.ones(n_sv, int), ns=np.full(n_sv, 14), cov_ecef_m2=cov_sv,
                               ratio=30.0)
    return surveys, cam_err


def _scene(cfg, cam, uv, r, rng, static) -> dict:
    """The real-scene render options of one image (none drawn when the config asks for none)."""
    out = {}
    if cfg.n_lookalikes:
        n_static = {"static": cfg.n_lookalikes, "moving": 0}.get(cfg.lookalike_motion, cfg.n_lookalikes // 2)
        moving = []
        while len(moving) < cfg.n_lookalikes - n_static:
            du, dv = rng.uniform(0.05, 0.95) * cam.width, rng.uniform(0.05, 0.95) * cam.height
            if np.hypot(du - uv[0], dv - uv[1]) > 6 * r:
                moving.append((du, dv, rng.uniform(0.9, 1.1), rng.uniform(0.9, 1.1)))
        fixed = [s for s in static[:n_static] if np.hypot(s[0] - uv[0], s[1] - uv[1]) > 4 * r]
        out["lookalikes"] = fixed + moving
    if cfg.lamp_brightness:
        a = rng.uniform(0, 2 * np.pi)
        lamp = (uv[0] + cam.width / 3 * np.cos(a), uv[1] + cam.width / 3 * np.sin(a), 1.0, cfg.lamp_brightness)
        if 0 <= lamp[0] < cam.width and 0 <= lamp[1] < cam.height:
            out.setdefault("lookalikes", []).append(lamp)
    if cfg.pole:
        out["pole"] = (max(2.0, 0.5 * r), 0.5 * cfg.contrast)
    if cfg.vignetting:
        out["vignetting"] = cfg.vignetting
    if cfg.occlusion_fraction:
        out["occlusion"] = (cfg.occlusion_fraction, float(rng.uniform(0, 360)))
    if cfg.n_hot_spots and cam.kind == "ir16":
        out["hot_spots"] = [(rng.uniform(0, cam.width), rng.uniform(0, cam.height), r * rng.uniform(0.7, 4.0),
                             cfg.contrast * rng.uniform(0.3, 1.0)) for _ in range(cfg.n_hot_spots)]
    return out


def _draw_images(cfg, geo, fault_of, acq_ids, rng_img) -> tuple[list, list]:
    """Per image (acquisition-major, camera order): its render parameters, drawn in a fixed order."""
    jobs, image_truth = [], [dict() for _ in acq_ids]
    real_scene = cfg.n_lookalikes or cfg.lamp_brightness or cfg.pole or cfg.vignetting or cfg.occlusion_fraction \
        or cfg.n_hot_spots
    statics = {c.id: [(rng_img.uniform(0.1, 0.9) * c.width, rng_img.uniform(0.1, 0.9) * c.height, 1.0, 1.05)
                      for _ in range(cfg.n_lookalikes)] for c in cfg.cameras} if cfg.n_lookalikes else {}
    for i in range(len(acq_ids)):
        for k, cam in enumerate(cfg.cameras):
            if not geo["seen"][i, k]:
                continue
            uv, r = geo["uv_px"][i, k], geo["radius_px"][i, k]
            kw = dict(kind=cam.kind, contrast=cfg.contrast, polarity=cfg.polarity, blur_sigma_px=cfg.blur_sigma_px,
                      noise_sigma=cfg.noise_sigma,
                      background=cfg.backgrounds[int(rng_img.integers(len(cfg.backgrounds)))],
                      saturate=bool(rng_img.uniform() < cfg.saturate_fraction),
                      distractors=_distractors(cfg, cam, uv, r, rng_img), rng=int(rng_img.integers(2**63)))
            if real_scene:
                kw.update(_scene(cfg, cam, uv, r, rng_img, statics.get(cam.id, [])))
            path = f"images/{cam.id}/{acq_ids[i]}.png"
            uv_drawn = uv
            if fault_of.get(i) == "wrong_target":  # hide the target, draw the same blob beside it
                towards = np.array([(cam.width - 1) / 2, (cam.height - 1) / 2]) - uv
                n_ = np.linalg.norm(towards)
                uv_drawn = uv + cfg.fault_target_offset_px * (towards / n_ if n_ > 1 else np.array([1.0, 0.0]))
            elif fault_of.get(i) == "target_hidden":  # rendered far outside the frame: not in the image
                uv_drawn = np.array([-10.0 * cam.width, -10.0 * cam.height])
            jobs.append((path, cam.width, cam.height, uv_drawn, r, kw))
            image_truth[i][cam.id] = dict(image=path, u_px=float(uv[0]), v_px=float(uv[1]), radius_px=float(r),
                                          background=kw["background"], saturated=kw["saturate"],
                                          distractors=[list(map(float, d)) for d in kw["distractors"]])
            if "lookalikes" in kw:
                image_truth[i][cam.id]["lookalikes"] = [list(map(float, d)) for d in kw["lookalikes"]]
            if fault_of.get(i) == "wrong_target":
                image_truth[i][cam.id].update(blob_u_px=float(uv_drawn[0]), blob_v_px=float(uv_drawn[1]))
            elif fault_of.get(i) == "target_hidden":
                image_truth[i][cam.id]["hidden"] = True
    return jobs, image_truth


def _truth(cfg, preset, seed, geo, tl, acq_ids, fault_of, ahrs, target, cam_err, intrs, image_truth, nominal):
    scale = cfg.time_scale
    starts, ends = iso_times(tl["win_start"], scale), iso_times(tl["win_end"], scale)
    truth = {
        "format": "boresight-truth v1",
        "preset": preset, "seed": int(seed), "time_scale": scale,
        "site": {"lat_deg": cfg.lat_deg, "lon_deg": cfg.lon_deg, "h_m": cfg.h_m},
        "attitude_true_deg": {"heading": cfg.heading_deg, "pitch": cfg.pitch_deg, "roll": cfg.roll_deg},
        "declination_true_deg": ahrs["decl_true"],
        "declination_stated_deg": ahrs["decl_stated"],
        "ahrs_bias_deg": {"heading": ahrs["bias_deg"][0], "pitch": ahrs["bias_deg"][1], "roll": ahrs["bias_deg"][2]},
        "ahrs_origin_ecef_m": geo["ahrs_ecef_m"].tolist(),
        "phase_centre_offset_m": cfg.phase_centre_offset_m,
        "cameras": {},
        "acquisitions": [],
        "noise_model": noise_model(cfg),
        "faults": {category: list(ids) for category, ids in (cfg.faults or {}).items()},
    }
    for k, (cam, intr) in enumerate(zip(cfg.cameras, intrs)):
        M = cam.M_cam_body()
        truth["cameras"][cam.id] = {
            "kind": cam.kind,
            "yaw_deg": cam.ypr_deg[0], "pitch_deg": cam.ypr_deg[1], "roll_deg": cam.ypr_deg[2],
            "M_cam_body": M.tolist(), "quaternion_wxyz": quaternion_wxyz_from_matrix(M).tolist(),
            "nominal_ypr_deg": nominal[cam.id],
            "position_body_m": list(cam.position_body_m),
            "antenna_offset_body_m": list(cam.antenna_offset_body_m),
            "position_ecef_m": geo["camera_ecef_m"][k].tolist(),
            "survey_error_ecef_m": cam_err[k].tolist(),
            "survey_start": iso_times(tl["survey_start"][k:k + 1], scale)[0],
            "intrinsics": {"width": intr.width, "height": intr.height, "K": intr.K.tolist(),
                           "dist": intr.dist.tolist()},
            "n_images": int(geo["seen"][:, k].sum()),
        }
    for i in range(len(acq_ids)):
        truth["acquisitions"].append({
            "id": acq_ids[i], "start": starts[i], "end": ends[i],
            "designed_for": cfg.cameras[geo["designed_for"][i]].id,
            "target_ecef_m": geo["target_ecef_m"][i].tolist(),
            "target_window_error_ecef_m": target["window_error"][i].tolist(),
            "images": image_truth[i],
            "fault": fault_of.get(i),
        })
        if acq_ids[i] in target["fault_offset"]:
            truth["acquisitions"][-1]["rtk_float_offset_ecef_m"] = target["fault_offset"][acq_ids[i]]
    return truth


def _nominal(ypr_deg, step) -> list[float]:
    """The truth rounded to ``step`` deg, yaw and roll wrapped into (-180, 180] (session.toml's ranges)."""
    out = [float(np.round(a / step) * step) + 0.0 for a in ypr_deg]
    for k in (0, 2):
        out[k] = float(180.0 - np.mod(180.0 - out[k], 360.0)) + 0.0
    return out


def draw_session(cfg: SimConfig, *, seed: int = 0, preset: str = "paper") -> SimulatedSession:
    """Draw a whole simulated session from ``cfg`` and ``seed`` (see the module docstring)."""
    # the first six streams are those of a clean session; faults draw from their own seventh stream
    rng_geom, rng_ahrs, rng_decl, rng_rtk, rng_survey, rng_img, rng_fault, rng_offsets = (
        np.random.default_rng(s) for s in np.random.SeedSequence(int(seed)).spawn(8))
    geo = design_geometry(cfg, rng_geom)
    n_acq = len(geo["target_ecef_m"])
    tl = _timeline(cfg, len(cfg.cameras), n_acq)
    acq_ids = [f"T{i + 1:02d}" for i in range(n_acq)]
    fault_of = _faults_by_index(cfg, acq_ids)

    def in_window(t, i):
        return (t >= tl["win_start"][i]) & (t <= tl["win_end"][i])

    ahrs = _draw_ahrs(cfg, tl, fault_of, rng_decl, rng_ahrs, rng_fault, in_window)
    target = _draw_target(cfg, geo, tl, fault_of, acq_ids, rng_rtk, rng_fault, in_window)
    surveys, cam_err = _draw_surveys(cfg, geo, tl, rng_survey)
    intrs = [c.intrinsics() for c in cfg.cameras]
    jobs, image_truth = _draw_images(cfg, geo, fault_of, acq_ids, rng_img)
    starts, ends = iso_times(tl["win_start"], cfg.time_scale), iso_times(tl["win_end"], cfg.time_scale)
    rows = tuple([acq_ids[i], starts[i], ends[i]] + [image_truth[i].get(c.id, {}).get("image", "") for c in cfg.cameras]
                 for i in range(n_acq))
    nominal = {c.id: _nominal(c.ypr_deg, cfg.nominal_round_deg) for c in cfg.cameras}
    truth = _truth(cfg, preset, seed, geo, tl, acq_ids, fault_of, ahrs, target, cam_err, intrs, image_truth, nominal)
    toml = session_toml(cfg, preset, seed, ahrs["decl_stated"], nominal, stated_offsets(cfg, rng_offsets))
    if cfg.marks:                            # reference marks (simulate.marks), from their own stream
        from .marks import draw_marks
        mark_surveys, toml["marks"], truth["datum"] = draw_marks(cfg, geo, tl, seed, ahrs["bias_deg"], cfg.cameras)
        surveys = {**surveys, **mark_surveys}
    return SimulatedSession(cfg, cfg.time_scale, ahrs, target, surveys, {c.id: i for c, i in zip(cfg.cameras, intrs)},
                            tuple(jobs), rows, toml, truth)
