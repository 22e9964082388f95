"""Pass/fail verdicts of a solved session against its requirements (session.toml ``[requirements]``, or the
CLI's ``--require-*`` options), for result.json ``verdict`` (docs/result-format.md).

Judged on the :class:`~boresight.estimate.result.SessionResult` (:func:`session_result_verdict`: each
camera's values taken from its :class:`~boresight.estimate.result.CameraResult` by :func:`camera_values`), a
:class:`~boresight.formats.session_spec.RequirementsSpec` and the cameras' ``nominal_ypr_deg``. Every stated
requirement becomes one check ``{"name", "value", "limit", "pass", "advice"}`` per camera (``advice``: what
would pass a failed check, each action with its predicted value, :mod:`boresight.estimate.advice`; empty for
a passed check):

- ``sigma_yaw_deg``, ``sigma_pitch_deg``, ``sigma_roll_deg``: the analytic 1-sigma of the angle (deg),
  passes when <= that angle's ``sigma_deg``;
- ``rms_deg``: the rms residual of the used points (deg), passes when <= ``max_rms_deg``;
- ``n_used``: the points used, passes when >= ``min_points``;
- ``nominal_distance_deg``: the rotation angle (deg) between ``M_cam_body`` and ``M321(nominal_ypr_deg)``,
  passes when <= ``nominal_tolerance_deg``.

A value that cannot be computed (no uncertainty was propagated) is ``null`` and fails its check: a
requirement that cannot be shown to hold is not met. Without any requirement the verdict is
``{"pass": null, "reason": "no requirement stated"}``: a session never passes by default.
"""

from __future__ import annotations

import dataclasses
import math

from ..errors import InputError
from ..formats.session_spec import RequirementsSpec, bounds_text

# numpy and geometry.attitude (scipy) are imported where used: the CLI names the --require-* options with
# cli_option at start-up and must start fast

__all__ = ["NO_REQUIREMENT", "requirements_dict", "requirements_stated", "nominal_distance_deg",
           "camera_values", "camera_verdict", "session_verdict", "session_result_verdict", "with_verdicts",
           "check_text", "failed_checks_text",
           "override_requirements", "with_requirements", "cli_option"]

NO_REQUIREMENT = "no requirement stated"


def requirements_dict(req: RequirementsSpec) -> dict:
    """The requirements as JSON: ``sigma_deg`` ({yaw, pitch, roll} or null), ``max_rms_deg``,
    ``min_points``, ``nominal_tolerance_deg`` (null: not required)."""
    from ..geometry.attitude import ANGLES
    return {"sigma_deg": None if req.sigma_deg is None else dict(zip(ANGLES, map(float, req.sigma_deg))),
            "max_rms_deg": req.max_rms_deg, "min_points": req.min_points,
            "nominal_tolerance_deg": req.nominal_tolerance_deg}


def requirements_stated(req: RequirementsSpec) -> bool:
    """True when at least one requirement is stated."""
    return any(getattr(req, f.name) is not None for f in dataclasses.fields(req))


def nominal_distance_deg(M_cam_body, nominal_ypr_deg) -> float:
    """Rotation angle (deg) between the estimated ``M_cam_body`` and ``M321(nominal_ypr_deg)`` (deg)."""
    import numpy as np

    from ..geometry.attitude import M321, rotation_angle
    M_nom = M321(*np.radians(np.asarray(nominal_ypr_deg, float)))
    return float(np.degrees(rotation_angle(np.asarray(M_cam_body, float) @ M_nom.T)))


def _finite(x):
    import numpy as np

    if x is None or not math.isfinite(float(x)):
        return None
    return int(x) if isinstance(x, (int, np.integer)) and not isinstance(x, bool) else float(x)


def _check(name: str, value, limit, at_most: bool = True) -> dict:
    value = _finite(value)
    ok = value is not None and (value <= limit if at_most else value >= limit)
    return {"name": name, "value": value, "limit": limit, "pass": bool(ok)}


def camera_values(cam) -> dict:
    """The values a verdict judges, from a :class:`~boresight.estimate.result.CameraResult`: ``id``,
    ``sigma_deg`` ({yaw, pitch, roll}, or None without uncertainty), ``rms_deg``, ``n_used``, ``M_cam_body``."""
    return {"id": cam.id, "sigma_deg": None if cam.uncertainty is None else dict(cam.uncertainty.sigma_deg),
            "rms_deg": cam.rms_deg, "n_used": cam.n_used, "M_cam_body": cam.M_cam_body}


def camera_verdict(camera: dict, req: RequirementsSpec, nominal_ypr_deg, result=None) -> dict:
    """The verdict of one camera (its values: ``sigma_deg``, ``rms_deg``, ``n_used``, ``M_cam_body``, e.g.
    :func:`camera_values`) against ``req``: ``{"pass": bool, "checks": [...]}``, or ``{"pass": None,
    "reason": NO_REQUIREMENT, "checks": []}`` when nothing is required. With ``result`` (the camera's
    :class:`~boresight.estimate.result.CameraResult`) each failed check gets its ``advice``."""
    from ..geometry.attitude import ANGLES

    if not requirements_stated(req):
        return {"pass": None, "reason": NO_REQUIREMENT, "checks": []}
    checks = []
    if req.sigma_deg is not None:
        sigma = camera.get("sigma_deg") or {}
        checks += [_check(f"sigma_{a}_deg", sigma.get(a), float(lim)) for a, lim in zip(ANGLES, req.sigma_deg)]
    if req.max_rms_deg is not None:
        checks.append(_check("rms_deg", camera.get("rms_deg"), float(req.max_rms_deg)))
    if req.min_points is not None:
        checks.append(_check("n_used", camera.get("n_used"), int(req.min_points), at_most=False))
    if req.nominal_tolerance_deg is not None:
        checks.append(_check("nominal_distance_deg", nominal_distance_deg(camera["M_cam_body"], nominal_ypr_deg),
                             float(req.nominal_tolerance_deg)))
    if result is not None:
        from .advice import check_advice
        checks = [{**c, "advice": check_advice(c, result)} for c in checks]
    return {"pass": all(c["pass"] for c in checks), "checks": checks}


