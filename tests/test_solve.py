"""q-method against scipy's align_vectors and eigh, batched shapes, residuals, and property tests (the
M321 and Euler-angle properties live in tests/test_attitude.py)."""

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from boresight.estimate.qmethod import (
    _q_method_eigh,
    attitude_profile,
    azimuth_elevation,
    davenport_K,
    q_method,
    q_method_eigenvalues,
    residuals,
)
from boresight.geometry.attitude import M321


def unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def random_problem(rng, n, angle_rad=None, noise=0.0):
    """r (n, 3) random unit vectors, M (3, 3) a random rotation (of angle_rad if given), b = M r + noise."""
    r = unit(rng.standard_normal((n, 3)))
    if angle_rad is None:
        rot = Rotation.random(random_state=rng)
    else:
        rot = Rotation.from_rotvec(unit(rng.standard_normal(3)) * angle_rad)
    M = rot.as_matrix()
    b = unit(r @ M.T + noise * rng.standard_normal((n, 3)))
    return b, r, M


def scipy_M(b, r, w=None):
    return Rotation.align_vectors(b, r, weights=w)[0].as_matrix()


def well_posed(b, r, w=None, rel_gap=1e-2):
    ev = q_method_eigenvalues(b, r, w)
    total = len(b) if w is None else np.sum(w)
    return (ev[-1] - ev[-2]) / total > rel_gap


@pytest.mark.parametrize("n", [2, 3, 15])
@pytest.mark.parametrize("angle", [None, np.pi, np.pi - 1e-7, np.pi - 1e-3, 1e-9])
@pytest.mark.parametrize("weighted", [False, True])
def test_q_method_matches_scipy_align_vectors(n, angle, weighted):
    rng = np.random.default_rng(n * 100 + weighted)
    count = 0
    while count < 20:
        b, r, _ = random_problem(rng, n, angle, noise=0.01)
        w = rng.uniform(0.2, 3.0, n) if weighted else None
        if not well_posed(b, r, w):
            continue
        count += 1
        M = q_method(b, r, w)
        np.testing.assert_allclose(M, scipy_M(b, r, w), atol=1e-12)
        np.testing.assert_allclose(M, _q_method_eigh(b[None], r[None], None if w is None else w[None])[0],
                                   atol=1e-12)


def test_noise_free_recovery_batched_with_two_leading_axes():
    rng = np.random.default_rng(7)
    M_true = Rotation.random(2 * 3, random_state=1).as_matrix().reshape(2, 3, 3, 3)
    r = unit(rng.standard_normal((2, 3, 15, 3)))
    b = np.einsum("...ij,...nj->...ni", M_true, r)
    M = q_method(b, r)
    assert M.shape == (2, 3, 3, 3)
    np.testing.assert_allclose(M, M_true, atol=1e-13)
    np.testing.assert_allclose(M @ np.swapaxes(M, -1, -2), np.broadcast_to(np.eye(3), M.shape), atol=1e-13)
    # weights (N,) broadcast over the batch; each element equals its own unbatched solve
    w = rng.uniform(0.5, 2.0, 15)
    Mw = q_method(b, r, w)
    np.testing.assert_allclose(Mw[1, 2], q_method(b[1, 2], r[1, 2], w), atol=1e-15)
    np.testing.assert_allclose(Mw, M_true, atol=1e-13)


def test_leading_axes_broadcast_like_numpy():
    # b, r and w each with their own leading axes: the batch is their numpy broadcast, and every element
    # is the unbatched solve of its own (b, r, w)
    rng = np.random.default_rng(13)
    r = unit(rng.standard_normal((3, 6, 3)))                  # (3, N, 3)
    M_true = Rotation.random(2, random_state=4).as_matrix()   # one rotation per row of the batch
    b = unit(np.einsum("aij,cnj->acni", M_true, r)[:, :1] + 0.01 * rng.standard_normal((2, 1, 6, 3)))  # (2, 1, N, 3)
    w = rng.uniform(0.5, 2.0, (2, 3, 6))                      # (2, 3, N)
    M = q_method(b, r, w)
    assert M.shape == (2, 3, 3, 3)
    for i in range(2):
        for j in range(3):
            np.testing.assert_allclose(M[i, j], scipy_M(b[i, 0], r[j], w[i, j]), atol=1e-12)


@pytest.mark.parametrize("n", [3, 15])
def test_well_posed_problems_take_the_fast_path(monkeypatch, n):
    # the docstring's promise: LAPACK's eigh only for the problems the fast path cannot certify
    from boresight.estimate import qmethod

    sent = []
    real = qmethod._q_method_eigh
    monkeypatch.setattr(qmethod, "_q_method_eigh", lambda b, r, w: sent.append(len(b)) or real(b, r, w))
    rng = np.random.default_rng(21)
    M_true = Rotation.random(6000, random_state=5).as_matrix()
    r = unit(rng.standard_normal((6000, n, 3)))
    b = unit(np.einsum("kij,knj->kni", M_true, r) + 0.01 * rng.standard_normal((6000, n, 3)))
    ok = np.array([well_posed(b[k], r[k], rel_gap=0.05) for k in range(6000)])
    M = q_method(b[ok], r[ok])
    assert sum(sent) == 0
    np.testing.assert_allclose(M, _q_method_eigh(b[ok], r[ok], None), atol=1e-12)


