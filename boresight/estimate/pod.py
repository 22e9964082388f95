"""The pod as one estimation problem: the error budget of all cameras of a session propagated together.

The sources common to the session (AHRS bias, declination, ...) are one draw for every camera, and an
acquisition's target position and AHRS window mean are one draw for every camera that sees it; so the
cameras' errors are correlated. :func:`pod_uncertainty` gives the 3K x 3K covariance of the K cameras'
(yaw, pitch, roll) and, for each pair, the camera-to-camera rotation ``M_to_from = M_B_body @ M_A_body.T``
with its covariance, in which the common errors cancel. :func:`monte_carlo_pod` draws the common terms once
per trial for all cameras.

Small rotations about a camera's own axes (``phi``, with ``M = exp([phi x]) M_hat``, x the optical axis)
are defined at any mounting; the 3-2-1 angles are singular at pitch +-90 deg (nadir). For a pair,
``phi_rel = phi_B - M_rel phi_A`` (B's axes), and the relative Euler angles follow from ``phi_rel``
through the Jacobian of the Euler angles at ``M_rel``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.attitude import euler321_from_matrix, matrix_from_rotvec, wrap_pi
from . import error_model as em
from .observations import CameraObservations

__all__ = ["PodCamera", "RelativeRotation", "PodUncertainty", "pod_uncertainty", "monte_carlo_pod",
           "euler_from_axes_jacobian", "joint_parameters", "block_quadratic"]


@dataclass(frozen=True)
class PodCamera:
    """One camera as the pod sees it: its observations, estimate and the Jacobians of its angles
    (``J_euler``, ``J_axes``: {source: (3, P)}, :func:`~boresight.estimate.predict.jacobians_with_axes`)."""

    camera_id: str
    observations: CameraObservations
    M_cam_body: np.ndarray
    J_euler: dict
    J_axes: dict


@dataclass(frozen=True)
class RelativeRotation:
    """``M_to_from = M_to_body @ M_from_body.T`` = M321(ypr_deg) with its covariance (deg^2) in 3-2-1 angles
    and in small rotations about the ``to`` camera's axes."""

    from_id: str
    to_id: str
    M_to_from: np.ndarray
    ypr_deg: tuple[float, float, float]
    covariance_deg2: np.ndarray
    covariance_axes_deg2: np.ndarray
    mc_sigma_deg: dict | None = None


@dataclass(frozen=True)
class PodUncertainty:
    """``covariance_deg2`` (3K, 3K): the cameras' (yaw, pitch, roll) in ``camera_ids`` order;
    ``covariance_axes_deg2`` (3K, 3K): the same in small rotations about each camera's axes;
    ``relative``: one :class:`RelativeRotation` per pair (``from`` before ``to`` in session order)."""

    camera_ids: tuple[str, ...]
    covariance_deg2: np.ndarray
    covariance_axes_deg2: np.ndarray
    relative: tuple[RelativeRotation, ...]


