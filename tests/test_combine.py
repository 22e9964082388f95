"""`boresight combine`: several sessions' estimates of a camera against the closed form (the inverse-variance
mean of hand-made results), the average taken on the rotation (across yaw +-180), the consistency test's
false-alarm rate, and the CLI on result.json files and session folders."""

from __future__ import annotations

import json
from math import erfc, exp, pi, sqrt

import numpy as np
import pytest

from boresight.cli import main
from boresight.errors import InputError
from boresight.estimate.combine import SCHEMA, combine_results, format_combine
from boresight.geometry.attitude import M321

ANG = ("yaw", "pitch", "roll")


def cam(cid, ypr, cov, with_matrix=False):
    out = {"id": cid, **{f"{a}_deg": float(v) for a, v in zip(ANG, ypr)},
           "covariance_deg2": np.asarray(cov, float).tolist()}
    if with_matrix:
        out["M_cam_body"] = M321(*np.radians(ypr)).tolist()
    return out


def result(name, *cams):
    return {"schema": "boresight.result/1", "session": name, "cameras": list(cams)}


def test_inverse_variance_mean_of_hand_made_results():
    # three sessions of one camera, diagonal covariances: per angle the mean is sum(x / s^2) / sum(1 / s^2), its
    # variance 1 / sum(1 / s^2) (to second order in the 0.1 deg deviations), chi2 = sum (x - mean)^2 / s^2
    x = np.array([[-3.90, 0.10, -1.00], [-4.05, 0.02, -0.80], [-3.98, 0.14, -1.25]])
    s = np.array([[0.10, 0.05, 0.12], [0.05, 0.05, 0.20], [0.08, 0.04, 0.10]])
    res = [result(f"h{k}", cam("pan", x[k], np.diag(s[k] ** 2), with_matrix=k == 1)) for k in range(3)]
    out = combine_results(res)
    assert out["schema"] == SCHEMA and out["sessions"] == ["h0", "h1", "h2"]
    (c,) = out["cameras"]
    w = 1 / s ** 2
    mean = (w * x).sum(0) / w.sum(0)
    np.testing.assert_allclose([c[f"{a}_deg"] for a in ANG], mean, atol=2e-4)
    np.testing.assert_allclose([c["sigma_deg"][a] for a in ANG], 1 / np.sqrt(w.sum(0)), rtol=1e-3)
    np.testing.assert_allclose(np.diag(c["covariance_deg2"]), 1 / w.sum(0), rtol=2e-3)
    assert c["chi2"] == pytest.approx(float((w * (x - mean) ** 2).sum()), rel=2e-3)
    assert c["dof"] == 6 and c["n_sessions"] == 3
    from scipy.stats import chi2
    assert c["p_value"] == pytest.approx(chi2.sf(c["chi2"], 6), rel=1e-9)
    assert c["consistent"] == (c["p_value"] >= 0.01)
    assert set(c) == {"id", "yaw_deg", "pitch_deg", "roll_deg", "sigma_deg", "covariance_deg2", "chi2", "dof",
                      "p_value", "consistent", "n_sessions"}


def test_two_sessions_chi_square_with_3_dof_and_the_verdict():
    # two sessions differing by 2 sigma_diff in yaw and roll: chi2 = 8 with 3 dof, p = 0.046
    a = cam("ir", (1.0, 0.3, -1.1), np.diag([0.03, 0.04, 0.12]) ** 2)
    b = cam("ir", (1.1, 0.3, -0.7), np.diag([0.04, 0.03, 0.16]) ** 2)
    c = combine_results([result("a", a), result("b", b)])["cameras"][0]
    assert c["chi2"] == pytest.approx(8.0, rel=2e-3)
    assert c["p_value"] == pytest.approx(sqrt(2 * 8 / pi) * exp(-4) + erfc(2), rel=5e-3)
    assert c["consistent"] is True
    assert combine_results([result("a", a), result("b", b)], alpha=0.05)["cameras"][0]["consistent"] is False


def test_the_mean_is_taken_on_the_rotation_across_yaw_180():
    # 179.9 and -179.9 deg are 0.2 deg apart: the mean is 180, not the naive Euler average 0
    cov = np.diag([0.1, 0.1, 0.1]) ** 2
    c = combine_results([result("a", cam("aft", (179.9, 2.0, 0.0), cov)),
                         result("b", cam("aft", (-179.9, 2.0, 0.0), cov))])["cameras"][0]
    assert abs(abs(c["yaw_deg"]) - 180.0) < 1e-3 and c["pitch_deg"] == pytest.approx(2.0, abs=1e-4)
    assert c["chi2"] == pytest.approx((0.2 * np.cos(np.radians(2.0))) ** 2 / (2 * 0.01), rel=0.01)


