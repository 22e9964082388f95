"""Synthetic target images (render.py) and target extraction (target.py)."""

import cv2
import numpy as np
import pytest

from boresight.errors import InputError
from boresight.formats.images import decode_image
from boresight.image.render import occlusion_centroid_shift, render_target_image
from boresight.image.target import Detection, detect_target, thumbnail


def _centroid(img):
    im = img.astype(float) - img.min()
    vv, uu = np.mgrid[: im.shape[0], : im.shape[1]]
    return (im * uu).sum() / im.sum(), (im * vv).sum() / im.sum()


def test_render_types_ranges_and_exact_centre():
    mono = render_target_image(320, 240, (100.3, 80.7), 8, kind="mono8", rng=0)
    rgb = render_target_image(320, 240, (100.3, 80.7), 8, kind="rgb8", rng=0)
    ir = render_target_image(320, 240, (100.3, 80.7), 6, kind="ir16", rng=0)
    assert mono.dtype == np.uint8 and mono.shape == (240, 320)
    assert rgb.dtype == np.uint8 and rgb.shape == (240, 320, 3)
    assert ir.dtype == np.uint16 and ir.shape == (240, 320) and 7000 <= ir.min() and ir.max() <= 9000
    assert mono[80, 100] > mono[10, 10]  # bright target by default
    clean = render_target_image(64, 64, (30.3, 31.7), 6, noise_sigma=0, rng=0)
    assert np.allclose(_centroid(clean), (30.3, 31.7), atol=0.01)  # radially symmetric about centre_uv
    dark = render_target_image(64, 64, (30.0, 30.0), 6, polarity=-1, noise_sigma=0)
    assert dark[30, 30] < dark[2, 2]
    assert np.array_equal(render_target_image(64, 48, (20, 20), 4, background="clutter", rng=3),
                          render_target_image(64, 48, (20, 20), 4, background="clutter", rng=3))


@pytest.mark.parametrize("kind,size,radius", [("mono8", (1280, 960), 15), ("ir16", (320, 240), 6),
                                              ("rgb8", (640, 480), 10)])
def test_centre_accuracy(kind, size, radius):
    rng = np.random.default_rng(1)
    w, h = size
    n = 50 if kind == "ir16" else 12
    err = []
    for _ in range(n):
        c = rng.uniform([40, 40], [w - 40, h - 40])
        img = render_target_image(w, h, c, radius, kind=kind, background="gradient", rng=rng)
        det = detect_target(img, expected_radius_px=radius)
        assert det.ok and det.method == "extracted", det.reason
        err.append(np.hypot(det.u_px - c[0], det.v_px - c[1]))
        assert abs(det.radius_px - radius) < 1.0
    err = np.array(err)
    assert err.max() < 0.1
    assert np.sqrt(np.mean(err**2)) < 0.05


def _mean_within(err, tol):
    return bool(np.all(np.abs(np.mean(err, axis=0)) < tol))


@pytest.mark.slow
@pytest.mark.parametrize("kind,radius", [("mono8", 8), ("ir16", 6), ("rgb8", 10)])
def test_centre_not_biased(kind, radius):
    """The mean centre error over many noisy renders at random sub-pixel centres is below 0.01 px per axis
    (the renderer's centre is exact), and the test is sharp enough that a 0.04 px bias would fail it."""
    rng = np.random.default_rng(21)
    err = []
    for _ in range(150):
        c = rng.uniform([50, 40], [110, 80])
        img = render_target_image(160, 120, c, radius, kind=kind, background="gradient", rng=rng)
        det = detect_target(img, expected_radius_px=radius)
        assert det.ok, det.reason
        err.append((det.u_px - c[0], det.v_px - c[1]))
    err = np.array(err)
    assert _mean_within(err, 0.01)
    sem = err.std(axis=0) / np.sqrt(len(err))
    assert np.all(sem < 0.01 / 3)  # so a 0.04 px bias could not hide in the noise of the mean
    for bias in ((0.04, 0.0), (0.0, -0.04)):
        assert not _mean_within(err + bias, 0.01)


