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

from boresight.estimate import identify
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


def test_a_stated_diameter_searches_the_true_disc_size_and_gives_the_same_angles(ir_scene, tmp_path, monkeypatch):
    folder, truth, every_size = ir_scene
    searched = []
    real = identify.find_candidates

    def spy(image, **kw):
        searched.append((image.shape, kw.get("expected_radius_px")))
        return real(image, **kw)

    monkeypatch.setattr(identify, "find_candidates", spy)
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
