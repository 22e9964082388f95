"""The blob filter's small parts against their definitions: the 3 x 3 extrema against scipy.ndimage's
maximum and minimum filters, the Hessian's blob test against surfaces of known curvature, the parabola's
vertex against the quadratic it was sampled from, a scale's nearest-pixel sampling against the level's grid."""

import numpy as np
import pytest
from scipy import ndimage

from boresight.image import seeds


@pytest.mark.parametrize("signs", [(1,), (-1,), (1, -1)])
def test_peaks_are_the_interior_3x3_extrema_above_the_threshold(signs):
    rng = np.random.default_rng(3)
    resp = np.round(rng.normal(0, 1, (61, 83)), 1).astype(np.float32)   # rounded: ties between neighbours
    thr = 0.8
    x, y, sg, block = seeds._peaks(resp, thr, signs)
    expected = []
    for s in signs:
        extreme = (ndimage.maximum_filter if s > 0 else ndimage.minimum_filter)(resp, size=3, mode="nearest")
        hit = (s * resp > thr) & (resp == extreme)
        hit[0, :] = hit[-1, :] = hit[:, 0] = hit[:, -1] = False              # interior only
        yy, xx = np.nonzero(hit)                                              # raster order, one sign after the other
        expected += [(int(a), int(b), float(s)) for a, b in zip(xx, yy)]
    assert list(zip(x.tolist(), y.tolist(), sg.tolist())) == expected
    assert len(expected) > 20
    for i in range(len(x)):
        assert np.array_equal(block[i], resp[y[i] - 1:y[i] + 2, x[i] - 1:x[i] + 2].ravel())


def test_no_peak_gives_empty_arrays_of_the_documented_shapes():
    x, y, sg, block = seeds._peaks(np.zeros((20, 20), np.float32), 1.0, (1, -1))
    assert x.size == y.size == sg.size == 0 and block.shape == (0, 9)


def _surface(f, n=21):
    yy, xx = np.mgrid[-n:n + 1, -n:n + 1].astype(np.float32) / 4
    return f(xx, yy).astype(np.float32)


@pytest.mark.parametrize("f, blob", [
    (lambda x, y: np.exp(-(x**2 + y**2) / 8), True),                  # round blob
    (lambda x, y: -np.exp(-(x**2 + y**2) / 8), True),                 # dark blob: both curvatures positive
    (lambda x, y: np.exp(-(x**2 + 5 * y**2) / 8), True),              # curvature ratio 5 < 10
    (lambda x, y: np.exp(-(x**2 + 20 * y**2) / 8), False),            # ratio 20: an edge-like ridge
    (lambda x, y: np.exp(-x**2 / 8) + 0 * y, False),                  # a ridge: one curvature zero
    (lambda x, y: x**2 - y**2, False),                                # a saddle
])
def test_the_blob_test_is_both_curvatures_of_one_sign_in_a_ratio_below_10(f, blob):
    b = _surface(f)
    c = b.shape[0] // 2
    assert bool(seeds._blob_like(b, np.array([c]), np.array([c]))[0]) is blob


@pytest.mark.parametrize("t0", [-0.5, -0.3, 0.0, 0.2, 0.49])
def test_the_parabola_vertex_is_that_of_the_sampled_quadratic(t0):
    f = lambda t: 7.0 - 2.0 * (t - t0) ** 2   # noqa: E731
    off = seeds._parabola(np.array([f(-1.0)]), np.array([f(0.0)]), np.array([f(1.0)]))
    assert off[0] == pytest.approx(t0, abs=1e-12)


def test_the_parabola_vertex_is_clipped_to_half_a_step_and_zero_where_not_a_maximum():
    a, c, b = np.array([9.0, 0.0, 1.0]), np.array([5.0, 1.0, 1.0]), np.array([0.0, 0.0, 1.0])
    # vertex far left (clipped to -0.5); a minimum (convex: 0); flat (0)
    np.testing.assert_array_equal(seeds._parabola(a, c, b), [-0.5, 0.0, 0.0])


def test_a_scale_is_sampled_at_the_nearest_pixel_of_its_level_inside_the_frame():
    resp = np.arange(12 * 10, dtype=np.float32).reshape(12, 10)
    space = {4: (2, resp, None)}
    u = np.array([0.0, 8.1, 9.9, -30.0, 1000.0])
    v = np.array([0.0, 4.0, 14.1, 2.0, -5.0])
    got = seeds._sample(space, 4, u, v)
    # level 2: pixel (u / 4, v / 4) rounded, clipped to the level's 10 x 12 pixels
    cols, rows = [0, 2, 2, 0, 9], [0, 1, 4, 0, 0]
    np.testing.assert_array_equal(got, resp[rows, cols].astype(np.float64))
    assert got.dtype == np.float64
    assert seeds._sample(space, 5, u, v) is None
