"""Attitude conventions: the paper's 3-2-1 Euler matrix (Eq. 2), its inverse, quaternions, circular means.

``M321(yaw, pitch, roll) = R1(roll) @ R2(pitch) @ R3(yaw)`` with the passive elementary rotations
``R3(a) = [[c, s, 0], [-s, c, 0], [0, 0, 1]]`` etc. It maps vectors of the reference frame into the
rotated frame: ``M_body_ned = M321(heading, pitch, roll)`` and ``M_cam_body = M321(yaw, pitch, roll)``.
All angles in radians; every function broadcasts over leading axes.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

__all__ = ["ANGLES", "M321", "euler321_from_matrix", "quaternion_wxyz_from_matrix", "matrix_from_quaternion_wxyz",
           "rotation_angle", "circular_mean", "circular_std", "wrap_pi", "wrap_deg"]

#: the names of the three 3-2-1 Euler angles, in the order every array and table of boresight uses
ANGLES = ("yaw", "pitch", "roll")


def M321(yaw, pitch, roll) -> np.ndarray:
    """Paper Eq. (2): rotation (..., 3, 3) for 3-2-1 Euler angles (rad)."""
    psi, theta, phi = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (yaw, pitch, roll)))
    cps, sps = np.cos(psi), np.sin(psi)
    cth, sth = np.cos(theta), np.sin(theta)
    cph, sph = np.cos(phi), np.sin(phi)
    M = np.empty(psi.shape + (3, 3))
    M[..., 0, 0], M[..., 0, 1], M[..., 0, 2] = cth * cps, cth * sps, -sth
    M[..., 1, 0] = sph * sth * cps - cph * sps
    M[..., 1, 1] = sph * sth * sps + cph * cps
    M[..., 1, 2] = sph * cth
    M[..., 2, 0] = cph * sth * cps + sph * sps
    M[..., 2, 1] = cph * sth * sps - sph * cps
    M[..., 2, 2] = cph * cth
    return M


def euler321_from_matrix(M) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Inverse of :func:`M321`: (yaw, pitch, roll) in rad, yaw and roll in (-pi, pi], pitch in
    [-pi/2, pi/2]. At pitch = +-90 deg yaw and roll are not separable; roll is then set to 0."""
    M = np.asarray(M, dtype=float)
    pitch = np.arctan2(-M[..., 0, 2], np.hypot(M[..., 0, 0], M[..., 0, 1]))  # arcsin loses digits near 90
    gimbal = np.hypot(M[..., 0, 0], M[..., 0, 1]) < 1e-14
    yaw = np.where(gimbal, np.arctan2(-M[..., 1, 0], M[..., 1, 1]), np.arctan2(M[..., 0, 1], M[..., 0, 0]))
    roll = np.where(gimbal, 0.0, np.arctan2(M[..., 1, 2], M[..., 2, 2]))
    return yaw, pitch, roll


def quaternion_wxyz_from_matrix(M) -> np.ndarray:
    """Scalar-first unit quaternion of the same rotation as ``M`` in scipy's convention
    (``Rotation.from_quat(q, scalar_first=True).as_matrix() == M``), with w >= 0."""
    M = np.asarray(M, dtype=float)
    q = Rotation.from_matrix(M.reshape(-1, 3, 3)).as_quat(scalar_first=True)
    q = q * np.where(q[:, :1] < 0, -1.0, 1.0)
    return q.reshape(M.shape[:-2] + (4,))


def matrix_from_quaternion_wxyz(q) -> np.ndarray:
    """Rotation matrix (..., 3, 3) of scalar-first unit quaternions (..., 4), scipy's convention: the
    inverse of :func:`quaternion_wxyz_from_matrix`."""
    q = np.asarray(q, dtype=float)
    return Rotation.from_quat(q.reshape(-1, 4), scalar_first=True).as_matrix().reshape(q.shape[:-1] + (3, 3))


def rotation_angle(M) -> np.ndarray:
    """Angle (rad) of the rotation matrix ``M`` (..., 3, 3)."""
    tr = np.trace(np.asarray(M, dtype=float), axis1=-2, axis2=-1)
    return np.arccos(np.clip((tr - 1.0) / 2.0, -1.0, 1.0))


def circular_mean(angles_rad, axis=-1):
    """Mean direction of angles (rad) along ``axis``, in (-pi, pi]. 359.9 and 0.1 deg average to 0."""
    a = np.asarray(angles_rad, dtype=float)
    return np.arctan2(np.sin(a).mean(axis=axis), np.cos(a).mean(axis=axis))


def circular_std(angles_rad, axis=-1):
    """Standard deviation (rad) of angles about their circular mean (small-spread formula)."""
    a = np.asarray(angles_rad, dtype=float)
    m = circular_mean(a, axis=axis)
    d = wrap_pi(a - np.expand_dims(m, axis))
    n = a.shape[axis]
    return np.sqrt((d ** 2).sum(axis=axis) / max(n - 1, 1))


def wrap_pi(a):
    """Wrap angles (rad) into (-pi, pi]."""
    a = np.asarray(a, dtype=float)
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


def wrap_deg(a_deg):
    """Wrap angles (deg) into (-180, 180]."""
    return np.degrees(wrap_pi(np.radians(a_deg)))
