"""The pod as one estimation problem: the cameras' joint covariance and their relative rotations, against
closed forms (a rotation of the body frame cancels in M_B M_A^T; a heading error of a nadir camera is a
rotation about its optical axis) and a Monte Carlo that draws each common term once for all cameras."""

import dataclasses

import numpy as np
import pytest
from test_uncertainty import errors, make_obs

from boresight.estimate.pod import PodCamera, monte_carlo_pod, pod_uncertainty
from boresight.estimate.predict import jacobians_with_axes
from boresight.estimate.uncertainty import camera_uncertainty
from boresight.geometry.attitude import ANGLES, M321


def pod_camera(cid, obs, M):
    J, Ja = jacobians_with_axes(obs, M)
    return PodCamera(cid, dataclasses.replace(obs, camera_id=cid), M, J, Ja)


def test_a_common_body_rotation_cancels_in_the_relative_rotation():
    # both cameras see the same AHRS bias: M_k' = M_k R (R the body error) => M_B' M_A'^T = M_B M_A^T exactly
    a, Ma = make_obs(ypr_cam_deg=(-4, 0, -1), ypr_body_deg=(123.4, 0.8, -0.4), target_sigma_m=1e-5)
    b, Mb = make_obs(ypr_cam_deg=(4, -1.5, -1.3), ypr_body_deg=(123.4, 0.8, -0.4), target_sigma_m=1e-5)
    a, b = errors(a, bias=(0.1, 0.05, 0.05)), errors(b, bias=(0.1, 0.05, 0.05))
    pod = pod_uncertainty([pod_camera("a", a, Ma), pod_camera("b", b, Mb)])
    for k in range(2):  # each camera alone: the bias passes into its angles (0.1 deg in yaw)
        assert np.sqrt(pod.covariance_deg2[3 * k, 3 * k]) == pytest.approx(0.1, rel=0.01)
    assert pod.covariance_deg2[0, 3] == pytest.approx(0.01, rel=0.02)          # fully correlated yaw
    rel = pod.relative[0]
    assert (rel.from_id, rel.to_id) == ("a", "b")
    np.testing.assert_allclose(rel.M_to_from, Mb @ Ma.T, atol=1e-15)
    np.testing.assert_allclose(M321(*np.radians(rel.ypr_deg)), Mb @ Ma.T, atol=1e-12)
    assert np.sqrt(np.diag(rel.covariance_deg2)).max() < 2e-3               # only the 1e-5 m target noise left


def test_heading_error_of_a_nadir_camera_is_a_rotation_about_its_optical_axis():
    # a heading error turns the body about the local down axis; seen from a camera looking (almost) down, it
    # turns the image about the optical axis: sigma_axes = 0.1 deg x |M_cam_body e_z| per axis (closed form),
    # while the 3-2-1 yaw and roll, singular at pitch -90 deg, trade off
    ypr_cam = (10.0, -88.0, 5.0)
    obs, M = make_obs(ypr_cam_deg=ypr_cam, target_sigma_m=1e-5)
    u = camera_uncertainty(errors(obs, bias=(0.1, 0.0, 0.0)), M)
    np.testing.assert_allclose([u.sigma_axes_deg[a] for a in "xyz"], 0.1 * np.abs(M[:, 2]), rtol=1e-3, atol=1e-5)
    assert any("ill-conditioned" in w for w in u.warnings)


@pytest.fixture(scope="module")
def pod_of_the_paper_session(paper_solution):
    cams = [PodCamera(c.id, c.observations, c.M_cam_body, c.uncertainty.J_euler, c.uncertainty.J_axes)
            for c in paper_solution.cameras.values()]
    return cams, paper_solution.pod


