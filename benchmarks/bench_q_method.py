"""Batched q-method throughput, side by side in one run, on ONE core.

Problems: random rotations, N = 15 unit vectors over a 48.6 x 37.6 deg field of view (the paper's visible
camera), 1 mrad noise. Compared: ``boresight.q_method`` (LAPACK-free, batched), the reference
``numpy.linalg.eigh`` of Davenport's K (batched) and ``scipy.spatial.transform.Rotation.align_vectors``
called in a Python loop. Prints a table with the ratios and writes ``benchmarks/out/q_method.json``.

    python benchmarks/bench_q_method.py [--problems 1000000] [--scipy-problems 5000]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"   # one core; set before numpy is imported (OPENBLAS_CORETYPE left alone)

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from boresight.estimate.qmethod import _q_method_eigh, q_method  # noqa: E402

OUT = Path(__file__).resolve().parent / "out" / "q_method.json"


def make_problems(n_problems, n_points=15, noise_rad=1e-3, seed=0):
    """(b_cam, r_body, M_true): b ~ M_true r over the visible camera's FOV, with noise."""
    rng = np.random.default_rng(seed)
    half_h, half_v = np.radians(48.6 / 2), np.radians(37.6 / 2)
    az = rng.uniform(-half_h, half_h, (n_problems, n_points))
    el = rng.uniform(-half_v, half_v, (n_problems, n_points))
    b = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), -np.sin(el)], -1)
    M = Rotation.random(n_problems, random_state=seed).as_matrix()
    r = np.einsum("kji,knj->kni", M, b)                       # r = M^T b
    b = b + noise_rad * rng.standard_normal(b.shape)
    b /= np.linalg.norm(b, axis=-1, keepdims=True)
    return b, r, M


def best_time(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def scipy_loop(b, r):
    return np.stack([Rotation.align_vectors(b[k], r[k])[0].as_matrix() for k in range(len(b))])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problems", type=int, default=1_000_000)
    ap.add_argument("--eigh-problems", type=int, default=200_000)
    ap.add_argument("--scipy-problems", type=int, default=5_000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", default=str(OUT))
    args = ap.parse_args(argv)

    b, r, M_true = make_problems(args.problems)
    q_method(b[:1000], r[:1000])                               # warm-up
    t_fast, M_fast = best_time(lambda: q_method(b, r), args.repeats)
    ne, ns = min(args.eigh_problems, args.problems), min(args.scipy_problems, args.problems)
    t_eigh, M_eigh = best_time(lambda: _q_method_eigh(b[:ne], r[:ne], None), args.repeats)
    t_scipy, M_scipy = best_time(lambda: scipy_loop(b[:ns], r[:ns]), 1)

    rows = [
        ("boresight.q_method (batched, no LAPACK)", args.problems, t_fast),
        ("eigh of Davenport K (batched)", ne, t_eigh),
        ("scipy Rotation.align_vectors loop", ns, t_scipy),
    ]
    rate = {name: n / t for name, n, t in rows}
    r_fast = rate[rows[0][0]]
    result = {
        "n_points": int(b.shape[-2]),
        "threads": 1,
        "machine": platform.processor() or platform.machine(),
        "numpy": np.__version__,
        "methods": [{"name": name, "problems": n, "seconds": t, "problems_per_s": n / t,
                     "speedup_of_q_method": r_fast / (n / t)} for name, n, t in rows],
        "max_abs_diff_vs_eigh": float(np.abs(M_fast[:ne] - M_eigh).max()),
        "max_abs_diff_vs_scipy": float(np.abs(M_fast[:ns] - M_scipy).max()),
        "max_abs_error_vs_truth": float(np.abs(M_fast - M_true).max()),
        "goals": {"problems_per_s_ge_1e6": r_fast >= 1e6,
                  "speedup_vs_scipy_loop_ge_100": r_fast / rate[rows[2][0]] >= 100},
    }

    print(f"q-method, N = {result['n_points']} vectors, 1 thread")
    print(f"{'method':42s} {'problems':>10s} {'seconds':>9s} {'problems/s':>12s} {'q_method x':>10s}")
    for m in result["methods"]:
        print(f"{m['name']:42s} {m['problems']:10d} {m['seconds']:9.3f} {m['problems_per_s']:12.4g} "
              f"{m['speedup_of_q_method']:10.1f}")
    print(f"max |M - M_eigh| = {result['max_abs_diff_vs_eigh']:.1e}, "
          f"max |M - M_scipy| = {result['max_abs_diff_vs_scipy']:.1e}")
    print("goals:", ", ".join(f"{k}: {'PASS' if v else 'FAIL'}" for k, v in result["goals"].items()))
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
    return result


if __name__ == "__main__":
    main()
