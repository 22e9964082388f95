"""boresight watch: a simulated IR session fed into a folder step by step (half-written lines and images
included) reaches ``done`` at the window where the data first meet the requirement (found by solving
each prefix of the session independently), its final status equals the solve of the folder, and its
suggested next point, added as a real window (rendered from the simulator's truth), lowers the sigma as
predicted."""

from __future__ import annotations

import io
import json
import shutil
import subprocess
import tempfile
from pathlib import Path

import cv2
import numpy as np
import pytest

from boresight.errors import InputError
from boresight.estimate.pipeline import solve_session
from boresight.estimate.serialise import result_dict
from boresight.formats.rtklib import read_pos, write_pos
from boresight.geometry.attitude import M321
from boresight.geometry.camera import Intrinsics
from boresight.geometry.geodesy import M_ned_ecef, ecef_to_geodetic
from boresight.image.render import render_target_image
from boresight.simulate import simulate_session
from boresight.simulate.draw import true_pixel
from boresight.simulate.live import LiveSession
from boresight.watch.predict import next_placements
from boresight.watch.run import Watcher, watch

ANGLES = ("yaw", "pitch", "roll")


def _prefix_folder(full: Path, out: Path, k: int) -> Path:
    """A copy of ``full`` whose acquisitions.csv keeps its first ``k`` rows."""
    shutil.copytree(full, out)
    lines = (full / "acquisitions.csv").read_text().splitlines(keepends=True)
    (out / "acquisitions.csv").write_text("".join(lines[:k + 1]))
    return out


@pytest.fixture(scope="module")
def fed(tmp_path_factory):
    """The session fed step by step into a live folder, watched after each step."""
    root = tmp_path_factory.mktemp("watch")
    full = root / "full"
    truth = simulate_session(full, preset="paper", seed=3, camera_ids=("ir",), grid=(3, 2))
    n = len(truth["acquisitions"])
    # the requirement: between the sigma of the 4- and 5-window prefixes (solved independently)
    ref = {k: result_dict(solve_session(_prefix_folder(full, root / f"prefix{k}", k)))["cameras"][0]["sigma_deg"]
           for k in (4, 5)}
    req = tuple(float(np.sqrt(ref[4][a] * ref[5][a])) if ref[4][a] > ref[5][a] * 1.001 else ref[5][a] * 1.001
                for a in ANGLES)
    first = next(k for k in (4, 5) if all(ref[k][a] <= r for a, r in zip(ANGLES, req)))
    live = root / "live"
    feed = LiveSession(full, live)
    feed.begin()
    w = Watcher(live, root / "out", {"sigma_deg": req}, grace_s=1e9, echo=io.StringIO())
    ends = [np.datetime64(a["end"], "ns") for a in truth["acquisitions"]]
    steps = set(np.arange(feed.first_time, feed.last_time + np.timedelta64(5, "s"), np.timedelta64(5, "s")))
    for e in ends:
        steps |= {e + np.timedelta64(600, "ms"), e + np.timedelta64(1200, "ms")}
    done_at, waited, partial = None, False, False
    for t in sorted(steps):
        more = feed.advance(t)
        partial |= not any((live / f).read_bytes().endswith(b"\n") for f in ("ahrs.csv", "gnss/target.pos"))
        status = w.update() or w.status
        waited |= any(win.state == "waiting" for win in w.snapshot.windows)
        if done_at is None and status is not None and status["done"]:
            done_at = len(status["windows"])
        if not more:
            break
    feed.advance(feed.last_time + np.timedelta64(10, "s"))
    w.update()
    return dict(root=root, full=full, live=live, truth=truth, n=n, req=req, first=first, done_at=done_at,
                waited=waited, partial=partial, watcher=w)


@pytest.mark.slow  # end to end: several solves (make test-fast deselects it)
def test_done_at_the_first_window_meeting_the_requirement(fed):
    assert fed["partial"] and fed["waited"]   # half-written AHRS lines, RTK epochs and images seen, and waited for
    assert fed["done_at"] == fed["first"]
    status = json.loads((fed["root"] / "out" / "status.json").read_text())
    assert status["schema"] == "boresight.watch/1" and status["done"] is True
    assert set(status) == {"schema", "session", "updated", "done", "why", "windows", "cameras", "next"}
    assert [win["id"] for win in status["windows"]] == [a["id"] for a in fed["truth"]["acquisitions"]]
    assert all(win["used"] for win in status["windows"])
    cam = status["cameras"][0]
    assert set(cam) == {"id", "n_used", "not_solved", "sigma_deg", "verdict", "next"}
    assert cam["n_used"] == fed["n"] and cam["verdict"]["pass"] is True


