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

from ..geometry.attitude import matrix_from_rotvec

__all__ = ["q_method", "refine_gls", "attitude_profile", "davenport_K", "q_method_eigenvalues", "azimuth_elevation",
           "residuals"]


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


def _shuster_matrix(q) -> np.ndarray:
    """Attitude matrix (..., 3, 3) of Davenport's eigenvector ``[qx, qy, qz, qw]`` in Shuster's convention
    (``A(q) = (q4^2 - |qv|^2) I + 2 qv qv^T - 2 q4 [qv x]``, the passive rotation). It is the *transpose*
    of the scipy/Hamilton matrix of the same numbers; the one public quaternion convention of boresight is
    :func:`boresight.geometry.attitude.quaternion_wxyz_from_matrix` (scipy's, scalar first): the public
    quaternion of ``A(q)`` is ``(q4, -qx, -qy, -qz)``. Private to the q-method."""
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

    The optimum is the eigenvector of largest eigenvalue of Davenport's K (reference:
    :func:`_q_method_eigh`); it is computed here without LAPACK by :func:`_q_method_fast`, which hands
    the rare problems it cannot certify (degenerate or nearly degenerate eigenvalue) to ``eigh``.
    """
    b = np.asarray(b_cam, dtype=float)
    r = np.asarray(r_body, dtype=float)
    w = None if weights is None else np.asarray(weights, dtype=float)
    lead = np.broadcast_shapes(b.shape[:-2], r.shape[:-2], () if w is None else w.shape[:-1])
    n = np.broadcast_shapes(b.shape[-2:-1], r.shape[-2:-1], () if w is None else w.shape[-1:])[0]
    b = np.broadcast_to(b, lead + (n, 3)).reshape(-1, n, 3)
    r = np.broadcast_to(r, lead + (n, 3)).reshape(-1, n, 3)
    if w is not None:
        w = np.broadcast_to(w, lead + (n,)).reshape(-1, n)
    out = np.empty((b.shape[0], 3, 3))
    for s in range(0, b.shape[0], _CHUNK):
        sl = slice(s, s + _CHUNK)
        out[sl] = _q_method_fast(b[sl], r[sl], None if w is None else w[sl])
    return out.reshape(lead + (3, 3))


_CHUNK = 4096          # problems per block: keeps the scalar temporaries of _q_method_fast in cache
_NEWTON_MAX_ITER = 30
_NEWTON_RTOL = 1e-12   # Newton stops when every step is below this fraction of lambda0 = sum(w)
_DP_RTOL = 1e-4        # eigh fallback when p'(lambda) = prod(lambda - lambda_i) < _DP_RTOL * lambda0**3


def _q_method_eigh(b, r, w) -> np.ndarray:
    """Reference: LAPACK ``eigh`` of Davenport's K, (m, N, 3) -> (m, 3, 3)."""
    _, vecs = np.linalg.eigh(davenport_K(attitude_profile(b, r, w)))
    return _shuster_matrix(vecs[..., :, -1])


