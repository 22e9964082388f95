"""Pass/fail verdicts of a solved session against its requirements (session.toml ``[requirements]``, or the
CLI's ``--require-*`` options), for result.json ``verdict`` (docs/result-format.md).

Pure functions on the camera dicts of result.json (:func:`boresight.estimate.serialise.result_dict`), a
:class:`~boresight.formats.session_spec.RequirementsSpec` and the cameras' ``nominal_ypr_deg``. Every stated
requirement becomes one check ``{"name", "value", "limit", "pass"}`` per camera:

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

# numpy and geometry.attitude (scipy) are imported where used: the CLI registers the --require-* options from
# this module (cli_arguments) and must start fast

__all__ = ["NO_REQUIREMENT", "requirements_dict", "requirements_stated", "nominal_distance_deg",
           "camera_verdict", "session_verdict", "with_verdicts", "check_text", "failed_checks_text",
           "override_requirements", "with_requirements", "cli_option", "cli_arguments", "cli_overrides"]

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


def camera_verdict(camera: dict, req: RequirementsSpec, nominal_ypr_deg) -> dict:
    """The verdict of one camera (a result.json camera dict: ``sigma_deg``, ``rms_deg``, ``n_used``,
    ``M_cam_body``) against ``req``: ``{"pass": bool, "checks": [...]}``, or ``{"pass": None, "reason":
    NO_REQUIREMENT, "checks": []}`` when nothing is required."""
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
    return {"pass": all(c["pass"] for c in checks), "checks": checks}


def session_verdict(cameras: list[dict], req: RequirementsSpec) -> dict:
    """The session's verdict from its cameras' ``verdict`` entries: ``{"pass", "cameras_failed",
    "requirements"}`` (+ ``"reason"`` when nothing is required, then ``pass`` is null)."""
    out = {"pass": None, "cameras_failed": [], "requirements": requirements_dict(req)}
    if not requirements_stated(req):
        return {**out, "reason": NO_REQUIREMENT}
    failed = [c["id"] for c in cameras if c["verdict"]["pass"] is not True]
    return {**out, "pass": not failed, "cameras_failed": failed}


def with_verdicts(data: dict, session) -> dict:
    """``data`` (result.json of ``session``) with a ``verdict`` added to each camera and to the session,
    judged against ``session.requirements`` and each camera's ``nominal_ypr_deg``."""
    nominal = {c.id: c.nominal_ypr_deg for c in session.cameras}
    cameras = [{**c, "verdict": camera_verdict(c, session.requirements, nominal.get(c["id"], (0.0, 0.0, 0.0)))}
               for c in data["cameras"]]
    return {**data, "cameras": cameras, "verdict": session_verdict(cameras, session.requirements)}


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


def cli_arguments() -> list[tuple[str, dict]]:
    """The ``--require-*`` options of ``boresight solve`` and ``boresight report``, one per requirement key
    of :class:`RequirementsSpec`: ``(flag, argparse keyword arguments)``, stored as ``require_<key>``."""
    out = []
    for f in dataclasses.fields(RequirementsSpec):
        m = f.metadata
        kw = {"dest": f"require_{f.name}", "default": None,
              "help": f"{m['doc']}" + (f" ({m['unit']})" if m["unit"] else "") + "; "
                      "overrides session.toml [requirements]"}
        if m["kind"] == "triple":
            kw.update(nargs=3, type=float, metavar=("Y", "P", "R"))
        else:
            kw.update(type=int if m["kind"] == "integer" else float, metavar="N" if m["kind"] == "integer" else "X")
        out.append((cli_option(f.name), kw))
    return out


def cli_overrides(args) -> dict:
    """``{key: value}`` of the ``--require-*`` options given on the command line (see :func:`cli_arguments`)."""
    return {f.name: getattr(args, f"require_{f.name}") for f in dataclasses.fields(RequirementsSpec)
            if getattr(args, f"require_{f.name}", None) is not None}