def test_large_batch_mixes_fast_path_and_eigh_fallback():
    # degenerate problems (all vectors parallel) are sent to eigh; the others must be unaffected
    rng = np.random.default_rng(11)
    M_true = Rotation.random(5000, random_state=2).as_matrix()
    r = unit(rng.standard_normal((5000, 4, 3)))
    r[::7] = unit(np.array([1.0, 2.0, 3.0]) + 1e-9 * rng.standard_normal((len(r[::7]), 4, 3)))
    b = np.einsum("kij,knj->kni", M_true, r)
    M = q_method(b, r)
    good = np.ones(5000, bool)
    good[::7] = False
    np.testing.assert_allclose(M[good], M_true[good], atol=1e-12)
    np.testing.assert_allclose(M[~good], _q_method_eigh(b[~good], r[~good], None), atol=1e-12)


def test_davenport_K_largest_eigenvalue_is_sum_of_weights_without_noise():
    rng = np.random.default_rng(3)
    b, r, _ = random_problem(rng, 6)
    w = rng.uniform(1, 2, 6)
    K = davenport_K(attitude_profile(b, r, w))
    np.testing.assert_allclose(K, np.swapaxes(K, -1, -2))
    assert np.linalg.eigvalsh(K)[-1] == pytest.approx(w.sum(), rel=1e-13)


def test_eigenvalue_gap_is_small_for_nearly_collinear_points():
    rng = np.random.default_rng(5)
    axis = np.array([1.0, 0.0, 0.0])
    gaps = {}
    for spread in (0.3, 1e-3):
        r = unit(axis + spread * rng.standard_normal((15, 3)))
        b = r @ M321(0.1, 0.2, 0.3).T
        ev = q_method_eigenvalues(b, r)
        assert np.all(np.diff(ev) >= 0)
        gaps[spread] = (ev[-1] - ev[-2]) / 15
    assert gaps[1e-3] < 1e-5 < 1e-2 < gaps[0.3]


def test_azimuth_elevation_signs():
    az, el = azimuth_elevation(unit([[1, 1, 0], [1, 0, -1], [1, 0, 0]]))
    np.testing.assert_allclose(np.degrees(az), [45, 0, 0], atol=1e-12)
    np.testing.assert_allclose(np.degrees(el), [0, 45, 0], atol=1e-12)


def test_residuals_against_closed_forms():
    az = np.radians([1.0, -2.0, 0.5, 10.0])
    el = np.radians([0.5, 1.5, -3.0, -20.0])
    b = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), -np.sin(el)], -1)
    r = np.tile([1.0, 0.0, 0.0], (4, 1))
    angle, d_az, d_el = residuals(b, r, np.eye(3))
    np.testing.assert_allclose(angle, np.arccos(np.cos(el) * np.cos(az)), atol=1e-14)
    np.testing.assert_allclose(d_az, az, atol=1e-14)
    np.testing.assert_allclose(d_el, el, atol=1e-14)
    # a pure yaw of the camera moves the predicted point left by yaw: d_az = +yaw, d_el = 0
    yaw = np.radians(3.0)
    angle, d_az, d_el = residuals(np.tile([1.0, 0, 0], (2, 1)), np.tile([1.0, 0, 0], (2, 1)), M321(yaw, 0, 0))
    np.testing.assert_allclose(angle, yaw, atol=1e-14)
    np.testing.assert_allclose(d_az, yaw, atol=1e-14)
    np.testing.assert_allclose(d_el, 0, atol=1e-14)


def test_residuals_off_the_optical_axis_are_measured_minus_predicted():
    # predicted (M r) at az 2, el 1 deg; measured at az 2.5, el 1.75 deg: d_az = +0.5, d_el = +0.75 deg
    def los(az_deg, el_deg):
        az, el = np.radians(az_deg), np.radians(el_deg)
        return np.array([[np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), -np.sin(el)]])
    angle, d_az, d_el = residuals(los(2.5, 1.75), los(2.0, 1.0), np.eye(3))
    np.testing.assert_allclose(np.degrees([d_az[0], d_el[0]]), [0.5, 0.75], atol=1e-12)
    assert np.degrees(angle[0]) == pytest.approx(np.degrees(np.arccos(los(2.5, 1.75)[0] @ los(2.0, 1.0)[0])), abs=1e-9)


