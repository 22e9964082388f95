"""The consensus identification (``boresight.estimate.consensus``) on hand-made candidate sets: the true
target of each image hidden among distractors, whose answer is known by construction (the candidate
index the target was put at, the rotation that made it), checked with scipy's ``align_vectors`` and the
score the module docstring defines (``1 - (d / gate)^2`` inside the gate, the nominal prior's
``0.5 (angle / sigma)^2``)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from boresight.estimate.consensus import consensus, static_candidates
from boresight.geometry.attitude import M321

GATE = np.radians(0.5)


def scene(n=10, k=4, seed=0, noise=np.radians(0.02), ypr_deg=(30.0, -10.0, 4.0)):
    """n images; image i's candidates: the target at a random index, k - 1 distractors uniformly within the
    view. Returns (b (n, k, 3), valid, r_body, M_cam_body, target index per image)."""
    rng = np.random.default_rng(seed)
    M = M321(*np.radians(ypr_deg))
    az, el = np.radians(rng.uniform(-20, 20, n)), np.radians(rng.uniform(-15, 15, n))
    b_true = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), -np.sin(el)], -1)
    r = b_true @ M                                                    # M.T @ b: body-frame lines of sight
    b_true = b_true + noise * rng.standard_normal(b_true.shape)
    b_true /= np.linalg.norm(b_true, axis=1, keepdims=True)
    daz, del_ = np.radians(rng.uniform(-20, 20, (n, k))), np.radians(rng.uniform(-15, 15, (n, k)))
    b = np.stack([np.cos(del_) * np.cos(daz), np.cos(del_) * np.sin(daz), -np.sin(del_)], -1)
    target = rng.integers(0, k, n)
    b[np.arange(n), target] = b_true
    return b, np.ones((n, k), bool), r, M, target


def test_the_assignment_one_rotation_explains_is_found_among_distractors():
    for seed in range(5):
        b, valid, r, M, target = scene(seed=seed)
        res = consensus(b, valid, r, np.full(len(r), GATE))
        assert not res.ambiguous
        np.testing.assert_array_equal(res.best.assignment, target)
        assert res.best.n_inliers == len(r)
        # the refined rotation is Wahba's solution on the chosen candidates
        R, _ = Rotation.align_vectors(b[np.arange(len(r)), target], r)
        np.testing.assert_allclose(res.best.M_cam_body, R.as_matrix(), atol=1e-9)
        assert np.degrees(np.arccos((np.trace(res.best.M_cam_body @ M.T) - 1) / 2)) < 0.2   # 0.02 deg noise


def test_the_score_is_the_documented_one():
    b, valid, r, M, target = scene(seed=7)
    gate = np.full(len(r), GATE)
    res = consensus(b, valid, r, gate)
    d = np.arccos(np.clip(np.einsum("ni,ni->n", b[np.arange(len(r)), target], r @ res.best.M_cam_body.T), -1, 1))
    assert res.best.score == pytest.approx(np.sum(1 - (d / gate) ** 2), rel=1e-9)
    assert res.distance.shape == valid.shape
    np.testing.assert_allclose(res.distance[np.arange(len(r)), target], d, atol=1e-9)
    # with the nominal stated at the truth's rotation 1 deg away, the prior subtracts 0.5 (angle / sigma)^2
    M_nom = M321(*np.radians([1.0, 0.0, 0.0])) @ M
    sig = np.radians(2.0)
    res2 = consensus(b, valid, r, gate, M_nominal=M_nom, nominal_sigma=sig)
    angle = np.arccos(np.clip((np.trace(res2.best.M_cam_body @ M_nom.T) - 1) / 2, -1, 1))
    d2 = np.arccos(np.clip(np.einsum("ni,ni->n", b[np.arange(len(r)), target], r @ res2.best.M_cam_body.T), -1, 1))
    assert res2.best.score == pytest.approx(np.sum(1 - (d2 / gate) ** 2) - 0.5 * (angle / sig) ** 2, rel=1e-9)


def test_an_image_whose_target_is_missing_gets_no_candidate():
    b, valid, r, M, target = scene(seed=3)
    b[4, target[4]] = b[4, (target[4] + 1) % b.shape[1]]              # image 4: only distractors
    d_true = np.arccos(np.clip(b[4] @ (M @ r[4]), -1, 1))
    res = consensus(b, valid, r, np.full(len(r), GATE))
    expected = target.copy()
    expected[4] = int(np.argmin(d_true)) if d_true.min() < GATE else -1
    np.testing.assert_array_equal(res.best.assignment, expected)
    assert res.best.n_inliers == int((expected >= 0).sum())


def test_invalid_candidates_are_never_chosen():
    b, valid, r, M, target = scene(seed=4)
    valid[2, target[2]] = False                                      # the target of image 2 is masked
    res = consensus(b, valid, r, np.full(len(r), GATE))
    assert res.best.assignment[2] != target[2]
    np.testing.assert_array_equal(np.delete(res.best.assignment, 2), np.delete(target, 2))
    assert np.isinf(res.distance[2, target[2]])


def test_too_few_separated_images_give_no_hypothesis():
    b, valid, r, M, target = scene(n=3, seed=1)
    r = np.tile(r[:1], (3, 1))                                        # one line of sight: no pair 3 deg apart
    res = consensus(b, valid, r, np.full(3, GATE))
    assert res.best is None and res.runner_up is None and not res.ambiguous
    assert np.isinf(res.distance).all()


def test_a_second_rotation_explaining_fewer_images_is_a_runner_up_not_an_ambiguity():
    # images 0..9 carry, besides the target, a lookalike placed where a rotation 6 deg off would see it:
    # that hypothesis explains 10 of 12 images (score ~10), the truth all 12 (~12): within the 3 searched,
    # beyond the 1 of an ambiguity
    b, valid, r, M, target = scene(n=12, k=3, seed=5)
    M_alt = M321(*np.radians([6.0, 0.0, 0.0])) @ M
    other = (target + 1) % 3
    b[np.arange(10), other[:10]] = r[:10] @ M_alt.T
    res = consensus(b, valid, r, np.full(12, GATE))
    np.testing.assert_array_equal(res.best.assignment, target)
    assert not res.ambiguous
    assert res.runner_up is not None and res.runner_up.score < res.best.score - 1.0
    np.testing.assert_array_equal(res.runner_up.assignment[:10], other[:10])
    # both rotations explaining every image alike: ambiguous (one image's worth apart at most)
    b[np.arange(10, 12), other[10:]] = r[10:] @ M_alt.T
    assert consensus(b, valid, r, np.full(12, GATE)).ambiguous


def test_static_candidates_need_enough_images_and_motion():
    r = np.array([[1, 0, 0], [0.99, 0.1, 0], [0.99, -0.1, 0], [0.99, 0, 0.1]], float)
    r /= np.linalg.norm(r, axis=1, keepdims=True)
    uv = np.array([[[100, 100], [500, 300]], [[101.2, 100], [600, 350]], [[100, 98.6], [400, 200]],
                   [[300, 300], [520, 330]]], float)
    valid = np.ones((4, 2), bool)
    # candidate 0 stays within 2 px (1.2 to 1.8 px apart) in images 0..2, whose lines of sight are 5.7-11.5 deg
    # apart: static
    np.testing.assert_array_equal(static_candidates(uv, valid, r)[:, 0], [True, True, True, False])
    assert not static_candidates(uv, valid, r, min_images=4).any()     # only 3 images agree
    assert not static_candidates(uv, valid, r, tol_px=1.0)[:, 0].any()  # > 1 px apart: not the same pixel
    assert not static_candidates(uv, valid, r, min_motion=np.radians(12)).any()   # 11.5 deg at most
    valid[1, 0] = False
    assert not static_candidates(uv, valid, r)[:, 0].any()             # two images left


def _with_alternative(n_exact, half=False, n=12, seed=5):
    """A noise-free scene of n images (3 candidates each) plus a second rotation 6 deg off that sees a
    lookalike exactly in ``n_exact`` images and, with ``half``, one more at gain 1/2 (d = gate / sqrt 2):
    its score is n_exact (+ 0.5) against the truth's n."""
    b, valid, r, M, target = scene(n=n, k=3, seed=seed, noise=0.0)
    M_alt = M321(*np.radians([6.0, 0.0, 0.0])) @ M
    other = (target + 1) % 3
    alt = r @ M_alt.T
    b[np.arange(n_exact), other[:n_exact]] = alt[:n_exact]
    if half:
        k = n_exact
        tilt = np.cross(alt[k], [0.0, 0.0, 1.0])
        tilt /= np.linalg.norm(tilt)
        d = GATE / np.sqrt(2)
        b[k, other[k]] = np.cos(d) * alt[k] + np.sin(d) * tilt
    return b, valid, r, target, other