def test_dark_target_on_clutter():
    img = render_target_image(640, 480, (321.4, 200.2), 10, polarity=-1, background="clutter", rng=4)
    det = detect_target(img, polarity="dark", expected_radius_px=10)
    assert det.ok and np.hypot(det.u_px - 321.4, det.v_px - 200.2) < 0.1 and det.contrast < 0
    auto = detect_target(img, polarity="auto", expected_radius_px=10)
    assert auto.ok and np.hypot(auto.u_px - 321.4, auto.v_px - 200.2) < 0.1


def test_prediction_picks_target_among_distractors():
    truth = (400.6, 300.3)
    img = render_target_image(640, 480, truth, 10, background="clutter",
                              distractors=[(150, 120, 11, 0.6), (520, 80, 9, 0.5)], rng=5)
    det = detect_target(img, predicted_uv=(410, 292), predicted_sigma_px=15, expected_radius_px=10)
    assert det.ok and np.hypot(det.u_px - truth[0], det.v_px - truth[1]) < 0.1
    # the same image, the prediction near a distractor: it picks the distractor, not the target
    det2 = detect_target(img, predicted_uv=(155, 125), predicted_sigma_px=15, expected_radius_px=10)
    assert det2.ok and np.hypot(det2.u_px - 150, det2.v_px - 120) < 0.3


def test_two_identical_candidates_without_prediction_is_ambiguous():
    img = render_target_image(320, 240, (100.0, 120.0), 8, distractors=[(220.0, 120.0, 8, 0.5)], rng=6)
    det = detect_target(img)
    assert det.ambiguous and not det.ok and det.n_candidates >= 2
    assert "ambiguous" in det.reason and det.confidence < 0.6


def test_empty_and_blank_images_not_ok():
    empty = detect_target(np.zeros((0, 0), np.uint8))
    assert not empty.ok and empty.reason and np.isnan(empty.u_px)
    blank = detect_target(np.full((240, 320), 90, np.uint8))
    assert not blank.ok and "no blob" in blank.reason
    far = detect_target(render_target_image(320, 240, (60, 60), 6, rng=7), predicted_uv=(250, 200),
                        predicted_sigma_px=5)
    assert not far.ok and "no blob" in far.reason


def test_decoded_image_and_thumbnail(tmp_path):
    ir = render_target_image(320, 240, (100.3, 80.7), 6, kind="ir16", rng=8)
    p = tmp_path / "ir.png"
    cv2.imwrite(str(p), ir)
    back = decode_image(p.read_bytes(), p)
    assert back.dtype == np.uint16 and np.array_equal(back, ir)
    det = detect_target(back)
    thumb = thumbnail(back, det, size_px=64)
    assert thumb.shape == (64, 64, 3) and thumb.dtype == np.uint8
    assert thumbnail(back, Detection(np.nan, np.nan, 0, False, "x", False, 0, np.nan), 32).shape == (32, 32, 3)
    bad = tmp_path / "corrupt.png"
    bad.write_bytes(b"\x89PNG\r\n\x1a\n not really")
    with pytest.raises(InputError, match="corrupt.png"):
        decode_image(bad.read_bytes(), bad)


def _excess(img, level):
    return img.astype(float) - level


def test_scene_options_draw_no_random_numbers_and_change_only_their_pixels():
    base = render_target_image(320, 240, (100.3, 80.7), 8, background="clutter", rng=5)
    hot = render_target_image(320, 240, (100.3, 80.7), 8, background="clutter", rng=5,
                              hot_spots=[(250.0, 180.0, 10, 0.2)], lookalikes=[(250.0, 60.0)],
                              pole=(3, 0.2))
    changed = np.argwhere(hot != base)
    near = lambda p, q, d: np.hypot(p[:, 1] - q[0], p[:, 0] - q[1]) < d
    in_pole = (np.abs(changed[:, 1] - 100.3) < 6) & (changed[:, 0] > 80.7 - 10)
    assert np.all(near(changed, (250, 180), 10 + 4 * 5 + 6) | near(changed, (250, 60), 8 + 6) | in_pole)


