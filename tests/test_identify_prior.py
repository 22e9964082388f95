"""Identification's prior and its static-background mask, on scenes built so that only they can decide.

A simulated one-camera session gets, in every image, a copy of the target disc where a mounting turned by
``LOOK_DEG`` in yaw would see it: two assignments explain every image alike, and only the nominal prior tells
them apart (``0.5 (angle / nominal_sigma)^2``, consensus.py's closed form, checked on the two hypotheses). Then a
frame whose target is hidden, with a static copy of the target (the same pixel in four images) inside its
predicted gate: the static lamp is never chosen. Each test fails on a mutation that passed the suite before
(issue 24): the prior's width passed in degrees, the static mask dropped.
"""

import re
import shutil
import tomllib

import cv2
import numpy as np
import pytest
import tomli_w

from boresight.errors import SolveError
from boresight.estimate.pipeline import solve_session
from boresight.formats.intrinsics import read_intrinsics
from boresight.geometry.attitude import M321
from boresight.geometry.camera import cam_to_pixel, pixel_to_cam
from boresight.simulate import simulate_session

pytestmark = pytest.mark.slow  # end to end (docs/testing.md: make test-fast deselects it)

CAM = "pan"
LOOK_DEG = 3.0          # the look-alike assignment's rotation from the true mounting (yaw)


def angle_deg(A, B):
    return float(np.degrees(np.arccos(np.clip((np.trace(A @ B.T) - 1) / 2, -1, 1))))


def _patch(img, u, v, half):
    ui, vi = int(round(u)), int(round(v))
    return img[vi - half:vi + half + 1, ui - half:ui + half + 1].copy(), ui, vi


def _paste(img, patch, ui, vi):
    half = patch.shape[0] // 2
    img[vi - half:vi + half + 1, ui - half:ui + half + 1] = patch


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    """(folder, truth, M_true, M_look, [(acq id, image truth, look-alike uv)], sign of the turn): every image
    holds the target and a copy of it where M_look (the true mounting turned LOOK_DEG in yaw) predicts it."""
    folder = tmp_path_factory.mktemp("prior") / "s"
    truth = simulate_session(folder, preset="paper", seed=3, camera_ids=(CAM,), grid=(3, 2))
    t = truth["cameras"][CAM]
    M_true = np.array(t["M_cam_body"])
    intr = read_intrinsics(folder / "intrinsics" / f"{CAM}.yaml")
    items = []
    for sign in (1.0, -1.0):          # the turn that keeps every copy inside the frame
        M_look = M321(*np.radians([t["yaw_deg"] + sign * LOOK_DEG, t["pitch_deg"], t["roll_deg"]]))
        items = []
        for a in truth["acquisitions"]:
            im = a["images"][CAM]
            r_body = M_true.T @ pixel_to_cam(np.array([im["u_px"], im["v_px"]]), intr)
            items.append((a["id"], im, cam_to_pixel(M_look @ r_body, intr)))
        margin = 1.5 * max(im["radius_px"] for _, im, _ in items) + 3     # the pasted patch fits
        if all(margin < uv[0] < intr.width - margin and margin < uv[1] < intr.height - margin for *_, uv in items):
            break
    else:
        pytest.fail("no look-alike rotation keeps every copy in the frame")
    for _, im, uv in items:
        path = folder / im["image"]
        img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        half = int(1.5 * im["radius_px"]) + 2                                  # the disc and its blur
        patch, ui, vi = _patch(img, im["u_px"], im["v_px"], half)
        _paste(img, patch, ui + int(round(uv[0] - im["u_px"])), vi + int(round(uv[1] - im["v_px"])))
        assert cv2.imwrite(str(path), img)
    return folder, truth, M_true, M_look, items, sign


def _with_nominal(folder, dst, ypr_deg, sigma_deg):
    shutil.copytree(folder, dst)
    doc = tomllib.loads((dst / "session.toml").read_text())
    doc["cameras"][0]["nominal_ypr_deg"] = [float(x) for x in ypr_deg]
    doc["cameras"][0]["nominal_sigma_deg"] = float(sigma_deg)
    (dst / "session.toml").write_text(tomli_w.dumps(doc))
    return dst


