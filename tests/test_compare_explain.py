"""`boresight compare` (schema boresight.compare/3) names what moved as the simplest explanation the data do not
reject: one camera, two of three, all alike (the common change of the AHRS or whole pod), a common change plus
one camera, nothing; a camera the data cannot place is "undecided"; the false-alarm rate stays at alpha; the
relative covariance of a pair written in the other order goes through the inverse rotation's Jacobian."""

from __future__ import annotations

import json

import numpy as np
import pytest
from test_compare_pod import IDS, _common, drawn

from boresight.estimate.compare import any_moved, changed_ids, compare_results, relative_angles

ANG = ("yaw", "pitch", "roll")
ZERO = np.zeros(9)
#: a small AHRS bias (0.05 deg per angle, common to the pod) and 0.06 / 0.06 / 0.08 deg per camera: a camera's
#: absolute pitch change has sigma sqrt(2 (0.05^2 + 0.06^2)) = 0.11 deg
SMALL = _common((0.05, 0.05, 0.05)) + np.kron(np.eye(3), np.diag(np.square((0.06, 0.06, 0.08))))


def _verdicts(cmp):
    return {c["id"]: c["moved"] for c in cmp["cameras"]}


def test_two_of_three_remounted_names_exactly_pan_and_ir():
    # IR yaw +0.60, pan pitch -0.50, colour untouched: colour's own test sees nothing (its change is zero) while
    # a common pitch change of the whole pod of 0.5 deg would be z ~ 4.5 in it
    move = {"ir": (0.6, 0, 0), "pan": (0, -0.5, 0)}
    cmp = compare_results(drawn("jan", SMALL, None, e=ZERO), drawn("mar", SMALL, None, move=move, e=ZERO))
    assert cmp["schema"] == "boresight.compare/3"
    assert _verdicts(cmp) == {"pan": True, "colour": False, "ir": True}
    assert cmp["common"]["moved"] is False and cmp["common"]["change_deg"] is None
    assert cmp["explanation"]["chosen"] == "pan + ir" and cmp["explanation"]["separated"] is True
    assert cmp["finding"].startswith("pan and ir moved; colour did not")
    cams = {c["id"]: c for c in cmp["cameras"]}
    assert cams["ir"]["fitted_deg"] == pytest.approx({"yaw": 0.6, "pitch": 0.0, "roll": 0.0}, abs=1e-6)
    assert cams["pan"]["fitted_deg"] == pytest.approx({"yaw": 0.0, "pitch": -0.5, "roll": 0.0}, abs=1e-6)
    assert cams["colour"]["fitted_deg"] is None
    ev = cams["colour"]["evidence"]
    assert ev["absolute"]["rejected"] is False and ev["explanation"] == "pan + ir"
    assert {r["with"]: r["rejected"] for r in ev["relative"]} == {"pan": True, "ir": True}
    assert changed_ids(cmp) == ["pan", "ir"]
    json.dumps(cmp, allow_nan=False)


def test_two_of_three_with_noise_never_calls_colour_moved():
    rng = np.random.default_rng(21)
    move = {"ir": (0.6, 0, 0), "pan": (0, -0.5, 0)}
    named = 0
    for _ in range(12):
        v = _verdicts(compare_results(drawn("a", SMALL, rng), drawn("b", SMALL, rng, move=move)))
        assert v["colour"] is not True, v
        named += v == {"pan": True, "colour": False, "ir": True}
    assert named >= 7             # pan's 0.5 deg is 4.5 sigma of its own change: most draws name both exactly


def test_one_camera_remounted():
    cmp = compare_results(drawn("a", SMALL, None, e=ZERO), drawn("b", SMALL, None, move={"ir": (0, 0.6, 0)}, e=ZERO))
    assert _verdicts(cmp) == {"pan": False, "colour": False, "ir": True} and cmp["common"]["moved"] is False
    assert cmp["explanation"]["chosen"] == "ir" and cmp["finding"].startswith("ir moved relative to the other cameras")


def test_all_three_alike_is_the_common_change():
    # every camera pitched +1 deg: the body frame rotated (M_cam_body M321(0, 1, 0) with small mounting
    # angles: a pitch change of each camera of about 1)
    move = {i: (0, 1.0, 0) for i in IDS}
    cmp = compare_results(drawn("a", SMALL, None, e=ZERO), drawn("b", SMALL, None, move=move, e=ZERO))
    assert _verdicts(cmp) == {i: False for i in IDS} and cmp["common"]["moved"] is True
    assert cmp["explanation"]["chosen"] == "common"
    assert cmp["common"]["change_deg"]["pitch"] == pytest.approx(1.0, abs=0.01)
    assert "AHRS or the whole pod" in cmp["finding"] and changed_ids(cmp) == list(IDS)


def test_a_common_change_plus_one_camera():
    move = {"pan": (1.0, 0, 0), "colour": (1.0, 0, 0.8), "ir": (1.0, 0, 0)}
    cmp = compare_results(drawn("a", SMALL, None, e=ZERO), drawn("b", SMALL, None, move=move, e=ZERO))
    assert _verdicts(cmp) == {"pan": False, "colour": True, "ir": False} and cmp["common"]["moved"] is True
    assert cmp["explanation"]["chosen"] == "common + colour"
    colour = next(c for c in cmp["cameras"] if c["id"] == "colour")
    assert colour["fitted_deg"]["roll"] == pytest.approx(0.8, abs=0.03)
    assert cmp["common"]["change_deg"]["yaw"] == pytest.approx(1.0, abs=0.03)


