"""``export --frame datum``: the exports in the airframe's body axes that the reference marks define
(result.json ``datum`` and ``cameras[].datum``, docs/result-format.md) instead of the AHRS's axes.

The parent (ROS ``base_link``, FLU) is then the airframe's body axes; each camera's rotation is its
``M_cam_datum`` (and its covariance, in which the AHRS bias cancels); the AHRS is one more child, ``imu_link``
(REP-145: the IMU's axes in FLU), whose rotation maps its vectors into the parent: ``R = M_FLU_FRD @
M_ahrs_datum.T @ M_FLU_FRD`` (``M_FRD_FLU = M_FLU_FRD``), its position unknown (zero, with a comment).
Kalibr's ``T_cam_imu`` relates a camera to the IMU, which the body axes do not change: the camera chain is the
body frame's (``M_cam_datum @ M_ahrs_datum.T = M_cam_body``) with the AHRS's alignment to the body axes in a
comment. A result without ``datum`` (a session without ``[[marks]]``) is refused.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError

__all__ = ["FRAMES", "datum_frame", "R_flu_imu"]

FRAMES = ("body", "datum")


def _need(value, what: str):
    if value is None:
        raise InputError(f"the result has no {what}: --frame datum needs a session with [[marks]] (session.toml)",
                         field="--frame")
    return value


def datum_frame(result: dict) -> tuple[dict, np.ndarray]:
    """(the result with each camera's ``M_cam_body`` and ``covariance_deg2`` replaced by its ``datum``'s
    ``M_cam_datum`` and covariance, ``M_ahrs_datum`` (3, 3)). Raises ``InputError`` without a datum."""
    datum = _need(result.get("datum") if isinstance(result, dict) else None, "datum")
    ahrs = _need(datum.get("ahrs") if isinstance(datum, dict) else None, "datum.ahrs (fewer than two usable marks)")
    M_ahrs = np.asarray(ahrs.get("M_ahrs_datum"), float)
    if M_ahrs.shape != (3, 3) or not np.allclose(M_ahrs @ M_ahrs.T, np.eye(3), atol=1e-6):
        raise InputError("is not a rotation matrix", field="datum.ahrs.M_ahrs_datum")
    cams = []
    for k, c in enumerate(result.get("cameras") or []):
        d = _need(c.get("datum") if isinstance(c, dict) else None, f"cameras[{k}].datum")
        cams.append({**c, "M_cam_body": d.get("M_cam_datum"), "covariance_deg2": d.get("covariance_deg2")})
    return {**result, "cameras": cams}, M_ahrs


def R_flu_imu(M_ahrs_datum: np.ndarray) -> np.ndarray:
    """The AHRS (``imu_link``, FLU) in the parent (the body axes, FLU): maps imu_link vectors into base_link."""
    F = np.diag([1.0, -1.0, -1.0])
    return F @ np.asarray(M_ahrs_datum, float).T @ F
