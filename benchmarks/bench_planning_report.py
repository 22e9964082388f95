"""Wall time of the planning report (``boresight plan --report DIR``): papermill executes
notebooks/planning.ipynb (kernel start, 8 figures) and nbconvert renders planning.html. Goal: < 60 s on the
2-core machine. Runs the paper's visible camera (the notebook's defaults) ``--repeat`` times and prints
the times; writes ``benchmarks/out/planning_report.json``.

    python benchmarks/bench_planning_report.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
from pathlib import Path

from boresight.reports.planning_report import run_planning_report

OUT = Path(__file__).resolve().parent / "out" / "planning_report.json"
GOAL_S = 60.0
PARAMS = dict(hfov_deg=48.6, vfov_deg=37.6, ifov_deg=0.041, gps_sigma_mm=3.0, gps_ppm=1.0)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", default=str(OUT))
    args = ap.parse_args()
    times = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeat):
            t0 = time.perf_counter()
            html = run_planning_report(Path(tmp) / f"r{k}", PARAMS)
            times.append(time.perf_counter() - t0)
            size = html.stat().st_size
            print(f"planning report {k + 1}/{args.repeat}: {times[-1]:.2f} s ({size / 1e6:.2f} MB html)", flush=True)
    best, worst = min(times), max(times)
    print(f"planning report: best {best:.2f} s, worst {worst:.2f} s (goal < {GOAL_S:.0f} s): "
          f"{'OK' if worst < GOAL_S else 'TOO SLOW'}")
    result = {"benchmark": "planning_report", "times_s": times, "best_s": best, "worst_s": worst,
              "goal_s": GOAL_S, "html_bytes": size, "cpus": os.cpu_count(),
              "machine": platform.processor() or platform.machine(), "python": platform.python_version()}
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
    return 0 if worst < GOAL_S else 1


if __name__ == "__main__":
    raise SystemExit(main())
