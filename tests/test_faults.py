"""Injected faults: a session with two disturbed AHRS windows, one float RTK window 20 cm off, one
wrong target (a blob 40 px from the hidden target) and one hidden target rejects exactly the injected
faults, each for the right reason, and then solves to exactly what the clean session of the same seed
gives without those acquisitions: the faults leave no trace. Target extraction runs on every image here.

The checks hold for any seed: the deterministic ones were run for seeds 1..10, the statistical one (each
angle within 4.5 sigma of the truth, false failure 7e-6 per angle) has a bound taken from the normal
distribution, not from a seed. CI runs ``SEEDS``."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from boresight.errors import InputError, SolveError
from boresight.estimate.pipeline import solve_session
from boresight.estimate.serialise import result_dict
from boresight.simulate import FAULTS, make_config, simulate_session

pytestmark = pytest.mark.slow  # end to end (docs/testing.md: make test-fast deselects it)

FAULTS_INJECTED = {"ahrs_disturbed": ["T03", "T07"], "rtk_float": ["T05"], "wrong_target": ["T09"],
                   "target_hidden": ["T12"]}
KW = dict(preset="paper", grid=(5, 3), camera_ids=("pan",))
SEEDS = (1, 4)  # seed 4 broke the former "within 1 sigma of the clean angles" (tuned to seed 1)
ANGLES = ("yaw", "pitch", "roll")
_BUILT: dict = {}


def build(seed: int, root) -> dict:
    """{"clean" | "faulty" | "clean-without-faults": (folder, truth, result dict)} for ``seed``."""
    if seed not in _BUILT:
        out = {}
        for name, faults in (("clean", None), ("faulty", FAULTS_INJECTED)):
            truth = simulate_session(root / f"{name}-{seed}", faults=faults, seed=seed, **KW)
            out[name] = (root / f"{name}-{seed}", truth, result_dict(solve_session(root / f"{name}-{seed}")))
        # the clean session without the faulty acquisitions' rows in acquisitions.csv
        folder = shutil.copytree(out["clean"][0], root / f"clean-without-faults-{seed}")
        faulty = {a for ids in FAULTS_INJECTED.values() for a in ids}
        rows = (folder / "acquisitions.csv").read_text().splitlines()
        (folder / "acquisitions.csv").write_text("\n".join(r for r in rows if r.split(",")[0] not in faulty) + "\n")
        out["clean-without-faults"] = (folder, out["clean"][1], result_dict(solve_session(folder)))
        _BUILT[seed] = out
    return _BUILT[seed]


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    yield tmp_path_factory.mktemp("faults")
    _BUILT.clear()


@pytest.fixture(scope="module", params=SEEDS, ids=[f"seed{s}" for s in SEEDS])
def sessions(request, root):
    return build(request.param, root)


def category(reason: str) -> str:
    """The fault category a rejection reason points to."""
    if reason.startswith("AHRS "):
        return "ahrs_disturbed"
    if reason.startswith("no fixed RTK epoch") or reason.startswith("RTK sd"):
        return "rtk_float"
    if reason.startswith(("outlier:", "detection confidence")):
        return "wrong_target"
    if reason.startswith("target not extracted"):
        return "target_hidden"
    return "other: " + reason


def rejected(d: dict) -> dict:
    """{acquisition id: category} of every rejected acquisition and every rejected point."""
    out = {a["id"]: category(a["reason"]) for a in d["acquisitions"] if not a["used"]}
    for c in d["cameras"]:
        for p in c["points"]:
            if not p["used"]:
                out.setdefault(p["acquisition"], category(p["reason"]))
    return out


def test_truth_records_the_injected_faults(sessions):
    _, truth, _ = sessions["faulty"]
    assert truth["faults"] == FAULTS_INJECTED
    by_id = {a["id"]: a["fault"] for a in truth["acquisitions"]}
    assert {k: v for k, v in by_id.items() if v} == {a: c for c, ids in FAULTS_INJECTED.items() for a in ids}
    offset = np.array(next(a for a in truth["acquisitions"] if a["id"] == "T05")["rtk_float_offset_ecef_m"])
    assert np.linalg.norm(offset) == pytest.approx(0.20)
    im = next(a for a in truth["acquisitions"] if a["id"] == "T09")["images"]["pan"]
    assert np.hypot(im["blob_u_px"] - im["u_px"], im["blob_v_px"] - im["v_px"]) == pytest.approx(40.0)
    assert sessions["clean"][1]["faults"] == {}


def test_the_clean_session_rejects_nothing(sessions):
    d = sessions["clean"][2]
    assert rejected(d) == {}


def test_exactly_the_injected_faults_are_rejected(sessions):
    d = sessions["faulty"][2]
    expected = {a: c for c, ids in FAULTS_INJECTED.items() for a in ids}
    assert rejected(d) == expected
    reasons = {a["id"]: a["reason"] for a in d["acquisitions"]}
    assert reasons["T05"].startswith("no fixed RTK epoch in window")
    assert "AHRS heading std" in reasons["T03"] and "AHRS heading std" in reasons["T07"]
    t09 = next(p for p in d["cameras"][0]["points"] if p["acquisition"] == "T09")
    assert t09["used"] is False and t09["pixel_source"] == "extracted"
    # the rejected acquisitions' points stay in the camera's points with their reason
    for a in ("T03", "T05", "T07"):
        p = next(p for p in d["cameras"][0]["points"] if p["acquisition"] == a)
        assert p["used"] is False and p["reason"].startswith(reasons[a])
    assert d["cameras"][0]["n_used"] == 10 and d["cameras"][0]["n_rejected"] == 5
    t12 = next(p for p in d["cameras"][0]["points"] if p["acquisition"] == "T12")
    assert t12["reason"].startswith("target not extracted")


def test_faulty_session_solves_as_the_clean_one_without_the_faulty_acquisitions(sessions):
    """Deterministic, so it holds for every seed: the same ten points, the same windows, the same error
    model -- the rejected faults change nothing else (angles to 1e-9 deg, sigmas and chi-square to 1e-9)."""
    faulty, subset = sessions["faulty"][2]["cameras"][0], sessions["clean-without-faults"][2]["cameras"][0]
    assert faulty["n_used"] == subset["n_used"] == 10
    assert [p["acquisition"] for p in faulty["points"] if p["used"]] == [p["acquisition"] for p in subset["points"]]
    for a in ANGLES:
        assert faulty[f"{a}_deg"] == pytest.approx(subset[f"{a}_deg"], abs=1e-9)
        assert faulty["sigma_deg"][a] == pytest.approx(subset["sigma_deg"][a], rel=1e-9)
    np.testing.assert_allclose(faulty["covariance_deg2"], subset["covariance_deg2"], rtol=1e-9, atol=1e-15)
    assert faulty["chi_square"]["chi2"] == pytest.approx(subset["chi_square"]["chi2"], rel=1e-9)


def test_clean_and_faulty_angles_agree_with_the_truth(sessions):
    """Each angle within 4.5 of its own sigma (a normal tail of 7e-6: 4e-5 for the six per seed)."""
    t = sessions["clean"][1]["cameras"]["pan"]
    for name in ("clean", "faulty"):
        cam = sessions[name][2]["cameras"][0]
        z = np.array([(cam[f"{a}_deg"] - t[f"{a}_deg"]) / cam["sigma_deg"][a] for a in ANGLES])
        assert np.all(np.abs(z) < 4.5), (name, z)


def test_faults_change_only_their_own_windows_and_images(sessions):
    c_dir, f_dir = sessions["clean"][0], sessions["faulty"][0]
    for name in ("acquisitions.csv", "session.toml", "gnss/pan.pos", "intrinsics/pan.yaml"):
        assert (c_dir / name).read_bytes() == (f_dir / name).read_bytes(), name
    for png in sorted((c_dir / "images/pan").iterdir()):
        same = png.read_bytes() == (f_dir / "images/pan" / png.name).read_bytes()
        assert same == (png.stem not in ("T09", "T12")), png.name
    windows = [(np.datetime64(a["start"]), np.datetime64(a["end"])) for a in sessions["clean"][1]["acquisitions"]
               if a["id"] in ("T03", "T07")]
    c_lines = (c_dir / "ahrs.csv").read_text().splitlines()
    f_lines = (f_dir / "ahrs.csv").read_text().splitlines()
    assert len(c_lines) == len(f_lines)
    for a, b in zip(c_lines[1:], f_lines[1:]):
        t = np.datetime64(a.split(",")[0])
        assert (a != b) <= any(s <= t <= e for s, e in windows)


def test_faults_preset_and_bad_fault_arguments(tmp_path):
    assert make_config("faults").faults == {"ahrs_disturbed": ("T03", "T07"), "rtk_float": ("T05",),
                                            "wrong_target": ("T09",), "target_hidden": ("T12",)}
    assert set(FAULTS) == {"ahrs_disturbed", "rtk_float", "wrong_target", "target_hidden"}
    with pytest.raises(InputError, match="unknown fault category 'gremlins'"):
        make_config(faults={"gremlins": ["T01"]})
    with pytest.raises(InputError, match="two faults"):
        make_config(faults={"rtk_float": ["T01"], "wrong_target": ["T01"]})
    with pytest.raises(InputError, match="no acquisition 'T99'"):
        simulate_session(tmp_path / "s", preset="paper", seed=0, grid=(2, 2), camera_ids=("ir",),
                         faults={"rtk_float": ["T99"]})


def test_heading_in_radians_is_refused_with_a_hint_when_extracting(root, tmp_path):
    # with automatic extraction the radians heading sends the predicted pixel ~117 deg off: either no
    # point is extracted or the solution is implausible; either way the refusal says radians
    folder = shutil.copytree(build(SEEDS[0], root)["clean"][0], tmp_path / "s")
    lines = (folder / "ahrs.csv").read_text().splitlines()
    out = [lines[0]]
    for ln in lines[1:]:
        t, h, p, r = ln.split(",")
        out.append(f"{t},{np.radians(float(h)):.6f},{p},{r}")
    (folder / "ahrs.csv").write_text("\n".join(out) + "\n")
    with pytest.raises(SolveError) as e:
        solve_session(folder, uncertainty=False)
    msg = str(e.value)
    assert "\n" not in msg
    assert "nominal_ypr_deg" in msg and "heading_deg values all lie in" in msg and "radians" in msg
    assert json.loads((folder / "truth.json").read_text())["faults"] == {}