def test_final_status_equals_the_solve(fed):
    ref = result_dict(solve_session(fed["live"]))["cameras"][0]
    status = fed["watcher"].status["cameras"][0]
    got = fed["watcher"].outcome.data["cameras"][0]
    assert status["sigma_deg"] == ref["sigma_deg"]
    assert (got["yaw_deg"], got["pitch_deg"], got["roll_deg"]) == (ref["yaw_deg"], ref["pitch_deg"], ref["roll_deg"])


def test_restarted_watch_rebuilds_the_same_status_and_ends_done(fed, tmp_path):
    done = watch(fed["live"], tmp_path / "again", until_done=True, timeout_s=60, overrides={"sigma_deg": fed["req"]},
                 echo=None, sleep=lambda s: None)
    assert done is True
    again = json.loads((tmp_path / "again" / "status.json").read_text())
    before = fed["watcher"].status
    assert again["windows"] == before["windows"]
    assert again["cameras"] == before["cameras"]


def _append_window(folder: Path, truth: dict, target_true_ecef: np.ndarray, acq_id: str, after_s: int = 60) -> None:
    """A new acquisition ``after_s`` after the truth's last one with the target at ``target_true_ecef``: the AHRS
    samples and the RTK epochs (their errors about the true target) of the first window, shifted in time and place,
    and the IR image rendered at the target's true pixel."""
    a0 = truth["acquisitions"][0]
    start0, end0 = np.datetime64(a0["start"], "ns"), np.datetime64(a0["end"], "ns")
    last_end = np.datetime64(truth["acquisitions"][-1]["end"], "ns")
    shift = last_end + np.timedelta64(after_s, "s") - start0
    lines = (folder / "ahrs.csv").read_text().splitlines()
    rows = [ln for ln in lines[1:] if start0 <= np.datetime64(ln.split(",")[0], "ns") <= end0]
    with open(folder / "ahrs.csv", "a") as f:
        for ln in rows:
            t, rest = ln.split(",", 1)
            f.write(str(np.datetime64(t, "ns") + shift)[:23] + "," + rest + "\n")
    pos = read_pos(folder / "gnss" / "target.pos")
    e = pos.epochs
    sel = ((e["time"] >= start0) & (e["time"] <= end0)).to_numpy()
    xyz = e[["x_m", "y_m", "z_m"]].to_numpy()[sel] - np.array(a0["target_ecef_m"]) + target_true_ecef
    tmp = folder.parent / "chunk.pos"
    write_pos(tmp, e["time"].to_numpy()[sel] + shift, xyz, e["Q"].to_numpy()[sel], e["ns"].to_numpy()[sel],
              pos.cov_ecef_m2[sel], time_scale=truth["time_scale"], age_s=1.0, ratio=e["ratio"].to_numpy()[sel])
    with open(folder / "gnss" / "target.pos", "a") as f:
        f.writelines(ln for ln in tmp.read_text().splitlines(keepends=True) if not ln.startswith("%"))
    cam = truth["cameras"]["ir"]
    i = cam["intrinsics"]
    intr = Intrinsics(i["width"], i["height"], np.array(i["K"]), np.array(i["dist"]))
    att = truth["attitude_true_deg"]
    cam_ecef = np.array(cam["position_ecef_m"])
    uv = true_pixel(target_true_ecef, cam_ecef, np.radians([att["heading"], att["pitch"], att["roll"]]),
                    np.array(cam["M_cam_body"]), intr)[0]
    r = intr.K[0, 0] * 0.15 / 2 / np.linalg.norm(target_true_ecef - cam_ecef)
    img = render_target_image(i["width"], i["height"], uv, r, kind="ir16", rng=7)
    cv2.imwrite(str(folder / "images" / "ir" / f"{acq_id}.png"), img)
    t0, t1 = (str(t + shift)[:23] for t in (start0, end0))
    with open(folder / "acquisitions.csv", "a") as f:
        f.write(f"{acq_id},{t0},{t1},images/ir/{acq_id}.png\n")


