"""The session report's wall time as a ratio to the solve of the same session, measured in one run (goal: a report
with its default Monte Carlo and posterior <= 4x ``solve``; a re-rendered report, its result.json reused, costs its
figures only), and ``batch --jobs 2`` against the same sessions reported one after another (goal <= 0.65x on 2
cores). Every case runs the command line in a fresh interpreter (``python -m boresight``: process start-up, the
notebook kernel's start and imports are part of the cost), the cases interleaved ``--repeat`` times; the least
time of each is kept (the machine may be shared: ratios within one run, the load average recorded). The CPU seconds
of each case (its processes and their kernels, user + system) are recorded too: on a loaded machine their ratio is
the steadier measure of the work done (the batch's gain is in wall time only).

Simulates two sessions of the paper preset (seeds 1 and 2) into a temporary folder unless session folders are
given. Writes ``benchmarks/out/report.json``.

    python benchmarks/bench_report.py [--repeat 3] [SESSION ...]

Measured (2 cores, nearly idle: load 0.6-1.4; two simulated paper sessions; least of 2 runs; issue 35):

| case | before (c86052d) | after (c33b046) |
|---|---|---|
| solve (same code both times) | 2.90 s | 4.01 s |
| report, default --mc 2000 and posterior | 27.01 s (27.5 s CPU) | 19.14 s (19.5 s CPU) |
| report again into its folder (result.json reused) | 26.63 s (solved again) | 15.31 s |
| two reports one after another | 51.10 s | 34.71 s |
| batch --jobs 2 of the two | 25.49 s | 20.26 s |
| report / solve, wall (CPU) | 9.32 (8.68) | 4.77 (4.51); 6.6 against the before run's solve |
| re-rendered report / solve | 9.19 | 3.82 |
| batch --jobs 2 / one after another | 0.50 | 0.58 |

The solve's least time differs by a second between the two runs for the same code (the machine is shared): the
after ratio against the before run's 2.90 s is 6.6, so the 4x goal is not met yet. What is left in a report is the
kernel's start and imports (~3 s), the solve, the twenty figures' drawing (~6 s, half of it matplotlib's
constrained layout) and the posterior's emcee import (scipy.stats, ~0.7 s).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

OUT = Path(__file__).resolve().parent / "out" / "report.json"
ROOT = Path(__file__).resolve().parents[1]
GOALS = {"report_over_solve": 4.0, "batch_jobs2_over_sequential": 0.65}


CPU = {}   # case -> CPU seconds (user + system) of the processes it ran, kernels included: the load-proof measure


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _run(*argv) -> float:
    """Wall seconds of ``python -m boresight ARGV`` (its CPU seconds added to CPU["last"])."""
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    c0, t0 = _cpu(), time.perf_counter()
    subprocess.run([sys.executable, "-m", "boresight", *map(str, argv)], check=True, env=env,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    CPU["last"] = CPU.get("last", 0.0) + _cpu() - c0
    return time.perf_counter() - t0


def _cases(sessions: list[Path], tmp: Path) -> dict:
    """name -> a function running that case once (fresh output folders: nothing reused unless the case says so)."""
    first = sessions[0]
    n = {"k": 0}

    def fresh(name):
        n["k"] += 1
        path = tmp / f"{name}-{n['k']}"
        shutil.rmtree(path, ignore_errors=True)
        return path

    rerender = tmp / "rerender"
    return {
        "solve": lambda: _run("solve", first, "--json", fresh("solve.json"), "--no-progress"),
        "report": lambda: _run("report", first, "--out", fresh("report"), "--quiet"),
        "report_rerender": lambda: _run("report", first, "--out", rerender, "--quiet"),
        "sequential_reports": lambda: sum(_run("report", s, "--out", fresh("seq"), "--quiet") for s in sessions),
        "batch_jobs2": lambda: _run("batch", *sessions, "--out", fresh("batch"), "--jobs", 2, "--quiet"),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sessions", nargs="*", help="session folders (default: two simulated paper sessions)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", default=str(OUT))
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench-report-") as tmp:
        tmp = Path(tmp)
        sessions = [Path(s).resolve() for s in args.sessions]
        if not sessions:
            from boresight.simulate import simulate_session
            for seed in (1, 2):
                simulate_session(tmp / f"paper-{seed}", preset="paper", seed=seed)
                sessions.append(tmp / f"paper-{seed}")
        cases = _cases(sessions, tmp)
        _run("report", sessions[0], "--out", tmp / "rerender", "--quiet")     # what report_rerender re-renders
        times, cpu = {name: [] for name in cases}, {name: [] for name in cases}
        load = [os.getloadavg()[0]]
        for k in range(args.repeat):
            for name, case in cases.items():
                CPU["last"] = 0.0
                times[name].append(case())
                cpu[name].append(CPU["last"])
                print(f"{k + 1}/{args.repeat} {name:20s} {times[name][-1]:6.2f} s wall {cpu[name][-1]:6.2f} s CPU",
                      flush=True)
            load.append(os.getloadavg()[0])
    best = {name: min(t) for name, t in times.items()}
    best_cpu = {name: min(t) for name, t in cpu.items()}
    ratios = {"report_over_solve": best["report"] / best["solve"],
              "report_rerender_over_solve": best["report_rerender"] / best["solve"],
              "batch_jobs2_over_sequential": best["batch_jobs2"] / best["sequential_reports"],
              "report_over_solve_cpu": best_cpu["report"] / best_cpu["solve"],
              "report_rerender_over_solve_cpu": best_cpu["report_rerender"] / best_cpu["solve"]}
    for name, r in ratios.items():
        goal = GOALS.get(name)
        print(f"{name:30s} {r:5.2f}" + (f"  (goal <= {goal}: {'OK' if r <= goal else 'NOT MET'})" if goal else ""))
    result = {"benchmark": "report", "sessions": [s.name for s in sessions], "times_s": times, "best_s": best,
              "cpu_s": cpu, "best_cpu_s": best_cpu, "ratios": ratios, "goals": GOALS, "load_average_1min": load,
              "cpus": os.cpu_count(),
              "machine": platform.processor() or platform.machine(), "python": platform.python_version()}
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
    return 0 if all(ratios[n] <= g for n, g in GOALS.items()) else 1


if __name__ == "__main__":
    raise SystemExit(main())
