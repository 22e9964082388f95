"""`boresight compare`'s false-alarm rate (issue 20): two sessions of the same mounting must be called "moved"
in at most alpha of comparisons, over all the tests of the pod together (Holm).

1. Real solves: ``N_REAL`` small simulated sessions of the paper's pod (three cameras, a 3 x 2 grid each,
   independent seeds, the same mounting), solved; every pair compared (``N_REAL (N_REAL - 1) / 2`` pairs).
2. Estimates drawn from the solves' covariances: for each of ``N_DRAWN`` pairs two of those results, each
   camera's angles replaced by the truth plus an error drawn from its session's joint covariance
   (``session_covariance_deg2``), compared. The same draws with the colour camera's yaw moved by +0.5 deg in
   the new session give the detection rate; with IR yaw +0.6 and pan pitch -0.5 deg (colour untouched), how
   often exactly pan and IR are named, and how often colour is called moved.
3. The demo (paper, seed 16, the full grid): its ``detectable_deg`` against a session like it (the demo
   compared with itself: the sum of the two covariances is twice its own), and the issue's check (paper seed 5
   against the same seed with the colour yaw +0.5 deg: colour moved).

Writes benchmarks/out/bench_compare_false_alarm.json.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ALPHA = 0.01
N_REAL = 6
N_DRAWN = 1000
ANG = ("yaw", "pitch", "roll")


def _solve(folder, **sim):
    from boresight.estimate.pipeline import solve_session
    from boresight.estimate.serialise import result_dict
    from boresight.simulate import simulate_session

    truth = simulate_session(folder, **sim)
    return result_dict(solve_session(folder)), truth


def _drawn(result: dict, truth: dict, rng, move: dict | None = None) -> dict:
    """``result`` with its cameras' angles = truth (+ move) + a draw from session_covariance_deg2."""
    out = json.loads(json.dumps(result))
    S = np.asarray(result["session_covariance_deg2"], float)
    e = rng.multivariate_normal(np.zeros(len(S)), S)
    true = truth["cameras"]                                      # {camera id: its true mounting}
    for k, c in enumerate(out["cameras"]):
        d = (move or {}).get(c["id"], (0.0, 0.0, 0.0))
        for j, a in enumerate(ANG):
            c[f"{a}_deg"] = float(true[c["id"]][f"{a}_deg"] + d[j] + e[3 * k + j])
        c.pop("M_cam_body", None)
    return out


def _rate(k: int, n: int) -> dict:
    p = k / n
    return {"called_moved": k, "of": n, "rate": p, "binomial_sd": float(np.sqrt(max(p, 1 / n) * (1 - p) / n))}


def main() -> int:
    from boresight.estimate.compare import any_moved, compare_results

    t0 = time.process_time()
    out = {"alpha": ALPHA}
    with tempfile.TemporaryDirectory() as tmp:
        real = [_solve(Path(tmp) / f"s{seed}", preset="paper", seed=seed, grid=(3, 2))
                for seed in range(40, 40 + N_REAL)]
        pairs = [(i, j) for i in range(N_REAL) for j in range(i + 1, N_REAL)]
        k = sum(any_moved(compare_results(real[i][0], real[j][0], ALPHA)) for i, j in pairs)
        out["real_solves"] = {"sessions": N_REAL, **_rate(k, len(pairs))}
        print(f"real solves: {k} of {len(pairs)} same-mounting pairs called moved", flush=True)

        rng = np.random.default_rng(20)
        false, found, exact, colour_called = 0, 0, 0, 0
        for _ in range(N_DRAWN):
            i, j = rng.choice(N_REAL, 2, replace=False)
            old = _drawn(*real[i], rng)
            e_new = rng.bit_generator.state
            new = _drawn(*real[j], rng)
            rng.bit_generator.state = e_new                    # the same draw, the colour camera moved
            moved = _drawn(*real[j], rng, move={"colour": (0.5, 0.0, 0.0)})
            rng.bit_generator.state = e_new                    # the same draw, IR yaw +0.6 and pan pitch -0.5
            two = _drawn(*real[j], rng, move={"ir": (0.6, 0.0, 0.0), "pan": (0.0, -0.5, 0.0)})
            false += any_moved(compare_results(old, new, ALPHA))
            cmp = compare_results(old, moved, ALPHA)
            found += next(c for c in cmp["cameras"] if c["id"] == "colour")["moved"] is True
            verdicts = {c["id"]: c["moved"] for c in compare_results(old, two, ALPHA)["cameras"]}
            exact += verdicts == {"pan": True, "colour": False, "ir": True}
            colour_called += verdicts["colour"] is True
        out["drawn_from_covariances"] = {"pairs": N_DRAWN, **_rate(false, N_DRAWN),
                                         "colour_yaw_0.5_deg_detected": _rate(found, N_DRAWN),
                                         "two_of_three_named_exactly": _rate(exact, N_DRAWN),
                                         "two_of_three_colour_called_moved": _rate(colour_called, N_DRAWN)}
        print(f"drawn: {false} of {N_DRAWN} called moved; colour +0.5 deg yaw found in {found}; IR yaw +0.6 and "
              f"pan pitch -0.5 named exactly in {exact}, colour called moved in {colour_called}", flush=True)

        demo, _ = _solve(Path(tmp) / "demo", preset="paper", seed=16)
        cmp = compare_results(demo, demo, ALPHA)
        out["demo_detectable_deg"] = {c["id"]: c["detectable_deg"] for c in cmp["cameras"]}
        s5, _ = _solve(Path(tmp) / "s5", preset="paper", seed=5)
        s5m, _ = _solve(Path(tmp) / "s5m", preset="paper", seed=5, move={"colour": (0.5, 0.0, 0.0)})
        cmp = compare_results(s5, s5m, ALPHA)
        out["seed5_colour_yaw_0.5"] = {"moved": {c["id"]: c["moved"] for c in cmp["cameras"]},
                                       "finding": cmp["finding"]}
    out["cpu_s"] = time.process_time() - t0
    print(json.dumps(out, indent=1))
    (HERE / "out").mkdir(exist_ok=True)
    (HERE / "out" / "bench_compare_false_alarm.json").write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