def test_nothing_moved_and_the_empty_fit_is_the_pod_test():
    rng = np.random.default_rng(4)
    old, new = drawn("a", SMALL, rng), drawn("b", SMALL, rng)
    cmp = compare_results(old, new)
    assert _verdicts(cmp) == {i: False for i in IDS} and cmp["common"]["moved"] is False
    assert cmp["explanation"]["chosen"] == "none" and not any_moved(cmp)
    # the explanation "none" leaves every change: chi2 = d^T (S_old + S_new)^-1 d, 9 dof, as the pod test
    d = np.concatenate([[new["cameras"][k][f"{a}_deg"] - old["cameras"][k][f"{a}_deg"] for a in ANG]
                        for k in range(3)])
    none = next(e for e in cmp["explanation"]["candidates"] if e["label"] == "none")
    assert none["chi2"] == pytest.approx(d @ np.linalg.solve(2 * SMALL, d), rel=1e-9) and none["dof"] == 9
    assert cmp["pod"]["chi2"] == pytest.approx(none["chi2"], rel=1e-9)


def test_two_cameras_one_moved_cannot_be_told_apart():
    # two cameras and a large AHRS bias: pan alone or ir alone explain the relative change equally well
    S2 = _common((0.3, 0.3, 0.3))[:6, :6] + np.eye(6) * 0.03 ** 2
    ids = ("pan", "ir")

    def two(name, move):
        r = drawn(name, np.eye(9) * 0.03 ** 2, None, move=move, e=ZERO)
        keep = [0, 2]
        r["cameras"] = [r["cameras"][k] for k in keep]
        r["relative"] = [x for x in r["relative"] if {x["from"], x["to"]} == set(ids)]
        r["relative"][0]["covariance_deg2"] = (np.eye(3) * 2 * 0.03 ** 2).tolist()
        r["session_covariance_deg2"] = S2.tolist()
        for k, c in enumerate(r["cameras"]):
            c["covariance_deg2"] = S2[3 * k:3 * k + 3, 3 * k:3 * k + 3].tolist()
        return r

    cmp = compare_results(two("a", None), two("b", {"ir": (0.4, 0, 0)}))
    assert _verdicts(cmp) == {"pan": "undecided", "ir": "undecided"}
    assert cmp["explanation"]["separated"] is False and "cannot separate" in cmp["finding"]
    assert set(changed_ids(cmp)) == set(ids) and any_moved(cmp)


def test_false_alarm_rate_stays_at_alpha():
    # 100 pairs of sessions of the same mounting (errors drawn from the pod covariance, AHRS bias 0.127 deg in
    # yaw): a camera or the common change called moved or undecided in at most alpha of them (binomial sd 0.03;
    # tests/test_compare_pod.py has 600 at 0.05, slow)
    from test_compare_pod import S
    rng = np.random.default_rng(8)
    alpha, n = 0.1, 100
    flagged = sum(any_moved(compare_results(drawn("a", S, rng), drawn("b", S, rng), alpha)) for _ in range(n))
    assert flagged / n <= alpha + 2 * np.sqrt(alpha * (1 - alpha) / n), flagged / n


def _inverse_pair_result(name, ypr, cov_a):
    """Two cameras 90 deg apart in yaw, camera a's error anisotropic (pitch 0.3 deg, roll 0.02 deg), b exact;
    relative[] written from b to a (the inverse of what compare tests) with its covariance through the Jacobian
    of relative_angles(b, a) by finite differences written here."""
    x0 = np.concatenate([ypr["b"], ypr["a"]])
    J = np.stack([(relative_angles(*np.split(x0 + e, 2)) - relative_angles(*np.split(x0 - e, 2))) / 2e-5
                  for e in np.eye(6) * 1e-5], -1)[:, 3:]
    r = relative_angles(ypr["b"], ypr["a"])
    return {"schema": "boresight.result/1", "session": name,
            "cameras": [{"id": i, **{f"{n}_deg": float(v) for n, v in zip(ANG, ypr[i])},
                         "covariance_deg2": (cov_a if i == "a" else np.eye(3) * 1e-8).tolist()} for i in ("a", "b")],
            "relative": [{"from": "b", "to": "a", **{f"{n}_deg": float(v) for n, v in zip(ANG, r)},
                          "covariance_deg2": (J @ cov_a @ J.T).tolist()}]}


def test_relative_written_the_other_way_goes_through_the_inverse_jacobian():
    cov_a = np.diag([0.05, 0.3, 0.02]) ** 2
    ypr = {"a": np.zeros(3), "b": np.array([90.0, 0.0, 0.0])}
    old, new = _inverse_pair_result("a", ypr, cov_a), _inverse_pair_result("b", ypr, cov_a)
    rel = compare_results(old, new)["relative"][0]
    assert (rel["from"], rel["to"]) == ("a", "b")
    # independently: M_b_a's angles as a function of a's angles, its covariance from a's covariance (both
    # sessions alike: doubled)
    J = np.stack([(relative_angles(ypr["a"] + e, ypr["b"]) - relative_angles(ypr["a"] - e, ypr["b"])) / 2e-5
                  for e in np.eye(3) * 1e-5], -1)
    want = np.sqrt(2 * np.diag(J @ cov_a @ J.T))
    assert [rel["sigma_deg"][a] for a in ANG] == pytest.approx(want, rel=1e-3)
    assert want[2] > 5 * want[1]          # a's pitch error is M_b_a's roll: the inverse's own would be its pitch
