"""Attitude conventions: the paper's 3-2-1 Euler matrix (Eq. 2), its inverse, quaternions, rotation vectors,
circular means.

``M321(yaw, pitch, roll) = R1(roll) @ R2(pitch) @ R3(yaw)`` with the passive elementary rotations
``R3(a) = [[c, s, 0], [-s, c, 0], [0, 0, 1]]`` etc. It maps vectors of the reference frame into the
rotated frame: ``M_body_ned = M321(heading, pitch, roll)`` and ``M_cam_body = M321(yaw, pitch, roll)``.
All angles in radians; every function broadcasts over leading axes.

Quaternions and rotation vectors follow scipy's ``Rotation`` (the active rotation of the matrix: ``q`` and
``phi`` with ``Rotation.from_quat(q, scalar_first=True).as_matrix() == M`` and
``Rotation.from_rotvec(phi).as_matrix() == M``, checked against scipy in tests/test_attitude.py); they are
written out here (Shepperd's choice of the largest pivot, Rodrigues' formula) because importing
``scipy.spatial`` costs a solve ~0.12 s of CPU, a tenth of reading its images.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ANGLES", "M321", "euler321_from_matrix", "quaternion_wxyz_from_matrix", "matrix_from_quaternion_wxyz",
           "matrix_from_rotvec", "rotvec_from_matrix", "rotation_angle", "circular_mean", "circular_std", "wrap_pi",
           "wrap_deg"]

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
    lead = np.shape(M)[:-2]
    M = np.asarray(M, dtype=float).reshape(-1, 3, 3)
    diag = np.stack([M[:, 0, 0], M[:, 1, 1], M[:, 2, 2]], -1)
    trace = diag.sum(-1)
    choice = np.argmax(np.concatenate([diag, trace[:, None]], -1), -1)   # Shepperd: the largest pivot
    q = np.empty((len(M), 4))                                            # w, x, y, z
    t = choice == 3
    q[t, 0] = 1.0 + trace[t]
    q[t, 1] = M[t, 2, 1] - M[t, 1, 2]
    q[t, 2] = M[t, 0, 2] - M[t, 2, 0]
    q[t, 3] = M[t, 1, 0] - M[t, 0, 1]
    for i in range(3):
        s = choice == i
        j, k = (i + 1) % 3, (i + 2) % 3
        q[s, 1 + i] = 1.0 - trace[s] + 2.0 * M[s, i, i]
        q[s, 1 + j] = M[s, j, i] + M[s, i, j]
        q[s, 1 + k] = M[s, k, i] + M[s, i, k]
        q[s, 0] = M[s, k, j] - M[s, j, k]
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    q = q * np.where(q[:, :1] < 0, -1.0, 1.0)
    return q.reshape(lead + (4,))


def matrix_from_quaternion_wxyz(q) -> np.ndarray:
    """Rotation matrix (..., 3, 3) of scalar-first quaternions (..., 4) (normalised first), scipy's
    convention: the inverse of :func:`quaternion_wxyz_from_matrix`."""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    M = np.empty(q.shape[:-1] + (3, 3))
    M[..., 0, 0], M[..., 0, 1], M[..., 0, 2] = 1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)
    M[..., 1, 0], M[..., 1, 1], M[..., 1, 2] = 2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)
    M[..., 2, 0], M[..., 2, 1], M[..., 2, 2] = 2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)
    return M


def matrix_from_rotvec(phi) -> np.ndarray:
    """``exp([phi x])`` (..., 3, 3) of rotation vectors ``phi`` (..., 3) rad: the active rotation by
    ``|phi|`` about ``phi / |phi|`` (Rodrigues' formula; scipy's ``Rotation.from_rotvec(phi).as_matrix()``)."""
    phi = np.asarray(phi, dtype=float)
    theta = np.linalg.norm(phi, axis=-1)[..., None, None]
    K = np.zeros(phi.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -phi[..., 2], phi[..., 1], -phi[..., 0]
    K = K - np.swapaxes(K, -1, -2)
    safe = np.where(theta > 0, theta, 1.0)
    a = np.where(theta > 0, np.sin(safe) / safe, 1.0)                        # sin(t) / t
    b = np.where(theta > 0, 2.0 * (np.sin(0.5 * safe) / safe) ** 2, 0.5)    # (1 - cos t) / t^2, no cancellation
    return np.eye(3) + a * K + b * (K @ K)


def rotvec_from_matrix(M) -> np.ndarray:
    """The rotation vector (..., 3) rad of ``M`` (..., 3, 3), angle in [0, pi]: the inverse of
    :func:`matrix_from_rotvec` (scipy's ``Rotation.from_matrix(M).as_rotvec()``), through the quaternion."""
    q = quaternion_wxyz_from_matrix(M)
    w, v = q[..., :1], q[..., 1:]
    s = np.linalg.norm(v, axis=-1, keepdims=True)
    scale = np.where(s > 1e-9, 2.0 * np.arctan2(s, w) / np.where(s > 1e-9, s, 1.0), 2.0 / w)  # 2 atan2(s, w) / s
    return scale * v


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
