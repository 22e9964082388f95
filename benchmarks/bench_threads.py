"""BLAS threads under load: the CPU time of a solve with the libraries' default thread pools against one thread,
while a second solve runs beside it (issue 10: "the default thread pool makes a solve 3-4x slower in CPU time
under load"). Prints the ratio default / one-thread; the goal is <= 1.2 (the solve limits itself to one)."""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
CHILD = """
import resource, sys, time
from boresight.estimate.pipeline import solve_session
threads = None if sys.argv[2] == "default" else 1
solve_session(sys.argv[1], threads=threads, uncertainty=True)
r = resource.getrusage(resource.RUSAGE_SELF)
print(r.ru_utime + r.ru_stime)
"""


def cpu_of_pair(folder: str, mode: str) -> float:
    """CPU seconds of one solve while an identical one runs beside it (both in ``mode``)."""
    procs = [subprocess.Popen([sys.executable, "-c", CHILD, folder, mode], stdout=subprocess.PIPE, text=True)
             for _ in range(2)]
    return max(float(p.communicate()[0].strip().splitlines()[-1]) for p in procs)


def main() -> int:
    from boresight.simulate import simulate_session

    with tempfile.TemporaryDirectory() as tmp:
        folder = str(Path(tmp) / "paper")
        simulate_session(folder, preset="paper", seed=1)
        one = cpu_of_pair(folder, "one")
        default = cpu_of_pair(folder, "default")
    out = {"cpu_s_one_thread": one, "cpu_s_default_threads": default, "ratio_default_over_one": default / one}
    print(json.dumps(out, indent=1))
    (HERE / "out").mkdir(exist_ok=True)
    (HERE / "out" / "bench_threads.json").write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
