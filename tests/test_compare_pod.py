"""`boresight compare` tests the pod (schema boresight.compare/3): a re-mount one camera's absolute angles cannot
show behind the session's AHRS bias is seen by the relative rotations; a common shift is attributed to the AHRS
or the whole pod; Holm keeps the family-wise false-alarm rate at alpha; detectable_deg has 80 % power; combine and
batch use the same test; `simulate --move` makes the re-mounted session (paper seed 5, colour yaw +0.5 deg)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from boresight.cli import main
from boresight.estimate.combine import combine_results
from boresight.estimate.compare import SCHEMA, any_moved, compare_results, holm, relative_angles

ANG = ("yaw", "pitch", "roll")
IDS = ("pan", "colour", "ir")
MOUNT = {"pan": (-3.94, 0.06, -1.06), "colour": (3.89, -1.48, -1.48), "ir": (0.85, 0.29, -1.27)}


def _common(common) -> np.ndarray:
    """3K x 3K: one AHRS bias draw common to every camera's angles (deg^2)."""
    c = np.diag(np.square(common))
    return np.block([[c, c, c], [c, c, c], [c, c, c]])


def pod_result(name, ypr: dict, S: np.ndarray) -> dict:
    """A result.json dict with cameras, session_covariance_deg2 and relative[] (covariance from S through the
    relative rotation's Jacobian, by finite differences written here)."""
    cams = [{"id": i, **{f"{a}_deg": float(v) for a, v in zip(ANG, ypr[i])},
             "covariance_deg2": S[3 * k:3 * k + 3, 3 * k:3 * k + 3].tolist()} for k, i in enumerate(IDS)]
    rel = []
    for a in range(3):
        for b in range(a + 1, 3):
            x0 = np.concatenate([ypr[IDS[a]], ypr[IDS[b]]])
            J = np.stack([(relative_angles(*np.split(x0 + e, 2)) - relative_angles(*np.split(x0 - e, 2))) / 2e-5
                          for e in np.eye(6) * 1e-5], -1)
            rows = np.r_[3 * a:3 * a + 3, 3 * b:3 * b + 3]
            C = J @ S[np.ix_(rows, rows)] @ J.T
            r = relative_angles(ypr[IDS[a]], ypr[IDS[b]])
            rel.append({"from": IDS[a], "to": IDS[b], **{f"{n}_deg": float(v) for n, v in zip(ANG, r)},
                        "covariance_deg2": C.tolist()})
    return {"schema": "boresight.result/1", "session": name, "cameras": cams, "session_covariance_deg2": S.tolist(),
            "relative": rel}


def drawn(name, S, rng, move=None, e=None):
    e = rng.multivariate_normal(np.zeros(9), S) if e is None else e
    ypr = {i: np.add(MOUNT[i], e[3 * k:3 * k + 3]) + np.asarray((move or {}).get(i, (0, 0, 0)))
           for k, i in enumerate(IDS)}
    return pod_result(name, ypr, S)


S = _common((0.127, 0.05, 0.05)) + np.kron(np.eye(3), np.diag(np.square((0.06, 0.06, 0.08))))


