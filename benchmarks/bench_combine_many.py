"""`boresight combine` of many sessions (issue 30): linear in the sessions (each session against the combination
of the others, Holm over the sessions), not one pod test per pair (1000 sessions: 499 500 pairs).

Builds N result files (default 1000) from the demo's result.json (``--demo``, default
/work/baseline/demo-result.json, else reports/demo/result.json): the same pod, each camera's angles moved by an
error drawn from the demo's ``session_covariance_deg2`` (so the sessions agree: a consistent family), its
``M_cam_body`` and ``relative[]`` angles made to match; one more set with the colour camera's yaw moved by
+0.5 deg in one session. Times ``boresight combine`` through the command (reading every file included) on
1/10, 1/2 and all of them, and the library's consistency alone, and says which sessions are called moved.

    python benchmarks/bench_combine_many.py [--n 1000] [--demo FILE]

Writes benchmarks/out/bench_combine_many.json.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
ANG = ("yaw", "pitch", "roll")


def _demo(path) -> dict:
    for p in ([Path(path)] if path else [Path("/work/baseline/demo-result.json"), ROOT / "reports/demo/result.json"]):
        if p.is_file():
            return json.loads(p.read_text())
    sys.exit("no demo result.json: give --demo FILE (boresight solve sessions/demo --json FILE)")


def perturbed(demo: dict, e: np.ndarray, name: str, move: dict | None = None) -> dict:
    """The demo result with every camera's angles moved by ``e`` (3K, deg), plus ``move`` {id: (dy, dp, dr)}."""
    from boresight.estimate.compare import relative_angles
    from boresight.geometry.attitude import M321

    r = json.loads(json.dumps(demo))
    r["session"] = name
    ypr = {}
    for k, c in enumerate(r["cameras"]):
        v = np.array([c[f"{a}_deg"] for a in ANG]) + e[3 * k:3 * k + 3] + np.asarray((move or {}).get(c["id"],
                                                                                                     (0, 0, 0)))
        ypr[c["id"]] = v
        c.update({f"{a}_deg": float(x) for a, x in zip(ANG, v)}, M_cam_body=M321(*np.radians(v)).tolist())
    for rel in r.get("relative") or []:
        a = relative_angles(ypr[rel["from"]], ypr[rel["to"]])
        rel.update({f"{n}_deg": float(x) for n, x in zip(ANG, a)}, M_to_from=M321(*np.radians(a)).tolist())
    return r


def write_set(folder: Path, demo: dict, n: int, seed: int, move_one: bool) -> list[Path]:
    rng = np.random.default_rng(seed)
    S = np.array(demo["session_covariance_deg2"])
    paths = []
    for k in range(n):
        move = {"colour": (0.5, 0, 0)} if move_one and k == n // 2 else None
        p = folder / f"s{k:04d}.json"
        p.write_text(json.dumps(perturbed(demo, rng.multivariate_normal(np.zeros(len(S)), S), f"s{k:04d}", move)))
        paths.append(p)
    return paths


def run_cli(paths, out_json: Path) -> tuple[float, dict]:
    t0 = time.perf_counter()
    run = subprocess.run([sys.executable, "-m", "boresight", "combine", *map(str, paths), "--json", str(out_json)],
                         capture_output=True, text=True, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"},
                         timeout=1200)
    dt = time.perf_counter() - t0
    if run.returncode != 0:
        sys.exit(run.stderr)
    return dt, json.loads(out_json.read_text())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--demo")
    args = ap.parse_args(argv)
    demo = _demo(args.demo)
    out = {"n": args.n, "cli_s": {}, "moved_sessions": {}}
    with tempfile.TemporaryDirectory(prefix="bench-combine-") as tmp:
        tmp = Path(tmp)
        for label, move in (("same mounting", False), ("one session's colour yaw +0.5 deg", True)):
            folder = tmp / ("moved" if move else "same")
            folder.mkdir()
            paths = write_set(folder, demo, args.n, seed=7 if move else 3, move_one=move)
            sizes = sorted({max(2, args.n // 10), max(2, args.n // 2), args.n}) if not move else [args.n]
            for n in sizes:
                dt, cmb = run_cli(paths[:n], tmp / "c.json")
                out["cli_s"][f"{label}: {n}"] = round(dt, 2)
                moved = [(c["new"], c["moved"]) for c in cmb["consistency"]["comparisons"] if c["moved"]]
                out["moved_sessions"][f"{label}: {n}"] = moved
                print(f"{label}: combine of {n} result files {dt:.1f} s (the command, reading included); "
                      f"called moved: {moved or 'none'}", flush=True)
        results = [json.loads(p.read_text()) for p in sorted((tmp / "same").iterdir())]
    from boresight.estimate.combine import combine_results
    t0 = time.perf_counter()
    combine_results(results)
    out["library_s"] = round(time.perf_counter() - t0, 2)
    print(f"combine_results of {args.n} dicts (no reading): {out['library_s']:.1f} s")
    (HERE / "out").mkdir(exist_ok=True)
    (HERE / "out" / "bench_combine_many.json").write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
