"""Reference marks of a simulated session (``simulate --marks``, ``SimConfig(marks=True)``): four marks of
the airframe surveyed by RTK, and an AHRS mounted off the airframe's body axes.

Frames: the simulator's ``body`` is the AHRS (every camera's true ``M_cam_body`` refers to it; its true
attitude is the configuration's heading, pitch, roll). The airframe's axes (``datum``) are the AHRS's
rotated by its mounting ``M_ahrs_datum = M321(ahrs_mount_deg)``: ``M_datum_ned = M_ahrs_datum^T @
M_ahrs_ned``. Each mark's true body coordinates are the stated ``body_m`` + N(0, ``body_sigma_m``^2 I) (the
drawing's tolerance); the antenna stands ``antenna_height_m`` above it along the local up; its survey (1 Hz,
``mark_survey_s``) has one offset ~ N(0, diag(``mark_sigma_enu_m``)^2) (ENU) plus white noise, and its sd
columns report that offset's sigma, as the cameras' surveys do. Every draw comes from its own stream (the
seed and 34), after the clean session's: the rest of the session is the one the seed draws without marks.
truth.json gets ``datum``: the mounting, each camera in the body axes (``M_cam_datum = M_cam_body @
M_ahrs_datum``) and the AHRS as it read (``M321(attitude + bias) @ M_ned_datum``: mounting plus bias).
"""

from __future__ import annotations

import numpy as np

from ..geometry.attitude import M321, euler321_from_matrix
from ..geometry.geodesy import M_ned_ecef, enu_cov_to_ecef

__all__ = ["SIM_MARKS", "MARKS_OVERRIDES", "card_heading_error_deg", "draw_marks"]

#: the simulated airframe's marks: id -> body_m (m; x nose, y right wing, z down; origin near the AHRS)
SIM_MARKS = {"nose": (6.2, 0.0, 0.55), "tail": (-6.8, 0.0, -0.35), "left-wing": (-0.6, -5.6, -0.25),
             "right-wing": (-0.6, 5.6, -0.25)}
#: ``simulate --marks``: marks, and a magnetic AHRS with a 0.3 deg heading bias (its stated sigma 0.3 deg)
MARKS_OVERRIDES = dict(marks=True, ahrs_bias_deg=(0.3, 0.0, 0.0), ahrs_bias_sigma_deg=(0.3, 0.05, 0.05))
_SEC = np.timedelta64(1, "s")


def _ypr(M) -> list[float]:
    return [float(np.degrees(a)) for a in euler321_from_matrix(M)]


def card_heading_error_deg(cfg, decl_true_deg: float, start_deg: float = 0.0) -> float:
    """The heading error (deg) of the AHRS's card ``cfg.ahrs_card_deg`` at the magnetic heading it reads, ``h =
    heading_true - declination + error`` (solved by fixed-point iteration: the card is a function of what it reads)."""
    A, B, C, D, E = (float(x) for x in cfg.ahrs_card_deg)
    err = float(start_deg)
    for _ in range(50):
        h = np.radians(cfg.heading_deg - decl_true_deg + err)
        err = A + B * np.sin(h) + C * np.cos(h) + D * np.sin(2 * h) + E * np.cos(2 * h)
    return float(err)


def draw_marks(cfg, geo: dict, tl: dict, seed: int, bias_deg, cameras) -> tuple[dict, list, dict]:
    """({"mark-<id>": survey dict as ``SimulatedSession.surveys``}, session.toml's ``[[marks]]`` list, truth.json's
    ``datum``) of a session whose geometry is ``geo`` and time line ``tl``; ``bias_deg``: the AHRS's drawn bias
    (heading, pitch, roll); ``cameras``: the configuration's cameras."""
    rng = np.random.default_rng([int(seed), 34])
    lat0, lon0 = np.radians(cfg.lat_deg), np.radians(cfg.lon_deg)
    R = M_ned_ecef(lat0, lon0)
    M_ahrs_ned = M321(*np.radians([cfg.heading_deg, cfg.pitch_deg, cfg.roll_deg]))
    M_ahrs_datum = M321(*np.radians(cfg.ahrs_mount_deg))
    M_ned_datum = (M_ahrs_datum.T @ M_ahrs_ned).T
    C_ecef = enu_cov_to_ecef(np.diag(np.asarray(cfg.mark_sigma_enu_m, float) ** 2), lat0, lon0)
    L = np.linalg.cholesky(C_ecef)
    n_sv = int(round(cfg.mark_survey_s))
    t_first = tl["win_end"][-1] + 60 * _SEC
    surveys, toml, marks_truth = {}, [], {}
    for k, (mid, body) in enumerate(SIM_MARKS.items()):
        true_body = np.asarray(body, float) + cfg.mark_body_sigma_m * rng.standard_normal(3)
        mark = geo["ahrs_ecef_m"] + R.T @ (M_ned_datum @ true_body)
        antenna = mark - cfg.mark_antenna_height_m * R[2]          # R[2]: down in ECEF
        xyz = antenna + L @ rng.standard_normal(3) + 0.001 * rng.standard_normal((n_sv, 3))
        t = t_first + k * (n_sv + 30) * _SEC + np.arange(n_sv) * _SEC
        surveys[f"mark-{mid}"] = dict(time=t, xyz_m=xyz, Q=np.ones(n_sv, int), ns=np.full(n_sv, 14),
                                      cov_ecef_m2=np.broadcast_to(C_ecef, (n_sv, 3, 3)), ratio=30.0)
        toml.append({"id": mid, "body_m": [float(x) for x in body], "position": f"gnss/mark-{mid}.pos",
                     "antenna_height_m": float(cfg.mark_antenna_height_m),
                     "body_sigma_m": float(cfg.mark_body_sigma_m)})
        marks_truth[mid] = {"body_m_true": true_body.tolist(), "mark_ecef_m": mark.tolist()}
    M_read = M321(*np.radians(np.array([cfg.heading_deg, cfg.pitch_deg, cfg.roll_deg]) + np.asarray(bias_deg)))
    M_ahrs_datum_read = M_read @ M_ned_datum
    truth = {"ahrs_mount_deg": list(cfg.ahrs_mount_deg), "M_ahrs_datum": M_ahrs_datum.tolist(),
             "M_ned_datum": M_ned_datum.tolist(), "marks": marks_truth,
             "ahrs_as_read": {"M_ahrs_datum": M_ahrs_datum_read.tolist(), "ypr_deg": _ypr(M_ahrs_datum_read)},
             "cameras": {c.id: {"M_cam_datum": (c.M_cam_body() @ M_ahrs_datum).tolist(),
                                "ypr_deg": _ypr(c.M_cam_body() @ M_ahrs_datum)} for c in cameras}}
    return surveys, toml, truth