def test_suggested_point_lowers_the_sigma_as_predicted(fed):
    w = fed["watcher"]
    status = w.status["cameras"][0]
    assert w.status["done"] and w.status["next"] == [] and status["next"] == []     # none once done
    nxt = next_placements(w.snapshot.session, w.outcome.result, n_next=3, requirement_deg=fed["req"])[0]["ir"][0]
    assert nxt["seen_by"] == ["ir"]
    # the placement back into ECEF from the truth: body axes from the (only) camera's centre
    t = fed["truth"]
    att = t["attitude_true_deg"]
    cam_ecef = np.array(t["cameras"]["ir"]["position_ecef_m"])
    lat, lon, _ = ecef_to_geodetic(cam_ecef)
    M_ecef_body = (M321(*np.radians([att["heading"], att["pitch"], att["roll"]])) @ M_ned_ecef(lat, lon)).T
    p = np.array([nxt["x_m"], nxt["y_m"], nxt["z_m"]])
    assert np.linalg.norm(p) == pytest.approx(nxt["distance_m"], rel=1e-6)
    folder = fed["root"] / "plus-next"
    shutil.copytree(fed["live"], folder)
    _append_window(folder, t, cam_ecef + M_ecef_body @ p, "N01")
    after = result_dict(solve_session(folder))["cameras"][0]
    assert after["n_used"] == status["n_used"] + 1
    before = status["sigma_deg"]
    worst = max(ANGLES, key=lambda a: before[a] / fed["req"][ANGLES.index(a)])
    assert after["sigma_deg"][worst] < before[worst]
    for a in ANGLES:
        assert after["sigma_deg"][a] == pytest.approx(nxt["sigma_after_deg"][a], rel=0.15)


def test_three_placements_each_with_the_earlier_ones(fed):
    """Each placement's ``sigma_after_deg`` counts the earlier picks: three picks, the sigma never rising, and
    the last equal to the solve of the folder with the three windows added (rendered from the truth)."""
    w, t = fed["watcher"], fed["truth"]
    picks = next_placements(w.snapshot.session, w.outcome.result, n_next=3, requirement_deg=None)[0]["ir"]
    assert len(picks) == 3
    for a in ANGLES:
        s = [p["sigma_after_deg"][a] for p in picks]
        assert s[0] >= s[1] >= s[2] and s[0] > s[2]
    att = t["attitude_true_deg"]
    cam_ecef = np.array(t["cameras"]["ir"]["position_ecef_m"])
    lat, lon, _ = ecef_to_geodetic(cam_ecef)
    M_ecef_body = (M321(*np.radians([att["heading"], att["pitch"], att["roll"]])) @ M_ned_ecef(lat, lon)).T
    folder = fed["root"] / "plus-three"
    shutil.copytree(fed["live"], folder)
    for k, p in enumerate(picks):
        _append_window(folder, t, cam_ecef + M_ecef_body @ np.array([p["x_m"], p["y_m"], p["z_m"]]), f"N{k + 1:02d}",
                       after_s=60 * (k + 1))
    after = result_dict(solve_session(folder))["cameras"][0]
    assert after["n_used"] == w.status["cameras"][0]["n_used"] + 3
    for a in ANGLES:
        assert after["sigma_deg"][a] == pytest.approx(picks[-1]["sigma_after_deg"][a], rel=0.05)


def test_a_camera_not_solvable_yet_gets_placements_that_make_it_solvable(fed, tmp_path):
    """Three windows on one line (the collinear refusal): watch offers placements, and the folder with the
    first of them added (rendered from the truth) solves."""
    t = fed["truth"]
    folder = _prefix_folder(fed["full"], tmp_path / "line", 3)
    w = Watcher(folder, tmp_path / "out", echo=None)
    status = w.update()
    cam = status["cameras"][0]
    assert cam["sigma_deg"] is None and "collinear" in cam["not_solved"] and cam["n_used"] == 3
    assert len(status["next"]) == 3 and status["next"][0]["seen_by"] == ["ir"]
    att = t["attitude_true_deg"]
    cam_ecef = np.array(t["cameras"]["ir"]["position_ecef_m"])
    lat, lon, _ = ecef_to_geodetic(cam_ecef)
    M_ecef_body = (M321(*np.radians([att["heading"], att["pitch"], att["roll"]])) @ M_ned_ecef(lat, lon)).T
    p = status["next"][0]
    _append_window(folder, t, cam_ecef + M_ecef_body @ np.array([p["x_m"], p["y_m"], p["z_m"]]), "N01")
    after = result_dict(solve_session(folder))["cameras"][0]
    assert after["n_used"] == 4