def test_pole_vignetting_lookalikes_and_hot_spots_noise_free():
    kw = dict(noise_sigma=0, blur_sigma_px=0, kind="ir16", contrast=0.5)  # ir16: fine counts, 2000 per unit
    level = 7000 + 2000 * 0.25  # background of a bright target of contrast 0.5
    pole = _excess(render_target_image(200, 200, (100.0, 60.0), 10, pole=(4, 0.3), **kw), level)
    assert pole[150, 100] == pytest.approx(600, abs=1) and pole[150, 90] == pytest.approx(0, abs=1)
    assert pole[30, 100] == pytest.approx(0, abs=1)  # nothing above the antenna
    assert pole[150].sum() == pytest.approx(4 * 600, rel=1e-3)  # 4 px wide, area-exact
    assert pole[60, 100] == pytest.approx(1000, abs=1)  # the antenna in front of its pole
    vig = render_target_image(201, 151, (100.0, 75.0), 10, vignetting=0.4, **kw).astype(float) - 7000
    corner2 = 100.0**2 + 75.0**2  # squared distance of a corner to the image centre
    assert vig[0, 0] == pytest.approx(500 * 0.6, abs=1)
    assert vig[75, 150] == pytest.approx(500 * (1 - 0.4 * 50.0**2 / corner2), abs=1)
    assert vig[75, 100] == pytest.approx(500 + 1000, abs=1)  # the disc keeps its contrast
    target = _excess(render_target_image(200, 200, (60.3, 60.6), 10, **kw), level)
    both = _excess(render_target_image(200, 200, (60.3, 60.6), 10, lookalikes=[(140.2, 140.7, 1.1, 0.9)], **kw),
                   level)
    assert both[100:, 100:].sum() == pytest.approx(target.sum() * 1.1**2 * 0.9, rel=2e-3)
    spot = _excess(render_target_image(200, 200, (30.0, 30.0), 5, hot_spots=[(130.0, 120.0, 20, 0.2, 2.0)], **kw),
                   level)
    assert spot[120, 130] == pytest.approx(400, abs=1) and spot[120, 150] == pytest.approx(200, abs=2)
    with pytest.raises(ValueError):
        render_target_image(64, 64, (30, 30), 5, vignetting=1.0)
    with pytest.raises(ValueError):
        render_target_image(64, 64, (30, 30), 5, occlusion=(1.2, 0))


@pytest.mark.parametrize("fraction,direction", [(0.1, 0.0), (0.25, 90.0)])
def test_occlusion_hides_its_fraction_and_moves_the_visible_centroid(fraction, direction):
    kw = dict(noise_sigma=0, blur_sigma_px=0, kind="ir16", contrast=0.5)
    level = 7000 + 2000 * 0.25
    full = _excess(render_target_image(160, 160, (80.3, 79.6), 20, **kw), level)
    part = _excess(render_target_image(160, 160, (80.3, 79.6), 20, occlusion=(fraction, direction), **kw), level)
    assert part.sum() / full.sum() == pytest.approx(1 - fraction, abs=2e-3)
    vv, uu = np.mgrid[:160, :160]
    cu, cv = (part * uu).sum() / part.sum(), (part * vv).sum() / part.sum()
    a = np.radians(direction)
    shift = occlusion_centroid_shift(20, fraction)  # away from the occluded side
    assert cu == pytest.approx(80.3 - shift * np.cos(a), abs=0.02)
    assert cv == pytest.approx(79.6 - shift * np.sin(a), abs=0.02)
    assert occlusion_centroid_shift(20, 0.0) == 0.0
