"""Sign conventions of the paper's Eq. (2), against scipy and hand-derived cases."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from boresight.geometry.attitude import (
    M321,
    circular_mean,
    circular_std,
    euler321_from_matrix,
    matrix_from_quaternion_wxyz,
    quaternion_wxyz_from_matrix,
    wrap_deg,
)


def test_M321_is_the_transpose_of_scipy_intrinsic_ZYX():
    rng = np.random.default_rng(3)
    ypr = rng.uniform([-np.pi, -1.5, -np.pi], [np.pi, 1.5, np.pi], size=(50, 3))
    expected = Rotation.from_euler("ZYX", ypr).as_matrix().transpose(0, 2, 1)
    np.testing.assert_allclose(M321(ypr[:, 0], ypr[:, 1], ypr[:, 2]), expected, atol=1e-14)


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


def test_euler_round_trip():
    rng = np.random.default_rng(4)
    ypr = rng.uniform([-3.1, -1.5, -3.1], [3.1, 1.5, 3.1], size=(100, 3))
    y, p, r = euler321_from_matrix(M321(*ypr.T))
    np.testing.assert_allclose(np.stack([y, p, r], -1), ypr, atol=1e-12)


def test_quaternion_matches_scipy():
    M = M321(0.3, -0.2, 1.0)
    q = quaternion_wxyz_from_matrix(M)
    assert q[0] >= 0
    np.testing.assert_allclose(Rotation.from_quat(q[[1, 2, 3, 0]]).as_matrix(), M, atol=1e-14)
    np.testing.assert_allclose(matrix_from_quaternion_wxyz(q), M, atol=1e-14)


def test_circular_mean_across_north():
    a = np.radians([359.9, 0.1, 359.95, 0.05])
    assert wrap_deg(np.degrees(circular_mean(a))) == pytest.approx(0.0, abs=1e-9)
    assert np.degrees(circular_std(a)) == pytest.approx(np.std([-0.1, 0.1, -0.05, 0.05], ddof=1), rel=1e-6)
