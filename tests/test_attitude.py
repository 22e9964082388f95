"""Sign conventions of the paper's Eq. (2), against scipy and hand-derived cases; M321 and its inverse as
properties (hypothesis), gimbal lock included."""

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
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