def test_two_lookalike_assignments_without_a_decisive_prior_are_refused(scene, tmp_path):
    folder, truth, M_true, M_look, items, sign = scene
    t = truth["cameras"][CAM]
    # a nominal half-way in yaw: the same angle (LOOK_DEG / 2) from both assignments, so the prior cannot decide
    mid = (t["yaw_deg"] + sign * LOOK_DEG / 2, t["pitch_deg"], t["roll_deg"])
    M_mid = M321(*np.radians(mid))
    assert angle_deg(M_mid, M_true) == pytest.approx(angle_deg(M_mid, M_look), abs=1e-9)
    with pytest.raises(SolveError, match="ambiguous") as err:
        solve_session(_with_nominal(folder, tmp_path / "mid", mid, 1.0), uncertainty=False)
    # both hypotheses named: the true mounting and the look-alike, LOOK_DEG apart in yaw, each explaining every image
    found = re.findall(r"yaw (-?\d+\.\d\d), pitch (-?\d+\.\d\d), roll (-?\d+\.\d\d) deg \((\d+) images, "
                       r"score -?\d+\.\d\)", str(err.value))
    assert str(err.value).startswith(f"camera {CAM}: target identification is ambiguous") and len(found) == 2
    (y1, p1, r1, n1), (y2, p2, r2, n2) = [tuple(map(float, f)) for f in found]
    assert abs(abs(y1 - y2) - LOOK_DEG) < 0.1 and abs(p1 - p2) < 0.1 and abs(r1 - r2) < 0.1
    assert n1 == n2 == len(items)
    assert min(abs(y - t["yaw_deg"]) for y in (y1, y2)) < 0.5


@pytest.mark.parametrize("sigma_deg, offset_deg", [(1.5, 0.0), (4.0, -8.0)], ids=["at-truth", "8-deg-off"])
def test_the_nominal_prior_decides_between_lookalike_assignments(scene, tmp_path, sigma_deg, offset_deg):
    # the nominal at the true mounting (width 1.5 deg), or 8 deg off it on the side away from the look-alike
    # (width 4 deg: a prior, not a gate): the look-alike pays 0.5 (angle / sigma)^2 more (2.0, 1.8); the truth
    # is chosen. Without the prior (or with its width taken as radians) the two are ambiguous: refused
    folder, truth, M_true, M_look, items, sign = scene
    t = truth["cameras"][CAM]
    nominal = (t["yaw_deg"] - sign * abs(offset_deg), t["pitch_deg"], t["roll_deg"])
    result = solve_session(_with_nominal(folder, tmp_path / "n", nominal, sigma_deg), uncertainty=False)
    cam = result.cameras[CAM]
    assert cam.n_used == len(items)
    pts = cam.points.set_index("acquisition")
    for acq, im, _ in items:
        assert np.hypot(pts.loc[acq, "u_px"] - im["u_px"], pts.loc[acq, "v_px"] - im["v_px"]) < 1.0, acq
    assert angle_deg(cam.M_cam_body, M_true) < 1.0          # (the AHRS bias and declination error: a few 0.1 deg)
    c = cam.identification.consensus
    assert not c.ambiguous and c.runner_up is not None
    # the runner-up is the look-alike assignment, LOOK_DEG from the best
    assert angle_deg(c.runner_up.M_cam_body, c.best.M_cam_body) == pytest.approx(LOOK_DEG, abs=0.05)
    # the closed form: score = sum_i (1 - (d_i / gate_i)^2) over the inliers - 0.5 (angle / sigma)^2. Both
    # hypotheses explain the same lines of sight (the copies sit where M_look puts them, to the pixel's rounding),
    # so their sums of gains agree (measured to 0.01) and the scores differ by the priors' difference alone
    M_nom = M321(*np.radians(nominal))
    prior = [0.5 * (angle_deg(h.M_cam_body, M_nom) / sigma_deg) ** 2 for h in (c.best, c.runner_up)]
    gains = [h.score + p for h, p in zip((c.best, c.runner_up), prior)]
    assert [h.n_inliers for h in (c.best, c.runner_up)] == [len(items)] * 2
    assert all(len(items) - 0.6 < g <= len(items) for g in gains), gains
    assert gains[0] - gains[1] == pytest.approx(0.0, abs=0.05), (gains, prior)
    assert c.best.score - c.runner_up.score > 1.0                             # decided: not within one image


