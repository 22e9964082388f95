"""Wall-clock of the demo session's main jobs on this machine: the solve (goal < 10 s) and a
100,000-trial Monte Carlo of the whole procedure for every camera (goal < 10 s).

Simulates the paper preset (seed 1, as ``make demo``) into a temporary folder unless a session folder is
given as the first argument. Writes benchmarks/out/session.json.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

OUT = Path(__file__).resolve().parent / "out"


def main() -> None:
    from boresight.estimate.pipeline import solve_session
    from boresight.estimate.uncertainty import monte_carlo
    from boresight.simulate import simulate_session

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tmp) / "demo"
        if not (folder / "session.toml").exists():
            simulate_session(folder, preset="paper", seed=1)
        t0 = time.perf_counter()
        sol = solve_session(folder)
        t_solve = time.perf_counter() - t0
        t0 = time.perf_counter()
        n_trials = 100_000
        for cam in sol.cameras.values():
            monte_carlo(cam.observations, cam.M_cam_body, sol.session.errors, n_trials, seed=1)
        t_mc = time.perf_counter() - t0
    rows = {"solve_s": t_solve, "monte_carlo_100k_all_cameras_s": t_mc, "cameras": len(sol.cameras),
            "images": int(sum(len(c.points) for c in sol.cameras.values()))}
    print(f"solve of the demo session     {t_solve:6.2f} s   (goal < 10 s; {rows['images']} images)")
    print(f"Monte Carlo 100k x {rows['cameras']} cameras  {t_mc:6.2f} s   (goal < 10 s)")
    OUT.mkdir(exist_ok=True)
    (OUT / "session.json").write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