def test_a_remount_behind_the_ahrs_bias_is_found_and_attributed():
    # no error at all in either session, colour yaw +0.5: its own 3-dof test has z = 0.5 / sqrt(2 (0.127^2 +
    # 0.06^2)) = 2.5 (p 0.07, not significant), its pairs' relative yaw z = 0.5 / sqrt(2 * 2 * 0.06^2) = 4.2
    zero = np.zeros(9)
    old = drawn("jan", S, None, e=zero)
    new = drawn("mar", S, None, move={"colour": (0.5, 0, 0)}, e=zero)
    cmp = compare_results(old, new)
    assert cmp["schema"] == SCHEMA == "boresight.compare/3"
    cams = {c["id"]: c for c in cmp["cameras"]}
    assert cams["colour"]["z"]["yaw"] == pytest.approx(0.5 / np.sqrt(2 * (0.127 ** 2 + 0.06 ** 2)), rel=1e-6)
    assert cams["colour"]["evidence"]["absolute"]["rejected"] is False  # the per-camera test alone misses it
    assert [c["moved"] for c in cmp["cameras"]] == [False, True, False]
    rel = {(r["from"], r["to"]): r for r in cmp["relative"]}
    assert rel["pan", "colour"]["rejected"] and rel["colour", "ir"]["rejected"] and not rel["pan", "ir"]["rejected"]
    assert rel["pan", "colour"]["sigma_deg"]["yaw"] == pytest.approx(np.sqrt(4 * 0.06 ** 2), rel=2e-3)
    assert set(rel["pan", "ir"]) == {"from", "to", "diff_deg", "sigma_deg", "chi2", "p_value", "rejected"}
    assert set(cmp["pod"]) >= {"chi2", "dof", "p_value"} and cmp["pod"]["dof"] == 9
    assert cmp["finding"].startswith("colour moved relative to the other cameras")
    json.dumps(cmp, allow_nan=False)


def test_a_common_shift_is_the_ahrs_or_the_whole_pod():
    zero = np.zeros(9)
    old = drawn("jan", S, None, e=zero)
    new = drawn("mar", S, None, move={i: (1.0, 0, 0) for i in IDS}, e=zero)
    cmp = compare_results(old, new)
    assert all(not r["rejected"] for r in cmp["relative"]) and cmp["pod"]["rejected"]
    assert all(c["moved"] is False for c in cmp["cameras"]) and cmp["common"]["moved"] is True
    assert cmp["common"]["change_deg"] == pytest.approx({"yaw": 1.0, "pitch": 0.0, "roll": 0.0}, abs=1e-6)
    assert "AHRS or the whole pod" in cmp["finding"] and "no camera data can tell" in cmp["finding"]


def test_holm():
    # m = 4, alpha 0.05: thresholds 0.0125, 0.0167, 0.025, 0.05 on the sorted p; stops at the first miss
    assert holm([0.01, 0.04, 0.015, 0.5], 0.05) == [True, False, True, False]
    assert holm([0.02, 0.001], 0.05) == [True, True]
    assert holm([0.013, 0.001], 0.05) == [True, True]          # 0.001 < 0.025, then 0.013 < 0.05
    assert holm([0.03, 0.001], 0.05) == [True, True] and holm([0.06, 0.001], 0.05) == [False, True]
    assert holm([0.03, 0.03], 0.05) == [False, False]


@pytest.mark.slow
def test_family_wise_false_alarm_rate_is_at_most_alpha():
    # 600 pairs of sessions of the same mounting, errors drawn from the pod covariance: any camera called moved
    # in at most alpha of them (binomial sd at 0.05: 0.009); the same tests without Holm would flag more
    rng = np.random.default_rng(3)
    alpha, n = 0.05, 600
    flagged = naive = 0
    for _ in range(n):
        cmp = compare_results(drawn("a", S, rng), drawn("b", S, rng), alpha)
        flagged += any_moved(cmp)
        ps = ([c["evidence"]["absolute"]["p_value"] for c in cmp["cameras"]]
              + [r["p_value"] for r in cmp["relative"]] + [cmp["pod"]["p_value"]])
        naive += min(ps) < alpha
    assert flagged / n <= alpha + 3 * np.sqrt(alpha * (1 - alpha) / n), flagged / n
    assert naive > flagged and naive / n > alpha + 2 * np.sqrt(alpha * (1 - alpha) / n)


