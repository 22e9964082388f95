"""Davenport's q-method (Wahba's problem) and the residuals of an alignment.

Wahba's loss (paper Eq. 3): ``J(M) = 1/2 sum_i w_i |b_i - M r_i|^2`` with ``b_i`` the measured unit
vectors in the camera frame and ``r_i`` the same lines of sight in the body frame. The minimiser is
``M_cam_body``. With ``B = sum_i w_i b_i r_i^T``, ``S = B + B^T``, ``sigma = tr B`` and
``z = [B23 - B32, B31 - B13, B12 - B21]``, Davenport's matrix is ``K = [[S - sigma I, z], [z^T, sigma]]``;
its eigenvector of largest eigenvalue is the optimal quaternion ``q = [q_vec, q_scalar]`` and
``M = (q4^2 - |qv|^2) I + 2 qv qv^T - 2 q4 [qv x]`` (Shuster & Oh 1981; Markley & Crassidis 2014, 5.5).
"""

from __future__ import annotations

import numpy as np


def attitude_profile(b_cam, r_body, weights=None) -> np.ndarray:
    """``B = sum_i w_i b_i r_i^T`` (..., 3, 3) for vectors of shape (..., N, 3)."""
    b = np.asarray(b_cam, dtype=float)
    r = np.asarray(r_body, dtype=float)
    if weights is None:
        return np.einsum("...ni,...nj->...ij", b, r)
    w = np.asarray(weights, dtype=float)
    return np.einsum("...n,...ni,...nj->...ij", w, b, r)


def davenport_K(B) -> np.ndarray:
    """Davenport's symmetric 4x4 matrix (..., 4, 4) from the attitude profile matrix B."""
    B = np.asarray(B, dtype=float)
    S = B + np.swapaxes(B, -1, -2)
    sigma = np.trace(B, axis1=-2, axis2=-1)
    z = np.stack([B[..., 1, 2] - B[..., 2, 1], B[..., 2, 0] - B[..., 0, 2], B[..., 0, 1] - B[..., 1, 0]], -1)
    K = np.zeros(B.shape[:-2] + (4, 4))
    K[..., :3, :3] = S - sigma[..., None, None] * np.eye(3)
    K[..., :3, 3] = z
    K[..., 3, :3] = z
    K[..., 3, 3] = sigma
    return K


def matrix_from_q(q) -> np.ndarray:
    """Attitude matrix (..., 3, 3) of a quaternion ``[qx, qy, qz, qw]`` in Shuster's convention."""
    q = np.asarray(q, dtype=float)
    qv, q4 = q[..., :3], q[..., 3]
    eye = np.eye(3)
    cross = np.zeros(q.shape[:-1] + (3, 3))
    cross[..., 0, 1], cross[..., 0, 2], cross[..., 1, 2] = -qv[..., 2], qv[..., 1], -qv[..., 0]
    cross = cross - np.swapaxes(cross, -1, -2)
    return ((q4 ** 2 - (qv ** 2).sum(-1))[..., None, None] * eye
            + 2.0 * qv[..., :, None] * qv[..., None, :] - 2.0 * q4[..., None, None] * cross)


def q_method(b_cam, r_body, weights=None) -> np.ndarray:
    """Optimal ``M_cam_body`` (..., 3, 3) with ``b_cam ~ M_cam_body @ r_body``.

    ``b_cam``, ``r_body``: unit vectors of shape (..., N, 3) (N >= 2, not all parallel);
    ``weights``: (..., N) or None for equal weights. Vectorized over the leading axes.
    """
    K = davenport_K(attitude_profile(b_cam, r_body, weights))
    _, vecs = np.linalg.eigh(K)
    return matrix_from_q(vecs[..., :, -1])


def q_method_eigenvalues(b_cam, r_body, weights=None) -> np.ndarray:
    """Eigenvalues (..., 4), ascending, of Davenport's K: the gap between the two largest measures how
    well the attitude is determined (a small gap means a rotation axis is weakly observable)."""
    return np.linalg.eigvalsh(davenport_K(attitude_profile(b_cam, r_body, weights)))


def azimuth_elevation(v_cam) -> tuple[np.ndarray, np.ndarray]:
    """Azimuth (positive right) and elevation (positive up) in rad of vectors (..., 3) in the cam frame."""
    v = np.asarray(v_cam, dtype=float)
    return np.arctan2(v[..., 1], v[..., 0]), np.arctan2(-v[..., 2], np.hypot(v[..., 0], v[..., 1]))


def residuals(b_cam, r_body, M_cam_body):
    """Per point: angle (rad) between ``b_cam`` and ``M_cam_body @ r_body``, and the azimuth and
    elevation differences (measured minus predicted, rad)."""
    b = np.asarray(b_cam, dtype=float)
    p = np.einsum("...ij,...nj->...ni", np.asarray(M_cam_body, dtype=float), np.asarray(r_body, float))
    angle = np.arctan2(np.linalg.norm(np.cross(b, p), axis=-1), (b * p).sum(-1))
    az_b, el_b = azimuth_elevation(b)
    az_p, el_p = azimuth_elevation(p)
    d_az = np.arctan2(np.sin(az_b - az_p), np.cos(az_b - az_p))
    return angle, d_az, el_b - el_p