def test_session_covariance_holds_each_cameras_own_and_the_relative_sigma_is_smaller(paper_solution,
                                                                                    pod_of_the_paper_session):
    _, pod = pod_of_the_paper_session
    for k, c in enumerate(paper_solution.cameras.values()):
        np.testing.assert_allclose(pod.covariance_deg2[3 * k:3 * k + 3, 3 * k:3 * k + 3], c.uncertainty.covariance_deg2,
                                   rtol=1e-9)
    pan, colour = paper_solution.cameras["pan"], paper_solution.cameras["colour"]
    rel = next(r for r in pod.relative if (r.from_id, r.to_id) == ("pan", "colour"))
    # yaw is dominated by the AHRS heading bias and the declination, common to both cameras: they cancel
    assert np.sqrt(rel.covariance_deg2[0, 0]) < 0.75 * min(pan.uncertainty.sigma_deg["yaw"],
                                                          colour.uncertainty.sigma_deg["yaw"])


def test_monte_carlo_of_the_pod_agrees_with_the_joint_covariance(pod_of_the_paper_session):
    cams, pod = pod_of_the_paper_session
    draws, rel = monte_carlo_pod(cams, 20_000, seed=7)
    mc = np.degrees(np.degrees(np.cov(draws.reshape(len(draws), -1).T)))
    sd = np.sqrt(np.diag(pod.covariance_deg2))
    # sigmas within 3 % (the MC's own sd is 0.5 %), correlations within 0.03 (sd 0.007)
    np.testing.assert_allclose(np.sqrt(np.diag(mc)), sd, rtol=0.03)
    np.testing.assert_allclose(mc / np.outer(sd, sd), pod.covariance_deg2 / np.outer(sd, sd), atol=0.03)
    for r in pod.relative:
        np.testing.assert_allclose(np.degrees(rel[r.from_id, r.to_id].std(0)), np.sqrt(np.diag(r.covariance_deg2)),
                                   rtol=0.03, err_msg=f"{r.from_id}->{r.to_id}")


def test_result_json_carries_the_pod(paper_solution):
    from boresight.estimate.serialise import result_dict

    d = result_dict(paper_solution)
    K = len(d["cameras"])
    assert np.array(d["session_covariance_deg2"]).shape == (3 * K, 3 * K)
    assert [(r["from"], r["to"]) for r in d["relative"]] == [("pan", "colour"), ("pan", "ir"), ("colour", "ir")]
    for r in d["relative"]:
        a = next(c for c in d["cameras"] if c["id"] == r["from"])
        b = next(c for c in d["cameras"] if c["id"] == r["to"])
        np.testing.assert_allclose(r["M_to_from"], np.array(b["M_cam_body"]) @ np.array(a["M_cam_body"]).T, atol=1e-14)
        assert set(r["sigma_deg"]) == set(ANGLES) and set(r["sigma_axes_deg"]) == set("xyz")
    for c in d["cameras"]:
        assert set(c["sigma_axes_deg"]) == set("xyz")


@pytest.mark.parametrize("ypr", [(90.0, -30.0, 10.0), (-150.0, 60.0, -80.0), (3.0, 1.0, -2.0)])
def test_euler_from_axes_jacobian_inverts_the_rotation_vector_of_an_angle_step(ypr):
    # the other direction, through scipy: step the angles, measure the small rotation exp([phi x]) = M' M^T by
    # its rotation vector; d(angles)/d(phi) times d(phi)/d(angles) is the identity (a transposed Jacobian is not,
    # away from identity)
    from scipy.spatial.transform import Rotation

    from boresight.estimate.pod import euler_from_axes_jacobian

    a = np.radians(ypr)
    M = M321(*a)
    h = 1e-6
    dphi = np.stack([(Rotation.from_matrix(M321(*(a + h * e)) @ M.T).as_rotvec()
                      - Rotation.from_matrix(M321(*(a - h * e)) @ M.T).as_rotvec()) / (2 * h) for e in np.eye(3)], -1)
    J = euler_from_axes_jacobian(M)
    np.testing.assert_allclose(J @ dphi, np.eye(3), atol=1e-7)
    assert not np.allclose(J.T @ dphi, np.eye(3), atol=1e-3) or np.allclose(J, J.T, atol=1e-6)


