"""Target identification across the session: in scenes with target-like distractors (static and moving), a
lamp, a pole, vignetting and IR hot spots, the candidate one rotation explains is the target. Checked
against the simulator's true pixels, and against the solve from perfect pixels (pixels.csv)."""

import shutil
import tomllib

import numpy as np
import pytest
import tomli_w

from boresight.errors import SolveError
from boresight.estimate.consensus import consensus, static_candidates
from boresight.estimate.pipeline import solve_session
from boresight.geometry.attitude import M321
from boresight.simulate import PAPER_CAMERAS, simulate_session

pytestmark = pytest.mark.slow  # end to end (docs/testing.md: make test-fast deselects it)


def wrong_identifications(result, truth, tol_px=3.0):
    """(images whose used pixel is more than tol_px from the true centre, images used)."""
    wrong, n = 0, 0
    for acq in truth["acquisitions"]:
        for cid, im in acq["images"].items():
            if im.get("hidden") or "blob_u_px" in im:
                continue
            p = result.cameras[cid].points.set_index("acquisition").loc[acq["id"]]
            if not p["used"]:
                continue
            n += 1
            wrong += np.hypot(p["u_px"] - im["u_px"], p["v_px"] - im["v_px"]) > tol_px
    return wrong, n


def perfect(folder, truth, dst):
    """The same session with the true pixels picked in pixels.csv."""
    shutil.copytree(folder, dst)
    rows = ["acquisition,camera,u_px,v_px"]
    for acq in truth["acquisitions"]:
        for cid, im in acq["images"].items():
            rows.append(f"{acq['id']},{cid},{im['u_px']:.4f},{im['v_px']:.4f}")
    (dst / "pixels.csv").write_text("\n".join(rows) + "\n")
    return dst


@pytest.fixture(scope="module")
def cluttered(simulated):
    """Seeds 0 (simulate's default, the one test_print prints) and 1: (folder, truth, result); the folders
    are shared with other test files (only read here)."""
    out = {}
    for seed in (0, 1):
        folder, truth = simulated(preset="cluttered", seed=seed)
        out[seed] = (folder, truth, solve_session(folder))
    return out


def test_no_wrong_identification_in_cluttered_scenes(cluttered):
    # 2 sessions x 82 images (pan, colour, IR), each with two target-like discs (one static, one moving), a lamp
    # slightly brighter than the target, a pole, vignetting, IR hot spots: the target is chosen every time
    total_wrong, total = 0, 0
    for folder, truth, result in cluttered.values():
        w, n = wrong_identifications(result, truth)
        total_wrong += w
        total += n
    assert total >= 150
    assert total_wrong == 0


def test_angles_equal_the_perfect_pixel_solve(cluttered, tmp_path):
    folder, truth, result = cluttered[1]
    ref = solve_session(perfect(folder, truth, tmp_path / "perfect"), uncertainty=False)
    for cid, cam in result.cameras.items():
        np.testing.assert_allclose(cam.ypr_deg, ref.cameras[cid].ypr_deg, atol=0.02, err_msg=cid)


def test_static_lookalikes_are_background(cluttered):
    _, truth, result = cluttered[0]
    verdicts = [v for cam in result.cameras.values() for cands in cam.identification.candidates.values()
                for _, v in cands]
    assert any(v.startswith("static background") for v in verdicts)
    # most targets are chosen among the first pass's candidates; the rest are found by the second look
    n_images = sum(len(cam.points) for cam in result.cameras.values())
    assert sum(v == "chosen" for v in verdicts) >= 0.9 * n_images


def _drop_nominal(folder, dst, nominal=None):
    shutil.copytree(folder, dst)
    doc = tomllib.loads((dst / "session.toml").read_text())
    for c in doc["cameras"]:
        if nominal is None:
            c.pop("nominal_ypr_deg")
        else:
            c["nominal_ypr_deg"] = [a + d for a, d in zip(c["nominal_ypr_deg"], nominal)]
    (dst / "session.toml").write_text(tomli_w.dumps(doc))
    return dst


