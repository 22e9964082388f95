"""The identification's small pieces without a solve, against closed forms: the thumbnail crop around a
candidate (a square of half-width max(40, 4 r + 8) px, clipped by the frame, the frame's centre when nothing
was found) and the points table of hand-picked pixels (pixels.csv: every picked pixel used as given, in the
table's documented columns)."""

import numpy as np
import pytest

from boresight.estimate.identify import POINT_COLUMNS, _crop


def _image(h=300, w=400):
    """Each pixel's value encodes its own (row, column): a crop says exactly where it was cut."""
    rows, cols = np.mgrid[0:h, 0:w]
    return (rows * 1000 + cols).astype(np.int64)


@pytest.mark.parametrize("u,v,r,half", [(200.0, 150.0, 3.0, 40), (200.4, 149.6, 12.0, 56), (201.0, 150.0, np.nan, 40)])
def test_a_crop_is_the_square_of_half_width_max_40_4r_plus_8_about_the_candidate(u, v, r, half):
    crop, (u0, v0) = _crop(_image(), u, v, r)
    uc, vc = round(u), round(v)
    assert (u0, v0) == (uc - half, vc - half)
    assert crop.shape == (2 * half + 1, 2 * half + 1)
    assert crop[0, 0] == v0 * 1000 + u0 and crop[-1, -1] == (vc + half) * 1000 + uc + half


def test_a_crop_is_clipped_by_the_frame_and_keeps_its_origin():
    img = _image()
    crop, (u0, v0) = _crop(img, 5.0, 296.0, 2.0)             # near the left and bottom edges
    assert (u0, v0) == (0, 256)
    assert crop.shape == (300 - 256, 5 + 40 + 1)
    assert crop[0, 0] == 256 * 1000 and crop[-1, -1] == 299 * 1000 + 45


def test_nothing_found_crops_the_frame_centre():
    img = _image()
    crop, (u0, v0) = _crop(img, np.nan, np.nan, np.nan)
    centre_u, centre_v = round((400 - 1) / 2), round((300 - 1) / 2)   # 200, 150 (round half to even)
    assert (u0, v0) == (centre_u - 40, centre_v - 40)
    assert crop.shape == (81, 81)
    assert crop[40, 40] == centre_v * 1000 + centre_u


def test_the_points_table_has_its_documented_columns():
    assert POINT_COLUMNS == ("acquisition", "image", "pixel_source", "u_px", "v_px", "confidence", "r_body",
                             "range_m", "used", "reasons", "reason")


def test_picked_pixels_are_used_as_given_and_an_unpicked_blank_image_says_so(tmp_path):
    from boresight.estimate.pipeline import solve_session
    from boresight.simulate import simulate_session

    folder = tmp_path / "s"
    truth = simulate_session(folder, preset="paper", seed=3, camera_ids=("pan",), blank_images=True,
                             grid={"pan": (3, 2)}, ahrs_rate_hz=5.0)
    picked = {a["id"]: (round(a["images"]["pan"]["u_px"], 3), round(a["images"]["pan"]["v_px"], 3))
              for a in truth["acquisitions"][1:] if "pan" in a["images"]}
    lines = ["acquisition,camera,u_px,v_px"] + [f"{k},pan,{u},{v}" for k, (u, v) in picked.items()]
    (folder / "pixels.csv").write_text("\n".join(lines) + "\n")
    points = solve_session(folder, uncertainty=False).cameras["pan"].identification.points
    assert tuple(points.columns) == POINT_COLUMNS
    by_id = points.set_index("acquisition")
    for k, (u, v) in picked.items():
        row = by_id.loc[k]
        assert (row.pixel_source, row.u_px, row.v_px, row.confidence) == ("picked", u, v, 1.0)
        assert row.used and np.isfinite(row.range_m) and np.all(np.isfinite(row.r_body))
    first = by_id.loc[truth["acquisitions"][0]["id"]]        # a blank image, no pixel picked
    assert first.pixel_source == "extracted" and not first.used and np.isnan(first.u_px)
    assert "no blob found" in first.reason or "no contrast" in first.reason


def test_a_colour_crop_keeps_its_channels():
    img = np.dstack([_image(), _image() + 1, _image() + 2])
    crop, (u0, v0) = _crop(img, 200.0, 150.0, 3.0)
    assert crop.shape == (81, 81, 3) and (u0, v0) == (160, 110)
    assert tuple(crop[0, 0]) == (110 * 1000 + 160, 110 * 1000 + 161, 110 * 1000 + 162)


class _Intr:
    width, height = 400, 300


@pytest.mark.parametrize("u,v,r,outside", [
    (200.0, 150.0, 10.0, 0.0),                  # inside
    (9.5, 150.0, 10.0, 0.0),                    # touching the left edge (pixels span -0.5 .. width - 0.5)
    (5.0, 150.0, 10.0, 4.5), (392.0, 150.0, 10.0, 2.5),   # beyond the left and the right edge
    (200.0, 3.0, 10.0, 6.5), (200.0, 296.0, 10.0, 6.5),   # beyond the top and the bottom edge
    (-30.0, 150.0, 10.0, 39.5),                 # wholly outside: at least 2 r
])
def test_how_far_a_disc_reaches_beyond_the_frame(u, v, r, outside):
    from boresight.estimate.identify import outside_frame_px
    assert outside_frame_px((u, v), r, _Intr()) == pytest.approx(outside, abs=1e-12)


def _two_image_session(simulated, tmp_path, extra_target="", min_points=2):
    import shutil
    base, truth = simulated(preset="paper", seed=3, camera_ids=("pan",), grid={"pan": (2, 1)})
    folder = tmp_path / "two"
    shutil.copytree(base, folder)
    toml = (folder / "session.toml").read_text().replace("[target]\n", "[target]\n" + extra_target, 1)
    # two points lie on a line: the spread-ratio gate off (the identification is under test, not the geometry)
    (folder / "session.toml").write_text(toml + f"\n[quality]\nmin_points = {min_points}\nmin_spread_ratio = 0\n")
    return folder, truth


def test_with_too_few_images_for_a_consensus_each_is_judged_alone_against_the_nominal(simulated, tmp_path):
    """Two images (a consensus needs three): each image's target found alone, the nominal mounting's prediction
    as its prior, every candidate marked "judged alone"; a stated diameter is not questioned (no consensus
    either way) and says nothing."""
    from boresight.estimate.pipeline import solve_session
    folder, truth = _two_image_session(simulated, tmp_path, extra_target="diameter_m = 0.15\n")
    cam = solve_session(folder, uncertainty=False).cameras["pan"]
    assert cam.identification.consensus is None
    assert cam.identification.measured_diameter_m is None     # no consensus: nothing for the next cameras
    pts = cam.points.set_index("acquisition")
    for a in truth["acquisitions"]:
        im = a["images"]["pan"]
        assert pts.loc[a["id"], "used"]
        assert np.hypot(pts.loc[a["id"], "u_px"] - im["u_px"], pts.loc[a["id"], "v_px"] - im["v_px"]) < 0.5
        verdicts = {v for c, v in cam.identification.candidates[a["id"]] if c.ok}
        assert verdicts == {"judged alone"}
    assert not any("diameter_m" in w for w in cam.warnings)
    assert cam.identification.warnings == ()         # a nominal is stated: no "identified by consensus alone"
