"""Hostile inputs (issue 19): the peak memory (max RSS, MB) and time of ``boresight compare OK BAD`` for every
hostile result file of tests/test_hostile_json.py plus the largest files accepted for reading (5 MB of tiny
numbers, strings, empty lists or objects), each in its own process; goal: every case refused (exit 2) under
400 MB. Writes benchmarks/out/hostile_inputs.json."""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))

# the child's peak resident memory (KiB) from /proc's VmHWM (getrusage's ru_maxrss is kept across execve: it
# would report this benchmark's own size when that is larger)
_RUN = ("import sys\nfrom boresight.cli import main\nrc = main(sys.argv[1:])\n"
        "print(rc, next(int(l.split()[1]) for l in open('/proc/self/status') if l.startswith('VmHWM:')))\n")


def _measure(argv) -> tuple[int, float, float]:
    t0 = time.perf_counter()
    env = dict(os.environ, PYTHONPATH=str(HERE.parent))
    out = subprocess.run([sys.executable, "-c", _RUN, *argv], capture_output=True, text=True, env=env, timeout=600)
    rc, kb = out.stdout.split()[-2:]
    return int(rc), int(kb) / 1000, time.perf_counter() - t0


def main() -> int:
    from test_hostile_json import CASES, _write, good

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        ok = tmp / "ok.json"
        ok.write_text(json.dumps(good()))
        rc, base_mb, _ = _measure(["compare", str(ok), str(ok)])
        files = {}
        for k, name in enumerate(CASES):
            files[name] = tmp / f"bad{k}.json"
            _write(files[name], CASES[name])
        from test_hostile_json import worst_file
        for item in ("0,", "0.5,", '"ab",', "[],", "{},", "[0],"):
            files[f"5 MB of {item}"] = tmp / f"worst{len(files)}.json"
            worst_file(files[f"5 MB of {item}"], item)
        for name, path in files.items():
            rc, mb, s = _measure(["compare", str(ok), str(path)])
            rows.append({"case": name, "exit": rc, "peak_mb": round(mb, 1), "seconds": round(s, 2)})
            print(f"{name:32s} exit {rc}  peak {mb:7.1f} MB  {s:6.2f} s", flush=True)
    peak = max(r["peak_mb"] for r in rows)
    summary = {"cases": len(rows), "all_refused": all(r["exit"] == 2 for r in rows), "peak_mb": peak,
               "good_file_peak_mb": round(base_mb, 1), "goal_mb": 400, "rows": rows,
               "children_maxrss_mb": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1000}
    (HERE / "out").mkdir(exist_ok=True)
    (HERE / "out" / "hostile_inputs.json").write_text(json.dumps(summary, indent=1) + "\n")
    print(f"{len(rows)} cases, all refused: {summary['all_refused']}, peak {peak:.1f} MB (a good file: "
          f"{base_mb:.1f} MB; goal < 400 MB)")
    return 0 if summary["all_refused"] and peak < 400 else 1


if __name__ == "__main__":
    sys.exit(main())