def test_each_cameras_block_of_the_pod_is_its_own_analytic_covariance():
    # every source at once (target, camera survey, AHRS noise and bias, pixel): the pod's (3, 3) block of a
    # camera is what camera_uncertainty gives for it alone; their per-point blocks (diagonal and scalar) included
    kw = dict(ypr_body_deg=(123.4, 0.8, -0.4), target_sigma_m=0.004, camera_sigma_m=0.003, noise_deg=(0.05, 0.02, 0.02))
    a, Ma = make_obs(ypr_cam_deg=(-4, 0, -1), **kw)
    b, Mb = make_obs(ypr_cam_deg=(60, -30, 10), **kw)
    a, b = errors(a, bias=(0.1, 0.05, 0.05), pixel=0.3), errors(b, bias=(0.1, 0.05, 0.05), pixel=0.3)
    pod = pod_uncertainty([pod_camera("a", a, Ma), pod_camera("b", b, Mb)])
    for k, (o, M) in enumerate(((a, Ma), (b, Mb))):
        own = camera_uncertainty(o, M)
        np.testing.assert_allclose(pod.covariance_deg2[3 * k:3 * k + 3, 3 * k:3 * k + 3], own.covariance_deg2,
                                   rtol=1e-9, atol=1e-15)


def test_a_three_camera_pod_is_consistent_block_by_block():
    # three cameras (the middle pair exercises every slice): the joint covariance is 9 x 9, each camera's blocks
    # (3-2-1 and axes) are its own analytic ones, and each relative covariance (in the 'to' camera's axes) is
    # [I, -M_rel] Cov_axes[from, to] [I, -M_rel]^T of the joint axes covariance
    kw = dict(ypr_body_deg=(123.4, 0.8, -0.4), target_sigma_m=0.004, camera_sigma_m=0.003, noise_deg=(0.05, 0.02, 0.02))
    cams, obs = [], []
    for cid, ypr in (("a", (-4, 0, -1)), ("b", (60, -30, 10)), ("c", (-120, 45, -20))):
        o, M = make_obs(ypr_cam_deg=ypr, **kw)
        o = errors(o, bias=(0.1, 0.05, 0.05), pixel=0.3)
        cams.append(pod_camera(cid, o, M))
        obs.append((o, M))
    pod = pod_uncertainty(cams)
    assert pod.covariance_deg2.shape == (9, 9) and pod.covariance_axes_deg2.shape == (9, 9)
    for k, (o, M) in enumerate(obs):
        own = camera_uncertainty(o, M)
        blk = slice(3 * k, 3 * k + 3)
        np.testing.assert_allclose(pod.covariance_deg2[blk, blk], own.covariance_deg2, rtol=1e-9, atol=1e-15)
        np.testing.assert_allclose(pod.covariance_axes_deg2[blk, blk], own.covariance_axes_deg2, rtol=1e-9,
                                   atol=1e-15)
    ids = pod.camera_ids
    assert [(r.from_id, r.to_id) for r in pod.relative] == [("a", "b"), ("a", "c"), ("b", "c")]
    for r in pod.relative:
        i, j = ids.index(r.from_id), ids.index(r.to_id)
        C = pod.covariance_axes_deg2
        T = np.hstack([-r.M_to_from, np.eye(3)])
        blocks = np.block([[C[3 * i:3 * i + 3, 3 * i:3 * i + 3], C[3 * i:3 * i + 3, 3 * j:3 * j + 3]],
                           [C[3 * j:3 * j + 3, 3 * i:3 * i + 3], C[3 * j:3 * j + 3, 3 * j:3 * j + 3]]])
        np.testing.assert_allclose(r.covariance_axes_deg2, T @ blocks @ T.T, rtol=1e-9, atol=1e-15)
        assert r.mc_sigma_deg is None                                   # no Monte Carlo asked
    with pytest.raises(dataclasses.FrozenInstanceError):
        pod.relative[0].ypr_deg = (0.0, 0.0, 0.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        pod.camera_ids = ()
    with pytest.raises(dataclasses.FrozenInstanceError):
        cams[0].camera_id = "z"