def _lamp_session(scene, tmp):
    """The scene with T01's target hidden and a copy of it 3.6 px away (inside its gate) in T01 and 3 more
    images, where their targets are not: a static lamp. -> (folder, T01, the lamp's pixel)."""
    folder, truth, M_true, M_look, items, _ = scene
    dst = tmp / "lamp"
    shutil.copytree(folder, dst)
    acq, im, _ = items[0]
    others = [it for it in items[1:] if np.hypot(it[1]["u_px"] - im["u_px"], it[1]["v_px"] - im["v_px"]) > 200
              and np.hypot(it[2][0] - im["u_px"], it[2][1] - im["v_px"]) > 200]
    assert len(others) >= 3
    half = int(1.5 * im["radius_px"]) + 2
    img = cv2.imread(str(dst / im["image"]), cv2.IMREAD_UNCHANGED)
    disc, ui, vi = _patch(img, im["u_px"], im["v_px"], half)
    background, *_ = _patch(cv2.imread(str(dst / others[0][1]["image"]), cv2.IMREAD_UNCHANGED), ui, vi, half)
    _paste(img, background, ui, vi)                                           # the target hidden
    lamp = (ui + 3, vi + 2)                                                   # 3.6 px from it: inside its gate
    _paste(img, disc, *lamp)
    cv2.imwrite(str(dst / im["image"]), img)
    for _, other, _ in others[:3]:                                            # the same lamp in three more images
        o = cv2.imread(str(dst / other["image"]), cv2.IMREAD_UNCHANGED)
        _paste(o, disc, *lamp)
        cv2.imwrite(str(dst / other["image"]), o)
    doc = tomllib.loads((dst / "session.toml").read_text())
    doc["cameras"][0]["nominal_sigma_deg"] = 1.5
    (dst / "session.toml").write_text(tomli_w.dumps(doc))
    return dst, acq, lamp


@pytest.fixture(scope="module")
def lamp_scene(scene, tmp_path_factory):
    dst, acq, lamp = _lamp_session(scene, tmp_path_factory.mktemp("lamp"))
    return solve_session(dst, uncertainty=False).cameras[CAM], acq, lamp, len(scene[4])


def test_a_static_lamp_in_the_gate_of_a_hidden_target_does_not_vote(lamp_scene):
    # the consensus sees the lamp as background: the hidden frame has no inlier, the other five their target
    cam, acq, lamp, n = lamp_scene
    c = cam.identification.consensus
    k = list(cam.points["acquisition"]).index(acq)
    assert c.best.n_inliers == n - 1 and c.best.assignment[k] == -1
    assert sum(v.startswith("static background") for cands in cam.identification.candidates.values()
               for _, v in cands) >= 3                                        # the lamp in the other frames


def test_a_static_lamp_in_the_gate_of_a_hidden_target_is_never_chosen(lamp_scene):
    cam, acq, lamp, n = lamp_scene
    row = cam.points.set_index("acquisition").loc[acq]
    assert not row["used"] and not np.hypot(row["u_px"] - lamp[0], row["v_px"] - lamp[1]) < 5.0
    assert cam.n_used == n - 1