def _q_method_fast(b, r, w) -> np.ndarray:
    """q-method for one block of problems (m, N, 3) -> (m, 3, 3), on scalar arrays of length m.

    1. ``B = sum_i w_i b_i r_i^T`` by one batched matmul.
    2. Davenport's characteristic polynomial (Shuster & Oh 1981, QUEST)
       ``p(l) = (l^2 - a)(l^2 - b) - c l + (c sigma - d)``, ``a = sigma^2 - tr adj S``, ``b = sigma^2 + z.z``,
       ``c = det S + z.S z``, ``d = z.S^2 z``.
    3. Newton from ``l0 = sum w``. For unit vectors ``l0 >= lambda_max``, so the iterates decrease
       monotonically onto lambda_max. The root found is certified the largest when p'(l), p''(l) and
       p'''(l) = 24 l are all > 0 (Budan-Fourier: no sign change, no root above l). It is also required
       that p'(l) = prod_{i != max}(l - l_i) >= 1e-4 l0^3: then the gap to the next eigenvalue is
       >= 2.5e-5 l0 and the rounding error of l (~ eps l0^4 / p') is <= ~1e-7 of that gap.
    4. ``adj(K - l I) = prod_{i != max} (l_i - l) q q^T``. Its column j with the largest diagonal entry
       (|q_j| >= 1/2, so 180 deg rotations are no special case) is parallel to q; multiplying it once
       more by the adjugate squares the error left by an inexact l.
    Problems failing the certificate or the Newton convergence test are re-solved by
    :func:`_q_method_eigh` (in practice: nearly collinear observations).
    """
    bt = np.swapaxes(b, -1, -2)
    if w is None:
        B = bt @ r
        lam0 = np.full(b.shape[0], float(b.shape[-2]))
    else:
        B = (bt * w[:, None, :]) @ r
        lam0 = w.sum(-1)
    m = B.shape[0]
    B00, B01, B02, B10, B11, B12, B20, B21, B22 = B.reshape(m, 9).T.copy()
    sig = B00 + B11 + B22
    S00, S11, S22 = 2.0 * B00, 2.0 * B11, 2.0 * B22
    S01, S02, S12 = B01 + B10, B02 + B20, B12 + B21
    z0, z1, z2 = B12 - B21, B20 - B02, B01 - B10
    # cofactors of the symmetric 3x3 S
    A00 = S11 * S22 - S12 * S12
    A11 = S00 * S22 - S02 * S02
    A22 = S00 * S11 - S01 * S01
    A01 = S02 * S12 - S01 * S22
    A02 = S01 * S12 - S02 * S11
    detS = S00 * A00 + S01 * A01 + S02 * A02
    Sz0 = S00 * z0 + S01 * z1 + S02 * z2
    Sz1 = S01 * z0 + S11 * z1 + S12 * z2
    Sz2 = S02 * z0 + S12 * z1 + S22 * z2
    sig2 = sig * sig
    ca = sig2 - (A00 + A11 + A22)
    cb = sig2 + (z0 * z0 + z1 * z1 + z2 * z2)
    cc = detS + (z0 * Sz0 + z1 * Sz1 + z2 * Sz2)
    cd = Sz0 * Sz0 + Sz1 * Sz1 + Sz2 * Sz2
    apb = ca + cb
    p0 = ca * cb + cc * sig - cd
    # Newton on p(l) = l^4 - apb l^2 - cc l + p0
    lam = lam0.copy()
    tol = _NEWTON_RTOL * lam0
    for _ in range(_NEWTON_MAX_ITER):
        l2 = lam * lam
        step = ((l2 - apb) * l2 - cc * lam + p0) / ((4.0 * l2 - 2.0 * apb) * lam - cc)
        lam -= step
        small = np.abs(step) <= tol
        if small.all():
            break
    l2 = lam * lam
    dp = (4.0 * l2 - 2.0 * apb) * lam - cc
    ok = small & (lam > 0) & (6.0 * l2 - apb > 0) & (dp > _DP_RTOL * lam0 ** 3)
    # H = K - lam I with K = [[S - sigma I, z], [z^T, sigma]]
    h00, h11, h22, h33 = S00 - sig - lam, S11 - sig - lam, S22 - sig - lam, sig - lam
    h01, h02, h12, h03, h13, h23 = S01, S02, S12, z0, z1, z2
    # adjugate of the symmetric 4x4 H from the 2x2 minors of rows 0-1 (s*) and rows 2-3 (c*)
    s0 = h00 * h11 - h01 * h01
    s1 = h00 * h12 - h01 * h02
    s2 = h00 * h13 - h01 * h03
    s3 = h01 * h12 - h11 * h02
    s4 = h01 * h13 - h11 * h03
    s5 = h02 * h13 - h12 * h03
    c5 = h22 * h33 - h23 * h23
    c4 = h12 * h33 - h13 * h23
    c3 = h12 * h23 - h13 * h22
    c2 = h02 * h33 - h03 * h23
    c1 = h02 * h23 - h03 * h22
    adj = np.empty((4, 4, m))
    adj[0, 0] = h11 * c5 - h12 * c4 + h13 * c3
    adj[1, 1] = h00 * c5 - h02 * c2 + h03 * c1
    adj[2, 2] = h03 * s4 - h13 * s2 + h33 * s0
    adj[3, 3] = h02 * s3 - h12 * s1 + h22 * s0
    adj[0, 1] = adj[1, 0] = -h01 * c5 + h02 * c4 - h03 * c3
    adj[0, 2] = adj[2, 0] = h13 * s5 - h23 * s4 + h33 * s3
    adj[0, 3] = adj[3, 0] = -h12 * s5 + h22 * s4 - h23 * s3
    adj[1, 2] = adj[2, 1] = -h03 * s5 + h23 * s2 - h33 * s1
    adj[1, 3] = adj[3, 1] = h02 * s5 - h22 * s2 + h23 * s1
    adj[2, 3] = adj[3, 2] = -h02 * s4 + h12 * s2 - h23 * s0
    # column of largest |diagonal| (diag adj = -|prod| q_j^2 since the three l_i - l are < 0)
    best, v = -adj[0, 0], adj[:, 0]
    for k in (1, 2, 3):
        dk = -adj[k, k]
        take = dk > best
        best = np.maximum(best, dk)
        v = np.where(take, adj[:, k], v)
    v = (adj * v).sum(1)
    with np.errstate(invalid="ignore", divide="ignore"):   # degenerate problems: sent to eigh below
        qx, qy, qz, qw = v / np.sqrt((v * v).sum(0))
    ok &= np.isfinite(qw)
    xx, yy, zz, ww = qx * qx, qy * qy, qz * qz, qw * qw
    xy, xz, yz, wx, wy, wz = qx * qy, qx * qz, qy * qz, qw * qx, qw * qy, qw * qz
    out = np.empty((m, 3, 3))
    out[:, 0, 0] = ww + xx - yy - zz
    out[:, 1, 1] = ww - xx + yy - zz
    out[:, 2, 2] = ww - xx - yy + zz
    out[:, 0, 1] = 2.0 * (xy + wz)
    out[:, 1, 0] = 2.0 * (xy - wz)
    out[:, 0, 2] = 2.0 * (xz - wy)
    out[:, 2, 0] = 2.0 * (xz + wy)
    out[:, 1, 2] = 2.0 * (yz + wx)
    out[:, 2, 1] = 2.0 * (yz - wx)
    bad = np.flatnonzero(~ok)
    if bad.size:
        out[bad] = _q_method_eigh(b[bad], r[bad], None if w is None else w[bad])
    return out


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


