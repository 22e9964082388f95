"""Slips in watch's and advice's code that the rest of the suite let pass (issue 36's mutation run), each
pinned by a test that fails on it:

- a window marked used only when *all* its cameras' points are used (``watch.status``): a window whose
  point one camera rejected and another used is used;
- the done check dropped when ``--timeout`` runs out (``watch.run``): requirements met at the timeout exit 0;
- a log rewritten longer after a logger restart taken as grown (``watch.growing``, the prefix hash): the
  frame is the new file's rows, read by the session loader's own reader;
- the advised source size scaled by the variance ratio instead of its square root (``estimate.advice``): the
  advised size lies within the two-digit rounding below the size at which the re-solving propagation of the
  error model just meets the limit (found here by bisection).
"""

from __future__ import annotations

import io
import json
import re
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from boresight.estimate.align import error_model_weighting
from boresight.estimate.pipeline import solve_session
from boresight.estimate.predict import analytic_covariance
from boresight.estimate.serialise import result_dict
from boresight.estimate.verdict import with_requirements
from boresight.formats.session_files import read_ahrs
from boresight.formats.session_spec import RequirementsSpec
from boresight.simulate import simulate_session
from boresight.watch import run as watch_run
from boresight.watch.growing import AhrsLog
from boresight.watch.status import status_dict

# -- watch.status: a window is used when any camera uses its point -------------------------------------------

def _window(wid, images):
    return SimpleNamespace(id=wid, state="ready", reason=None, images=images)


def test_a_window_one_camera_used_and_another_rejected_is_used():
    pts = {
        "pan": pd.DataFrame({"acquisition": ["A01", "A02"], "used": [True, True], "reasons": [(), ()]}),
        "ir": pd.DataFrame({"acquisition": ["A01", "A02"], "used": [False, True], "reasons": [(), ()]}),
    }
    result = SimpleNamespace(cameras={cid: SimpleNamespace(points=df) for cid, df in pts.items()})
    acq = pd.DataFrame({"id": ["A01", "A02"], "used": [True, True], "reasons": [(), ()]})
    outcome = SimpleNamespace(acquisitions=acq, result=result, refused={}, data=None)
    snap = SimpleNamespace(windows=[_window("A01", {"pan": 1, "ir": 1}), _window("A02", {"pan": 1, "ir": 1})])
    windows = status_dict("s", snap, outcome, {}, RequirementsSpec(), ["pan", "ir"])["windows"]
    assert [w["used"] for w in windows] == [True, True]
    assert windows[0]["reason"].startswith("camera ir")       # the rejection is still said
    assert windows[1]["reason"] is None


# -- watch.run: met requirements at the timeout exit 0 -------------------------------------------------------

class _DoneWatcher:
    """A watcher whose every update says done (the requirement met)."""

    def __init__(self, *args, **kwargs):
        self.status = None

    def update(self):
        self.status = {"done": True}
        return self.status


def test_requirements_met_when_the_timeout_runs_out_exit_0(monkeypatch, tmp_path):
    monkeypatch.setattr(watch_run, "Watcher", _DoneWatcher)
    (tmp_path / "s").mkdir()
    (tmp_path / "s" / "session.toml").write_text("")
    t = iter(np.arange(0.0, 100.0, 10.0))
    code = watch_run.watch(tmp_path / "s", tmp_path / "o", until_done=False, timeout_s=5.0, echo=io.StringIO(),
                           sleep=lambda s: None, clock=lambda: float(next(t)))
    assert code is True                  # met: the CLI exits 0


# -- watch.growing: a log rewritten longer after a logger restart is parsed again ----------------------------

def _ahrs_rows(t0, n, heading):
    times = pd.date_range(t0, periods=n, freq="50ms")
    return "".join(f"{t.strftime('%Y-%m-%dT%H:%M:%S.%f')[:-3]},{heading + 0.001 * i:.4f},0.5000,-0.2500\n"
                   for i, t in enumerate(times))