def test_ambiguity_is_a_runner_up_within_one_image_and_the_search_stops_three_images_below():
    # runner-up 11.5 of 12: ambiguous; 10.5: a runner-up, not ambiguous; 8: not even searched (< 12 - 3)
    b, valid, r, target, other = _with_alternative(11, half=True)
    res = consensus(b, valid, r, np.full(12, GATE))
    assert res.ambiguous and res.runner_up.score == pytest.approx(11.5, abs=0.1)   # refined: 11.58
    b, valid, r, target, other = _with_alternative(10, half=True)
    res = consensus(b, valid, r, np.full(12, GATE))
    np.testing.assert_array_equal(res.best.assignment, target)
    assert not res.ambiguous and res.runner_up.score == pytest.approx(10.5, abs=0.1)
    np.testing.assert_array_equal(res.runner_up.assignment[:10], other[:10])
    b, valid, r, target, other = _with_alternative(8)
    res = consensus(b, valid, r, np.full(12, GATE))
    assert not res.ambiguous and res.runner_up is None
    assert res.best.score == pytest.approx(12.0, abs=1e-9)


def test_one_candidate_per_image_and_many_images():
    # a clean scene (the target alone in every image), and 40 images (780 image pairs: a sample of 400 tried)
    b, valid, r, M, target = scene(n=8, k=1, seed=2)
    res = consensus(b, valid, r, np.full(8, GATE))
    assert res.best is not None and (res.best.assignment == 0).all() and not res.ambiguous
    b, valid, r, M, target = scene(n=40, k=3, seed=6)
    res = consensus(b, valid, r, np.full(40, GATE))
    np.testing.assert_array_equal(res.best.assignment, target)
    again = consensus(b, valid, r, np.full(40, GATE))                   # seeded: the same sample
    np.testing.assert_array_equal(again.best.M_cam_body, res.best.M_cam_body)
