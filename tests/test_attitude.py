"""Sign conventions of the paper's Eq. (2), against scipy and hand-derived cases; M321 and its inverse as
properties (hypothesis), gimbal lock included."""

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from boresight.geometry.attitude import (
    ANGLES,
    M321,
    circular_mean,
    circular_std,
    euler321_from_matrix,
    matrix_from_quaternion_wxyz,
    matrix_from_rotvec,
    quaternion_wxyz_from_matrix,
    rotation_angle,
    rotvec_from_matrix,
    wrap_deg,
    wrap_pi,
)


def test_angle_names_are_the_order_of_every_array_and_result_key():
    # docs/architecture.md and docs/result-format.md: (yaw, pitch, roll) = the 3-2-1 angles, in that order
    assert ANGLES == ("yaw", "pitch", "roll")


def test_heading_90_maps_east_to_nose():
    # an aircraft heading east sees an eastward vector on its nose (x body)
    np.testing.assert_allclose(M321(np.pi / 2, 0, 0) @ [0, 1, 0], [1, 0, 0], atol=1e-15)


def test_positive_pitch_puts_the_horizon_below_the_nose():
    # nose up by 10 deg: a horizontal northward vector appears 10 deg below the nose (+z body is down)
    v = M321(0, np.radians(10), 0) @ [1, 0, 0]
    assert np.degrees(np.arctan2(v[2], v[0])) == pytest.approx(10)


def test_positive_roll_puts_the_right_wing_down():
    # right wing down by 5 deg: local "down" leans toward the right wing (+y body) by 5 deg
    v = M321(0, 0, np.radians(5)) @ [0, 0, 1]
    assert np.degrees(np.arctan2(v[1], v[2])) == pytest.approx(5)


def test_quaternion_matches_scipy():
    M = M321(0.3, -0.2, 1.0)
    q = quaternion_wxyz_from_matrix(M)
    assert q[0] >= 0
    np.testing.assert_allclose(Rotation.from_quat(q[[1, 2, 3, 0]]).as_matrix(), M, atol=1e-14)
    np.testing.assert_allclose(matrix_from_quaternion_wxyz(q), M, atol=1e-14)


def test_quaternions_batched_unit_scalar_first_non_negative():
    M = Rotation.random(100, random_state=8).as_matrix().reshape(4, 25, 3, 3)
    q = quaternion_wxyz_from_matrix(M)
    assert q.shape == (4, 25, 4)
    np.testing.assert_allclose(np.linalg.norm(q, axis=-1), 1.0, atol=1e-15)
    assert np.all(q[..., 0] >= 0)
    np.testing.assert_allclose(Rotation.from_quat(q.reshape(-1, 4)[:, [1, 2, 3, 0]]).as_matrix().reshape(M.shape), M,
                               atol=1e-14)
    back = matrix_from_quaternion_wxyz(q)
    assert back.shape == (4, 25, 3, 3)
    np.testing.assert_allclose(back, M, atol=1e-14)
    # scipy gives w < 0 for about half of these: the sign is normalised, not inherited
    assert np.any(Rotation.from_matrix(M.reshape(-1, 3, 3)).as_quat(scalar_first=True)[:, 0] < 0)


@pytest.mark.parametrize("axis", [(1, 0, 0), (0, 1, 0), (0, 0, 1), (0.3, -0.5, 0.8)])
@pytest.mark.parametrize("angle", [0.0, 1e-12, 1e-5, 0.3, 2.0, np.pi - 1e-7, np.pi])
def test_rotation_vectors_and_quaternions_equal_scipy_at_every_pivot(axis, angle):
    """Each of Shepperd's four pivots (the trace for small angles, the largest diagonal element near pi about
    x, y or z), the zero and near-zero angles and pi itself: the hand-written maps equal scipy's Rotation."""
    phi = angle * np.asarray(axis, float) / np.linalg.norm(axis)
    M = Rotation.from_rotvec(phi).as_matrix()
    np.testing.assert_allclose(matrix_from_rotvec(phi), M, atol=2e-16 * 8)
    q = Rotation.from_matrix(M).as_quat(scalar_first=True)
    q = q if q[0] >= 0 else -q
    if angle < np.pi:   # at exactly pi, q and -q both have w = 0: either sign is the rotation
        np.testing.assert_allclose(quaternion_wxyz_from_matrix(M), q, atol=1e-15)
        np.testing.assert_allclose(rotvec_from_matrix(M), Rotation.from_matrix(M).as_rotvec(), atol=1e-15)
    np.testing.assert_allclose(matrix_from_rotvec(rotvec_from_matrix(M)), M, atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(rotvec_from_matrix(M)), angle, atol=1e-15)


def test_rotation_vectors_batched_against_scipy():
    R = Rotation.random(600, random_state=12)
    phi = R.as_rotvec().reshape(20, 30, 3)
    M = matrix_from_rotvec(phi)
    assert M.shape == (20, 30, 3, 3)
    np.testing.assert_allclose(M.reshape(-1, 3, 3), R.as_matrix(), atol=2e-15)
    np.testing.assert_allclose(rotvec_from_matrix(M).reshape(-1, 3), R.as_rotvec(), atol=2e-15)