def test_every_candidate_of_the_lamp_scene_has_its_verdict_in_words(lamp_scene, scene):
    """Each image's candidates as the report lists them: the target "chosen" at its true pixel, the lamp
    "static background: ...", any other plausible blob "not explained by the session's rotation (x deg ...)";
    the hidden frame's row says how far its nearest candidate is from the predicted direction."""
    cam, acq, lamp, n = lamp_scene
    truth_uv = {a: (im["u_px"], im["v_px"]) for a, im, _ in scene[4]}
    static = "static background: at the same pixel in several images while the target moved"
    for a, cands in cam.identification.candidates.items():
        chosen = [c for c, v in cands if v == "chosen"]
        if a == acq:
            assert not chosen
            continue
        assert len(chosen) == 1 and np.hypot(chosen[0].u_px - truth_uv[a][0], chosen[0].v_px - truth_uv[a][1]) < 1.0
        for c, v in cands:
            if v in ("chosen", static) or not c.ok:
                continue
            assert re.fullmatch(r"not explained by the session's rotation \(\d+\.\d\d deg from the predicted "
                                r"direction\)", v), v
    lamp_verdicts = [v for cands in cam.identification.candidates.values() for c, v in cands
                     if np.hypot(c.u_px - lamp[0], c.v_px - lamp[1]) < 2.0]
    assert lamp_verdicts and set(lamp_verdicts) == {static}
    reason = cam.points.set_index("acquisition").loc[acq, "reason"]
    assert re.search(r"no candidate within \d+\.\d\d deg of the direction the session's rotation predicts "
                     r"\(nearest \d+\.\d\d deg\)", reason), reason


def test_a_target_outranked_by_five_brighter_discs_is_found_by_the_second_look(simulated, tmp_path):
    """One image holds six copies of its target disc at 1.5 x its contrast, 130-260 px from it: the first pass
    keeps five candidates, all copies; the rotation the other images agree on predicts the target's pixel and
    the second look finds it there, not a copy (the look's gate is the solve's own few-pixel spread)."""
    base, truth = simulated(preset="paper", seed=3, camera_ids=(CAM,), grid=(3, 2))
    folder = tmp_path / "s"
    shutil.copytree(base, folder)
    h, w = cv2.imread(str(base / truth["acquisitions"][0]["images"][CAM]["image"]), cv2.IMREAD_UNCHANGED).shape[:2]
    acq = min(truth["acquisitions"], key=lambda a: np.hypot(a["images"][CAM]["u_px"] - w / 2,
                                                         a["images"][CAM]["v_px"] - h / 2))   # the central one
    im = acq["images"][CAM]
    path = folder / im["image"]
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    half = int(1.5 * im["radius_px"]) + 2
    patch, ui, vi = _patch(img, im["u_px"], im["v_px"], half)
    bg = np.median(np.concatenate([patch[0], patch[-1], patch[:, 0], patch[:, -1]]).astype(float))
    bright = np.clip(bg + 1.5 * (patch.astype(float) - bg), 0, 255).astype(img.dtype)
    placed = []
    for k in range(48):                                   # six places around the target, inside the frame
        ang, dist = 2 * np.pi * k / 48 * 7, 130 + 26 * (k % 6)
        u, v = int(ui + dist * np.cos(ang)), int(vi + dist * np.sin(ang))
        if (half + 2 < u < w - half - 2 and half + 2 < v < h - half - 2
                and all(np.hypot(u - a, v - b) > 2 * half + 4 for a, b in placed)):
            placed.append((u, v))
            _paste(img, bright, u, v)
        if len(placed) == 6:
            break
    assert len(placed) == 6
    assert cv2.imwrite(str(path), img)
    cam = solve_session(folder, uncertainty=False).cameras[CAM]
    first = [c for c, v in cam.identification.candidates[acq["id"]] if c.ok]
    assert len(first) == 5 and all(min(np.hypot(c.u_px - a, c.v_px - b) for a, b in placed) < 2 for c in first)
    row = cam.points.set_index("acquisition").loc[acq["id"]]
    assert row["used"] and np.hypot(row["u_px"] - im["u_px"], row["v_px"] - im["v_px"]) < 0.5