def test_a_log_rewritten_longer_after_a_restart_is_read_again(tmp_path):
    path = tmp_path / "ahrs.csv"
    head = "time,heading_deg,pitch_deg,roll_deg\n"
    path.write_text(head + _ahrs_rows("2026-06-15T08:30:00", 20, 119.0))
    log = AhrsLog(path, "GPST", None)
    assert log.update() and len(log.frame) == 20
    # the logger restarted: a new file, longer, with other values from an earlier time
    new_text = head + _ahrs_rows("2026-06-15T08:29:00", 35, 45.0)
    path.write_text(new_text)
    log.update()
    want = read_ahrs(path, new_text.encode(), "GPST", None)
    assert len(log.frame) == len(want) == 35
    np.testing.assert_array_equal(log.frame["heading_deg"].to_numpy(), want["heading_deg"].to_numpy())
    np.testing.assert_array_equal(log.frame["time"].to_numpy(), want["time"].to_numpy())


# -- estimate.advice: the advised size of a source is the one that just passes --------------------------------

def _resolved_sigma_deg(obs, M):
    cov, _ = analytic_covariance(error_model_weighting(replace(obs, weights=None, information=None), M), M)
    return np.degrees(np.sqrt(np.diag(cov)))


def _scaled_target(obs, k):
    return replace(obs, target_cov_ecef_m2=obs.target_cov_ecef_m2 * k * k)


@pytest.fixture(scope="module")
def gps_bound(tmp_path_factory):
    """An IR session whose pitch 1-sigma is dominated by the target's RTK sigma (70 % of its variance)."""
    path = tmp_path_factory.mktemp("advice-teeth") / "ir"
    simulate_session(path, preset="paper", seed=5, camera_ids=("ir",), grid=(3, 2))
    sol = solve_session(path)
    return sol, sol.cameras["ir"]


def test_advised_source_size_just_passes(gps_bound):
    sol, cam = gps_bound
    obs, M = cam.observations, cam.M_cam_body
    budget = {s: v["pitch"] ** 2 for s, v in cam.uncertainty.error_budget_deg.items()}
    assert max(budget, key=budget.get) == "target_gps"
    limit = 0.8 * cam.uncertainty.sigma_deg["pitch"]
    sol = with_requirements(sol, sigma_deg=(5.0, limit, 5.0))
    check = {c["name"]: c for c in result_dict(sol)["cameras"][0]["verdict"]["checks"]}["sigma_pitch_deg"]
    action = next(a for a in check["advice"] if a["action"].startswith("target RTK"))
    now, new = map(float, re.search(r"([\d.]+) -> ([\d.]+)", action["action"]).groups())
    k = new / now
    # the exact scale at which the re-solving propagation meets the limit, by bisection (sigma rises with k)
    lo, hi = 0.0, 1.0
    for _ in range(30):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if _resolved_sigma_deg(_scaled_target(obs, mid), M)[1] <= limit else (lo, mid)
    assert _resolved_sigma_deg(_scaled_target(obs, k), M)[1] <= limit * 1.002
    # two significant digits rounded down lose at most 10 % (the shown sizes are rounded to 3 digits):
    # the variance ratio instead of its square root would give about k*^2 (0.49 here against k* 0.70)
    assert 0.88 * lo <= k <= lo * 1.01, (k, lo)


# -- watch waits for session.toml: started together with the loggers ---------------------------------------

def test_watch_waits_for_session_toml_then_watches(tmp_path):
    full = tmp_path / "full"
    simulate_session(full, preset="paper", seed=3, camera_ids=("ir",), grid=(3, 2))
    live = tmp_path / "live"
    calls = []

    def sleep(s):                       # the session appears at the third look
        calls.append(s)
        if len(calls) == 3:
            import shutil
            shutil.copytree(full, live)

    t = iter(np.arange(0.0, 1000.0, 1.0))
    echo = io.StringIO()
    code = watch_run.watch(live, tmp_path / "out", timeout_s=5.0, poll_s=0.5, echo=echo, sleep=sleep,
                           clock=lambda: float(next(t)))
    text = echo.getvalue()
    assert text.count("waiting:") == 1 and "session.toml is not there yet" in text
    assert code is False                # no requirement stated: never done, the timeout ends it (exit 3)
    status = json.loads((tmp_path / "out" / "status.json").read_text())
    assert [c["id"] for c in status["cameras"]] == ["ir"] and len(status["windows"]) == 6


def test_watch_timeout_while_waiting_for_session_toml(tmp_path):
    t = iter(np.arange(0.0, 1000.0, 1.0))
    echo = io.StringIO()
    code = watch_run.watch(tmp_path / "never", tmp_path / "out", timeout_s=3.0, echo=echo, sleep=lambda s: None,
                           clock=lambda: float(next(t)))
    assert code is False and "before" in echo.getvalue() and "session.toml appeared" in echo.getvalue()
    assert not (tmp_path / "out" / "status.json").exists()