def euler_from_axes_jacobian(M: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """(3, 3): d(yaw, pitch, roll) / d(phi) at ``M`` (``M' = exp([phi x]) M``), central differences."""
    ref = np.array(euler321_from_matrix(M))
    cols = []
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        plus, minus = (matrix_from_rotvec(s * e) @ M for s in (1.0, -1.0))
        cols.append((wrap_pi(np.array(euler321_from_matrix(plus)) - ref)
                     - wrap_pi(np.array(euler321_from_matrix(minus)) - ref)) / (2 * h))
    return np.stack(cols, -1)


def _point_block(kind, c, i, p) -> np.ndarray:
    if kind == "full":
        return np.asarray(c[i], float)
    if kind == "diagonal":
        return np.diag(np.asarray(c[i], float) ** 2)
    return np.eye(p) * float(c) ** 2


def _global_parameters(cams: list[PodCamera]):
    """The session's error parameters, each once: ({key: (slice, covariance)}, per camera [(source, key,
    columns of that camera's Jacobian)]). Keys: (source,) for the session scope, (source, camera) for the
    camera and image scopes, (source, acquisition) for the acquisition scope."""
    blocks, size, use = {}, 0, []
    for cam in cams:
        o, cols = cam.observations, []
        for s in em.SOURCES:
            if s.scope == "acquisition":
                kind, c = s.point_covariance(o)
                p = s.shape(o)[1]
                for i, acq in enumerate(o.acquisition_ids):
                    key = (s.name, acq)
                    if key not in blocks:
                        blocks[key] = (slice(size, size + p), _point_block(kind, c, i, p))
                        size += p
                    cols.append((s.name, key, slice(i * p, i * p + p)))
            else:
                key = (s.name,) if s.scope == "session" else (s.name, cam.camera_id)
                P = int(np.prod(s.shape(o), dtype=int))
                if key not in blocks:
                    blocks[key] = (slice(size, size + P), np.atleast_2d(s.covariance(o)))
                    size += P
                cols.append((s.name, key, slice(0, P)))
        use.append(cols)
    return blocks, size, use


def _global_jacobian(cams, which: str, blocks, size, use) -> np.ndarray:
    G = np.zeros((3 * len(cams), size))
    for k, (cam, cols) in enumerate(zip(cams, use)):
        J = getattr(cam, which)
        for name, key, sl in cols:
            G[3 * k:3 * k + 3, blocks[key][0]] += J[name][:, sl]
    return G


def _quadratic(G: np.ndarray, blocks: dict, H: np.ndarray | None = None) -> np.ndarray:
    """``G C H^T`` for the block-diagonal parameter covariance C."""
    H = G if H is None else H
    out = np.zeros((G.shape[0], H.shape[0]))
    for sl, C in blocks.values():
        out += G[:, sl] @ C @ H[:, sl].T
    return out


def joint_parameters(cams: list[PodCamera], which: str = "J_axes"):
    """The session's error parameters, each once, and the cameras' Jacobian with respect to them: ({key: (slice,
    covariance)} as :func:`_global_parameters`'s, their number P, the (3K, P) Jacobian of the cameras' ``which``
    angles). :mod:`boresight.estimate.datum` extends the problem with the reference marks."""
    blocks, size, use = _global_parameters(cams)
    return blocks, size, _global_jacobian(cams, which, blocks, size, use)


def block_quadratic(G: np.ndarray, blocks: dict, H: np.ndarray | None = None) -> np.ndarray:
    """``G C H^T`` for the block-diagonal parameter covariance C of :func:`joint_parameters`."""
    return _quadratic(G, blocks, H)


def pod_uncertainty(cams: list[PodCamera]) -> PodUncertainty:
    """The cameras' joint covariance and their relative rotations (see the module docstring)."""
    blocks, size, use = _global_parameters(cams)
    G = _global_jacobian(cams, "J_euler", blocks, size, use)
    Ga = _global_jacobian(cams, "J_axes", blocks, size, use)
    cov = np.degrees(np.degrees(_quadratic(G, blocks)))
    cov_axes = np.degrees(np.degrees(_quadratic(Ga, blocks)))
    relative = []
    for a in range(len(cams)):
        for b in range(a + 1, len(cams)):
            A, B = cams[a], cams[b]
            M_rel = B.M_cam_body @ A.M_cam_body.T
            G_rel = Ga[3 * b:3 * b + 3] - M_rel @ Ga[3 * a:3 * a + 3]          # phi_rel in B's axes
            D = euler_from_axes_jacobian(M_rel)
            c_axes = _quadratic(G_rel, blocks)
            relative.append(RelativeRotation(
                A.camera_id, B.camera_id, M_rel, tuple(float(np.degrees(x)) for x in euler321_from_matrix(M_rel)),
                np.degrees(np.degrees(D @ c_axes @ D.T)), np.degrees(np.degrees(c_axes))))
    return PodUncertainty(tuple(c.camera_id for c in cams), cov, cov_axes, tuple(relative))


def _draw_pod(cams: list[PodCamera], n: int, rng: np.random.Generator) -> list[dict]:
    """Input errors {source: (n, *shape)} per camera, each common term drawn once for all cameras."""
    deltas = [dict() for _ in cams]
    for s in em.SOURCES:
        if s.scope == "session":
            d = s.draw(cams[0].observations, n, rng)
            for k in range(len(cams)):
                deltas[k][s.name] = d
        elif s.scope == "acquisition":
            draws = {}
            for k, cam in enumerate(cams):
                o = cam.observations
                kind, c = s.point_covariance(o)
                p = s.shape(o)[1]
                rows = []
                for i, acq in enumerate(o.acquisition_ids):
                    if acq not in draws:
                        L = np.linalg.cholesky(_point_block(kind, c, i, p) + 1e-30 * np.eye(p))
                        draws[acq] = rng.standard_normal((n, p)) @ L.T
                    rows.append(draws[acq])
                deltas[k][s.name] = np.stack(rows, 1)
        else:
            for k, cam in enumerate(cams):
                deltas[k][s.name] = s.draw(cam.observations, n, rng)
    return deltas


def monte_carlo_pod(cams: list[PodCamera], n_trials: int, *, seed: int = 0, chunk: int = 10_000):
    """(errors (n_trials, K, 3) of each camera's yaw, pitch, roll, rad; {(from, to): errors (n_trials, 3) of
    each relative rotation's angles, rad}), re-solving every camera with the common terms drawn once per
    trial for all of them."""
    rng = np.random.default_rng(seed)
    K = len(cams)
    out = np.empty((n_trials, K, 3))
    rel = {(cams[a].camera_id, cams[b].camera_id): np.empty((n_trials, 3)) for a in range(K) for b in range(a + 1, K)}
    ref = [np.array(euler321_from_matrix(c.M_cam_body)) for c in cams]
    for start in range(0, n_trials, chunk):
        m = min(chunk, n_trials - start)
        deltas = _draw_pod(cams, m, rng)
        Ms = [em.solve_perturbed(c.observations, d) for c, d in zip(cams, deltas)]
        for k in range(K):
            out[start:start + m, k] = wrap_pi(np.stack(euler321_from_matrix(Ms[k]), -1) - ref[k])
        for a in range(K):
            for b in range(a + 1, K):
                M_hat = cams[b].M_cam_body @ cams[a].M_cam_body.T
                M = Ms[b] @ np.swapaxes(Ms[a], -1, -2)
                rel[cams[a].camera_id, cams[b].camera_id][start:start + m] = wrap_pi(
                    np.stack(euler321_from_matrix(M), -1) - np.array(euler321_from_matrix(M_hat)))
    return out, rel
