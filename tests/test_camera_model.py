"""The camera model (boresight.geometry.camera) against closed forms written here: the cam <-> OpenCV frame
mapping, the pinhole, the plumb-bob distortion formula (Brown-Conrady, as OpenCV documents it), the
undistortion converged at strong distortion, FOV/IFOV, and the intrinsics Jacobian against perturbed
intrinsics."""

from __future__ import annotations

from dataclasses import FrozenInstanceError, replace

import numpy as np
import pytest

from boresight.geometry.camera import (
    Intrinsics,
    M_cv_cam,
    cam_to_pixel,
    pixel_to_cam,
    pixel_to_cam_jacobian_intrinsics,
)

W, H = 1280, 960
K = np.array([[1400.0, 0.0, 642.7], [0.0, 1390.0, 477.4], [0.0, 0.0, 1.0]])
STRONG = np.array([-0.32, 0.62, 2.0e-4, -1.5e-4, 0.05])  # the simulator's visible optics (~30 px in the corners)
PINHOLE = Intrinsics(W, H, K, np.zeros(5))
DISTORTED = Intrinsics(W, H, K, STRONG)


def unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def plumb_bob(v_cam, K, dist):
    """Distorted pixel of cam-frame vectors (x forward, y right, z down): OpenCV's documented model."""
    x, y = v_cam[..., 1] / v_cam[..., 0], v_cam[..., 2] / v_cam[..., 0]
    k1, k2, p1, p2, k3 = dist
    r2 = x * x + y * y
    radial = 1 + k1 * r2 + k2 * r2 ** 2 + k3 * r2 ** 3
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    return np.stack([K[0, 0] * xd + K[0, 2], K[1, 1] * yd + K[1, 2]], -1)


def directions(n=400, half_fov_deg=(24.0, 18.0), seed=0):
    rng = np.random.default_rng(seed)
    az = np.radians(rng.uniform(-half_fov_deg[0], half_fov_deg[0], n))
    el = np.radians(rng.uniform(-half_fov_deg[1], half_fov_deg[1], n))
    return unit(np.stack([np.ones(n), np.tan(az), -np.tan(el) / np.cos(az)], -1))


def test_cv_frame_is_x_right_y_down_z_forward():
    np.testing.assert_array_equal(M_cv_cam @ [1, 0, 0], [0, 0, 1])  # optical axis -> cv z
    np.testing.assert_array_equal(M_cv_cam @ [0, 1, 0], [1, 0, 0])  # right in the image -> cv x
    np.testing.assert_array_equal(M_cv_cam @ [0, 0, 1], [0, 1, 0])  # down in the image -> cv y
    assert np.linalg.det(M_cv_cam) == 1.0


def test_pinhole_closed_form_and_directions():
    # the optical axis hits the principal point; right (+y) and down (+z) move u and v up
    np.testing.assert_allclose(cam_to_pixel([1.0, 0.0, 0.0], PINHOLE), K[:2, 2], atol=1e-9)
    u, v = cam_to_pixel(unit([1.0, 0.1, 0.05]), PINHOLE)
    assert u == pytest.approx(K[0, 2] + 0.1 * K[0, 0], abs=1e-9)
    assert v == pytest.approx(K[1, 2] + 0.05 * K[1, 1], abs=1e-9)
    b = pixel_to_cam([K[0, 2] + 140.0, K[1, 2] - 139.0], PINHOLE)
    np.testing.assert_allclose(b, unit([1.0, 0.1, -0.1]), atol=1e-14)
    assert np.linalg.norm(b) == pytest.approx(1.0, abs=1e-15)


def test_distortion_is_opencvs_plumb_bob():
    v = directions()
    np.testing.assert_allclose(cam_to_pixel(v, DISTORTED), plumb_bob(v, K, STRONG), atol=1e-8)
    # each coefficient on its own (a swapped or dropped one shows)
    for k in range(5):
        d = np.zeros(5)
        d[k] = STRONG[k] if STRONG[k] else 1e-3
        np.testing.assert_allclose(cam_to_pixel(v, Intrinsics(W, H, K, d)), plumb_bob(v, K, d), atol=1e-8)


def test_undistortion_converges_at_strong_distortion():
    # OpenCV's default 5 iterations leave ~0.1 px in the corners; the 200 used must leave < 1e-6 px
    v = directions(half_fov_deg=(24.5, 18.5))
    uv = plumb_bob(v, K, STRONG)
    b = pixel_to_cam(uv, DISTORTED)
    np.testing.assert_allclose(b, v, atol=1e-9)
    np.testing.assert_allclose(plumb_bob(b, K, STRONG), uv, atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(b, axis=-1), 1.0, atol=1e-15)


def test_shapes_broadcast_and_behind_the_camera_is_nan():
    v = directions(12).reshape(3, 4, 3)
    uv = cam_to_pixel(v, DISTORTED)
    assert uv.shape == (3, 4, 2)
    assert pixel_to_cam(uv, DISTORTED).shape == (3, 4, 3)
    out = cam_to_pixel([[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1e-9, 0.0, 0.0]], PINHOLE)
    assert np.isnan(out[0]).all() and np.isnan(out[1]).all() and np.isfinite(out[2]).all()


def test_intrinsics_is_a_value():
    # frozen (shared by every solve of a camera); provenance and extra keys are not part of its identity
    with pytest.raises(FrozenInstanceError):
        PINHOLE.width = 640
    assert PINHOLE.source is None and PINHOLE.extra == {}
    assert replace(PINHOLE, extra={"intrinsics_sigma": [1.0] * 9}) == PINHOLE


def test_fov_and_ifov_closed_forms():
    assert PINHOLE.fov_deg[0] == pytest.approx(np.degrees(2 * np.arctan(640 / 1400)), rel=1e-12)
    assert PINHOLE.fov_deg[1] == pytest.approx(np.degrees(2 * np.arctan(480 / 1390)), rel=1e-12)
    assert PINHOLE.ifov_deg == pytest.approx(np.degrees(1 / 1400), rel=1e-12)


@pytest.mark.parametrize("k, name", list(enumerate(["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"])))
def test_intrinsics_jacobian_against_perturbed_intrinsics(k, name):
    uv = cam_to_pixel(directions(30), DISTORTED)
    J = pixel_to_cam_jacobian_intrinsics(uv, DISTORTED)
    assert J.shape == (30, 3, 9)
    h = 1e-4 * (K[0, 0] if k < 4 else 1.0)

    def moved(sign):
        Kp, dp = K.copy(), STRONG.copy()
        if k < 4:
            Kp[[(0, 0), (1, 1), (0, 2), (1, 2)][k]] += sign * h
        else:
            dp[k - 4] += sign * h
        return pixel_to_cam(uv, replace(DISTORTED, K=Kp, dist=dp))
    d = (moved(1) - moved(-1)) / 2  # the change of the line of sight for a change h of the parameter
    assert np.abs(d).max() > 1e-8
    np.testing.assert_allclose(J[..., k] * h, d, atol=1e-4 * np.abs(d).max())