def refine_gls(M, b_cam, r_body, E, W, iterations: int = 3) -> np.ndarray:
    """Generalised least squares refinement of ``M_cam_body`` (..., 3, 3): minimise
    ``sum_i e_i^T W_i e_i`` with ``e_i = E_i (b_i - M r_i)`` the residual of point i in its tangent plane
    (``E`` (N, 2, 3), fixed) and ``W`` (N, 2, 2) its information (inverse covariance), by Gauss-Newton on
    a small rotation ``phi`` (``M <- exp([phi x]) M``; ``d(M r)/d phi = -[M r x]``), starting from ``M``
    (the q-method's). Vectorised over the leading axes of ``M``, ``b_cam``, ``r_body`` ((..., N, 3))."""
    M = np.array(M, dtype=float)
    b = np.asarray(b_cam, float)
    r = np.asarray(r_body, float)
    for _ in range(iterations):
        p = np.einsum("...ij,...nj->...ni", M, r)
        e = np.einsum("nai,...ni->...na", E, b - p)
        px = np.zeros(p.shape + (3,))                   # [p x]
        px[..., 0, 1], px[..., 0, 2], px[..., 1, 2] = -p[..., 2], p[..., 1], -p[..., 0]
        px = px - np.swapaxes(px, -1, -2)
        J = np.einsum("nai,...nij->...naj", E, px)       # de/dphi = E [p x]
        # H = sum_n J_n^T W_n J_n, g = sum_n J_n^T W_n e_n, as matrix products over the stacked 2N rows (a
        # three-operand einsum runs as one unoptimised loop, ~50 x slower on a batch)
        Jt = np.swapaxes(J.reshape(J.shape[:-3] + (-1, 3)), -1, -2)
        H = Jt @ (W @ J).reshape(J.shape[:-3] + (-1, 3))
        g = (Jt @ (W @ e[..., None]).reshape(e.shape[:-2] + (-1, 1)))[..., 0]
        phi = -np.linalg.solve(H, g[..., None])[..., 0]
        M = matrix_from_rotvec(phi) @ M                   # exp([phi x]) M
    return M
