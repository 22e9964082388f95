"""Configuration of a simulated session: the cameras (:class:`SimCamera`), every parameter
(:class:`SimConfig`), the presets and the injectable faults. See :mod:`boresight.simulate` for the model."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, quoted
from ..geometry.attitude import M321
from ..geometry.camera import Intrinsics
from .preset_help import PRESET_HELP

__all__ = ["SimCamera", "PAPER_CAMERAS", "SimConfig", "FAULTS", "PRESETS", "PRESET_HELP", "make_config"]


@dataclass(frozen=True)
class SimCamera:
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
    antenna_offset_body_m: tuple[float, float, float] = (0.0, 0.0, 0.0)  # surveyed antenna -> projection centre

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
    SimCamera("pan", "mono8", 1280, 960, (48.6, 37.6), (3.2, -2.1), _VIS_DIST,
               (-3.94, 0.06, -1.06), (2.0, -0.15, -0.6), (5, 3)),
    SimCamera("colour", "rgb8", 1280, 960, (48.6, 37.6), (-1.7, 2.6), (-0.31, 0.60, -1.0e-4, 2.0e-4, 0.0),
               (3.89, -1.48, -1.48), (2.0, 0.15, -0.6), (5, 3)),
    SimCamera("ir", "ir16", 320, 240, (24.0, 18.0), (0.8, -0.6), _IR_DIST,
               (0.85, 0.29, -1.27), (2.0, 0.0, -0.75), (4, 2)),
)


@dataclass(frozen=True)
class SimConfig:
    """Everything a simulated session depends on (besides the seed). Any field can be overridden."""

    cameras: tuple[SimCamera, ...] = PAPER_CAMERAS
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
    distances_m: tuple[float, ...] | None = None  # or several: grid point k at distances_m[k % len] (6-DoF)
    grid_fill: float = 0.8                # fraction of width/height the grid spans
    grid_jitter: float = 0.01             # uniform jitter of each grid point, fraction of width/height
    antenna_diameter_m: float = 0.15
    state_diameter: bool = False          # session.toml states [target] diameter_m = antenna_diameter_m
    # noise model
    target_sigma_enu_m: tuple[float, float, float] = (0.01, 0.01, 0.02)
    target_white_sigma_m: float = 0.0015
    float_epochs: int = 10
    float_sigma_m: float = 0.3
    camera_survey_sigma_m: float = 0.004
    camera_white_sigma_m: float = 0.001
    ahrs_bias_sigma_deg: tuple[float, float, float] = (0.1, 0.05, 0.05)
    ahrs_noise_sigma_deg: tuple[float, float, float] = (0.05, 0.01, 0.01)
    ahrs_bias_deg: tuple[float, float, float] | None = None  # the AHRS's bias as given (None: drawn from its sigma)
    # the AHRS's deviation card (A, B, C, D, E) deg: its heading error A + B sin h + C cos h + D sin 2h + E cos 2h
    # at the magnetic heading h it reads, in place of the heading bias (None: the bias alone)
    ahrs_card_deg: tuple[float, float, float, float, float] | None = None
    # reference marks (simulate.marks): four marks surveyed by RTK, the AHRS mounted off the airframe's axes
    marks: bool = False
    ahrs_mount_deg: tuple[float, float, float] = (0.4, -0.25, 0.2)   # M_ahrs_datum = M321(yaw, pitch, roll)
    mark_sigma_enu_m: tuple[float, float, float] = (0.003, 0.003, 0.006)
    mark_body_sigma_m: float = 0.001
    mark_antenna_height_m: float = 0.12
    mark_survey_s: float = 60.0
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
    # a real scene (issue 10): target-like discs (size and brightness within +-10 %), "moving" (anywhere, a new
    # place in each image), "static" (the same pixel in every image of a camera) or "both" (half each); a lamp of
    # the target's size, brightness x lamp_brightness, a third of the image width from the target; the antenna on
    # a pole; vignetting; a fraction of the disc occluded; warm blobs in the IR images
    n_lookalikes: int = 0
    lookalike_motion: str = "both"
    lamp_brightness: float = 0.0            # 0 = no lamp
    pole: bool = False
    vignetting: float = 0.0
    occlusion_fraction: float = 0.0
    n_hot_spots: int = 0
    blank_images: bool = False            # constant images of the right size, no target (for pixels.csv tests)
    nominal_round_deg: float = 1.0    # nominal_ypr_deg = truth rounded to this step
    # injected faults (see FAULTS): {category: acquisition ids}; None = a clean session
    faults: dict | None = None
    fault_ahrs_sigma_deg: tuple[float, float, float] = (0.6, 0.12, 0.12)  # "ahrs_disturbed" in-window noise
    fault_rtk_offset_m: float = 0.20      # "rtk_float": horizontal offset of the float epochs
    fault_rtk_sigma_m: float = 0.15       # "rtk_float": sd columns of the float epochs
    fault_target_offset_px: float = 40.0  # "wrong_target": the blob is this far from the true pixel
    # offsets real set-ups have (truth; session.toml states truth + N(0, sigma^2) and the sigma)
    antenna_offset_sigma_m: float = 0.0   # 1-sigma per body axis of the stated antenna -> camera offsets
    phase_centre_offset_m: float = 0.0    # the target antenna's phase centre is this far above its visual centre
    phase_centre_offset_sigma_m: float = 0.0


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
    # targets at about 3 m and 8 m, alternating along the carrying order: the camera position is observable
    "two-distance": dict(distances_m=(3.0, 8.0), grid=(5, 4)),
    # a hangar scene: two target-like distractors per image (one static, one moving), a lamp a third of the
    # image away slightly brighter than the target, the antenna on a pole, vignetting, blur, low contrast,
    # warm blobs in the IR
    "cluttered": dict(n_lookalikes=2, lookalike_motion="both", lamp_brightness=1.05, pole=True, vignetting=0.3,
                      blur_sigma_px=1.5, contrast=0.3, n_hot_spots=3, backgrounds=("gradient", "clutter")),
    "hard": dict(contrast=0.2, blur_sigma_px=2.0, noise_sigma=0.03, backgrounds=("gradient", "clutter"),
                 n_distractors=3, saturate_fraction=0.25, pixel_sigma_px=0.3),
    # the paper's session with the kinds of bad data a real session brings (needs >= 12 acquisitions)
    "faults": dict(faults={"ahrs_disturbed": ("T03", "T07"), "rtk_float": ("T05",), "wrong_target": ("T09",),
                           "target_hidden": ("T12",)}),
}


def _moved(cams: tuple[SimCamera, ...], move: dict) -> tuple[SimCamera, ...]:
    """``cams`` with ``move`` = {camera id: (d_yaw, d_pitch, d_roll) deg} added to their true mountings."""
    unknown = sorted(set(move) - {c.id for c in cams})
    if unknown:
        raise InputError(f"unknown camera ids {unknown} (known: {[c.id for c in cams]})", field="move")
    out = []
    for c in cams:
        d = move.get(c.id)
        if d is not None:
            d = tuple(float(x) for x in d)
            if len(d) != 3 or not all(np.isfinite(d)) or any(abs(x) > 90 for x in d):
                raise InputError(f"camera {quoted(c.id)}: give three finite angles of at most 90 deg (yaw, pitch, "
                                 f"roll), got {d}", field="move")
            c = dataclasses.replace(c, ypr_deg=tuple(float(a + b) for a, b in zip(c.ypr_deg, d)))
        out.append(c)
    return tuple(out)


def make_config(preset: str = "paper", **overrides) -> SimConfig:
    """The preset's ``SimConfig`` with ``overrides`` applied. Extra keys: ``grid`` = (nx, ny) for every
    camera or {camera id: (nx, ny)}; ``camera_ids`` = the cameras to keep; ``move`` = {camera id: (d_yaw,
    d_pitch, d_roll)} (deg) added to that camera's true mounting (a re-mounted camera: the same seed draws
    the same errors)."""
    if preset not in PRESETS:
        raise InputError(f"unknown preset {quoted(preset)} (one of {', '.join(PRESETS)})", field="preset")
    kw = {**PRESETS[preset], **overrides}
    grid = kw.pop("grid", None)
    camera_ids = kw.pop("camera_ids", None)
    move = kw.pop("move", None) or {}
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
    cams = _moved(cams, move)
    if cfg.time_scale not in ("GPST", "UTC"):
        raise InputError("must be GPST or UTC", field="time_scale")
    faults = None
    if cfg.faults:
        if not isinstance(cfg.faults, dict):
            raise InputError("must be a dict {category: [acquisition ids]}", field="faults")
        faults, seen = {}, {}
        for category, ids in cfg.faults.items():
            if category not in FAULTS:
                raise InputError(f"unknown fault category {quoted(category)} (known: {', '.join(FAULTS)})",
                                 field="faults")
            ids = (ids,) if isinstance(ids, str) else tuple(ids)
            for a in ids:
                if a in seen:
                    raise InputError(f"acquisition {quoted(a)} has two faults ({seen[a]}, {category})", field="faults")
                seen[a] = category
            faults[category] = ids
    return dataclasses.replace(cfg, cameras=cams, faults=faults)




def noise_model(cfg: SimConfig) -> dict:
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
                  "saturate_fraction": cfg.saturate_fraction, "n_lookalikes": cfg.n_lookalikes,
                  "lookalike_motion": cfg.lookalike_motion, "lamp_brightness": cfg.lamp_brightness, "pole": cfg.pole,
                  "vignetting": cfg.vignetting, "occlusion_fraction": cfg.occlusion_fraction,
                  "n_hot_spots": cfg.n_hot_spots},
    }
