"""``[target] diameter_m``: the first candidate search of each image looks for the disc size the stated
diameter gives at the window's RTK range. The radius searched for is the simulator's own true radius (an
independent computation: truth.json's ``radius_px`` from the true range); the angles are those of the
search at every size (within the 0.003 deg of the project's extraction goal); a wrong diameter is said and
the targets are found anyway. A cluttered scene (the hard preset: clutter, look-alike discs, warm blobs in
the infrared): its infrared camera alone in the fast test, with the visible pan camera in the slow one."""

import re
import shutil

import numpy as np
import pytest

from boresight.estimate import identify, pipeline
from boresight.estimate.pipeline import solve_session


def _scene(simulated, cameras):
    folder, truth = simulated(preset="hard", seed=2, camera_ids=cameras)
    return folder, truth, solve_session(folder, uncertainty=False)


@pytest.fixture(scope="module")
def ir_scene(simulated):
    return _scene(simulated, ("ir",))


@pytest.fixture(scope="module")
def scene(simulated):
    return _scene(simulated, ("pan", "ir"))


def _stating(folder, tmp_path, diameter_m):
    out = tmp_path / "stated"
    shutil.copytree(folder, out)
    toml = (out / "session.toml").read_text()
    (out / "session.toml").write_text(toml.replace('[target]\n', f'[target]\ndiameter_m = {diameter_m}\n', 1))
    return out


def _angles(result):
    return {cid: np.array(c.alignment.ypr_deg) for cid, c in result.cameras.items()}


def _searches(monkeypatch):
    """[(image shape, expected_radius_px)] of every candidate search of the solves that follow."""
    searched = []
    real = identify.find_candidates

    def spy(image, **kw):
        searched.append((image.shape[:2], kw.get("expected_radius_px")))
        return real(image, **kw)

    monkeypatch.setattr(identify, "find_candidates", spy)
    return searched


def test_a_stated_diameter_searches_the_true_disc_size_and_gives_the_same_angles(ir_scene, tmp_path, monkeypatch):
    folder, truth, every_size = ir_scene
    searched = _searches(monkeypatch)
    sized = solve_session(_stating(folder, tmp_path, 0.15), uncertainty=False)   # the simulator's antenna: 15 cm
    true_r = sorted(im["radius_px"] for a in truth["acquisitions"] for im in a["images"].values())
    assert len(searched) == len(true_r) and all(r is not None for _, r in searched)
    # the window mean's range against the true range: within 1 % (RTK cm at 4 m)
    np.testing.assert_allclose(sorted(r for _, r in searched), true_r, rtol=0.01)
    for cid, ypr in _angles(sized).items():
        np.testing.assert_allclose(ypr, _angles(every_size)[cid], atol=0.003)
        used = [r.cameras[cid].alignment.points["used"].sum() for r in (sized, every_size)]
        assert used[0] == used[1]
        assert not any("diameter_m" in w for w in sized.cameras[cid].warnings)


@pytest.mark.slow
def test_a_wrong_diameter_is_said_and_the_targets_are_found_among_every_size(scene, tmp_path):
    folder, _, every_size = scene
    wrong = solve_session(_stating(folder, tmp_path, 0.5), uncertainty=False)   # 3.3 x the antenna
    for cid, ypr in _angles(wrong).items():
        said = [w for w in wrong.cameras[cid].warnings if "diameter_m = 0.5 m" in w]
        assert len(said) == 1 and "identified again among discs of every size" in said[0], wrong.cameras[cid].warnings
        np.testing.assert_allclose(ypr, _angles(every_size)[cid], atol=1e-9)   # the same search as without it


