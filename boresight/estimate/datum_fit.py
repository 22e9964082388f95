"""The body axes' attitude from reference marks: a weighted Procrustes (Wahba) fit, its covariance and the
mark-by-mark residual test. Pure functions on arrays; :mod:`boresight.estimate.datum` feeds them a session.

The marks' positions ``p_i`` (NED, m, the antenna height removed) and their body coordinates ``b_i``
(``datum``: the airframe's body axes, any fixed origin) obey ``p_i = t + M_ned_datum @ b_i + e_i``. With
weights ``w_i = 1 / s_i^2``, ``s_i^2 = tr(C_ned,i) / 3 + body_sigma_i^2``, the least-squares ``M_ned_datum``
maximises ``tr(M^T B)``, ``B = sum_i w_i (p_i - p_bar)(b_i - b_bar)^T`` about the weighted centroids: Wahba's
problem, solved by :func:`boresight.estimate.qmethod.q_method` (unit vectors, weights ``w_i |p_i| |b_i|``:
the same B). When the marks lie on one line (two marks), the rotation about that line is not observed: it is
taken from ``M_prior`` (the AHRS's ``M_ned_body``: the AHRS taken as aligned about the line), rotated by
the smallest rotation that turns the line as the prior sees it onto the line the marks measure.

Errors are small rotations ``phi`` (rad) in NED axes: ``M = exp([phi x]) M_hat``. :func:`mark_fit`
linearises the fit by central differences over every input (each mark's NED position and body coordinates,
and the prior's rotation), so that a caller can propagate errors shared with other estimates.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.attitude import matrix_from_rotvec, rotvec_from_matrix
from .qmethod import q_method

__all__ = ["MarkInputs", "MarkFit", "mark_weights", "fit_marks", "mark_fit", "collinear"]

#: the marks are taken as on one line when their spread across it is below this fraction of the spread along it
COLLINEAR_RATIO = 0.01
_H_M, _H_RAD = 1e-4, 1e-6    # finite-difference steps: positions (m), the prior's rotation (rad)


@dataclass(frozen=True)
class MarkInputs:
    """N marks: ``ned_m`` (N, 3) positions in a local NED (antenna height removed), ``cov_ned_m2`` (N, 3, 3)
    the error covariance of each (the RTK survey's), ``body_m`` (N, 3), ``body_sigma_m`` (N,)."""

    ids: tuple[str, ...]
    ned_m: np.ndarray
    cov_ned_m2: np.ndarray
    body_m: np.ndarray
    body_sigma_m: np.ndarray

    def subset(self, keep) -> "MarkInputs":
        k = np.asarray(keep, bool)
        return MarkInputs(tuple(i for i, u in zip(self.ids, k) if u), self.ned_m[k], self.cov_ned_m2[k],
                          self.body_m[k], self.body_sigma_m[k])

    def covariance(self) -> np.ndarray:
        """(6N, 6N): the inputs' error covariance, ordered [ned (N x 3), body (N x 3)]."""
        n = len(self.ids)
        C = np.zeros((6 * n, 6 * n))
        for i in range(n):
            C[3 * i:3 * i + 3, 3 * i:3 * i + 3] = self.cov_ned_m2[i]
            C[3 * n + 3 * i:3 * n + 3 * i + 3, 3 * n + 3 * i:3 * n + 3 * i + 3] = np.eye(3) * self.body_sigma_m[i] ** 2
        return C


@dataclass(frozen=True)
class MarkFit:
    """A fit: ``M_ned_datum`` (3, 3), ``t_ned_m`` (3,), ``residual_m`` (N, 3) = measured - fitted NED
    position; ``J_inputs`` (3, 6N): d phi / d inputs (:meth:`MarkInputs.covariance`'s order); ``J_prior`` (3, 3):
    d phi / d phi_prior (zeros unless ``collinear``); ``J_residual`` (N, 3, 6N); ``collinear``: the rotation about
    the marks' line came from the prior."""

    M_ned_datum: np.ndarray
    t_ned_m: np.ndarray
    residual_m: np.ndarray
    J_inputs: np.ndarray
    J_prior: np.ndarray
    J_residual: np.ndarray
    collinear: bool

    def covariance_rad2(self, inputs: MarkInputs) -> np.ndarray:
        """(3, 3): covariance of phi (NED axes) from the marks' own errors (the prior's not counted)."""
        return self.J_inputs @ inputs.covariance() @ self.J_inputs.T

    def normalised_residuals(self, inputs: MarkInputs) -> np.ndarray:
        """(N,): each mark's residual as sqrt(r^T C_r^+ r), ``C_r`` its covariance (the fit's leverage counted)."""
        C = inputs.covariance()
        out = np.empty(len(inputs.ids))
        for i, (r, J) in enumerate(zip(self.residual_m, self.J_residual)):
            Cr = J @ C @ J.T
            out[i] = np.sqrt(max(float(r @ np.linalg.pinv(Cr, rcond=1e-8, hermitian=True) @ r), 0.0))
        return out


def mark_weights(inputs: MarkInputs) -> np.ndarray:
    """w_i = 1 / (tr(C_ned,i) / 3 + body_sigma_i^2)."""
    return 1.0 / (np.trace(inputs.cov_ned_m2, axis1=-2, axis2=-1) / 3.0 + inputs.body_sigma_m ** 2)


def collinear(body_m: np.ndarray, w: np.ndarray) -> bool:
    """The marks lie on one line: their weighted spread across it below :data:`COLLINEAR_RATIO` of that along it."""
    b = body_m - (w[:, None] * body_m).sum(0) / w.sum()
    s = np.linalg.svd(np.sqrt(w)[:, None] * b, compute_uv=False)
    return bool(len(body_m) < 3 or s[1] < COLLINEAR_RATIO * s[0])


def _smallest_rotation(v: np.ndarray, u: np.ndarray) -> np.ndarray:
    """(B, 3, 3) the smallest rotations turning unit vectors v (B, 3) onto u (B, 3) (not opposite)."""
    k = np.cross(v, u)
    c = np.einsum("bi,bi->b", v, u)
    K = np.zeros(k.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -k[..., 2], k[..., 1], -k[..., 0]
    K = K - np.swapaxes(K, -1, -2)
    return np.eye(3) + K + (K @ K) / (1.0 + c)[:, None, None]


def fit_marks(ned_m, body_m, w, M_prior=None):
    """Batched fit: ``ned_m``, ``body_m`` (B, N, 3), ``w`` (N,); ``M_prior`` (B, 3, 3) or None (marks not on
    one line). -> (M_ned_datum (B, 3, 3), t (B, 3))."""
    ned_m, body_m = np.asarray(ned_m, float), np.asarray(body_m, float)
    wn = w / w.sum()
    p_bar, b_bar = np.einsum("n,bni->bi", wn, ned_m), np.einsum("n,bni->bi", wn, body_m)
    p, b = ned_m - p_bar[:, None], body_m - b_bar[:, None]
    if M_prior is None:
        np_, nb = np.linalg.norm(p, axis=-1), np.linalg.norm(b, axis=-1)
        ok = (np_ > 1e-9) & (nb > 1e-9)
        M = q_method(p / np.where(ok, np_, 1.0)[..., None], b / np.where(ok, nb, 1.0)[..., None],
                     np.where(ok, w * np_ * nb, 0.0))
    else:
        _, _, Vt = np.linalg.svd(np.sqrt(w)[None, :, None] * b)
        u_d = Vt[:, 0]                                             # the marks' line in the body axes
        s = np.einsum("bni,bi->bn", b, u_d)
        u_n = np.einsum("n,bn,bni->bi", w, s, p)                  # the same line as the NED positions draw it
        u_n /= np.linalg.norm(u_n, axis=-1, keepdims=True)
        v = np.einsum("bij,bj->bi", M_prior, u_d)
        M = _smallest_rotation(v, u_n) @ M_prior
    return M, p_bar - np.einsum("bij,bj->bi", M, b_bar)


def mark_fit(inputs: MarkInputs, M_prior: np.ndarray | None = None) -> MarkFit:
    """The fit of ``inputs`` with its central-difference Jacobians (see the module docstring). ``M_prior``
    (3, 3): the ``M_ned_datum`` the AHRS implies, used only when the marks lie on one line (then required)."""
    n = len(inputs.ids)
    w = mark_weights(inputs)
    line = collinear(inputs.body_m, w)
    if line and M_prior is None:
        raise ValueError("the marks lie on one line: the rotation about it needs M_prior")
    x0 = np.concatenate([inputs.ned_m.ravel(), inputs.body_m.ravel()])
    m = 6 * n + 3
    steps = np.concatenate([np.full(6 * n, _H_M), np.full(3, _H_RAD)])
    dx = np.concatenate([np.zeros((1, m)), np.eye(m) * steps, -np.eye(m) * steps])    # (1 + 2m, m)
    x = x0 + dx[:, :6 * n]
    ned, body = x[:, :3 * n].reshape(-1, n, 3), x[:, 3 * n:].reshape(-1, n, 3)
    prior = None
    if line:
        prior = matrix_from_rotvec(dx[:, 6 * n:]) @ np.asarray(M_prior, float)
    M, t = fit_marks(ned, body, w, prior)
    res = ned - t[:, None] - np.einsum("bij,bnj->bni", M, body)
    phi = rotvec_from_matrix(M @ M[0].T)                                              # (1 + 2m, 3)
    J = (phi[1:m + 1] - phi[m + 1:]) / (2 * steps)[:, None]                          # (m, 3)
    Jr = (res[1:m + 1] - res[m + 1:]) / (2 * steps)[:, None, None]                   # (m, N, 3)
    return MarkFit(M[0], t[0], res[0], J[:6 * n].T, J[6 * n:].T if line else np.zeros((3, 3)),
                   np.transpose(Jr[:6 * n], (1, 2, 0)), line)
