"""``boresight watch`` keeping up (issue 25): on the paper preset (38 windows, 3 cameras) the update after a
new window -- its rows and images added to a folder already watched -- takes under 2 s (goal), measured for
the last five windows one by one, beside a cold ``solve_session`` of the complete folder in the same run
(the ratio is the figure that travels between machines). Also checks that the final status equals the solve."""

from __future__ import annotations

import io
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main(last: int = 5) -> int:
    from boresight.estimate.pipeline import solve_session
    from boresight.estimate.serialise import result_dict
    from boresight.simulate import simulate_session
    from boresight.watch.run import Watcher

    with tempfile.TemporaryDirectory() as tmp:
        full, live = Path(tmp) / "full", Path(tmp) / "live"
        simulate_session(full, preset="paper", seed=0)
        shutil.copytree(full, live)
        rows = (full / "acquisitions.csv").read_text().splitlines(keepends=True)
        (live / "acquisitions.csv").write_text("".join(rows[:len(rows) - last]))
        w = Watcher(live, Path(tmp) / "out", {"sigma_deg": (0.1, 0.1, 0.1)}, echo=io.StringIO())
        t = time.perf_counter()
        w.update()
        first_s = time.perf_counter() - t
        updates = []
        for row in rows[len(rows) - last:]:
            with open(live / "acquisitions.csv", "a") as f:
                f.write(row)
            w.update()
            updates.append(dict(w.timings))
            print(f"window {row.split(',')[0]}: update {w.timings['total_s']:.2f} s "
                  f"({', '.join(f'{k} {v:.2f}' for k, v in w.timings.items() if k != 'total_s')})", flush=True)
        t, c = time.perf_counter(), time.process_time()
        ref = result_dict(solve_session(live))
        solve_s, solve_cpu_s = time.perf_counter() - t, time.process_time() - c
        angles = ("yaw_deg", "pitch_deg", "roll_deg")
        same = (all(a["sigma_deg"] == b["sigma_deg"] for a, b in zip(ref["cameras"], w.status["cameras"]))
                and all(all(a[k] == b[k] for k in angles) for a, b in zip(ref["cameras"], w.outcome.data["cameras"])))
    worst = max(u["total_s"] for u in updates)
    worst_cpu = max(u["cpu_s"] for u in updates)
    # on a shared machine the wall time counts the other jobs' time too; the CPU time of this process (its
    # linear algebra and OpenCV limited to one thread) is what an idle 2-core machine takes
    out = {"windows": len(rows) - 1, "first_update_s": first_s, "updates": updates, "max_update_s": worst,
           "max_update_cpu_s": worst_cpu, "goal_s": 2.0, "meets_goal_wall": worst < 2.0,
           "meets_goal_cpu": worst_cpu < 2.0, "cold_solve_s": solve_s, "cold_solve_cpu_s": solve_cpu_s,
           "update_over_cold_solve": worst / solve_s,
           "final_status_equals_solve": same, "load_average": os.getloadavg()}
    print(json.dumps(out, indent=1))
    (HERE / "out").mkdir(exist_ok=True)
    (HERE / "out" / "bench_watch.json").write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(int(sys.argv[1]) if len(sys.argv) > 1 else 5))