@pytest.mark.parametrize("factor, said", [(1.15, False), (1.35, True)])
def test_a_diameter_more_than_25_percent_off_the_chosen_discs_is_said(ir_scene, tmp_path, factor, said):
    """The search band (0.6-1.7 x) still holds the true disc, so the same targets are chosen; the measured
    diameter (chosen radius x RTK range, 0.15 m: the simulator's antenna) within 1.25 x of the stated one
    confirms it, beyond it is said, with the measured size."""
    folder, _, every_size = ir_scene
    result = solve_session(_stating(folder, tmp_path, round(0.15 * factor, 4)), uncertainty=False)
    warnings = [w for w in result.cameras["ir"].warnings if "diameter_m" in w]
    assert bool(warnings) == said, warnings
    if said:
        m = re.search(r"does not match the chosen discs, (\d\.\d{3}) m across at their RTK ranges", warnings[0])
        assert m and float(m.group(1)) == pytest.approx(0.15, abs=0.005), warnings[0]
    np.testing.assert_allclose(_angles(result)["ir"], _angles(every_size)["ir"], atol=0.003)


# ------------------------------------------------------------------ without a stated diameter: the first camera's

#: 0.15 m (the simulator's antenna) rounded to 1/8 octave, as a measured size is kept: 2^(-22/8) m
_HINT_OF_015 = 2.0 ** (-22 / 8)


@pytest.mark.parametrize("d, hint", [(0.15, _HINT_OF_015), (0.1498, _HINT_OF_015), (0.1502, _HINT_OF_015),
                                     (1.0, 1.0), (2 ** (3 / 16) * 0.999, 2 ** (1 / 8)),
                                     (2 ** (3 / 16) * 1.001, 2 ** (2 / 8)), (None, None), (float("nan"), None),
                                     (0.0, None), (-0.15, None), (float("inf"), None)])
def test_a_measured_size_is_kept_to_an_eighth_of_an_octave(d, hint):
    assert pipeline.size_hint_from(d) == (pytest.approx(hint, rel=1e-12) if hint else None)


def test_a_kept_size_is_within_a_sixteenth_of_an_octave_of_the_measured_one():
    d = 2.0 ** np.random.default_rng(0).uniform(-6, 3, 2000)
    h = np.array([pipeline.size_hint_from(x) for x in d])
    assert np.all(np.abs(np.log2(h / d)) <= 1 / 16 + 1e-12)
    assert len(set(h.round(12))) <= 9 * 8 + 1      # a grid: nine octaves of eight steps


@pytest.fixture(scope="module")
def pan_then_infrared(simulated):
    """session.toml lists the pan camera (35 images of 1280 x 960) before the infrared (12 of 320 x 240)."""
    folder, truth = simulated(preset="paper", seed=4, camera_ids=("pan", "ir"))
    return folder, truth


def _every_size(folder, monkeypatch):
    with monkeypatch.context() as m:
        m.setattr(pipeline, "size_hint_from", lambda d: None)
        return solve_session(folder, uncertainty=False)


def test_the_camera_of_fewest_pixels_measures_the_size_the_next_cameras_search_for(pan_then_infrared, monkeypatch):
    folder, truth = pan_then_infrared
    every_size = _every_size(folder, monkeypatch)
    searched = _searches(monkeypatch)
    result = solve_session(folder, uncertainty=False)
    assert [c.id for c in result.session.cameras] == ["pan", "ir"] == list(result.cameras)   # reported in order
    for cid in ("pan", "ir"):      # the chosen discs measure the simulator's 0.15 m antenna (RTK ranges: 1 %)
        assert result.cameras[cid].identification.measured_diameter_m == pytest.approx(0.15, rel=0.02)
    ir = [r for shape, r in searched if shape == (240, 320)]
    pan = [r for shape, r in searched if shape == (960, 1280)]
    assert searched == [((240, 320), r) for r in ir] + [((960, 1280), r) for r in pan] and ir and pan
    assert all(r is None for r in ir)           # identified first (its 0.9 Mpx against 43 Mpx): every size
    # then the pan camera: the radius the kept size gives at each window's RTK range, the true radius x
    # 2^(-22/8) / 0.15
    true_r = sorted(a["images"]["pan"]["radius_px"] for a in truth["acquisitions"] if "pan" in a["images"])
    np.testing.assert_allclose(sorted(pan), np.array(true_r) * _HINT_OF_015 / 0.15, rtol=0.01)
    for cid, ypr in _angles(result).items():
        np.testing.assert_allclose(ypr, _angles(every_size)[cid], atol=0.003)
        used = [r.cameras[cid].alignment.points["used"].sum() for r in (result, every_size)]
        assert used[0] == used[1]
        assert not any("diameter" in w for w in result.cameras[cid].warnings)


