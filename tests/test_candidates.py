"""Target candidates (image/candidates.py) on rendered images whose every disc is known exactly (render.py)."""

import numpy as np
import pytest

from boresight.image.candidates import Candidate, CandidateSet, find_candidates
from boresight.image.render import IR16_SPAN_COUNTS, render_target_image
from boresight.image.target import detect_target

RADII = (1.5, 2.5, 4.0, 6.0, 9.0, 14.0, 20.0, 28.0, 40.0)


def _many_scales(rng):
    """1280 x 960 image with one disc of each radius in RADII at known sub-pixel centres (grid cells of
    320 x 320 px, jittered), all of the same contrast. Returns (image, [(u, v, r)])."""
    cells = [(160 + 320 * (i % 4), 160 + 320 * (i // 4)) for i in range(len(RADII))]
    discs = [(cu + rng.uniform(-30, 30), cv + rng.uniform(-30, 30), r) for (cu, cv), r in zip(cells, RADII)]
    u0, v0, r0 = discs[0]
    img = render_target_image(1280, 960, (u0, v0), r0, contrast=0.4, background="gradient", rng=rng,
                              distractors=[(u, v, r, 0.4) for u, v, r in discs[1:]])
    return img, discs


def _match(cands, u, v, tol):
    return [c for c in cands if np.hypot(c.u_px - u, c.v_px - v) < tol]


def test_candidates_at_every_scale_in_one_image():
    rng = np.random.default_rng(11)
    for _ in range(2):
        img, discs = _many_scales(rng)
        cs = find_candidates(img, max_candidates=len(RADII) + 3)
        assert isinstance(cs, CandidateSet) and cs.reason is None
        assert len(cs.plausible) == len(RADII)  # every disc, nothing else
        for u, v, r in discs:
            hit = _match(cs.plausible, u, v, 0.2 if r < 3 else 0.05)
            assert len(hit) == 1, (u, v, r)
            if r >= 4:
                assert abs(hit[0].radius_px - r) < 0.05 * r
            else:  # a blurred small disc fits a smaller radius and a wider edge (the blur is 1 px)
                assert 1.0 <= hit[0].radius_px <= 1.2 * r
        # plausible first, strongest first; then the rejected ones, each with its reason
        ok = [c.ok for c in cs.candidates]
        assert ok == sorted(ok, reverse=True)
        strengths = [c.strength for c in cs.plausible]
        assert strengths == sorted(strengths, reverse=True)


def test_radius_range_keeps_only_that_range():
    img, discs = _many_scales(np.random.default_rng(12))
    cs = find_candidates(img, max_candidates=12, radius_range_px=(8.0, 24.0))
    inside = [d for d in discs if 8 <= d[2] <= 24]
    assert len(cs.plausible) == len(inside)
    for u, v, r in inside:
        assert len(_match(cs.plausible, u, v, 0.05)) == 1
    for c in cs.plausible:
        assert 8.0 <= c.radius_px <= 24.0
    # a fitted disc outside the range says so (the range's neighbours 6 and 28 px are within the search)
    outside = [c for c in cs.rejected if c.reason.startswith("outside the expected radius range")]
    assert outside and all(not 8.0 <= c.radius_px <= 24.0 for c in outside)


def test_rejected_candidates_carry_their_reason():
    rng = np.random.default_rng(13)
    sq = np.zeros((480, 640), np.uint8)
    img = render_target_image(640, 480, (320.3, 240.6), 10, contrast=0.4, rng=rng,
                              distractors=[(120.4, 110.7, 10, 0.045)],         # SNR ~4.5: too faint
                              hot_spots=[(520.0, 120.0, 40, 0.4)])              # a soft warm blob
    img = img.astype(np.int16)
    sq[360:384, 100:124] = 60  # a bright square, 24 px: a blob, not a disc
    img = np.clip(img + sq, 0, 255).astype(np.uint8)
    cs = find_candidates(img, max_candidates=5)
    assert len(cs.plausible) == 1 and _match(cs.plausible, 320.3, 240.6, 0.05)
    assert all(c.reason is None for c in cs.plausible)
    assert all(not c.ok and isinstance(c.reason, str) and c.reason for c in cs.rejected)
    faint = _match(cs.rejected, 120.4, 110.7, 1.0)
    assert faint and faint[0].reason.startswith("contrast below 6 sigma")
    soft = _match(cs.rejected, 520.0, 120.0, 5.0)
    assert soft and "soft blob" in soft[0].reason and soft[0].blur_px > 5
    square = _match(cs.rejected, 111.5, 371.5, 4.0)
    assert square and square[0].reason.startswith("not disc-shaped")
    # a prediction 6 sigma from the target: nothing plausible, the target rejected for its distance
    far = find_candidates(img, predicted_uv=(290.3, 240.6), predicted_sigma_px=5.0)
    assert not far.plausible
    gated = _match(far.rejected, 320.3, 240.6, 0.05)
    assert gated and gated[0].reason.startswith("6.0 sigma from the predicted pixel")


@pytest.mark.slow
def test_target_among_the_top_three_with_two_lookalikes_in_clutter():
    """300 cluttered images, the target and two target-like discs (radius and brightness within 10 %),
    no prediction and no expected radius: the target is one of the 3 strongest candidates in every one."""
    rng = np.random.default_rng(14)
    errors = []
    for i in range(300):
        kind = ("mono8", "rgb8", "ir16")[i % 3]
        w, h, r = (320, 240, rng.uniform(4, 8)) if kind == "ir16" else (400, 300, rng.uniform(5, 12))
        c = rng.uniform([40, 40], [w - 40, h - 40])
        looks = []
        while len(looks) < 2:
            p = rng.uniform([20, 20], [w - 20, h - 20])
            if all(np.hypot(*(p - q[:2])) > 4 * r for q in [c, *looks]):
                looks.append(np.array([p[0], p[1], rng.uniform(0.9, 1.1), rng.uniform(0.9, 1.1)]))
        img = render_target_image(w, h, c, r, kind=kind, background="clutter", contrast=rng.uniform(0.2, 0.5),
                                  noise_sigma=rng.uniform(0.005, 0.02), blur_sigma_px=rng.uniform(0.7, 1.5),
                                  lookalikes=[tuple(q) for q in looks], rng=rng)
        cs = find_candidates(img, max_candidates=3, polarity="bright")
        hit = _match(cs.plausible[:3], c[0], c[1], 1.0)  # the target's blob (a clutter edge across it may
        assert hit, (i, kind, c, r, cs.plausible)        # pull its centre a few tenths of a pixel)
        errors.append(np.hypot(hit[0].u_px - c[0], hit[0].v_px - c[1]))
    assert np.median(errors) < 0.05 and np.mean(np.array(errors) < 0.2) > 0.95


def test_ir16_with_hot_spots():
    rng = np.random.default_rng(15)
    for _ in range(5):
        c = rng.uniform([80, 70], [240, 170])
        spots = [(c[0] - 60, c[1] + 40, 25, 0.3),              # a warm patch (soft edge)
                 (c[0] + 55, c[1] - 35, 12, 0.2),              # a smaller soft one
                 (c[0] + 50, c[1] + 45, 6, 0.25, 1.5)]         # target-sized, fainter
        img = render_target_image(320, 240, c, 6, kind="ir16", contrast=0.5, hot_spots=spots, rng=rng)
        cs = find_candidates(img, max_candidates=5)
        assert abs(cs.sigma_n - 0.01 * IR16_SPAN_COUNTS) < 0.1 * 0.01 * IR16_SPAN_COUNTS
        best = cs.plausible[0]
        assert np.hypot(best.u_px - c[0], best.v_px - c[1]) < 0.05 and abs(best.radius_px - 6) < 0.3
        for u, v, r, *_ in spots[:2]:  # the soft patches are no candidates
            assert not _match(cs.plausible, u, v, 0.5 * r)
        warm = _match(cs.plausible, spots[2][0], spots[2][1], 0.3)  # target-like: a candidate, weaker
        assert warm and warm[0].strength < best.strength and warm[0].blur_px > best.blur_px
        # the single-image judgement flags it as a rival rather than guess
        det = detect_target(img, expected_radius_px=6)
        assert det.ambiguous and not det.ok and "ambiguous" in det.reason


def test_detect_target_is_the_best_candidate():
    rng = np.random.default_rng(16)
    img = render_target_image(640, 480, (250.2, 190.9), 9, background="clutter", rng=rng,
                              distractors=[(500.0, 300.0, 9, 0.08)])  # plausible, far weaker
    det = detect_target(img, expected_radius_px=9)
    best = find_candidates(img, expected_radius_px=9).plausible[0]
    assert det.ok and (det.u_px, det.v_px, det.radius_px, det.contrast) == (best.u_px, best.v_px,
                                                                          best.radius_px, best.contrast)
    assert np.hypot(det.u_px - 250.2, det.v_px - 190.9) < 0.05


def test_empty_blank_and_bad_arguments():
    assert find_candidates(np.zeros((0, 0), np.uint8)).reason == "empty image"
    blank = find_candidates(np.full((240, 320), 90, np.uint8))
    assert blank.reason == "image has no contrast" and blank.candidates == () and blank.sigma_n == 0.5
    img = render_target_image(160, 120, (80.0, 60.0), 5, rng=17)
    with pytest.raises(ValueError):
        find_candidates(img, polarity="grey")
    with pytest.raises(ValueError):
        find_candidates(img, max_candidates=0)
    with pytest.raises(ValueError):
        find_candidates(img, radius_range_px=(5.0, 2.0))
    c = find_candidates(img).plausible[0]
    assert isinstance(c, Candidate) and c.ok and c.reason is None and c.snr > 6 and 0 < c.shape <= 1
    assert c.looks == pytest.approx(np.sqrt(c.snr) * c.shape) and c.strength == c.looks  # no prediction


@pytest.mark.parametrize("dtype", [np.float32, np.float64, np.uint8, np.uint16, np.int64])
def test_the_fast_median_is_numpys_median(dtype):
    """seeds.median (one partition and a max) gives np.median's value to the last bit, for odd and even
    counts, many ties, integers near their type's top (np.mean averages them in float64) and NaN."""
    from boresight.image.seeds import median
    rng = np.random.default_rng(4)
    for n in [1, 2, 3, 4, 5, 10, 11, 1000, 1001, 150_000]:
        for a in (rng.normal(200, 60, n).clip(0, 250).astype(dtype), rng.integers(250, 256, n).astype(dtype),
                  rng.integers(0, 3, n).astype(dtype)):
            assert median(a) == np.median(a)
    if np.issubdtype(dtype, np.floating):
        a = rng.normal(0, 1, 101).astype(dtype)
        a[37] = np.nan
        assert np.isnan(median(a)) and np.isnan(np.median(a))