def test_index_html_in_headless_chromium(fed):
    from boresight.reports.pdf import chromium_command, find_chromium
    chromium = find_chromium()
    if chromium is None:
        pytest.skip("chromium not installed")
    page = fed["root"] / "out" / "index.html"
    with tempfile.TemporaryDirectory(prefix="boresight-chromium-") as profile:
        dom = subprocess.run(chromium_command(chromium, profile) + ["--dump-dom", "--virtual-time-budget=2000",
                                                                      page.as_uri()],
                             capture_output=True, text=True, timeout=120).stdout
    assert dom.count('<svg class="figure"') == 1
    assert 'id="done" class="done">done:' in dom
    assert dom.count('class="used"') >= fed["n"]                 # the points used, and the windows' rows
    assert "http://" not in dom.replace('xmlns="http://www.w3.org/2000/svg"', "")   # nothing to fetch


def test_timeout_ends_not_done_without_requirement_and_refuses_output_inside(fed, tmp_path):
    out = io.StringIO()
    ticks = iter(range(100))
    done = watch(fed["live"], tmp_path / "o", until_done=True, timeout_s=2, poll_s=1, echo=out,
                 sleep=lambda s: None, clock=lambda: float(next(ticks)))
    assert done is False
    status = json.loads((tmp_path / "o" / "status.json").read_text())
    assert status["done"] is False and "no requirement stated" in status["why"]
    with pytest.raises(InputError, match="--out"):
        watch(fed["live"], fed["live"] / "watch-out", poll_s=1, echo=None)


def test_rejections_say_what_to_do(tmp_path):
    folder = tmp_path / "s"
    simulate_session(folder, preset="paper", seed=3, camera_ids=("ir",), grid=(3, 2),
                     faults={"ahrs_disturbed": ("T02",)})
    png = folder / "images" / "ir" / "T05.png"
    png.write_bytes(png.read_bytes()[:200])                  # a recorder that stopped half-way
    clock = iter([0.0, 100.0, 200.0, 300.0])
    w = Watcher(folder, tmp_path / "out", grace_s=30.0, echo=None, clock=lambda: next(clock))
    (folder / "pixels.csv").write_text("acquisition,camera,u_px,v_px\nT99,ir,100,100\n")   # a window not in yet
    first = {win["id"]: win for win in w.update()["windows"]}
    assert any("'T99' is not an acquisition id" in n and "pixels.csv not used" in n for n in w.snapshot.notes)
    assert "T05" not in first                                 # closed, its image incomplete: waited for
    assert not first["T02"]["used"]
    assert "AHRS heading std" in first["T02"]["reason"]
    assert first["T02"]["reason"].endswith("the aircraft moved during the window - repeat this point")
    with open(folder / "ahrs.csv", "a") as f:                   # a complete line that is broken: shown, not fatal
        f.write("2026-06-15T09:30:00.000,north,0.8,-0.4\n")
    later = {win["id"]: win for win in w.update()["windows"]}   # 100 s later: still broken
    assert any("ahrs.csv" in n and "heading_deg" in n and "'north' is not a number" in n for n in w.snapshot.notes)
    # its grace over, the half-written image is that camera's rejected point (issue 30), not a lost window
    assert not later["T05"]["used"] and "images/ir/T05.png is damaged: truncated" in later["T05"]["reason"], later
    assert later["T05"]["reason"].startswith("camera ir: ")
    assert later["T05"]["reason"].endswith("the camera wrote a damaged image file - check its recorder - repeat "
                                           "this point")
    with open(folder / "acquisitions.csv", "a") as f:          # a row whose data never come (a logger stopped)
        f.write("T99,2026-06-15T10:00:00.000,2026-06-15T10:00:20.000,images/ir/T01.png\n")
    w.update()                                                  # 100 s more
    assert not any(n.startswith("window T99") for n in w.snapshot.notes)
    w.folder.grace_s = 50.0
    w.update()
    assert any(n.startswith("window T99: ahrs.csv ends at") and "is its logger running?" in n
               for n in w.snapshot.notes)


