"""Synthetic boresighting sessions (the paper's set-up) with a known truth, images included.

``simulate_session(out, preset="paper", seed=0, overwrite=False, **overrides)`` writes a complete session
folder (format v1: session.toml, acquisitions.csv, ahrs.csv, gnss/*.pos, intrinsics/*.yaml, images/) and
``truth.json``, and returns the truth as a dict.

Geometry (all exact, no noise): the aircraft is parked at ``site`` with true attitude (heading, pitch,
roll); the AHRS is the body origin; each camera sits at ``position_body_m`` with mounting
``M_cam_body = M321(yaw, pitch, roll)`` (paper Table 3). Target positions are designed per camera: a
``grid`` (nx, ny) of pixels spanning ``grid_fill`` of its image, each back-projected to the plane at
``distance_m`` along that camera's optical axis. Every acquisition lists the image of every camera that
sees the target inside its frame with a margin. The true pixel of a target in a camera is
``cam_to_pixel(M_cam_body @ line_of_sight_body(target, camera, true attitude))`` (NED at the camera).

Noise model (every draw from one seeded generator, per component, so the same seed gives byte-identical
files; the sigmas are in ``SimConfig`` and echoed in truth.json and session.toml ``[errors]``):

* target RTK: one offset per acquisition window ~ N(0, C), C = diag(``target_sigma_enu_m``)^2 in
  East/North/Up, plus white epoch noise N(0, ``target_white_sigma_m``^2 I). Every epoch's sd columns
  report C, i.e. the error of the window mean (RTK errors are time-correlated). All epochs are fixed
  (Q=1) except ``float_epochs`` float (Q=2, sd ``float_sigma_m``) epochs at the start of the file,
  before the first window. Between windows the target is carried (positions interpolated).
* camera survey: one offset per camera ~ N(0, ``camera_survey_sigma_m``^2 I) (3 mm + 1 ppm -> 4 mm per
  axis) plus white N(0, ``camera_white_sigma_m``^2 I); sd columns report the offset's sigma.
* AHRS: one constant bias per session ~ N(0, diag(``ahrs_bias_sigma_deg``)^2) on (heading, pitch, roll)
  plus white noise with sd ``ahrs_noise_sigma_deg`` per sample. The heading is written MAGNETIC:
  ``heading_true - declination_true + bias + noise`` wrapped into [0, 360).
* declination: true value = WMM2025 at the site and date (or ``declination_deg``); session.toml states
  ``true + N(0, declination_sigma_deg^2)``.
* pixels: the target is rendered at its true pixel by :func:`boresight.render.render_target_image`;
  the renderer's noise (and blur, clutter, distractors) is the only pixel error. ``pixel_sigma_px`` is
  the 1-sigma declared for extraction in ``[errors]``.

Faults (``faults={"ahrs_disturbed": [...], "rtk_float": [...], "wrong_target": [...]}`` by acquisition id,
or ``preset="faults"``; see ``FAULTS``): drawn from a seventh random stream after the clean data, so a
faulty session equals the clean session of the same seed except inside the faulty windows and images.
truth.json records them (``faults`` and each acquisition's ``fault``).
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import tomli_w

from ..errors import InputError
from ..estimate.observations import line_of_sight_body
from ..formats.intrinsics import write_intrinsics
from ..geometry.attitude import M321, quaternion_wxyz_from_matrix
from ..geometry.camera import Intrinsics, cam_to_pixel, pixel_to_cam
from ..geometry.geodesy import (
    M_ned_ecef,
    ecef_to_geodetic,
    enu_cov_to_ecef,
    geodetic_to_ecef,
)

_SEC = np.timedelta64(1_000_000_000, "ns")


@dataclass(frozen=True)
class CameraSpec:
    """One simulated camera: image kind, pinhole + plumb-bob optics, true mounting and position."""

    id: str
    kind: str                      # "mono8" | "rgb8" | "ir16" (render.render_target_image kinds)
    width: int
    height: int
    fov_deg: tuple[float, float]   # horizontal, vertical FOV of the undistorted pinhole
    principal_offset_px: tuple[float, float]  # (cx, cy) minus the image centre ((W-1)/2, (H-1)/2)
    dist: tuple[float, float, float, float, float]  # k1 k2 p1 p2 k3
    ypr_deg: tuple[float, float, float]             # true mounting: M_cam_body = M321(yaw, pitch, roll)
    position_body_m: tuple[float, float, float]     # projection centre in the body frame (AHRS origin)
    grid: tuple[int, int]          # target positions designed for this camera: nx x ny (0 = none)

    def intrinsics(self) -> Intrinsics:
        fx = (self.width / 2) / np.tan(np.radians(self.fov_deg[0] / 2))
        fy = (self.height / 2) / np.tan(np.radians(self.fov_deg[1] / 2))
        cx = (self.width - 1) / 2 + self.principal_offset_px[0]
        cy = (self.height - 1) / 2 + self.principal_offset_px[1]
        K = np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
        return Intrinsics(self.width, self.height, K, np.array(self.dist, dtype=float))

    def M_cam_body(self) -> np.ndarray:
        return M321(*np.radians(self.ypr_deg))


# Visible optics: FOV 48.6 x 37.6 deg at 1280 x 960 (paper Table 1); mostly radial barrel distortion,
# ~25 px at the left/right FOV limits and ~30 px in the corners (paper Figure 4, "25-30 pixels").
_VIS_DIST = (-0.32, 0.62, 2.0e-4, -1.5e-4, 0.0)
_IR_DIST = (-0.12, 0.10, 1.0e-4, 1.0e-4, 0.0)

PAPER_CAMERAS = (
    CameraSpec("pan", "mono8", 1280, 960, (48.6, 37.6), (3.2, -2.1), _VIS_DIST,
               (-3.94, 0.06, -1.06), (2.0, -0.15, -0.6), (5, 3)),
    CameraSpec("colour", "rgb8", 1280, 960, (48.6, 37.6), (-1.7, 2.6), (-0.31, 0.60, -1.0e-4, 2.0e-4, 0.0),
               (3.89, -1.48, -1.48), (2.0, 0.15, -0.6), (5, 3)),
    CameraSpec("ir", "ir16", 320, 240, (24.0, 18.0), (0.8, -0.6), _IR_DIST,
               (0.85, 0.29, -1.27), (2.0, 0.0, -0.75), (4, 2)),
)


@dataclass(frozen=True)
class SimConfig:
    """Everything a simulated session depends on (besides the seed). Any field can be overridden."""

    cameras: tuple[CameraSpec, ...] = PAPER_CAMERAS
    # site and true parked attitude
    lat_deg: float = 41.116          # near Capua airfield, Italy
    lon_deg: float = 14.178
    h_m: float = 70.0                # ellipsoidal height of the AHRS
    heading_deg: float = 123.4       # TRUE heading
    pitch_deg: float = 0.8
    roll_deg: float = -0.4
    declination_deg: float | None = None  # true declination (east +); None = WMM2025 at site and date
    # time line
    start: str = "2026-06-15T08:30:00"    # first camera survey starts, GPST
    time_scale: str = "GPST"              # scale of every time written ("GPST" or "UTC")
    survey_s: float = 180.0               # each camera survey: duration, 1 Hz, then survey_gap_s
    survey_rate_hz: float = 1.0
    survey_gap_s: float = 30.0
    lead_s: float = 30.0                  # target RTK running before the first window
    window_s: float = 20.0                # acquisition windows: length and gap between them
    gap_s: float = 10.0
    ahrs_rate_hz: float = 20.0
    rtk_rate_hz: float = 5.0
    # target placement
    distance_m: float = 4.0               # target plane distance along the designing camera's axis
    grid_fill: float = 0.8                # fraction of width/height the grid spans
    grid_jitter: float = 0.01             # uniform jitter of each grid point, fraction of width/height
    antenna_diameter_m: float = 0.15
    # noise model
    target_sigma_enu_m: tuple[float, float, float] = (0.01, 0.01, 0.02)
    target_white_sigma_m: float = 0.0015
    float_epochs: int = 10
    float_sigma_m: float = 0.3
    camera_survey_sigma_m: float = 0.004
    camera_white_sigma_m: float = 0.001
    ahrs_bias_sigma_deg: tuple[float, float, float] = (0.1, 0.05, 0.05)
    ahrs_noise_sigma_deg: tuple[float, float, float] = (0.05, 0.01, 0.01)
    declination_sigma_deg: float = 0.05
    pixel_sigma_px: float = 0.1
    # images (render.render_target_image)
    contrast: float = 0.5
    blur_sigma_px: float = 1.0
    noise_sigma: float = 0.01
    backgrounds: tuple[str, ...] = ("flat",)   # one chosen at random per image
    n_distractors: int = 0
    saturate_fraction: float = 0.0
    polarity: int = +1
    nominal_round_deg: float = 1.0    # nominal_ypr_deg = truth rounded to this step
    # injected faults (see FAULTS): {category: acquisition ids}; None = a clean session
    faults: dict | None = None
    fault_ahrs_sigma_deg: tuple[float, float, float] = (0.6, 0.12, 0.12)  # "ahrs_disturbed" in-window noise
    fault_rtk_offset_m: float = 0.20      # "rtk_float": horizontal offset of the float epochs
    fault_rtk_sigma_m: float = 0.15       # "rtk_float": sd columns of the float epochs
    fault_target_offset_px: float = 40.0  # "wrong_target": the blob is this far from the true pixel


#: Fault categories ``simulate_session(faults={category: [acquisition ids]})`` can inject, and what each
#: does to the acquisition's window / images (the clean data are drawn first, so the rest of the session
#: is identical to the clean session of the same seed):
FAULTS = {
    "ahrs_disturbed": "extra white AHRS noise (fault_ahrs_sigma_deg) in the window, as from a person "
                      "walking in the aircraft",
    "rtk_float": "every target epoch in the window is a float solution (Q=2) offset by fault_rtk_offset_m "
                 "horizontally, sd columns fault_rtk_sigma_m",
    "wrong_target": "the target is hidden and an identical blob is rendered fault_target_offset_px from its "
                    "true pixel (towards the image centre) in every image of the acquisition",
    "target_hidden": "the target is not in the images of the acquisition (hidden behind a wheel)",
}


PRESETS: dict[str, dict] = {
    "paper": {},
    "hard": dict(contrast=0.2, blur_sigma_px=2.0, noise_sigma=0.03, backgrounds=("gradient", "clutter"),
                 n_distractors=3, saturate_fraction=0.25, pixel_sigma_px=0.3),
    # the paper's session with the kinds of bad data a real session brings (needs >= 12 acquisitions)
    "faults": dict(faults={"ahrs_disturbed": ("T03", "T07"), "rtk_float": ("T05",), "wrong_target": ("T09",),
                           "target_hidden": ("T12",)}),
}


def make_config(preset: str = "paper", **overrides) -> SimConfig:
    """The preset's ``SimConfig`` with ``overrides`` applied. Extra keys: ``grid`` = (nx, ny) for every
    camera or {camera id: (nx, ny)}; ``camera_ids`` = the cameras to keep."""
    if preset not in PRESETS:
        raise InputError(f"unknown preset {preset!r} (one of {', '.join(PRESETS)})", field="preset")
    kw = {**PRESETS[preset], **overrides}
    grid = kw.pop("grid", None)
    camera_ids = kw.pop("camera_ids", None)
    names = {f.name for f in dataclasses.fields(SimConfig)}
    for key in kw:
        if key not in names:
            raise InputError(f"unknown simulation parameter (known: {', '.join(sorted(names))})", field=key)
    cfg = SimConfig(**kw)
    cams = cfg.cameras
    if camera_ids is not None:
        unknown = set(camera_ids) - {c.id for c in cams}
        if unknown or not camera_ids:
            raise InputError(f"unknown camera ids {sorted(unknown)} (known: {[c.id for c in cams]})",
                             field="camera_ids")
        cams = tuple(c for c in cams if c.id in set(camera_ids))
    if grid is not None:
        g = grid if isinstance(grid, dict) else {c.id: grid for c in cams}
        cams = tuple(dataclasses.replace(c, grid=tuple(g.get(c.id, c.grid))) for c in cams)
    if cfg.time_scale not in ("GPST", "UTC"):
        raise InputError("must be GPST or UTC", field="time_scale")
    faults = None
    if cfg.faults:
        if not isinstance(cfg.faults, dict):
            raise InputError("must be a dict {category: [acquisition ids]}", field="faults")
        faults, seen = {}, {}
        for category, ids in cfg.faults.items():
            if category not in FAULTS:
                raise InputError(f"unknown fault category {category!r} (known: {', '.join(FAULTS)})", field="faults")
            ids = (ids,) if isinstance(ids, str) else tuple(ids)
            for a in ids:
                if a in seen:
                    raise InputError(f"acquisition {a!r} has two faults ({seen[a]}, {category})", field="faults")
                seen[a] = category
            faults[category] = ids
    return dataclasses.replace(cfg, cameras=cams, faults=faults)


# ----------------------------------------------------------------------------------------- geometry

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
        r_cam = cfg.distance_m * b_cam / b_cam[:, :1]            # on the plane x_cam = distance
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


def _margin_px(cfg: SimConfig, cam: CameraSpec, intr: Intrinsics, radius_px=None):
    """Target disc + blur + a few pixels must be inside the frame."""
    if radius_px is None:
        radius_px = intr.K[0, 0] * cfg.antenna_diameter_m / 2 / cfg.distance_m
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


def _iso(t_gpst, scale: str) -> list[str]:
    from ..geometry.timescales import from_gpst
    return [str(s) for s in np.datetime_as_string(from_gpst(np.asarray(t_gpst), scale), unit="ms")]


# ----------------------------------------------------------------------------------------- session

_OURS = ("session.toml", "acquisitions.csv", "ahrs.csv", "truth.json", "gnss", "intrinsics", "images")


def _prepare(out: Path, overwrite: bool) -> None:
    if out.exists() and not out.is_dir():
        raise InputError("exists and is not a folder", file=out)
    if out.is_dir() and any(out.iterdir()):
        if not overwrite:
            raise InputError("exists and is not empty (use --force / overwrite=True to replace it)", file=out)
        for name in _OURS:  # only what a simulation writes; anything else in the folder is left alone
            p = out / name
            if p.is_dir():
                shutil.rmtree(p)
            elif p.exists():
                p.unlink()
    out.mkdir(parents=True, exist_ok=True)


def _enu_to_ecef_vec(v_enu, lat, lon):
    M = M_ned_ecef(lat, lon)  # rows N, E, D
    return v_enu[..., 0:1] * M[1] + v_enu[..., 1:2] * M[0] - v_enu[..., 2:3] * M[2]


def simulate_session(out, preset: str = "paper", seed: int = 0, overwrite: bool = False, **overrides) -> dict:
    """Write a simulated session folder at ``out`` and return its truth (the content of truth.json).

    ``preset``: "paper" (the paper's set-up), "hard" (clutter, gradients, distractors, blur, low
    contrast, some saturated targets) or "faults" (paper + two disturbed AHRS windows, a float RTK window
    a wrong and a hidden target). ``faults``: {category: acquisition ids} (see ``FAULTS``). ``overrides``: any :class:`SimConfig` field (e.g.
    ``distance_m``, ``heading_deg``, ``time_scale="UTC"``, ``ahrs_noise_sigma_deg``) plus ``grid`` and
    ``camera_ids`` (see :func:`make_config`). Raises ``InputError`` if ``out`` exists and is not empty
    and ``overwrite`` is false.
    """
    from ..formats import rtklib
    from ..geometry.declination import decimal_year, wmm_declination_deg
    from ..image.render import render_target_image

    cfg = make_config(preset, **overrides)
    out = Path(out)
    _prepare(out, overwrite)
    # the first six streams are those of a clean session; faults draw from their own seventh stream
    rng_geom, rng_ahrs, rng_decl, rng_rtk, rng_survey, rng_img, rng_fault = (
        np.random.default_rng(s) for s in np.random.SeedSequence(int(seed)).spawn(7))

    geo = design_geometry(cfg, rng_geom)
    cams, ncam = cfg.cameras, len(cfg.cameras)
    n_acq = len(geo["target_ecef_m"])
    tl = _timeline(cfg, ncam, n_acq)
    acq_ids = [f"T{i + 1:02d}" for i in range(n_acq)]
    fault_of = {}  # acquisition index -> fault category
    for category, ids in (cfg.faults or {}).items():
        for a in ids:
            if a not in acq_ids:
                raise InputError(f"fault {category!r}: no acquisition {a!r} in this session ({acq_ids[0]} .. "
                                 f"{acq_ids[-1]})" if acq_ids else "the session has no acquisition", field="faults")
            fault_of[acq_ids.index(a)] = category

    def in_window(t, i):
        return (t >= tl["win_start"][i]) & (t <= tl["win_end"][i])
    lat0, lon0 = np.radians(cfg.lat_deg), np.radians(cfg.lon_deg)
    scale = cfg.time_scale

    # --- declination and AHRS
    decl_true = cfg.declination_deg
    if decl_true is None:
        decl_true = wmm_declination_deg(cfg.lat_deg, cfg.lon_deg, cfg.h_m, decimal_year(cfg.start))[0]
    decl_true = float(decl_true)
    decl_stated = round(decl_true + cfg.declination_sigma_deg * rng_decl.standard_normal(), 3)
    bias_deg = np.asarray(cfg.ahrs_bias_sigma_deg, float) * rng_ahrs.standard_normal(3)
    n_ahrs = len(tl["ahrs_t"])
    noise_deg = np.asarray(cfg.ahrs_noise_sigma_deg, float) * rng_ahrs.standard_normal((n_ahrs, 3))
    for i, category in sorted(fault_of.items()):
        if category == "ahrs_disturbed":
            w = in_window(tl["ahrs_t"], i)
            noise_deg[w] += np.asarray(cfg.fault_ahrs_sigma_deg, float) * rng_fault.standard_normal((int(w.sum()), 3))
    ypr_written = np.array([cfg.heading_deg - decl_true, cfg.pitch_deg, cfg.roll_deg]) + bias_deg + noise_deg
    heading_mag = np.round(np.mod(ypr_written[:, 0], 360.0), 4) % 360.0
    with open(out / "ahrs.csv", "w", newline="") as f:
        f.write("time,heading_deg,pitch_deg,roll_deg\n")
        for t, h, p, r in zip(_iso(tl["ahrs_t"], scale), heading_mag, ypr_written[:, 1], ypr_written[:, 2]):
            f.write(f"{t},{h:.4f},{p:.4f},{r:.4f}\n")

    # --- target RTK (5 Hz): constant error per window + white noise; carried between windows
    (out / "gnss").mkdir()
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
    rtk_fault_offset = {}
    for i, category in sorted(fault_of.items()):
        if category == "rtk_float":
            w = in_window(t_rtk, i)
            az = rng_fault.uniform(0, 2 * np.pi)
            off = _enu_to_ecef_vec(cfg.fault_rtk_offset_m * np.array([np.sin(az), np.cos(az), 0.0]), lat0, lon0)
            rtk_fault_offset[acq_ids[i]] = off.tolist()
            white[w] += off + 0.3 * cfg.fault_rtk_sigma_m * rng_fault.standard_normal((int(w.sum()), 3))
            Q[w] = 2
            cov[w] = np.eye(3) * cfg.fault_rtk_sigma_m ** 2
    rtklib.write_pos(out / "gnss" / "target.pos", t_rtk, truth_pos + err + white, Q, ns, cov,
                     time_scale=scale, age_s=1.0, ratio=np.where(Q == 1, 30.0, 1.5), program="boresight simulate")

    # --- camera surveys (1 Hz): one offset per camera + white noise
    cam_err = cfg.camera_survey_sigma_m * rng_survey.standard_normal((ncam, 3))
    n_sv = int(round(cfg.survey_s * cfg.survey_rate_hz))
    cov_sv = np.broadcast_to(np.eye(3) * cfg.camera_survey_sigma_m ** 2, (n_sv, 3, 3))
    for k, cam in enumerate(cams):
        t = tl["survey_start"][k] + np.round(np.arange(n_sv) / cfg.survey_rate_hz * 1e9).astype("timedelta64[ns]")
        xyz = geo["camera_ecef_m"][k] + cam_err[k] + cfg.camera_white_sigma_m * rng_survey.standard_normal((n_sv, 3))
        rtklib.write_pos(out / "gnss" / f"{cam.id}.pos", t, xyz, np.ones(n_sv, int),
                         np.full(n_sv, 14), cov_sv, time_scale=scale, age_s=1.0, ratio=30.0,
                         program="boresight simulate")

    # --- intrinsics
    intrs = [c.intrinsics() for c in cams]
    for cam, intr in zip(cams, intrs):
        write_intrinsics(out / "intrinsics" / f"{cam.id}.yaml", intr)

    # --- images: parameters drawn in a fixed order, rendered and written in threads (seeded per image)
    jobs, image_truth = [], [dict() for _ in range(n_acq)]
    for i in range(n_acq):
        for k, cam in enumerate(cams):
            if not geo["seen"][i, k]:
                continue
            uv, r = geo["uv_px"][i, k], geo["radius_px"][i, k]
            kw = dict(kind=cam.kind, contrast=cfg.contrast, polarity=cfg.polarity, blur_sigma_px=cfg.blur_sigma_px,
                      noise_sigma=cfg.noise_sigma,
                      background=cfg.backgrounds[int(rng_img.integers(len(cfg.backgrounds)))],
                      saturate=bool(rng_img.uniform() < cfg.saturate_fraction),
                      distractors=_distractors(cfg, cam, uv, r, rng_img), rng=int(rng_img.integers(2**63)))
            path = f"images/{cam.id}/{acq_ids[i]}.png"
            uv_drawn = uv
            if fault_of.get(i) == "wrong_target":  # hide the target, draw the same blob beside it
                towards = np.array([(cam.width - 1) / 2, (cam.height - 1) / 2]) - uv
                n_ = np.linalg.norm(towards)
                uv_drawn = uv + cfg.fault_target_offset_px * (towards / n_ if n_ > 1 else np.array([1.0, 0.0]))
            elif fault_of.get(i) == "target_hidden":  # rendered far outside the frame: not in the image
                uv_drawn = np.array([-10.0 * cam.width, -10.0 * cam.height])
            jobs.append((out / path, cam.width, cam.height, uv_drawn, r, kw))
            image_truth[i][cam.id] = dict(image=path, u_px=float(uv[0]), v_px=float(uv[1]), radius_px=float(r),
                                          background=kw["background"], saturated=kw["saturate"],
                                          distractors=[list(map(float, d)) for d in kw["distractors"]])
            if fault_of.get(i) == "wrong_target":
                image_truth[i][cam.id].update(blob_u_px=float(uv_drawn[0]), blob_v_px=float(uv_drawn[1]))
            elif fault_of.get(i) == "target_hidden":
                image_truth[i][cam.id]["hidden"] = True
    for cam in cams:
        (out / "images" / cam.id).mkdir(parents=True)

    def render(job):
        path, w, h, uv, r, kw = job
        img = render_target_image(w, h, uv, r, **kw)
        # noise-dominated pixels: no row filter + Huffman only is 2x faster than the default and as small
        ok, buf = cv2.imencode(".png", img, [cv2.IMWRITE_PNG_COMPRESSION, 1, cv2.IMWRITE_PNG_FILTER,
                                             cv2.IMWRITE_PNG_FILTER_NONE, cv2.IMWRITE_PNG_STRATEGY,
                                             cv2.IMWRITE_PNG_STRATEGY_HUFFMAN_ONLY])
        path.write_bytes(buf.tobytes())

    with ThreadPoolExecutor(max_workers=min(8, os.cpu_count() or 1)) as pool:
        list(pool.map(render, jobs))

    # --- acquisitions.csv
    starts, ends = _iso(tl["win_start"], scale), _iso(tl["win_end"], scale)
    with open(out / "acquisitions.csv", "w", newline="") as f:
        f.write(",".join(["id", "start", "end"] + [c.id for c in cams]) + "\n")
        for i in range(n_acq):
            row = [acq_ids[i], starts[i], ends[i]] + [image_truth[i].get(c.id, {}).get("image", "") for c in cams]
            f.write(",".join(row) + "\n")

    # --- session.toml
    nominal = {c.id: [float(np.round(a / cfg.nominal_round_deg) * cfg.nominal_round_deg) + 0.0 for a in c.ypr_deg]
               for c in cams}
    toml = {
        "name": f"sim-{preset}-seed{seed}",
        "time_scale": scale,
        "ahrs": {"file": "ahrs.csv", "heading_reference": "magnetic", "declination_deg": decl_stated},
        "target": {"file": "gnss/target.pos"},
        "cameras": [{"id": c.id, "intrinsics": f"intrinsics/{c.id}.yaml", "position": f"gnss/{c.id}.pos",
                     "nominal_ypr_deg": nominal[c.id]} for c in cams],
        "errors": {"ahrs_bias_sigma_deg": [float(s) for s in cfg.ahrs_bias_sigma_deg],
                   "declination_sigma_deg": float(cfg.declination_sigma_deg),
                   "pixel_sigma_px": float(cfg.pixel_sigma_px)},
    }
    (out / "session.toml").write_bytes(tomli_w.dumps(toml).encode())

    # --- truth.json
    truth = {
        "format": "boresight-truth v1",
        "preset": preset, "seed": int(seed), "time_scale": scale,
        "site": {"lat_deg": cfg.lat_deg, "lon_deg": cfg.lon_deg, "h_m": cfg.h_m},
        "attitude_true_deg": {"heading": cfg.heading_deg, "pitch": cfg.pitch_deg, "roll": cfg.roll_deg},
        "declination_true_deg": decl_true,
        "declination_stated_deg": decl_stated,
        "ahrs_bias_deg": {"heading": bias_deg[0], "pitch": bias_deg[1], "roll": bias_deg[2]},
        "ahrs_origin_ecef_m": geo["ahrs_ecef_m"].tolist(),
        "cameras": {},
        "acquisitions": [],
        "noise_model": _noise_model(cfg),
        "faults": {category: list(ids) for category, ids in (cfg.faults or {}).items()},
    }
    for k, (cam, intr) in enumerate(zip(cams, intrs)):
        M = cam.M_cam_body()
        truth["cameras"][cam.id] = {
            "kind": cam.kind,
            "yaw_deg": cam.ypr_deg[0], "pitch_deg": cam.ypr_deg[1], "roll_deg": cam.ypr_deg[2],
            "M_cam_body": M.tolist(), "quaternion_wxyz": quaternion_wxyz_from_matrix(M).tolist(),
            "nominal_ypr_deg": nominal[cam.id],
            "position_body_m": list(cam.position_body_m),
            "position_ecef_m": geo["camera_ecef_m"][k].tolist(),
            "survey_error_ecef_m": cam_err[k].tolist(),
            "survey_start": _iso(tl["survey_start"][k:k + 1], scale)[0],
            "intrinsics": {"width": intr.width, "height": intr.height, "K": intr.K.tolist(),
                           "dist": intr.dist.tolist()},
            "n_images": int(geo["seen"][:, k].sum()),
        }
    for i in range(n_acq):
        truth["acquisitions"].append({
            "id": acq_ids[i], "start": starts[i], "end": ends[i],
            "designed_for": cams[geo["designed_for"][i]].id,
            "target_ecef_m": geo["target_ecef_m"][i].tolist(),
            "target_window_error_ecef_m": win_err[i].tolist(),
            "images": image_truth[i],
            "fault": fault_of.get(i),
        })
        if acq_ids[i] in rtk_fault_offset:
            truth["acquisitions"][-1]["rtk_float_offset_ecef_m"] = rtk_fault_offset[acq_ids[i]]
    truth = json.loads(json.dumps(truth, default=float))  # plain JSON types
    (out / "truth.json").write_text(json.dumps(truth, indent=1) + "\n")
    return truth


def _distractors(cfg: SimConfig, cam: CameraSpec, uv, radius_px, rng) -> list[tuple[float, float, float, float]]:
    """``n_distractors`` blobs (u, v, radius, amplitude) at least 4 target radii from the target."""
    out = []
    while len(out) < cfg.n_distractors:
        du, dv = rng.uniform(0, cam.width), rng.uniform(0, cam.height)
        if np.hypot(du - uv[0], dv - uv[1]) > 4 * radius_px:
            out.append((du, dv, radius_px * rng.uniform(0.3, 1.0), cfg.contrast * rng.uniform(0.3, 0.9)))
    return out


def _noise_model(cfg: SimConfig) -> dict:
    return {
        "target_rtk": {"window_offset_sigma_enu_m": list(cfg.target_sigma_enu_m),
                       "white_sigma_m": cfg.target_white_sigma_m,
                       "description": "one offset per acquisition window ~ N(0, C) (C = diag(sigma_enu)^2 "
                                      "in ENU) plus white epoch noise; sd columns report C, the error of the "
                                      "window mean; all epochs Q=1 except float_epochs Q=2 epochs before "
                                      "the first window",
                       "float_epochs": cfg.float_epochs, "float_sigma_m": cfg.float_sigma_m,
                       "rate_hz": cfg.rtk_rate_hz},
        "camera_survey": {"offset_sigma_m": cfg.camera_survey_sigma_m, "white_sigma_m": cfg.camera_white_sigma_m,
                          "description": "one offset per camera ~ N(0, sigma^2 I) (3 mm + 1 ppm) plus white "
                                         "noise; sd columns report the offset sigma",
                          "duration_s": cfg.survey_s, "rate_hz": cfg.survey_rate_hz},
        "ahrs": {"bias_sigma_deg": list(cfg.ahrs_bias_sigma_deg), "noise_sigma_deg": list(cfg.ahrs_noise_sigma_deg),
                 "description": "one constant bias per session on (heading, pitch, roll) plus white noise per "
                                "sample; heading written magnetic = true - declination_true + bias + noise",
                 "rate_hz": cfg.ahrs_rate_hz},
        "declination": {"sigma_deg": cfg.declination_sigma_deg,
                        "description": "stated = true + N(0, sigma^2), rounded to 0.001 deg"},
        "pixel": {"declared_sigma_px": cfg.pixel_sigma_px,
                  "description": "target rendered at its true pixel; image noise/blur/clutter is the only error",
                  "contrast": cfg.contrast, "blur_sigma_px": cfg.blur_sigma_px, "noise_sigma": cfg.noise_sigma,
                  "backgrounds": list(cfg.backgrounds), "n_distractors": cfg.n_distractors,
                  "saturate_fraction": cfg.saturate_fraction},
    }
