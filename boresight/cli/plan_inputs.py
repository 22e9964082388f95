"""``boresight plan``'s inputs: the command line's options turned into the keywords of
:func:`boresight.planning.single.plan` (and the planning notebook's parameters), ``--camera`` values parsed,
a ``--session``'s cameras and the error sizes it states."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..errors import InputError
from ..estimate.windows import acquisition_table, mean_attitude_rad
from ..formats.session import load_session
from ..formats.session_spec import ErrorSpec
from ..planning.cameras import PlanCamera, cameras_from_dicts, cameras_from_session
from ..planning.hangar import DEFAULTS, hangar_from
from ..planning.recorded import is_recorded, solved_nominal
from .numbers import FOV_DEG, IFOV_DEG, NOMINAL_DEG

__all__ = ["OPTIONS", "option_of", "camera_option", "plan_parameters"]

#: the command-line option of a planning input (:func:`boresight.planning.single.planning_inputs`) whose name
#: is not the option's spelled with dashes (users type the options)
OPTIONS = {"hfov_deg": "--fov-deg", "vfov_deg": "--fov-deg", "distances_m": "--distances", "cameras": "--camera"}


def option_of(field: str) -> str:
    """The option of a planning input named ``field`` (``cameras[2]`` -> ``--camera[2]``)."""
    name, bracket, rest = field.partition("[")
    return OPTIONS.get(name, "--" + name.replace("_", "-")) + bracket + rest


def camera_option(values) -> PlanCamera:
    """``--camera ID H V IFOV [YAW PITCH ROLL]`` -> a pinhole camera."""
    if len(values) not in (4, 7):
        raise InputError(f"expected ID H V IFOV [YAW PITCH ROLL], got {' '.join(values)!r}", field="--camera")
    nums = [n.parse(v, "--camera") for n, v in zip((FOV_DEG, FOV_DEG, IFOV_DEG) + (NOMINAL_DEG,) * 3,
                                                   values[1:])]
    d = {"id": values[0], "hfov_deg": nums[0], "vfov_deg": nums[1], "ifov_deg": nums[2],
         "nominal_ypr_deg": nums[3:] or [0.0, 0.0, 0.0]}
    return cameras_from_dicts([d], field="--camera")[0]


def _session_pod(session) -> tuple[tuple[PlanCamera, ...], dict]:
    """(cameras, error sizes) of ``--session``: where a camera looks from its ``nominal_ypr_deg`` or else, for
    a recorded session, from its solve; for a recorded session also the declination sigma it resolves (WMM's
    for a ``"wmm"`` declination without a stated sigma) and the median AHRS noise of its windows' means."""
    if not is_recorded(session):
        return cameras_from_session(session)
    loaded = load_session(session)
    level = np.degrees(mean_attitude_rad(acquisition_table(loaded))).tolist()
    nominal = None
    if any(c.nominal_ypr_deg is None for c in loaded.cameras):
        nominal = solved_nominal(loaded)
    cams, sizes = cameras_from_session(session, nominal=nominal)
    acq = acquisition_table(loaded)
    used = acq[acq["used"].astype(bool)]
    noise = (used[["heading_std_deg", "pitch_std_deg", "roll_std_deg"]].to_numpy(float)
             / np.sqrt(used["n_ahrs"].to_numpy(float))[:, None])
    return cams, {**sizes, "declination_sigma_deg": loaded.declination.sigma_deg,
                  "ahrs_noise_sigma_deg": np.median(noise, axis=0).tolist() if len(used) else None,
                  "level_ypr_deg": level}