def test_live_simulation_ends_byte_identical_to_the_session(tmp_path):
    from boresight.simulate.live import simulate_live
    kw = dict(preset="paper", seed=3, camera_ids=("ir",), grid=(2, 2))
    simulate_session(tmp_path / "whole", **kw)
    slept = []
    simulate_live(tmp_path / "live", rate=1e6, step_s=5.0, sleep=slept.append, **kw)
    files = sorted(p.relative_to(tmp_path / "whole") for p in (tmp_path / "whole").rglob("*") if p.is_file())
    assert files == sorted(p.relative_to(tmp_path / "live") for p in (tmp_path / "live").rglob("*") if p.is_file())
    for rel in files:
        assert (tmp_path / "live" / rel).read_bytes() == (tmp_path / "whole" / rel).read_bytes(), rel
    assert slept and all(s == pytest.approx(5e-6) for s in slept)
    with pytest.raises(InputError, match="not empty"):
        simulate_live(tmp_path / "live", rate=10, **kw)


def test_cli_watch_timeout_exits_with_the_requirement_failed_code(fed, tmp_path):
    from boresight.cli import main
    from boresight.cli.exit_codes import REQUIREMENT_FAILED

    with pytest.raises(SystemExit) as stop:
        main(["watch", str(fed["live"]), "--out", str(tmp_path / "o"), "--timeout", "0.01", "--poll-s", "0.01"])
    assert stop.value.code == REQUIREMENT_FAILED == 3               # the code --help and the README state
    assert json.loads((tmp_path / "o" / "status.json").read_text())["done"] is False


def test_a_refused_camera_is_known_by_its_field_not_by_its_words(fed, monkeypatch):
    import boresight.watch.solve as ws
    from boresight.errors import SolveError

    session = fed["watcher"].snapshot.session
    monkeypatch.setattr(ws, "solve_session", lambda s, cache=None: (_ for _ in ()).throw(
        SolveError("no word of this names it", camera=s.cameras[0].id)))
    out = ws.solve_ready(session, None)
    assert out.result is None and out.refused == {"ir": "no word of this names it"}
    monkeypatch.setattr(ws, "solve_session", lambda s, cache=None: (_ for _ in ()).throw(
        SolveError("camera ir: a refusal of the session, not of one camera")))
    with pytest.raises(SolveError, match="of the session"):
        ws.solve_ready(session, None)


def test_only_a_changed_file_is_retried_at_the_next_poll(fed, monkeypatch, tmp_path):
    import boresight.watch.run as wr
    from boresight.errors import FileChangedError

    w = Watcher(fed["live"], tmp_path / "o", echo=None)
    monkeypatch.setattr(wr, "solve_ready", lambda *a, **k: (_ for _ in ()).throw(
        FileChangedError("rewritten", file="images/ir/a.png")))
    assert w.update() is None and w.folder.last_key is None            # retried, not raised
    monkeypatch.setattr(wr, "solve_ready", lambda *a, **k: (_ for _ in ()).throw(
        InputError("the image changed since the session was loaded", file="images/ir/a.png")))
    with pytest.raises(InputError):                                     # the same words, not that type: raised
        w.update(force=True)


def test_a_log_with_its_header_only_is_typed_as_having_no_rows(tmp_path):
    from boresight.errors import NoRowsError
    from boresight.formats.csvfile import read_csv

    path = tmp_path / "acquisitions.csv"
    path.write_text("id,start,end,ir\n")
    with pytest.raises(NoRowsError):                   # what watch waits on, known by its type
        read_csv(path, ("id", "start", "end", "ir"), "acquisitions")
    path.write_text("id,start,end\n")
    with pytest.raises(InputError) as bad:             # a wrong header is another error
        read_csv(path, ("id", "start", "end", "ir"), "acquisitions")
    assert not isinstance(bad.value, NoRowsError)