def test_residuals_wrap_azimuth_across_180():
    b = unit([[-1.0, -1e-3, 0.0]])
    p = unit([[-1.0, 1e-3, 0.0]])
    _, d_az, _ = residuals(b, p, np.eye(3))
    # az(b) = -180 + 0.057 deg, az(p) = 180 - 0.057 deg: the difference is +0.115 deg, not -359.9 deg
    np.testing.assert_allclose(d_az, [2e-3], rtol=1e-6)


# ---- property tests ------------------------------------------------------------------------------

finite = dict(allow_nan=False, allow_infinity=False)
vec3 = st.tuples(*[st.floats(-1, 1, **finite)] * 3).filter(lambda v: np.linalg.norm(v) > 1e-2)


@st.composite
def rotations(draw):
    """Random rotation matrices, half of them within 1e-3 rad of a 180 deg turn."""
    axis = unit(draw(vec3))
    if draw(st.booleans()):
        angle = np.pi - draw(st.floats(0, 1e-3, **finite))
    else:
        angle = draw(st.floats(0, np.pi, **finite))
    return Rotation.from_rotvec(axis * angle).as_matrix()


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(M=rotations(), pts=st.lists(vec3, min_size=2, max_size=6),
       noise=st.floats(0, 0.05, **finite), seed=st.integers(0, 2**31), weighted=st.booleans())
@example(M=Rotation.from_rotvec([np.pi, 0.0, 0.0]).as_matrix(), pts=[(1.0, 0.0, 0.0), (0.0, 1.0, 0.0)],
         noise=0.0, seed=0, weighted=False)  # exactly 180 deg: the quaternion's scalar part is 0
@example(M=np.eye(3), pts=[(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)], noise=0.0, seed=0, weighted=True)
def test_property_q_method_equals_scipy(M, pts, noise, seed, weighted):
    rng = np.random.default_rng(seed)
    r = unit(np.array(pts))
    b = unit(r @ M.T + noise * rng.standard_normal(r.shape))
    w = rng.uniform(0.1, 2.0, len(r)) if weighted else None
    assume(well_posed(b, r, w))
    np.testing.assert_allclose(q_method(b, r, w), scipy_M(b, r, w), atol=1e-11)
    if noise == 0:
        np.testing.assert_allclose(q_method(b, r, w), M, atol=1e-11)


def test_gls_refinement_is_the_minimum_scipy_finds():
    # the generalised least-squares refinement against an independent minimiser of the same cost:
    # sum_i e_i^T W_i e_i, e_i = E_i (b_i - M r_i), with anisotropic W_i
    from scipy.optimize import least_squares
    from scipy.spatial.transform import Rotation

    from boresight.estimate.error_model import tangent_basis
    from boresight.estimate.qmethod import refine_gls

    rng = np.random.default_rng(3)
    n = 12
    r = rng.normal(size=(n, 3)) + [4.0, 0.0, 0.0]
    r /= np.linalg.norm(r, axis=1, keepdims=True)
    M_true = Rotation.from_euler("ZYX", [0.3, -0.2, 0.1]).as_matrix()
    b = r @ M_true.T + 2e-3 * rng.normal(size=(n, 3))
    b /= np.linalg.norm(b, axis=1, keepdims=True)
    E = tangent_basis(b)
    A = rng.normal(size=(n, 2, 2))
    W = A @ np.swapaxes(A, 1, 2) + 0.5 * np.eye(2)                     # positive definite, anisotropic
    L = np.linalg.cholesky(W)

    def whitened(phi):
        M = Rotation.from_rotvec(phi).as_matrix() @ q_method(b, r)
        e = np.einsum("nai,ni->na", E, b - r @ M.T)
        return np.einsum("nba,nb->na", L, e).ravel()                   # |L^T e|^2 = e^T W e
    phi = least_squares(whitened, np.zeros(3), xtol=1e-15, ftol=1e-15, gtol=1e-15).x
    expected = Rotation.from_rotvec(phi).as_matrix() @ q_method(b, r)
    got = refine_gls(q_method(b, r), b, r, E, W)
    np.testing.assert_allclose(got, expected, atol=1e-10)
    assert np.abs(got - q_method(b, r)).max() > 1e-5                   # the weighting moved the estimate
    # batched: the same for a stack of problems, each its own (here the second's lines of sight re-drawn)
    many = refine_gls(np.stack([q_method(b, r)] * 3), np.stack([b] * 3), np.stack([r] * 3), E, W)
    np.testing.assert_allclose(many, np.stack([got] * 3), atol=1e-14)
    b2 = b + 2e-3 * rng.normal(size=(n, 3))
    b2 /= np.linalg.norm(b2, axis=1, keepdims=True)
    two = refine_gls(np.stack([q_method(b, r), q_method(b2, r)]), np.stack([b, b2]), np.stack([r, r]), E, W)
    np.testing.assert_allclose(two[0], got, atol=1e-12)
    np.testing.assert_allclose(two[1], refine_gls(q_method(b2, r), b2, r, E, W), atol=1e-12)
    assert np.abs(two[1] - two[0]).max() > 1e-5