# -- watch: one pod list of placements, each once with the cameras that see it; "repeat" said once ----------

def test_one_pod_list_of_placements_printed_once(tmp_path):
    folder = tmp_path / "s"
    simulate_session(folder, preset="paper", seed=4, camera_ids=("pan", "colour"), grid=(3, 2))
    echo = io.StringIO()
    w = watch_run.Watcher(folder, tmp_path / "out", echo=echo)
    status = w.update()
    assert not status["done"] and 1 <= len(status["next"]) <= 3
    for k, p in enumerate(status["next"]):
        assert set(p["cameras"]) == set(p["seen_by"])
        for cid in p["seen_by"]:                          # the same placement in that camera's own list
            mine = [q for q in next(c for c in status["cameras"] if c["id"] == cid)["next"]
                    if (q["x_m"], q["y_m"], q["z_m"]) == (p["x_m"], p["y_m"], p["z_m"])]
            assert len(mine) == 1 and mine[0]["distance_m"] == p["cameras"][cid]["distance_m"]
    every = {(q["x_m"], q["y_m"], q["z_m"]) for c in status["cameras"] for q in c["next"]}
    assert every == {(p["x_m"], p["y_m"], p["z_m"]) for p in status["next"]}
    lines = echo.getvalue().splitlines()
    assert sum(ln.strip().startswith("next ") for ln in lines) == len(status["next"])
    assert not any("next at" in ln for ln in lines)


def test_repeat_this_point_said_once():
    from boresight.estimate.reasons import reason
    from boresight.watch.status import advice
    text = advice([reason("ahrs_std", angle="heading", value=0.59, limit=0.2),
                   reason("rtk_sd", value_cm=5.0, limit_cm=2.0),
                   reason("target_moved", value_cm=5.0, limit_cm=2.0)])
    assert text.count("repeat this point") == 1 and text.endswith(" - repeat this point")
    assert "the aircraft moved during the window" in text and "wait for a better fix" in text


# -- watch: a camera not solvable yet counts the points it uses, as its refusal says --------------------------

def test_a_camera_not_solved_yet_counts_its_usable_points(tmp_path):
    full = tmp_path / "full"
    simulate_session(full, preset="paper", seed=3, camera_ids=("ir",), grid=(3, 2))
    import shutil
    shutil.copytree(full, tmp_path / "two")
    lines = (full / "acquisitions.csv").read_text().splitlines(keepends=True)
    (tmp_path / "two" / "acquisitions.csv").write_text("".join(lines[:3]))          # the header and 2 windows
    echo = io.StringIO()
    status = watch_run.Watcher(tmp_path / "two", tmp_path / "out", echo=echo).update()
    cam = status["cameras"][0]
    assert cam["sigma_deg"] is None and cam["n_used"] == 2
    assert cam["not_solved"].startswith("camera ir: only 2 usable points")
    assert "  ir: 2 points used, not solved yet: only 2 usable points" in echo.getvalue()


# -- watch: placements inside the hangar ----------------------------------------------------------------------

def test_watch_places_targets_inside_the_hangar(tmp_path):
    folder = tmp_path / "s"
    simulate_session(folder, preset="paper", seed=4, camera_ids=("pan",), grid=(3, 2))
    with open(folder / "session.toml", "a") as f:           # a low band: the upper part of the view unreachable
        f.write("\n[hangar]\nfloor_m = 1.5\ntarget_height_m = [0.3, 1.55]\nroom_m = 10.0\n")
    echo = io.StringIO()
    status = watch_run.Watcher(folder, tmp_path / "out", echo=echo).update()
    assert status["next"]
    ahrs = pd.read_csv(folder / "ahrs.csv")                  # the level frame, from the log itself
    from boresight.geometry.attitude import M321
    M = M321(np.radians(ahrs["heading_deg"].mean()), np.radians(ahrs["pitch_deg"].mean()),
             np.radians(ahrs["roll_deg"].mean())).T
    for p in status["next"]:
        ned = M @ np.array([p["x_m"], p["y_m"], p["z_m"]])
        assert 1.5 - ned[2] == pytest.approx(p["height_above_floor_m"], abs=0.01)
        assert 0.3 - 0.01 <= p["height_above_floor_m"] <= 1.55 + 0.01
    assert "m above the floor" in echo.getvalue()