def test_a_size_the_next_camera_does_not_confirm_is_searched_again_at_every_size_silently(pan_then_infrared,
                                                                                          monkeypatch):
    folder, _ = pan_then_infrared
    every_size = _every_size(folder, monkeypatch)
    monkeypatch.setattr(pipeline, "size_hint_from", lambda d: None if d is None else 0.5)   # 3.3 x the antenna
    searched = _searches(monkeypatch)
    result = solve_session(folder, uncertainty=False)
    pan = [r for shape, r in searched if shape == (960, 1280)]
    n = len(every_size.cameras["pan"].points)
    assert len(pan) == 2 * n and all(r is not None for r in pan[:n]) and all(r is None for r in pan[n:])
    np.testing.assert_allclose(_angles(result)["pan"], _angles(every_size)["pan"], atol=1e-9)
    assert not any("diameter" in w for w in result.cameras["pan"].warnings)   # the user stated nothing


def test_cameras_are_identified_fewest_pixels_first_ties_in_the_sessions_order():
    from types import SimpleNamespace as NS

    from boresight.estimate.pipeline import identification_order
    sizes = {"a": (100, 100), "b": (1000, 1000), "c": (200, 50), "d": (2000, 2000), "e": (100, 100)}
    n = {"a": 10, "b": 2, "c": 10, "d": 1, "e": 100}      # pixels: 1e5, 2e6, 1e5, 4e6, 1e6
    session = NS(cameras=[NS(id=k) for k in sizes],
                 intrinsics={k: NS(width=w, height=h) for k, (w, h) in sizes.items()})
    assert [c.id for c in identification_order(session, n)] == ["a", "c", "e", "b", "d"]


@pytest.mark.parametrize("chosen, ambiguous, px_m, diameter", [
    (5, False, 60.0, 0.1),          # half of ten images chosen: 2 x 60 px m / 1200 px
    (10, False, 90.0, 0.15),
    (4, False, 60.0, None),         # under half
    (5, True, 60.0, None),          # ambiguous
    (5, None, 60.0, None),          # no consensus
    (5, False, None, None),         # no chosen disc at a known range
])
def test_a_camera_confirms_a_size_with_an_unambiguous_consensus_in_half_its_images(chosen, ambiguous, px_m, diameter):
    from types import SimpleNamespace as NS
    ident = NS(px_m=px_m, geo=NS(intrinsics=NS(K=np.diag([1200.0, 1200.0, 1.0]))))
    rows = [{"u_px": 10.0 if i < chosen else np.nan} for i in range(10)]
    result = None if ambiguous is None else NS(ambiguous=ambiguous)
    got = identify._confirmed_diameter_m(ident, result, rows)
    assert got == (pytest.approx(diameter, rel=1e-12) if diameter else None)


def test_of_several_refused_cameras_the_first_in_the_sessions_order_is_named(pan_then_infrared, tmp_path):
    """The infrared camera is identified first (fewest pixels), but the error names the pan camera, the first of
    session.toml, as when the cameras were solved in its order: 40 points asked of both."""
    from boresight.errors import SolveError
    folder, _ = pan_then_infrared
    out = tmp_path / "s"
    shutil.copytree(folder, out)
    (out / "session.toml").write_text((out / "session.toml").read_text() + "\n[quality]\nmin_points = 40\n")
    with pytest.raises(SolveError, match=r"^camera pan: only \d+ usable points \(need 40"):
        solve_session(out, uncertainty=False)