def test_detectable_change_has_80_percent_power():
    # one camera (one test, m = 1): a yaw change of detectable_deg["yaw"] is found in 80 % of drawn pairs
    C = np.diag([0.12, 0.08, 0.2]) ** 2
    one = {"schema": "boresight.result/1", "cameras": [{"id": "ir", "yaw_deg": 0.0, "pitch_deg": 0.0, "roll_deg": 0.0,
                                                        "covariance_deg2": C.tolist()}]}
    det = compare_results(one, one, 0.01)["cameras"][0]["detectable_deg"]
    rng = np.random.default_rng(5)
    found = 0
    for _ in range(1500):
        a, b = rng.multivariate_normal(np.zeros(3), C, 2)
        old = json.loads(json.dumps(one))
        new = json.loads(json.dumps(one))
        for j, ang in enumerate(ANG):
            old["cameras"][0][f"{ang}_deg"] = a[j]
            new["cameras"][0][f"{ang}_deg"] = b[j] + (det["yaw"] if ang == "yaw" else 0.0)
        found += compare_results(old, new, 0.01)["cameras"][0]["moved"] is True
    assert found / 1500 == pytest.approx(0.8, abs=0.035)             # binomial sd 0.010
    # the roll sigma is 2.5 x the yaw's (about the axis alone: C diagonal): so is its detectable change
    assert det["roll"] / det["yaw"] == pytest.approx(0.2 / 0.12, rel=1e-6)


def test_combine_uses_the_same_test():
    zero = np.zeros(9)
    res = [drawn("h1", S, None, e=zero), drawn("h2", S, None, move={"colour": (0.5, 0, 0)}, e=zero)]
    cmb = combine_results(res)
    assert {c["id"]: c["consistent"] for c in cmb["cameras"]} == {"pan": True, "colour": False, "ir": True}
    assert cmb["consistency"]["comparisons"][0]["moved"] == ["colour"]


def test_batch_marks_moved_by_the_pod_test():
    from boresight.reports.batch import changes

    zero = np.zeros(9)
    rows = [{"name": "jan", "ok": True, "result": drawn("jan", S, None, e=zero)},
            {"name": "mar", "ok": True, "result": drawn("mar", S, None, move={"colour": (0.5, 0, 0)}, e=zero)}]
    ch = changes(rows)
    assert {k[1]: v["moved"] for k, v in ch.items()} == {"pan": False, "colour": True, "ir": False}
    assert ch["mar", "colour"]["previous"] == "jan" and "colour moved" in ch["mar", "colour"]["finding"]


def test_simulate_move_bad_input(tmp_path, capsys):
    assert main(["simulate", str(tmp_path / "x"), "--move", "colour:0.5,0"]) == 2
    assert "--move" in capsys.readouterr().err
    assert main(["simulate", str(tmp_path / "y"), "--move", "nose:0.5,0,0"]) == 2
    assert "--move: unknown camera ids ['nose']" in capsys.readouterr().err


@pytest.mark.slow
def test_paper_seed_5_colour_yaw_half_a_degree_is_moved(tmp_path, capsys):
    from boresight.simulate import simulate_session

    truth = simulate_session(tmp_path / "s5", preset="paper", seed=5)
    assert main(["simulate", str(tmp_path / "s5m"), "--seed", "5", "--move", "colour:0.5,0,0"]) == 0
    moved = json.loads((tmp_path / "s5m" / "truth.json").read_text())
    assert moved["cameras"]["colour"]["yaw_deg"] == pytest.approx(truth["cameras"]["colour"]["yaw_deg"] + 0.5)
    assert moved["cameras"]["pan"] == truth["cameras"]["pan"]
    capsys.readouterr()
    out = tmp_path / "cmp.json"
    assert main(["compare", str(tmp_path / "s5"), str(tmp_path / "s5m"), "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    cmp = json.loads(out.read_text())
    assert {c["id"]: c["moved"] for c in cmp["cameras"]} == {"pan": False, "colour": True, "ir": False}
    assert "finding: colour moved relative to the other cameras" in printed
    det = {c["id"]: c["detectable_deg"] for c in cmp["cameras"]}
    assert all(set(d) == set(ANG) and all(0 < v < 5 for v in d.values()) for d in det.values())
    assert det["pan"]["yaw"] < 0.6 and det["colour"]["yaw"] < 0.6         # a 0.5 deg re-mount is about detectable
    assert det["ir"]["roll"] > 3 * det["ir"]["yaw"]                        # the narrow IR camera's weak roll
