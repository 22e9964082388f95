"""Peak memory of ``solve`` and ``watch`` on a 190 MB AHRS log (issue 30: inside the documented 200 MB limit,
the peak should be at most about 4x the file plus the libraries).

The demo session (``/work/baseline/demo``, else the paper preset simulated, or the folder given as the first
argument) is copied under a
temporary folder and its ``ahrs.csv`` extended, after the demo's own rows, by further 20 Hz rows (the demo's
angles again, times continuing) until it is 190 MB. ``boresight solve`` and ``boresight watch --timeout``
are each run in a child process (watch twice: on the whole file, and on its first half with the rest appended
while it runs); the peak resident memory of the child (``ru_maxrss`` of
``resource.getrusage(RUSAGE_CHILDREN)``, read in a fresh process per command) is reported beside the peak of
``python -c "import boresight.cli, numpy, pandas, scipy, cv2"`` (the libraries alone).

Usage: ``python benchmarks/bench_large_ahrs.py [DEMO] [--mb 190]``; nothing is written outside the
temporary folder (removed at the end) but ``benchmarks/out/large_ahrs.json``.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

_PEAK = ("import resource, subprocess, sys, time; t = time.perf_counter(); "
         "rc = subprocess.run(sys.argv[1:], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE).returncode; "
         "print(rc, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, time.perf_counter() - t)")


def build_large_ahrs(demo: Path, out: Path, mb: float) -> int:
    """Copy ``demo`` to ``out`` with its ahrs.csv extended to ``mb`` MB; returns the file's size in bytes."""
    shutil.copytree(demo, out)
    lines = (demo / "ahrs.csv").read_text().splitlines()
    rows = lines[1:]
    last = np.datetime64(rows[-1].split(",")[0], "ms")
    angles = [r.partition(",")[2] for r in rows]
    row_bytes = len(rows[0]) + 1
    n_more = int((mb * 1e6 - len("\n".join(lines)) - 1) // row_bytes)
    with open(out / "ahrs.csv", "a") as f:
        step, done = 200_000, 0
        while done < n_more:
            k = np.arange(done + 1, min(done + step, n_more) + 1)
            times = np.datetime_as_string(last + k * np.timedelta64(50, "ms"), unit="ms")
            f.write("".join(f"{t},{angles[i % len(angles)]}\n" for t, i in zip(times, k)))
            done += len(k)
    return (out / "ahrs.csv").stat().st_size


def peak(argv: list[str]) -> dict:
    """The exit code, peak RSS (MB) and wall time of ``argv`` run in a child of a fresh process."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    res = subprocess.run([sys.executable, "-c", _PEAK, *argv], capture_output=True, text=True, env=env, check=True)
    rc, kb, s = res.stdout.split()
    return {"exit": int(rc), "peak_mb": int(kb) / 1024, "wall_s": float(s)}


def _growing(sess: Path, tmp: Path, py: list[str]) -> dict:
    """``watch`` started on the session with the first half of its ahrs.csv, the rest appended (in 10 steps,
    one a second) while it runs: the log grows to its full size under watch."""
    data = (sess / "ahrs.csv").read_bytes()
    half = data.rfind(b"\n", 0, len(data) // 2) + 1
    grow = tmp / "growing"
    shutil.copytree(sess, grow, ignore=shutil.ignore_patterns("ahrs.csv"))
    (grow / "ahrs.csv").write_bytes(data[:half])

    def feed():
        time.sleep(15)
        step = (len(data) - half) // 10 + 1
        for k in range(half, len(data), step):
            with open(grow / "ahrs.csv", "ab") as f:
                f.write(data[k:k + step])
            time.sleep(1)

    t = threading.Thread(target=feed)
    t.start()
    try:
        return peak(py + ["watch", str(grow), "--out", str(tmp / "wg"), "--timeout", "60", "--poll-s", "1"])
    finally:
        t.join()


def main(argv: list[str]) -> int:
    mb = float(argv[argv.index("--mb") + 1]) if "--mb" in argv else 190.0
    args = [a for i, a in enumerate(argv) if a != "--mb" and (i == 0 or argv[i - 1] != "--mb")]
    demo = Path(args[0]) if args else Path("/work/baseline/demo")
    py = [sys.executable, "-m", "boresight"]
    with tempfile.TemporaryDirectory() as tmp:
        if not demo.is_dir():                  # not this machine's demo: the paper preset, as the demo is made
            from boresight.simulate import simulate_session
            demo = Path(tmp) / "demo"
            simulate_session(demo, preset="paper", seed=16)
        sess = Path(tmp) / "session"
        t = time.perf_counter()
        size = build_large_ahrs(demo, sess, mb)
        print(f"ahrs.csv {size / 1e6:.1f} MB built in {time.perf_counter() - t:.1f} s", flush=True)
        out = {"ahrs_mb": size / 1e6,
               "libraries": peak([sys.executable, "-c", "import boresight.cli, numpy, pandas, scipy, cv2"]),
               "solve": peak(py + ["solve", str(sess), "--json", str(Path(tmp) / "r.json")]),
               "watch": peak(py + ["watch", str(sess), "--out", str(Path(tmp) / "w"), "--timeout", "20",
                                   "--poll-s", "1"])}
        out["watch_growing"] = _growing(sess, Path(tmp), py)
    print(json.dumps(out, indent=1))
    (HERE / "out").mkdir(exist_ok=True)
    (HERE / "out" / "large_ahrs.json").write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
