"""The cameras of a pod plan: :class:`PlanCamera` (intrinsics, nominal mounting, ``min_points``, antenna
offset and survey 1-sigma), from dicts (the planning notebook's ``cameras``) or from a session folder
(:func:`cameras_from_session`, through :func:`boresight.formats.session.load_session_setup`: the one reader
of session.toml), with the error sizes the session states (``[errors]``, the target's and each camera's
``.pos`` sd when they are recorded). Angles in degrees, positions and sigmas in metres.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, quoted
from ..formats.gnss import read_gnss
from ..formats.session import load_session_setup
from ..formats.session_spec import QualitySpec
from ..geometry.attitude import M321
from ..geometry.camera import Intrinsics
from ..geometry.geodesy import M_ned_ecef, ecef_to_geodetic
from .model import planned_intrinsics

__all__ = ["PlanCamera", "YPR_BOUNDS", "camera_from_fov", "cameras_from_dicts", "pos_sigma_hv_m",
           "cameras_from_session"]

_ID = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")
#: bounds of ``nominal_ypr_deg`` (lo, hi, lo open), as session.toml's
YPR_BOUNDS = ((-180.0, 360.0, True), (-90.0, 90.0, False), (-180.0, 180.0, False))


@dataclass(frozen=True)
class PlanCamera:
    """One camera of the pod to plan for: ``intrinsics``, nominal mounting (deg), ``min_points``, the
    1-sigma (m, body axes) of its antenna offset (``[[cameras]] antenna_offset_sigma_m``) and of its
    position survey (``survey_sigma_m``: horizontal, vertical, m, e.g. its ``.pos`` sd; None = the plan's
    camera survey sigma)."""

    id: str
    intrinsics: Intrinsics
    nominal_ypr_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    min_points: int = 3
    antenna_offset_sigma_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    survey_sigma_m: tuple[float, float] | None = None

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
                "antenna_offset_sigma_m": [float(s) for s in self.antenna_offset_sigma_m],
                "survey_sigma_m": None if self.survey_sigma_m is None else [float(s) for s in self.survey_sigma_m]}


def camera_from_fov(camera_id, hfov_deg, vfov_deg, ifov_deg, nominal_ypr_deg=(0.0, 0.0, 0.0),
                    min_points: int = 3) -> PlanCamera:
    """A distortion-free camera of the given FOV (deg) and IFOV (deg per pixel), principal point centred."""
    return PlanCamera(str(camera_id), planned_intrinsics(float(hfov_deg), float(vfov_deg), float(ifov_deg)),
                      tuple(float(a) for a in nominal_ypr_deg), int(min_points))


def _camera_id(cid, seen, fail) -> str:
    if not isinstance(cid, str) or not _ID.fullmatch(cid) or cid in ("id", "start", "end"):
        raise fail(f"{quoted(cid)}: a camera id is letters, digits, '_', '.', '-' (and not id/start/end)")
    if cid in seen:
        raise fail(f"camera id {quoted(cid)} used twice")
    return cid


def _ypr(v, fail) -> tuple[float, float, float]:
    a = np.asarray(v, float).ravel()
    if a.size != 3 or not np.all(np.isfinite(a)) or any(
            x < lo or x > hi or (lo_open and x == lo) for x, (lo, hi, lo_open) in zip(a, YPR_BOUNDS)):
        raise fail(f"nominal_ypr_deg {quoted(list(np.ravel(v)))}: expected yaw in (-180, 360], pitch in [-90, 90], "
                   "roll in [-180, 180] deg")
    return tuple(float(x) for x in a)


def cameras_from_dicts(items, field: str = "cameras") -> tuple[PlanCamera, ...]:
    """Cameras from dicts: :meth:`PlanCamera.to_dict`'s form (``width``, ``height``, ``K``, ``dist``) or
    ``{"id", "hfov_deg", "vfov_deg", "ifov_deg"}``, with optional ``nominal_ypr_deg`` (deg), ``min_points``,
    ``antenna_offset_sigma_m``, ``survey_sigma_m`` (horizontal, vertical m, or None). Anything wrong:
    ``InputError`` naming ``field`` and the camera."""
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
            raise fail(f"min_points {quoted(mp)}: expected a whole number in [2, 1000000]")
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
        survey = d.get("survey_sigma_m")
        if survey is not None:
            survey = np.broadcast_to(np.asarray(survey, float), (2,)) if np.size(survey) in (1, 2) else None
            if survey is None or not np.all(np.isfinite(survey)) or np.any(survey < 0) or np.any(survey > 10):
                raise fail("survey_sigma_m: expected one or two numbers (horizontal, vertical) in [0, 10] m")
            survey = tuple(float(s) for s in survey)
        out.append(PlanCamera(cid, intr, ypr, int(mp), tuple(float(s) for s in sig), survey))
    return tuple(out)


def pos_sigma_hv_m(path) -> tuple[float, float] | None:
    """(horizontal, vertical) 1-sigma (m) of a GNSS file's fixed (Q = 1) epochs: the rms of their sd columns
    (mean covariance, local ENU axes at the mean position): how a solve sizes the target and survey errors
    (the sd of a window's mean, time-correlated errors). None without a fixed epoch."""
    sol = read_gnss(path)
    fixed = sol.epochs["Q"].to_numpy() == 1
    if not fixed.any():
        return None
    lat, lon, _ = ecef_to_geodetic(sol.epochs[["x_m", "y_m", "z_m"]].to_numpy()[fixed].mean(axis=0))
    M = M_ned_ecef(float(lat), float(lon))
    C = M @ sol.cov_ecef_m2[fixed].mean(axis=0) @ M.T                              # NED
    return float(np.sqrt((C[0, 0] + C[1, 1]) / 2)), float(np.sqrt(C[2, 2]))


def cameras_from_session(path, nominal: dict | None = None) -> tuple[tuple[PlanCamera, ...], dict]:
    """(cameras, error sizes) of a session folder or a session.toml, before or after the test: every
    ``[[cameras]]`` ``id``, intrinsics (the file must exist), ``nominal_ypr_deg`` (or ``nominal[id]``, e.g.
    the session's solve: the layout depends on where each camera looks), ``antenna_offset_sigma_m``, its
    survey sigma (``[errors] camera_sigma_m``, else its ``.pos`` sd when recorded) and ``[quality]
    min_points``. The error sizes as a solve reads them: ``{"ahrs_bias_sigma_deg", "pixel_sigma_px",
    "declination_sigma_deg" (None: WMM's, not known before the test), "target_sigma_m" ((horizontal,
    vertical) from ``[errors] target_sigma_m`` or the target's ``.pos`` sd; None when neither is there),
    "camera_sigma_m" (``[errors] camera_sigma_m`` or None), "weights" (``[solve] weights``)}`` and the target
    the cameras must see, "target_diameter_m" (``[target] diameter_m`` or None), and where they can be put,
    "hangar" (the ``[hangar]`` keys stated). Other files are not read."""
    s = load_session_setup(path)
    nominal = nominal or {}
    cameras = []
    for i, c in enumerate(s.cameras):
        ypr = c.nominal_ypr_deg if c.nominal_ypr_deg is not None else nominal.get(c.id)
        if ypr is None:
            raise InputError("planning needs where the camera looks: give its nominal_ypr_deg (or record the "
                             "session: its solve tells)", file=s.root / "session.toml",
                             line=s.camera_lines[i] if i < len(s.camera_lines) else None, field=f"cameras[{i}]")
        survey = None
        if s.errors.camera_sigma_m is not None:
            survey = (s.errors.camera_sigma_m,) * 2
        elif c.position_file is not None:
            survey = pos_sigma_hv_m(c.position_file)
        cameras.append(PlanCamera(c.id, s.intrinsics[c.id], tuple(float(a) for a in ypr), s.quality.min_points,
                                  tuple(c.antenna_offset_sigma_m), survey))
    target = None
    if s.errors.target_sigma_m is not None:
        target = (s.errors.target_sigma_m,) * 2
    elif s.target_file is not None:
        target = pos_sigma_hv_m(s.target_file)
    e = s.errors
    return tuple(cameras), {"ahrs_bias_sigma_deg": tuple(e.ahrs_bias_sigma_deg), "pixel_sigma_px": e.pixel_sigma_px,
                            "declination_sigma_deg": e.declination_sigma_deg, "target_sigma_m": target,
                            "camera_sigma_m": e.camera_sigma_m, "weights": s.solve.weights,
                            "target_diameter_m": s.target_diameter_m, "hangar": s.hangar}