def plan_parameters(*, fov_deg=None, ifov_deg=None, session=None, cameras=None, min_points=None, gps_sigma_mm=None,
                    gps_ppm=0.0, ahrs_bias_sigma_deg=None, pixel_sigma_px=None, declination_sigma_deg=None,
                    camera_sigma_mm=None, weights=None, floor_m=None, target_height_m=None, room_m=None,
                    **rest) -> dict:
    """The keywords of :func:`boresight.planning.single.plan` (and the planning notebook's parameters) from
    the command line's: one camera (``fov_deg`` (H, V), ``ifov_deg``) or a pod (``session``: a session folder
    or session.toml, :func:`boresight.planning.cameras.cameras_from_session`; or ``cameras``: ``--camera``
    value lists ``[ID, H, V, IFOV, (YAW, PITCH, ROLL)]``). An error size given here wins over what the
    session states (``[errors]``, the target's and each camera's ``.pos`` sd, ``[solve] weights``, a recorded
    session's declination sigma and median AHRS window noise), which wins
    over the session's defaults (:class:`~boresight.formats.session_spec.ErrorSpec`); ``gps_sigma_mm`` may be
    omitted when the session gives the target's sigma; ``min_points`` overrides ``[quality] min_points``.
    The widest camera's FOV and IFOV are the plan's. A pod is planned in its hangar (``hangar``: session.toml
    ``[hangar]`` with ``floor_m``, ``target_height_m``, ``room_m`` winning over it, the rest
    :data:`boresight.planning.hangar.DEFAULTS`), level or at a recorded session's mean parked attitude
    (``level_ypr_deg``). ``rest`` (distances, points, ...) passes through."""
    pod, errors = None, {}
    if session is not None and cameras:
        raise InputError("give --session or --camera, not both", field="--camera")
    if (session is not None or cameras) and (fov_deg is not None or ifov_deg is not None):
        raise InputError("give --fov-deg and --ifov-deg (one camera) or --session / --camera (a pod), not both",
                         field="--fov-deg")
    if session is not None:
        pod, errors = _session_pod(session)
    elif cameras:
        pod = tuple(camera_option(list(v)) for v in cameras)
        cameras_from_dicts(pod, field="--camera")                         # ids unique
    elif fov_deg is None or ifov_deg is None:
        raise InputError("give --fov-deg H V and --ifov-deg (one camera), or --session / --camera (a pod)",
                         field="--fov-deg")
    if pod is not None and min_points is not None:
        pod = tuple(replace(c, min_points=int(min_points)) for c in pod)
    if pod is not None and camera_sigma_mm is not None:                   # the option wins over each .pos sd
        pod = tuple(replace(c, survey_sigma_m=None) for c in pod)
    default = ErrorSpec()
    values = {"ahrs_bias_sigma_deg": ahrs_bias_sigma_deg, "pixel_sigma_px": pixel_sigma_px,
              "declination_sigma_deg": declination_sigma_deg, "camera_sigma_mm": camera_sigma_mm,
              "weights": weights, "ahrs_noise_sigma_deg": rest.pop("ahrs_noise_sigma_deg", None)}
    stated = {"ahrs_bias_sigma_deg": list(errors.get("ahrs_bias_sigma_deg", default.ahrs_bias_sigma_deg)),
              "pixel_sigma_px": errors.get("pixel_sigma_px", default.pixel_sigma_px),
              "declination_sigma_deg": errors.get("declination_sigma_deg") or 0.0,
              "camera_sigma_mm": None if errors.get("camera_sigma_m") is None else 1e3 * errors["camera_sigma_m"],
              "weights": errors.get("weights", "error-model"),
              "ahrs_noise_sigma_deg": errors.get("ahrs_noise_sigma_deg") or [0.0]}
    values = {k: stated[k] if v is None else v for k, v in values.items()}
    if errors.get("target_diameter_m") is not None:                     # the disc each camera must hold
        values["target_diameter_m"] = errors["target_diameter_m"]
    if gps_sigma_mm is None:
        if errors.get("target_sigma_m") is None:
            raise InputError("required (or a --session stating the target's sigma: [errors] target_sigma_m or its "
                             ".pos sd)", field="--gps-sigma-mm")
        gps_sigma_mm = [1e3 * s for s in errors["target_sigma_m"]]
        gps_ppm = 0.0 if gps_ppm is None else gps_ppm
    if pod is not None:
        widest = max(pod, key=lambda c: c.area)
        (h, v), i = widest.intrinsics.fov_deg, widest.intrinsics.ifov_deg
        if values["camera_sigma_mm"] is None and widest.survey_sigma_m is not None:   # its own survey's sd
            values["camera_sigma_mm"] = [1e3 * x for x in widest.survey_sigma_m]
    else:
        (h, v), i = fov_deg, ifov_deg
    hangar = None
    if pod is not None:
        try:                                      # session.toml [hangar] (read with the cameras), the options winning
            hangar = hangar_from(errors.get("hangar"), floor_m=floor_m, target_height_m=target_height_m,
                                 room_m=room_m).to_dict()
        except InputError as err:                  # an option's value: named as the user typed it
            raise InputError(err.message, field=option_of(err.field) if err.field in DEFAULTS else err.field) from None
    elif any(v is not None for v in (floor_m, target_height_m, room_m)):
        raise InputError("the hangar places a pod's targets: give --session or --camera", field="--floor-m")
    return {"hfov_deg": float(h), "vfov_deg": float(v), "ifov_deg": float(i), "gps_sigma_mm": list(gps_sigma_mm),
            "gps_ppm": float(gps_ppm), **values, **rest,
            "cameras": None if pod is None else [c.to_dict() for c in pod], "hangar": hangar,
            "level_ypr_deg": errors.get("level_ypr_deg")}