def session_verdict(cameras: list[dict], req: RequirementsSpec) -> dict:
    """The session's verdict from its cameras' ``verdict`` entries: ``{"pass", "cameras_failed",
    "requirements"}`` (+ ``"reason"`` when nothing is required, then ``pass`` is null)."""
    out = {"pass": None, "cameras_failed": [], "requirements": requirements_dict(req)}
    if not requirements_stated(req):
        return {**out, "reason": NO_REQUIREMENT}
    failed = [c["id"] for c in cameras if c["verdict"]["pass"] is not True]
    return {**out, "pass": not failed, "cameras_failed": failed}


def session_result_verdict(result, *, advice: bool = True) -> dict:
    """The verdicts of a :class:`~boresight.estimate.result.SessionResult` against its session's requirements
    and each camera's ``nominal_ypr_deg``: ``{"cameras": {id: camera verdict (with advice unless not
    ``advice``)}, **session verdict}`` (:func:`camera_verdict`, :func:`session_verdict`)."""
    req = result.session.requirements
    nominal = {c.id: c.nominal_ypr_deg for c in result.session.cameras}
    cams = {cid: camera_verdict(camera_values(c), req, nominal.get(cid, (0.0, 0.0, 0.0)), c if advice else None)
            for cid, c in result.cameras.items()}
    return {**session_verdict([{"id": k, "verdict": v} for k, v in cams.items()], req), "cameras": cams}


def with_verdicts(data: dict, result) -> dict:
    """``data`` (result.json of the :class:`~boresight.estimate.result.SessionResult` ``result``) with a
    ``verdict`` added to each camera and to the session (:func:`session_result_verdict`)."""
    v = session_result_verdict(result)
    cams = v.pop("cameras")
    return {**data, "cameras": [{**c, "verdict": cams[c["id"]]} for c in data["cameras"]], "verdict": v}


_WORDS = {"rms_deg": "rms residual", "n_used": "points used",
          "nominal_distance_deg": "distance from the nominal mounting",
          **{f"sigma_{a}_deg": f"1-sigma of {a}" for a in ("yaw", "pitch", "roll")}}   # geometry.attitude.ANGLES


def check_text(check: dict) -> str:
    """One check in words, e.g. ``1-sigma of roll 0.142 deg > 0.100 deg required``."""
    name, v, lim = check["name"], check["value"], check["limit"]
    words = _WORDS.get(name, name)
    if name == "n_used":
        return f"{words} {v if v is not None else 'unknown'} {'>=' if check['pass'] else '<'} {lim} required"
    value = "not computed" if v is None else f"{v:.3f} deg"
    return f"{words} {value} {'<=' if check['pass'] else '>'} {lim:.3f} deg required"


def failed_checks_text(verdict: dict) -> str:
    """The failing checks of a camera verdict in words, joined by '; ' (empty when none failed)."""
    return "; ".join(check_text(c) for c in verdict.get("checks", []) if not c["pass"])


def cli_option(name: str) -> str:
    """The CLI option of a requirement key: ``max_rms_deg`` -> ``--require-max-rms-deg``."""
    return "--require-" + name.replace("_", "-")


def _checked(name: str, value, meta):
    values = list(value) if meta["kind"] == "triple" else [value]
    if meta["kind"] == "triple" and len(values) != 3:
        raise InputError(f"give three values (yaw pitch roll), got {len(values)}", field=cli_option(name))
    for v in values:
        if not math.isfinite(v) or v < meta["lo"] or v > meta["hi"] or (meta["lo_open"] and v == meta["lo"]):
            unit = f" {meta['unit']}" if meta["unit"] else ""
            raise InputError(f"{v:g} is outside {bounds_text(meta)}{unit}", field=cli_option(name))
    if meta["kind"] == "triple":
        return tuple(float(v) for v in values)
    return int(value) if meta["kind"] == "integer" else float(value)


def override_requirements(req: RequirementsSpec, **overrides) -> RequirementsSpec:
    """``req`` with the given keys replaced (``None`` values are ignored: the session's value stays),
    checked against the bounds declared in :class:`RequirementsSpec`; a bad value raises ``InputError``
    naming its CLI option."""
    meta = {f.name: f.metadata for f in dataclasses.fields(RequirementsSpec)}
    unknown = set(overrides) - set(meta)
    if unknown:
        raise InputError(f"unknown requirement (known: {', '.join(meta)})", field=", ".join(sorted(unknown)))
    values = {k: _checked(k, v, meta[k]) for k, v in overrides.items() if v is not None}
    return dataclasses.replace(req, **values)


def with_requirements(result, **overrides):
    """A :class:`~boresight.estimate.result.SessionResult` whose session's requirements are overridden
    (:func:`override_requirements`); the result itself is unchanged (it is frozen)."""
    if not any(v is not None for v in overrides.values()):
        return result
    req = override_requirements(result.session.requirements, **overrides)
    return dataclasses.replace(result, session=dataclasses.replace(result.session, requirements=req))