def test_rotation_angle_against_scipy_rotation_vectors():
    rng = np.random.default_rng(9)
    axis = rng.standard_normal((200, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    theta = np.concatenate([rng.uniform(0, np.pi, 196), [0.0, 1e-3, np.pi - 1e-3, np.pi]])
    M = Rotation.from_rotvec(axis * theta[:, None]).as_matrix()
    np.testing.assert_allclose(rotation_angle(M.reshape(10, 20, 3, 3)).ravel(), theta, atol=2e-8)
    assert float(rotation_angle(np.eye(3))) == 0.0
    # products that are the identity / a half turn up to rounding stay finite (the cosine is clipped)
    R = Rotation.random(500, random_state=10).as_matrix()
    np.testing.assert_allclose(rotation_angle(R @ np.swapaxes(R, -1, -2)), 0.0, atol=1e-7)
    half = Rotation.from_rotvec(axis[:, None, :] * np.array([np.pi / 2, np.pi / 2])[:, None]).as_matrix()
    np.testing.assert_allclose(rotation_angle(half[:, 0] @ half[:, 1]), np.pi, atol=1e-7)


def test_exact_gimbal_lock_matrices():
    # pitch exactly +-90 deg with exact zeros (as built by hand or read from a file): only yaw -+ roll is
    # defined; the decomposition must still rebuild the matrix, with roll set to 0
    for pitch, yaw, roll in ((np.pi / 2, 0.3, -0.2), (-np.pi / 2, -2.0, 1.0)):
        M = M321(yaw, pitch, roll)
        M[np.abs(M) < 1e-15] = 0.0
        assert M[0, 0] == M[0, 1] == M[1, 2] == M[2, 2] == 0.0
        y, p, r = euler321_from_matrix(M)
        assert p == pytest.approx(pitch, abs=1e-15) and r == 0.0
        np.testing.assert_allclose(M321(y, p, r), M, atol=1e-15)


def test_wrap_ranges():
    np.testing.assert_allclose(wrap_pi([np.pi, -np.pi, 1.5 * np.pi, -0.5, 7.0]),
                               [np.pi, np.pi, -0.5 * np.pi, -0.5, 7.0 - 2 * np.pi], atol=1e-15)
    np.testing.assert_allclose(wrap_deg([180.0, -180.0, 540.0, -190.0, 359.9, 0.0]),
                               [180.0, 180.0, 180.0, 170.0, -0.1, 0.0], atol=1e-12)


def test_circular_std_along_an_axis_and_for_two_samples():
    a = np.radians([[359.0, 10.0], [1.0, 20.0], [0.0, 30.0]])
    np.testing.assert_allclose(np.degrees(circular_mean(a, axis=0)), [0.0, 20.0], atol=1e-12)
    np.testing.assert_allclose(np.degrees(circular_std(a, axis=0)), [1.0, 10.0], rtol=1e-12)
    assert np.degrees(circular_std(np.radians([359.5, 0.5]))) == pytest.approx(np.sqrt(0.5), rel=1e-12)
    assert circular_std(np.radians([42.0])) == 0.0


def test_circular_mean_across_north():
    a = np.radians([359.9, 0.1, 359.95, 0.05])
    assert wrap_deg(np.degrees(circular_mean(a))) == pytest.approx(0.0, abs=1e-9)
    assert np.degrees(circular_std(a)) == pytest.approx(np.std([-0.1, 0.1, -0.05, 0.05], ddof=1), rel=1e-6)


# ---- property tests ------------------------------------------------------------------------------

finite = dict(allow_nan=False, allow_infinity=False)
angle = st.floats(-np.pi, np.pi, **finite)
near_vertical = st.floats(-1e-3, 1e-3, **finite).map(lambda d: np.pi / 2 - abs(d))


def wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


@settings(max_examples=200, deadline=None)
@given(yaw=angle, roll=angle, pitch=st.one_of(st.floats(-1.5, 1.5, **finite), near_vertical,
                                                  near_vertical.map(lambda p: -p)))
@example(yaw=np.pi, pitch=0.0, roll=-np.pi)            # both at the +-180 deg seam
@example(yaw=0.3, pitch=np.pi / 2, roll=-0.2)          # the gimbal lock itself
@example(yaw=-2.0, pitch=-np.pi / 2, roll=1.0)
@example(yaw=1.0, pitch=np.pi / 2 - 1.001e-3, roll=2.0)  # just inside the angle check
@example(yaw=0.0, pitch=0.3, roll=0.5)                 # exact zeros in row 0 away from the gimbal lock
@example(yaw=np.pi / 2, pitch=0.0, roll=0.5)
def test_property_M321_round_trip_and_scipy(yaw, pitch, roll):
    M = M321(yaw, pitch, roll)
    np.testing.assert_allclose(M, Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_matrix().T, atol=1e-14)
    y, p, r = euler321_from_matrix(M)
    assert -np.pi / 2 <= p <= np.pi / 2 and -np.pi <= y <= np.pi and -np.pi <= r <= np.pi
    # matrix round trip, to rounding even next to the gimbal lock (pitch from atan2, not arcsin)
    np.testing.assert_allclose(M321(y, p, r), M, atol=1e-13)
    if np.cos(pitch) > 1e-3:
        # the angles themselves; yaw and roll lose digits as 1 / cos(pitch) towards the gimbal lock
        np.testing.assert_allclose(wrap([y - yaw, r - roll]), 0.0, atol=2e-15 / np.cos(pitch) + 1e-15)
        assert p == pytest.approx(pitch, abs=1e-15 / np.cos(pitch) + 1e-15)