@pytest.mark.slow
def test_correlated_covariances_and_the_false_alarm_rate():
    # K sessions of one camera drawn around a truth with their own correlated covariances: the combined
    # estimate's normalised error has the combined covariance, and the test flags alpha of consistent draws
    rng = np.random.default_rng(4)
    covs = [np.array([[0.012, 0.002, 0.0], [0.002, 0.009, -0.003], [0.0, -0.003, 0.05]]),
            np.diag([0.05, 0.03, 0.2]) ** 2, np.diag([0.08, 0.06, 0.1]) ** 2]
    truth = np.array([-3.94, 0.06, -1.06])
    flags, z2 = [], []
    for _ in range(600):
        res = [result(f"s{k}", cam("pan", truth + rng.multivariate_normal(np.zeros(3), C), C))
               for k, C in enumerate(covs)]
        c = combine_results(res, alpha=0.05)["cameras"][0]
        e = np.array([c[f"{a}_deg"] for a in ANG]) - truth
        z2.append(e @ np.linalg.solve(np.array(c["covariance_deg2"]), e))
        flags.append(not c["consistent"])
    assert np.mean(z2) == pytest.approx(3.0, abs=0.35)                  # chi2 with 3 dof: mean 3, sd of mean 0.1
    assert np.mean(flags) == pytest.approx(0.05, abs=0.03)              # sd of the rate 0.009


def test_only_cameras_in_every_session_and_bad_input():
    cov = np.eye(3) * 0.01
    out = combine_results([result("a", cam("pan", (0, 0, 0), cov), cam("ir", (1, 0, 0), cov)),
                           result("b", cam("ir", (1, 0, 0), cov))])
    assert [c["id"] for c in out["cameras"]] == ["ir"]
    assert "ir" in format_combine(out) and "repeats" in format_combine(out)
    with pytest.raises(InputError, match="at least two"):
        combine_results([result("a", cam("pan", (0, 0, 0), cov))])
    with pytest.raises(InputError, match="covariance"):
        combine_results([result("a", cam("pan", (0, 0, 0), cov)), result("b", {"id": "pan", "yaw_deg": 0,
                                                                                "pitch_deg": 0, "roll_deg": 0})])


