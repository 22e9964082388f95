"""Start-up time of the command line: ``boresight --help`` and ``boresight solve --help`` (goal < 0.5 s each;
the heavy libraries are imported only inside the sub-command that runs, boresight/cli/__init__.py). Each is
run ``--repeat`` times in a fresh interpreter (``python -m boresight``) and compared, in the same run, with a
bare ``python -c pass`` (the interpreter's own start) and with ``import numpy, scipy.spatial`` (what the old
parser paid). Writes ``benchmarks/out/cli_startup.json``.

    python benchmarks/bench_cli_startup.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

OUT = Path(__file__).resolve().parent / "out" / "cli_startup.json"
ROOT = Path(__file__).resolve().parents[1]
GOAL_S = 0.5
CASES = {
    "python -c pass": ["-c", "pass"],
    "boresight --help": ["-m", "boresight", "--help"],
    "boresight solve --help": ["-m", "boresight", "solve", "--help"],
    "import numpy, scipy.spatial": ["-c", "import numpy, scipy.spatial"],
}


def _time(argv: list[str], repeat: int) -> list[float]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, *argv], check=True, stdout=subprocess.DEVNULL, env=env)
        times.append(time.perf_counter() - t0)
    return times


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", default=str(OUT))
    args = ap.parse_args()
    rows = {}
    for name, argv in CASES.items():
        t = _time(argv, args.repeat)
        rows[name] = {"times_s": t, "best_s": min(t), "median_s": sorted(t)[len(t) // 2]}
        print(f"{name:30s} best {min(t):.3f} s  median {rows[name]['median_s']:.3f} s", flush=True)
    ok = all(rows[n]["median_s"] < GOAL_S for n in ("boresight --help", "boresight solve --help"))
    base = rows["python -c pass"]["median_s"]
    print(f"--help over a bare interpreter: {rows['boresight --help']['median_s'] / base:.1f}x; goal < {GOAL_S} s: "
          f"{'OK' if ok else 'TOO SLOW'}")
    result = {"benchmark": "cli_startup", "cases": rows, "goal_s": GOAL_S, "cpus": os.cpu_count(),
              "machine": platform.processor() or platform.machine(), "python": platform.python_version()}
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
