"""`boresight combine` of many sessions (issue 30): each session against the combination of the others, Holm
over the sessions; the number of pod comparisons linear in the sessions (it was one per pair), the
leave-one-out mean against the closed form, same-mounting sessions called moved in at most alpha of families,
a re-mounted one found and attributed."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chi2
from test_compare_pod import S, drawn

from boresight.estimate import compare
from boresight.estimate.combine import combine_results

ANG = ("yaw", "pitch", "roll")


def one_camera(name, ypr, var):
    return {"schema": "boresight.result/1", "session": name,
            "cameras": [{"id": "ir", **{f"{a}_deg": float(v) for a, v in zip(ANG, ypr)},
                         "covariance_deg2": np.diag(var).tolist()}]}


def test_the_comparisons_are_linear_in_the_sessions(monkeypatch):
    """Before: 40 sessions made 780 pod comparisons (every pair); now one per session (none re-run here)."""
    calls = []
    real = compare.compare_results
    monkeypatch.setattr(compare, "compare_results", lambda *a, **k: calls.append(1) or real(*a, **k))
    rng = np.random.default_rng(11)
    out = combine_results([drawn(f"s{k}", S, rng) for k in range(40)])
    assert len(calls) == 40 and len(out["consistency"]["comparisons"]) == 40


def test_each_session_against_the_inverse_variance_mean_of_the_others():
    # one camera, diagonal covariances: the others' mean per angle is sum(x / s^2) / sum(1 / s^2) over j != k,
    # its variance 1 / sum(1 / s^2); chi2 = sum (x_k - mean)^2 / (s_k^2 + var_rest), 3 dof, one test: p = sf
    x = np.array([[1.00, 0.30, -1.10], [1.05, 0.28, -1.00], [0.97, 0.33, -1.30], [1.02, 0.31, -1.12]])
    var = np.array([[0.03, 0.02, 0.10], [0.04, 0.03, 0.12], [0.02, 0.02, 0.08], [0.05, 0.04, 0.10]]) ** 2
    out = combine_results([one_camera(f"s{k}", x[k], var[k]) for k in range(4)], alpha=0.05)
    for k, c in enumerate(out["consistency"]["comparisons"]):
        others = [j for j in range(4) if j != k]
        w = 1 / var[others]
        mean, v_rest = (w * x[others]).sum(0) / w.sum(0), 1 / w.sum(0)
        q = float(((x[k] - mean) ** 2 / (var[k] + v_rest)).sum())
        assert c["new"] == f"s{k}" and c["old"] == "the other 3 sessions combined"
        assert c["p_value"] == pytest.approx(chi2.sf(q, 3), rel=2e-3)


def test_same_mounting_not_flagged_and_a_remount_found():
    rng = np.random.default_rng(5)
    errors = [rng.multivariate_normal(np.zeros(9), S) for _ in range(30)]
    out = combine_results([drawn(f"s{k}", S, None, e=e) for k, e in enumerate(errors)])
    assert not any(c["moved"] for c in out["consistency"]["comparisons"])
    assert all(c["consistent"] for c in out["cameras"])
    # the same 30 with session 17's colour camera re-mounted by +0.5 deg of yaw (hidden behind the AHRS bias in
    # its absolute angles, seen by its relative rotations: test_compare_pod)
    moved = [drawn(f"s{k}", S, None, e=e, move={"colour": (0.5, 0, 0)} if k == 17 else None)
             for k, e in enumerate(errors)]
    out = combine_results(moved)
    flagged = [(c["new"], c["moved"]) for c in out["consistency"]["comparisons"] if c["moved"]]
    # only s17; at its Holm level (0.01 / 30) this draw's colour->ir change is significant, pan->colour's
    # (p 4e-4) not: colour and ir are both marked (which of the two cannot be told from one pair)
    assert [f[0] for f in flagged] == ["s17"] and "colour" in flagged[0][1] and "pan" not in flagged[0][1]
    row = out["consistency"]["comparisons"][17]
    assert row["level"] == pytest.approx(0.01 / 30) and row["p_value"] < row["level"]
    assert {c["id"]: c["consistent"] for c in out["cameras"]}["colour"] is False


@pytest.mark.slow
def test_family_wise_false_alarm_rate_of_many_sessions_is_at_most_alpha():
    # 100 families of 5 same-mounting pod sessions at alpha 0.2: Holm over Bonferroni p-values is conservative,
    # so the rate of families with any session called moved is at most 0.2 (binomial sd 0.04 at 0.2)
    rng = np.random.default_rng(8)
    flagged = [any(c["moved"] for c in combine_results([drawn(f"s{k}", S, rng) for k in range(5)], alpha=0.2)[
        "consistency"]["comparisons"]) for _ in range(100)]
    assert np.mean(flagged) <= 0.2 + 2 * 0.04
