"""`boresight compare`: the difference of two results against its closed form (hand-made result dicts with
known covariances), the false-alarm rate of an unmoved camera, the detection of a moved one, the CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest

from boresight.cli import main
from boresight.cli.common import load_result
from boresight.errors import InputError
from boresight.estimate.compare import SCHEMA, camera_difference, compare_results, format_compare

ANG = ("yaw", "pitch", "roll")


def cam(cid, ypr, cov):
    return {"id": cid, **{f"{a}_deg": float(v) for a, v in zip(ANG, ypr)},
            "covariance_deg2": np.asarray(cov, float).tolist()}


def result(name, *cams):
    return {"schema": "boresight.result/1", "session": name, "cameras": list(cams)}


C_OLD = np.diag([0.1, 0.08, 0.2]) ** 2
C_NEW = np.array([[0.012, 0.002, 0.0], [0.002, 0.009, -0.003], [0.0, -0.003, 0.05]])


def test_diagonal_closed_form():
    old = cam("pan", (-4.0, 0.1, -1.0), np.diag([0.03, 0.04, 0.12]) ** 2)
    new = cam("pan", (-3.9, 0.1, -0.6), np.diag([0.04, 0.03, 0.16]) ** 2)
    d = camera_difference(old, new)
    # sigma of each difference: sqrt(0.03^2 + 0.04^2) = 0.05 (yaw, pitch), sqrt(0.12^2 + 0.16^2) = 0.2 (roll)
    assert d["diff_deg"] == pytest.approx({"yaw": 0.1, "pitch": 0.0, "roll": 0.4}, abs=1e-12)
    assert d["sigma_deg"] == pytest.approx({"yaw": 0.05, "pitch": 0.05, "roll": 0.2})
    assert d["z"] == pytest.approx({"yaw": 2.0, "pitch": 0.0, "roll": 2.0}, abs=1e-9)
    assert d["chi2"] == pytest.approx(8.0)
    # chi-square with 3 dof: survival function 2 * phi(sqrt x) * sqrt(x) + erfc(sqrt(x/2))
    from math import erfc, exp, pi, sqrt
    x = 8.0
    assert d["p_value"] == pytest.approx(sqrt(2 * x / pi) * exp(-x / 2) + erfc(sqrt(x / 2)), rel=1e-9)
    assert d["moved"] is False                       # p = 0.046 > 0.01
    assert camera_difference(old, new, alpha=0.05)["moved"] is True


def test_correlated_covariances_are_added():
    d_true = np.array([0.05, -0.02, 0.1])
    old = cam("ir", (1.0, 0.3, -1.1), C_OLD)
    new = cam("ir", np.array([1.0, 0.3, -1.1]) + d_true, C_NEW)
    out = camera_difference(old, new)
    L = np.linalg.cholesky(C_OLD + C_NEW)             # whitened difference: chi2 = |L^-1 d|^2
    w = np.linalg.solve(L, d_true)
    assert out["chi2"] == pytest.approx(w @ w, rel=1e-9)
    assert [out["sigma_deg"][a] for a in ANG] == pytest.approx(np.sqrt(np.diag(C_OLD) + np.diag(C_NEW)))


def test_yaw_wraps_across_180():
    old = cam("aft", (179.9, 0, 0), np.eye(3) * 0.01)
    new = cam("aft", (-179.9, 0, 0), np.eye(3) * 0.01)
    assert camera_difference(old, new)["diff_deg"]["yaw"] == pytest.approx(0.2)


@pytest.mark.slow
def test_false_alarm_rate_and_detection():
    """An unmoved camera measured twice (errors drawn from the two covariances) is flagged at the rate alpha;
    a camera moved by 0.5 deg in yaw (about 3 sigma of the difference in each of many trials) is found."""
    rng = np.random.default_rng(7)
    n, alpha = 4000, 0.05
    e_old = rng.multivariate_normal(np.zeros(3), C_OLD, n)
    e_new = rng.multivariate_normal(np.zeros(3), C_NEW, n)
    truth = np.array([2.0, -1.0, 0.5])
    flags = [camera_difference(cam("c", truth + a, C_OLD), cam("c", truth + b, C_NEW), alpha)["moved"]
             for a, b in zip(e_old, e_new)]
    rate = np.mean(flags)
    assert abs(rate - alpha) < 4 * np.sqrt(alpha * (1 - alpha) / n), rate     # binomial 4-sigma band
    moved = truth + np.array([0.5, 0.0, 0.0])
    found = [camera_difference(cam("c", truth + a, C_OLD), cam("c", moved + b, C_NEW), 0.01)["moved"]
             for a, b in zip(e_old[:500], e_new[:500])]
    # yaw sigma of the difference is sqrt(0.01 + 0.012) = 0.148: 0.5 deg is 3.4 sigma; the 3-dof test at
    # alpha 0.01 (chi2 > 11.34) sees it in most trials (non-central chi2 with lambda = d^T C^-1 d)
    lam = np.array([0.5, 0, 0]) @ np.linalg.solve(C_OLD + C_NEW, np.array([0.5, 0, 0]))
    from scipy.stats import ncx2
    power = ncx2.sf(11.3449, 3, lam)
    assert abs(np.mean(found) - power) < 4 * np.sqrt(power * (1 - power) / 500)
    assert np.mean(found) > 0.6


def test_compare_results_schema_and_cameras_in_both():
    old = result("jan", cam("pan", (0, 0, 0), C_OLD), cam("ir", (1, 0, 0), C_OLD))
    new = result("mar", cam("colour", (0, 0, 0), C_NEW), cam("pan", (0.01, 0, 0), C_NEW))
    out = compare_results(old, new, alpha=0.02)
    assert out["schema"] == SCHEMA and out["old"] == "jan" and out["new"] == "mar" and out["alpha"] == 0.02
    assert [c["id"] for c in out["cameras"]] == ["pan"]
    assert set(out["cameras"][0]) == {"id", "moved", "diff_deg", "sigma_deg", "z", "fitted_deg", "detectable_deg",
                                      "evidence"}
    json.dumps(out, allow_nan=False)
    text = format_compare(out)
    assert "pan" in text and "not moved" in text
    with pytest.raises(InputError, match="--alpha"):
        compare_results(old, new, alpha=1.5)


def test_without_covariance_no_test():
    old, new = cam("pan", (0, 0, 0), C_OLD), cam("pan", (1, 0, 0), C_NEW)
    del new["covariance_deg2"]
    out = camera_difference(old, new)
    assert out["moved"] is None and out["chi2"] is None and out["diff_deg"]["yaw"] == pytest.approx(1.0)


def test_cli_compare_result_files(tmp_path, capsys):
    old = result("jan", cam("pan", (0, 0, 0), np.eye(3) * 0.01))
    new = result("mar", cam("pan", (0.5, 0, 0), np.eye(3) * 0.01))
    for name, r in (("old.json", old), ("new.json", new)):
        (tmp_path / name).write_text(json.dumps(r))
    out = tmp_path / "cmp.json"
    assert main(["compare", str(tmp_path / "old.json"), str(tmp_path / "new.json"), "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "MOVED" in printed and "pan" in printed
    data = json.loads(out.read_text())
    # z = 0.5 / sqrt(0.02) = 3.54; chi2 = 12.5 > 11.34 (alpha 0.01, 3 dof)
    assert data["cameras"][0]["z"]["yaw"] == pytest.approx(0.5 / np.sqrt(0.02))
    assert data["cameras"][0]["evidence"]["absolute"]["chi2"] == pytest.approx(12.5)
    assert data["cameras"][0]["moved"] is True and data["common"]["moved"] is None      # one camera: no common
    (tmp_path / "bad.json").write_text("{not json")
    assert main(["compare", str(tmp_path / "bad.json"), str(tmp_path / "new.json")]) == 2
    assert "bad.json: not a result.json" in capsys.readouterr().err
    with pytest.raises(InputError, match="neither a session folder"):
        load_result(tmp_path / "missing")


def test_cli_compare_session_folder_against_its_result(paper_session, paper_solution, tmp_path, capsys):
    """A session folder is solved first; the same session against its own result.json: no change, z = 0."""
    from boresight.estimate.serialise import write_result

    folder, _ = paper_session
    write_result(paper_solution, tmp_path / "result.json")
    out = tmp_path / "cmp.json"
    assert main(["compare", str(tmp_path / "result.json"), str(folder), "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert [c["id"] for c in data["cameras"]] == ["pan", "colour", "ir"]
    for c in data["cameras"]:
        a = c["evidence"]["absolute"]
        assert a["chi2"] == pytest.approx(0.0, abs=1e-12) and c["moved"] is False and a["p_value"] == pytest.approx(1.0)
        assert all(abs(v) < 1e-12 for v in c["diff_deg"].values())
    assert "not moved" in capsys.readouterr().out