def test_cli_combine_result_files(tmp_path, capsys):
    cov = np.diag([0.1, 0.05, 0.12]) ** 2
    files = []
    for k, y in enumerate((-3.9, -4.0, -4.1)):
        f = tmp_path / f"r{k}.json"
        f.write_text(json.dumps(result(f"heading{k}", cam("pan", (y, 0.1, -1.0), cov))))
        files.append(str(f))
    out = tmp_path / "combined.json"
    assert main(["combine", *files, "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "pan" in text and "consistent" in text and "body frame repeats" in text
    data = json.loads(out.read_text())
    assert data["schema"] == SCHEMA and data["sessions"] == files
    assert data["cameras"][0]["yaw_deg"] == pytest.approx(-4.0, abs=1e-4)
    assert data["cameras"][0]["sigma_deg"]["yaw"] == pytest.approx(0.1 / np.sqrt(3), rel=1e-3)
    assert main(["combine", files[0]]) == 2
    assert "at least two" in capsys.readouterr().err
    assert main(["combine", files[0], str(tmp_path / "nothing")]) == 2


@pytest.mark.slow
def test_cli_combine_sessions_on_two_headings(tmp_path, capsys):
    # two simulated sessions of the pan camera parked on different headings (pixels.csv: the true pixel + the
    # declared noise), solved by the CLI: consistent, and the truth within 4 combined sigmas
    from boresight.simulate import simulate_session

    folders, truth = [], None
    for seed, heading in ((1, 123.4), (2, 300.0)):
        folder = tmp_path / f"h{heading:g}"
        truth = simulate_session(folder, preset="paper", seed=seed, camera_ids=("pan",), heading_deg=heading)
        rng = np.random.default_rng(seed)
        rows = ["acquisition,camera,u_px,v_px"]
        for acq in truth["acquisitions"]:
            img = acq["images"]["pan"]
            u, v = np.array([img["u_px"], img["v_px"]]) + 0.1 * rng.standard_normal(2)
            rows.append(f"{acq['id']},pan,{u:.4f},{v:.4f}")
        (folder / "pixels.csv").write_text("\n".join(rows) + "\n")
        folders.append(str(folder))
    out = tmp_path / "c.json"
    assert main(["combine", *folders, "--json", str(out)]) == 0
    assert "2 sessions combined" in capsys.readouterr().out
    (c,) = json.loads(out.read_text())["cameras"]
    t = truth["cameras"]["pan"]
    for a in ANG:
        assert abs(c[f"{a}_deg"] - t[f"{a}_deg"]) < 4 * c["sigma_deg"][a]
    assert c["n_sessions"] == 2 and c["dof"] == 3 and c["consistent"]


def test_schema_name_is_the_documented_one():
    assert SCHEMA == "boresight.combine/1"      # read by users' scripts (docs/formats.md)


def test_a_given_rotation_matrix_wins_only_when_it_is_a_rotation():
    from boresight.estimate.combine import camera_rotation

    c = cam("pan", (10.0, -2.0, 1.0), np.eye(3))
    M_other = M321(*np.radians([30.0, 5.0, -4.0]))
    np.testing.assert_allclose(camera_rotation({**c, "M_cam_body": M_other.tolist()}), M_other, atol=1e-15)
    from_angles = M321(*np.radians([10.0, -2.0, 1.0]))
    np.testing.assert_allclose(camera_rotation(c), from_angles, atol=1e-15)                   # none given
    for bad in (2 * M_other, M_other[:2], np.full((3, 3), np.nan), M_other + 1e-3):          # not a rotation
        np.testing.assert_allclose(camera_rotation({**c, "M_cam_body": bad.tolist()}), from_angles, atol=1e-15)
    near = M_other + 1e-8                                                                      # within 1e-6
    np.testing.assert_allclose(camera_rotation({**c, "M_cam_body": near.tolist()}), near, atol=1e-15)


@pytest.mark.parametrize("cov", [np.diag([0.01, 0.01, 0.0]), np.diag([0.01, -0.01, 0.01]), np.full((2, 2), 0.01),
                                 np.diag([0.01, np.inf, 0.01])], ids=["singular", "negative", "2x2", "inf"])
def test_a_covariance_that_cannot_weight_is_refused_naming_camera_and_session(cov):
    good = cam("pan", (0, 0, 0), np.eye(3) * 0.01)
    bad = {**good, "covariance_deg2": np.asarray(cov).tolist()}
    with pytest.raises(InputError) as e:
        combine_results([result("a", good), result("b", bad)])
    assert "camera 'pan' has no positive-definite covariance_deg2: it cannot be weighted" in str(e.value)


def test_without_names_the_sessions_are_counted_from_one():
    from boresight.estimate.combine import combine_camera

    good = cam("pan", (0, 0, 0), np.eye(3) * 0.01)
    bad = {**good, "covariance_deg2": np.zeros((3, 3)).tolist()}
    with pytest.raises(InputError) as e:
        combine_camera([good, good, bad])
    assert str(e.value).startswith("session 3: camera 'pan'"), str(e.value)


@pytest.mark.parametrize("alpha", [0.0, 1.0, 1.5])
def test_alpha_outside_0_1_is_refused(alpha):
    cov = np.eye(3) * 0.01
    with pytest.raises(InputError) as e:
        combine_results([result("a", cam("pan", (0, 0, 0), cov)), result("b", cam("pan", (0, 0, 0), cov))], alpha)
    assert str(e.value) == f"--alpha: must be in (0, 1), got {alpha:g}"


def test_one_session_is_refused_in_these_words():
    with pytest.raises(InputError) as e:
        combine_results([result("a", cam("pan", (0, 0, 0), np.eye(3) * 0.01))])
    assert str(e.value) == "sessions: give at least two sessions to combine, got 1"


def test_cameras_in_the_first_sessions_order_and_each_session_against_the_others():
    cov = np.eye(3) * 0.01
    a = result("a", cam("ir", (1, 0, 0), cov), cam("pan", (0, 0, 0), cov))
    b = result("b", cam("pan", (0, 0, 0), cov), cam("ir", (1, 0, 0), cov))
    c = result("c", cam("ir", (1, 0, 0), cov), cam("pan", (0, 0, 0), cov))
    out = combine_results([a, b, c], 0.03)
    assert [x["id"] for x in out["cameras"]] == ["ir", "pan"] and out["sessions"] == ["a", "b", "c"]
    cons = out["consistency"]
    assert set(cons) == {"test", "level", "comparisons"} and cons["level"] == 0.03
    others = "the other 2 sessions combined"
    assert [(x["old"], x["new"]) for x in cons["comparisons"]] == [(others, "a"), (others, "b"), (others, "c")]
    assert all(x["moved"] == [] and x["level"] is None and isinstance(x["finding"], str) for x in cons["comparisons"])
    # identical sessions: every test's chi2 is 0, p 1, so the Bonferroni p-value of each session is 1
    assert [x["p_value"] for x in cons["comparisons"]] == pytest.approx([1.0, 1.0, 1.0])
    assert cons["test"].startswith("boresight.compare/3")
