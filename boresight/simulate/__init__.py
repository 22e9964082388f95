"""Synthetic boresighting sessions (the paper's set-up) with a known truth, images included.

The package: :mod:`~boresight.simulate.config` (cameras, parameters, presets, faults),
:mod:`~boresight.simulate.draw` (the session as data: geometry, time line, every random draw) and
:mod:`~boresight.simulate.write` (the files).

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
* pixels: the target is rendered at its true pixel by :func:`boresight.image.render.render_target_image`;
  the renderer's noise (and blur, clutter, distractors) is the only pixel error. ``pixel_sigma_px`` is
  the 1-sigma declared for extraction in ``[errors]``.

Faults (``faults={"ahrs_disturbed": [...], "rtk_float": [...], "wrong_target": [...]}`` by acquisition id,
or ``preset="faults"``; see ``FAULTS``): drawn from a seventh random stream after the clean data, so a
faulty session equals the clean session of the same seed except inside the faulty windows and images.
truth.json records them (``faults`` and each acquisition's ``fault``).
"""

import importlib

_HOME = {"FAULTS": "config", "PAPER_CAMERAS": "config", "PRESETS": "config", "PRESET_HELP": "config",
         "SimCamera": "config", "SimConfig": "config", "make_config": "config", "SimulatedSession": "draw",
         "design_geometry": "draw", "draw_session": "draw", "true_pixel": "draw", "simulate_session": "write",
         "write_session": "write"}
__all__ = list(_HOME)


def __getattr__(name):
    """The public names, imported from their module on first use (the CLI's parser reads the presets'
    help without loading the renderer and the writers)."""
    if name not in _HOME:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{_HOME[name]}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