@pytest.mark.parametrize("ypr", [(55.0, -20.0, 3.0), (12.0, -88.0, 4.0)], ids=["oblique", "nadir"])
def test_far_from_identity_without_a_nominal_identified_by_consensus(tmp_path, ypr):
    import dataclasses
    cam = dataclasses.replace(PAPER_CAMERAS[1], ypr_deg=ypr, grid=(4, 3))
    truth = simulate_session(tmp_path / "s", preset="paper", seed=3, cameras=(cam,), n_lookalikes=2)
    result = solve_session(_drop_nominal(tmp_path / "s", tmp_path / "nonominal"))
    c = result.cameras["colour"]
    assert any("no nominal_ypr_deg stated" in w for w in c.warnings)
    assert c.n_used == len(c.points)                                          # every target found
    angle = np.degrees(np.arccos(np.clip((np.trace(c.M_cam_body @ M321(*np.radians(ypr)).T) - 1) / 2, -1, 1)))
    assert angle < 0.6, angle
    assert wrong_identifications(result, truth)[0] == 0


def test_a_nominal_off_by_8_deg_is_a_prior_not_a_gate(tmp_path):
    truth = simulate_session(tmp_path / "s", preset="paper", seed=4, camera_ids=("pan",), grid=(4, 3), n_lookalikes=2)
    result = solve_session(_drop_nominal(tmp_path / "s", tmp_path / "off", nominal=(6.0, -5.0, 0.0)))
    c = result.cameras["pan"]
    assert c.n_used == len(c.points)
    assert wrong_identifications(result, truth)[0] == 0


def test_two_assignments_alike_are_ambiguous_not_guessed():
    # two rotations 6 deg apart, each explaining every image with its own candidate: no data decides
    rng = np.random.default_rng(0)
    az, el = np.radians(rng.uniform(-20, 20, 8)), np.radians(rng.uniform(-15, 15, 8))
    r = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), -np.sin(el)], -1)
    M1, M2 = np.eye(3), M321(*np.radians([6.0, 0.0, 0.0]))
    b = np.stack([r @ M1.T, r @ M2.T], 1)                                    # (n, 2, 3)
    valid = np.ones((8, 2), bool)
    res = consensus(b, valid, r, np.full(8, np.radians(0.5)))
    assert res.ambiguous and res.runner_up is not None
    # a nominal mounting near one of them decides
    res = consensus(b, valid, r, np.full(8, np.radians(0.5)), M_nominal=M2, nominal_sigma=np.radians(1.0))
    assert not res.ambiguous and np.allclose(res.best.M_cam_body, M2, atol=1e-9)


def test_static_candidates_are_found_only_when_the_target_moved():
    r = np.array([[1, 0, 0], [0.99, 0.1, 0], [0.99, -0.1, 0], [0.99, 0, 0.1]], float)
    r /= np.linalg.norm(r, axis=1, keepdims=True)
    uv = np.array([[[100, 100], [500, 300]], [[100.5, 99.8], [600, 350]], [[99.7, 100.2], [400, 200]],
                   [[100.1, 100.3], [520, 330]]], float)
    static = static_candidates(uv, np.ones((4, 2), bool), r)
    assert static[:, 0].all() and not static[:, 1].any()
    still = static_candidates(uv, np.ones((4, 2), bool), np.tile(r[:1], (4, 1)))   # target did not move
    assert not still.any()


def test_identification_refuses_an_ambiguous_camera_with_both_hypotheses(tmp_path, monkeypatch):
    from boresight.estimate import identify
    from boresight.estimate.consensus import ConsensusResult, Hypothesis

    simulate_session(tmp_path / "s", preset="paper", seed=5, camera_ids=("pan",), grid=(3, 2))

    def fake(*a, **k):
        h1 = Hypothesis(np.eye(3), np.zeros(6, int), 5.0, 6)
        h2 = Hypothesis(M321(*np.radians([5, 0, 0])), np.ones(6, int), 4.8, 6)
        return ConsensusResult(h1, h2, True, np.zeros((6, 1)))
    monkeypatch.setattr(identify, "consensus", fake)
    with pytest.raises(SolveError, match="ambiguous.*yaw 0.00.*yaw 5.00"):
        solve_session(tmp_path / "s")
