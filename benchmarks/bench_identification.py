"""Target identification at scale (issue 10): simulated sessions of the paper's set-up with two target-like
distractors per image (one static, one moving), a lamp slightly brighter than the target, a pole, vignetting,
low contrast and IR hot spots (preset "cluttered"): the rate of wrong identifications over ~1000 images (goal
0) and the largest angle difference from the solve on perfect pixels (goal < 0.02 deg)."""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))


def main(n_sessions: int = 12) -> int:
    from test_identify import perfect, wrong_identifications

    from boresight.estimate.pipeline import solve_session
    from boresight.simulate import simulate_session

    wrong = images = 0
    worst = 0.0
    per_camera = {}
    t0 = time.process_time()
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(100, 100 + n_sessions):
            folder = Path(tmp) / f"s{seed}"
            truth = simulate_session(folder, preset="cluttered", seed=seed)
            result = solve_session(folder, uncertainty=False)
            w, n = wrong_identifications(result, truth)
            wrong, images = wrong + int(w), images + int(n)
            ref = solve_session(perfect(folder, truth, Path(tmp) / f"p{seed}"), uncertainty=False)
            for cid, cam in result.cameras.items():
                d = float(np.abs(np.subtract(cam.ypr_deg, ref.cameras[cid].ypr_deg)).max())
                worst = max(worst, d)
                per_camera.setdefault(cid, []).append(d)
            print(f"seed {seed}: {w} wrong of {n} images used; max |angle - perfect| "
                  f"{max(per_camera[c][-1] for c in per_camera):.4f} deg", flush=True)
    out = {"sessions": n_sessions, "images": images, "wrong": wrong, "max_angle_difference_deg": worst,
           "max_by_camera_deg": {c: max(v) for c, v in per_camera.items()},
           "cpu_s": time.process_time() - t0}
    print(json.dumps(out, indent=1))
    (HERE / "out").mkdir(exist_ok=True)
    (HERE / "out" / "bench_identification.json").write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(int(sys.argv[1]) if len(sys.argv) > 1 else 12))
