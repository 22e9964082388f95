"""CPU time of a whole ``boresight solve`` against the floor of reading the same images, and of target
extraction alone per image, on simulated sessions (paper and hard presets, or the folders given).

The project's goal (issue 23): the solve of a paper-sized session within 2 x (stretch 1.5 x) the CPU time of
reading its images with OpenCV plus importing numpy/scipy/pandas/cv2; the hard preset under 10 s of wall time
on 2 cores. Each preset is measured as simulated (no target size stated: every image searched at every
scale) and with ``[target] diameter_m`` stated (``state_diameter``: each first search looks for the disc
size the diameter gives at the RTK range).

    .venv/bin/python benchmarks/bench_read_vs_fit.py [SESSION ...]

Writes benchmarks/out/read_vs_fit.json.
"""

from __future__ import annotations

import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

OUT = Path(__file__).resolve().parent / "out"

_READ = """
import sys
import numpy, scipy, pandas, cv2
for p in sys.argv[1:]:
    cv2.imread(p, cv2.IMREAD_UNCHANGED)
"""


def _child_cpu(cmd):
    """(CPU s of the child process, user + system, and its wall s)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime), wall


def _images(folder):
    truth = json.loads((folder / "truth.json").read_text()) if (folder / "truth.json").exists() else None
    rows = []
    if truth:
        for acq in truth["acquisitions"]:
            for im in acq["images"].values():
                rows.append((folder / im["image"], im.get("radius_px")))
    else:
        rows = [(p, None) for p in sorted(folder.glob("images/*/*"))]
    return rows


def extraction(folder):
    """CPU ms per image of detect_target with no hint and with the true radius (the pipeline's usual call
    after its first image), the images read beforehand."""
    import cv2
    import numpy as np

    from boresight.image.target import detect_target
    imgs = [(cv2.imread(str(p), cv2.IMREAD_UNCHANGED), r) for p, r in _images(folder)]
    out = {}
    for label, use_r in (("no hint", False), ("expected radius", True)):
        t = time.process_time()
        for img, r in imgs:
            detect_target(img, expected_radius_px=r if use_r and r else None)
        out[label] = 1e3 * (time.process_time() - t) / max(len(imgs), 1)
    out["images"] = len(imgs)
    out["pixels_median"] = float(np.median([im.shape[0] * im.shape[1] for im, _ in imgs])) if imgs else 0.0
    return out


def measure(folder, repeats=3):
    """The floor and the solve, each the least of ``repeats`` runs taken in turn (a single run's CPU time varies
    by +-20 % with the page cache and the other core's work)."""
    paths = [str(p) for p, _ in _images(folder)]
    reads, solves = [], []
    for _ in range(repeats):
        reads.append(_child_cpu([sys.executable, "-c", _READ, *paths]))
        # ``python -m boresight``: the package on sys.path (PYTHONPATH, a worktree), as the console script would
        solves.append(_child_cpu([sys.executable, "-m", "boresight", "solve", str(folder)]))
    (read_cpu, _), (solve_cpu, solve_wall) = min(reads), min(solves)
    return dict(images=len(paths), read_and_import_cpu_s=read_cpu, solve_cpu_s=solve_cpu, solve_wall_s=solve_wall,
                ratio=solve_cpu / read_cpu, extraction_ms_per_image=extraction(folder))


def main():
    import compileall

    import boresight
    from boresight.simulate import simulate_session

    # the steady state of an installed package: its byte code written (pip does; a checkout run with
    # PYTHONDONTWRITEBYTECODE=1 would compile ~40 modules in every solve, 0.07 s of CPU)
    compileall.compile_dir(Path(boresight.__file__).parent, quiet=1)

    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        folders = [Path(a) for a in sys.argv[1:]]
        if not folders:
            for preset in ("paper", "hard"):
                for stated in (False, True):
                    f = Path(tmp) / (preset + ("+diameter" if stated else ""))
                    simulate_session(f, preset=preset, seed=1, state_diameter=stated)
                    folders.append(f)
        for f in folders:
            r = rows[f.name] = measure(f)
            e = r["extraction_ms_per_image"]
            print(f"{f.name:14s} {r['images']:3d} images: read+import {r['read_and_import_cpu_s']:5.2f} s CPU, solve "
                  f"{r['solve_cpu_s']:5.2f} s CPU ({r['ratio']:.2f} x; goal <= 2 x), {r['solve_wall_s']:5.2f} s wall; "
                  f"extraction {e['no hint']:.1f} ms/image without hints, {e['expected radius']:.1f} ms with the "
                  f"expected radius")
    OUT.mkdir(exist_ok=True)
    (OUT / "read_vs_fit.json").write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
