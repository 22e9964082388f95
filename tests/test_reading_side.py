"""The reading side of files, as a careless test day or an attacker meets it (issue 30):

* a truncated or corrupt image is a rejected point (that camera, that acquisition, the file and what is wrong
  named), not a refused session -- in solve, batch and watch; an image of the wrong size stays a refusal;
* all targets at one position is refused as degenerate geometry in one line (was a LinAlgError traceback);
* ``simulate OUT --live --force`` follows the marker rule of ``--force``: never a session simulate did not
  write, never a user's file inside a folder it wrote;
* ``watch`` never writes through a ``.scratch`` link into the session;
* ``watch`` started on a folder whose target .pos holds a broken epoch reports it and waits, as when the same
  line arrives during a run;
* a 200 000-character field is quoted cut, with its length, never echoed whole.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import struct
import zlib
from pathlib import Path

import cv2
import numpy as np
import pytest

from boresight.cli import main
from boresight.errors import InputError, quoted
from boresight.formats.paths import MARKER
from boresight.simulate.live import simulate_live
from boresight.watch.run import Watcher


def hashes(folder: Path) -> dict:
    return {p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file() and not p.is_symlink()}


@pytest.fixture(scope="module")
def two(simulated):
    """pan + colour, 12 acquisitions (T02: both cameras); its clean solve's points."""
    src, _ = simulated(preset="paper", seed=5, grid=(3, 2), camera_ids=("pan", "colour"))
    return src


def _solve(sess: Path, tmp: Path, capsys) -> dict:
    out = tmp / f"{sess.name}.json"
    assert main(["solve", str(sess), "--json", str(out)]) == 0, capsys.readouterr().err
    capsys.readouterr()
    return json.loads(out.read_text())


def _points(result) -> dict:
    return {(c["id"], p["acquisition"]): (p["used"], p["reason"]) for c in result["cameras"] for p in c["points"]}


def _corrupt_idat(data: bytes) -> bytes:
    """The PNG with bytes of its first IDAT's zlib stream overwritten and the chunk's CRC recomputed: the
    chunk structure is sound (the header check passes), the compressed rows are not (only decoding fails)."""
    pos = 8
    while True:
        length, kind = struct.unpack_from(">I4s", data, pos)
        if kind == b"IDAT":
            break
        pos += 12 + length
    body = bytearray(data[pos + 8:pos + 8 + length])
    body[2:min(len(body) - 4, 2 + 4000)] = b"\xff" * (min(len(body) - 4, 2 + 4000) - 2)
    crc = struct.pack(">I", zlib.crc32(bytes(kind) + bytes(body)))
    return data[:pos + 8] + bytes(body) + crc + data[pos + 12 + length:]


@pytest.mark.slow  # end to end: solves and watches (make test-fast deselects it)
@pytest.mark.parametrize("damage", ["truncated", "corrupt-rows"])
def test_a_damaged_colour_image_is_one_rejected_point(two, tmp_path, capsys, damage):
    clean = _points(_solve(two, tmp_path, capsys))
    sess = Path(shutil.copytree(two, tmp_path / "s"))
    img = sess / "images" / "colour" / "T02.png"
    data = img.read_bytes()
    img.write_bytes(data[:len(data) // 2] if damage == "truncated" else _corrupt_idat(data))
    got = _points(_solve(sess, tmp_path, capsys))
    used, why = got[("colour", "T02")]
    assert not used and "images/colour/T02.png" in why and "damaged" in why
    assert ("truncated" if damage == "truncated" else "corrupt") in why
    assert clean[("colour", "T02")][0]                       # it was used before the damage
    assert got[("pan", "T02")] == clean[("pan", "T02")]      # the window's other camera keeps its point
    others = {k: v[0] for k, v in got.items() if k != ("colour", "T02")}
    assert others == {k: v[0] for k, v in clean.items() if k != ("colour", "T02")}   # every other point as before


@pytest.mark.slow
def test_batch_rejects_the_damaged_point(two, tmp_path, capsys):
    sess = Path(shutil.copytree(two, tmp_path / "s"))
    img = sess / "images" / "colour" / "T03.png"
    img.write_bytes(img.read_bytes()[:300])
    try:
        rc = main(["batch", str(sess), "--out", str(tmp_path / "b"), "--mc", "0", "--quiet", "--jobs", "1"])
    except SystemExit as e:
        rc = e.code
    err = capsys.readouterr().err
    assert rc in (0, None), err
    result = json.loads(next((tmp_path / "b").rglob("result.json")).read_text())
    used, why = _points(result)[("colour", "T03")]
    assert not used and "images/colour/T03.png is damaged" in why


def test_an_image_of_the_wrong_size_stays_a_refusal(two, tmp_path, capsys):
    # no accident of a test day (another camera's file, a wrong intrinsics file): the session is refused
    sess = Path(shutil.copytree(two, tmp_path / "s"))
    ok, buf = cv2.imencode(".png", np.zeros((40, 50), np.uint8))
    (sess / "images" / "pan" / "T04.png").write_bytes(buf.tobytes())
    assert main(["solve", str(sess)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "T04.png" in err and "50x40" in err


@pytest.mark.slow  # end to end: solves and watches (make test-fast deselects it)
def test_watch_rejects_the_damaged_point_after_grace(two, tmp_path):
    sess = Path(shutil.copytree(two, tmp_path / "s"))
    img = sess / "images" / "colour" / "T05.png"
    good = img.read_bytes()
    img.write_bytes(good[:1000])
    clock = iter(range(0, 10_000, 100))
    w = Watcher(sess, tmp_path / "out", grace_s=50.0, echo=None, clock=lambda: next(clock))
    w.update()
    assert {win.id: win.state for win in w.snapshot.windows}["T05"] == "waiting"    # perhaps still written
    w.update(force=True)
    states = {win.id: win.state for win in w.snapshot.windows}
    assert states["T05"] == "ready" and set(states.values()) == {"ready"}
    points = _points(w.outcome.data)
    assert not points[("colour", "T05")][0] and "images/colour/T05.png is damaged" in points[("colour", "T05")][1]
    assert points[("pan", "T05")][0]
    img.write_bytes(good)                               # the recorder's file copied again, whole: used
    os.utime(img, ns=(10**18, 10**18))
    w.update()
    assert _points(w.outcome.data)[("colour", "T05")] == (True, None)


# ---------------------------------------------------------------------------------- degenerate geometry

def _one_position(sess: Path, quality_off: bool) -> None:
    """Every target epoch at the first one's position, the AHRS still, every pixel picked at one place: the
    lines of sight of all points coincide."""
    pos = sess / "gnss" / "target.pos"
    lines = pos.read_text().splitlines(keepends=True)
    first = next(ln for ln in lines if not ln.startswith("%")).split()
    out = []
    for ln in lines:
        if not ln.startswith("%"):
            f = ln.split()
            ln = ln.replace(f[2], first[2], 1).replace(f[3], first[3], 1).replace(f[4], first[4], 1)
        out.append(ln)
    pos.write_text("".join(out))
    ahrs = (sess / "ahrs.csv").read_text().splitlines()
    (sess / "ahrs.csv").write_text("\n".join([ahrs[0]] + [r.split(",")[0] + ",119.0000,0.8000,-0.4000"
                                                          for r in ahrs[1:]]) + "\n")
    ids = [r.split(",")[0] for r in (sess / "acquisitions.csv").read_text().splitlines()[1:]]
    (sess / "pixels.csv").write_text("acquisition,camera,u_px,v_px\n" + "".join(f"{a},pan,1000.0,800.0\n"
                                                                                for a in ids))
    if quality_off:
        with open(sess / "session.toml", "a") as f:
            f.write("\n[quality]\nmin_point_spread_deg = 0.0\nmin_spread_ratio = 0.0\n")


@pytest.mark.parametrize("quality_off", [False, True])
def test_all_targets_at_one_position_is_degenerate_geometry(simulated, tmp_path, capsys, quality_off):
    src, _ = simulated(preset="paper", seed=3, grid=(2, 2), camera_ids=("pan",))
    sess = Path(shutil.copytree(src, tmp_path / "s"))
    _one_position(sess, quality_off)
    assert main(["solve", str(sess)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and "LinAlgError" not in err, err
    assert "camera pan: degenerate geometry" in err
    assert ("do not determine the rotation" if quality_off else "bunched") in err


# ---------------------------------------------------------------------------------- simulate --live --force

def _live(out: Path, **kw):
    return simulate_live(out, rate=1e6, preset="paper", seed=0, grid=(2, 2), camera_ids=("pan",),
                         sleep=lambda s: None, **kw)


def test_live_force_never_replaces_a_session_simulate_did_not_write(tmp_path, two):
    real = Path(shutil.copytree(two, tmp_path / "real"))
    (real / MARKER).unlink(missing_ok=True)
    before = hashes(real)
    with pytest.raises(InputError, match="did not write: never replaced"):
        _live(real, overwrite=True)
    assert hashes(real) == before


@pytest.mark.slow  # end to end: solves and watches (make test-fast deselects it)
def test_live_force_keeps_the_users_file_in_a_folder_simulate_wrote(tmp_path):
    out = tmp_path / "sim"
    _live(out)
    (out / "notes.txt").write_text("flight card, keep")
    _live(out, overwrite=True)
    assert (out / "notes.txt").read_text() == "flight card, keep"
    assert "notes.txt" not in json.loads((out / MARKER).read_text())["entries"]
    _live(out, overwrite=True)                          # and again: still the user's, never listed as ours
    assert (out / "notes.txt").read_text() == "flight card, keep"


# ---------------------------------------------------------------------------------- watch and its scratch

@pytest.mark.slow  # end to end: solves and watches (make test-fast deselects it)
def test_watch_never_writes_through_a_scratch_link_into_the_session(two, tmp_path, capsys):
    sess = Path(shutil.copytree(two, tmp_path / "s"))
    before = hashes(sess)
    out = tmp_path / "out"
    out.mkdir()
    (out / ".scratch").symlink_to(sess / "gnss")
    rc = main(["watch", str(sess), "--out", str(out), "--timeout", "1", "--poll-s", "0.2"])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and ".scratch" in err, err
    assert sorted(p.name for p in (sess / "gnss").iterdir()) == ["colour.pos", "pan.pos", "target.pos"]
    # a real .scratch holding links to the session's files: the links are replaced, never followed
    (out / ".scratch").unlink()
    (out / ".scratch").mkdir()
    for name in ("chunk-target.pos", "whole-pan.pos", "whole-colour.pos"):
        (out / ".scratch" / name).symlink_to(sess / "gnss" / name.split("-", 1)[1])
    Watcher(sess, out, echo=None).update()
    assert hashes(sess) == before
    assert not any(p.is_symlink() for p in (out / ".scratch").iterdir())


def _broken_at(sess: Path, k: int) -> tuple[list[str], int]:
    """The target .pos lines and the index of its k-th epoch line."""
    lines = (sess / "gnss" / "target.pos").read_text().splitlines(keepends=True)
    epochs = [i for i, ln in enumerate(lines) if not ln.startswith("%")]
    return lines, epochs[k]


@pytest.mark.slow  # end to end: solves and watches (make test-fast deselects it)
def test_watch_started_on_a_broken_epoch_reports_and_waits_as_during_a_run(two, tmp_path):
    sess = Path(shutil.copytree(two, tmp_path / "s"))
    lines, i = _broken_at(sess, 200)
    bad = "2026/06/15 08:3x:00.000   garbage\n"
    pos = sess / "gnss" / "target.pos"
    # during a run: the good lines first, the broken one arrives later
    pos.write_text("".join(lines[:i]))
    run = Watcher(sess, tmp_path / "run", echo=None)
    run.update()
    pos.write_text("".join(lines[:i]) + bad + "".join(lines[i:]))
    run.update()
    # started on the folder as it is now
    start = Watcher(sess, tmp_path / "start", echo=None)
    start.update()                                       # exited 2 before
    for w in (run, start):
        notes = [n for n in w.snapshot.notes if "target.pos" in n]
        assert len(notes) == 1 and f":{i + 1}:" in notes[0] and "looked at again" in notes[0], w.snapshot.notes
    assert [n for n in run.snapshot.notes if "target.pos" in n] == [n for n in start.snapshot.notes
                                                                      if "target.pos" in n]
    assert run.folder.target.last_time == start.folder.target.last_time
    pos.write_text("".join(lines))                        # the line mended: both go on past it
    for w in (run, start):
        w.update()
        assert not [n for n in w.snapshot.notes if "target.pos" in n]
        assert w.folder.target.last_time == max(w.folder.target.solution.epochs["time"])


# ---------------------------------------------------------------------------------- bounded messages

def test_quoted_cuts_a_long_value_and_says_its_length():
    assert quoted("abc") == repr("abc") and quoted(3.5) == "3.5"
    long = "1" * 200_000
    q = quoted(long)
    assert len(q) < 90 and q.endswith("...' (200000 characters)") and q.startswith("'111")
    assert quoted(b"\x00" * 500).endswith("(500 bytes)") and len(quoted(b"\x00" * 500)) < 90


@pytest.mark.parametrize("field", ["heading", "time"])
def test_a_200000_character_ahrs_field_is_not_echoed(two, tmp_path, capsys, field):
    sess = Path(shutil.copytree(two, tmp_path / "s"))
    rows = (sess / "ahrs.csv").read_text().splitlines()
    t, h, p, r = rows[5].split(",")
    value = "9" * 200_000 if field == "heading" else "x" * 200_000
    rows[5] = ",".join([t, value, p, r] if field == "heading" else [value, h, p, r])
    (sess / "ahrs.csv").write_text("\n".join(rows) + "\n")
    assert main(["solve", str(sess)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and len(err) < 400, len(err)
    assert "(200000 characters)" in err and "ahrs.csv:6" in err
    assert os.path.getsize(sess / "ahrs.csv") > 200_000


# ---------------------------------------------------------------------------------- large logs in pieces

def _ahrs_bytes(rows: int, bad_line: int | None = None) -> bytes:
    t0 = np.datetime64("2026-06-15T08:30:00.000")
    times = np.datetime_as_string(t0 + np.arange(rows) * np.timedelta64(50, "ms"), unit="ms")
    body = [f"{t},{119 + (i % 900) / 1000:.4f},0.8166,-0.4194\n" for i, t in enumerate(times)]
    if bad_line is not None:
        body[bad_line - 2] = body[bad_line - 2].replace(",0.8166,", ",north,", 1)
    return ("time,heading_deg,pitch_deg,roll_deg\n" + "".join(body)).encode()


def test_a_large_ahrs_log_is_read_in_pieces_within_4x_its_size(monkeypatch):
    import tracemalloc

    import pandas as pd

    from boresight.formats import csvfile
    from boresight.formats.session_files import read_ahrs
    data = _ahrs_bytes(100_000)                                      # 4.8 MB
    whole = read_ahrs(Path("ahrs.csv"), data, "GPST")                # one piece (PIECE_BYTES 4 MB < size: 2)
    monkeypatch.setattr(csvfile, "PIECE_BYTES", 200_000)             # 24 pieces
    tracemalloc.start()
    try:
        pieces = read_ahrs(Path("ahrs.csv"), data, "GPST")
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    pd.testing.assert_frame_equal(pieces, whole)
    assert len(pieces) == 100_000 and pieces["line"].iloc[-1] == 100_001
    assert peak < 4 * len(data), peak / len(data)                   # whole, its rows' strings took ~13 x
    # an error in a later piece names the file's line, as when read whole
    with pytest.raises(InputError) as e:
        read_ahrs(Path("ahrs.csv"), _ahrs_bytes(100_000, bad_line=77_777), "GPST")
    assert (e.value.line, e.value.field) == (77_777, "pitch_deg") and "'north' is not a number" in e.value.message
    bad = bytearray(data)
    k = data.index(b"\n", 3_000_000) + 1                             # a row out of order at a piece's start
    nxt = data.index(b"\n", k) + 1
    bad[nxt:nxt + 23] = data[k - 48:k - 25]
    with pytest.raises(InputError, match="not after the previous row") as e:
        read_ahrs(Path("ahrs.csv"), bytes(bad), "GPST")
    assert e.value.line == data.count(b"\n", 0, nxt) + 1


def test_a_growing_log_is_parsed_by_offset_in_pieces(monkeypatch, tmp_path):
    from boresight.formats import csvfile
    from boresight.formats.session_files import read_ahrs
    from boresight.watch.growing import AhrsLog
    monkeypatch.setattr(csvfile, "PIECE_BYTES", 100_000)
    data = _ahrs_bytes(60_000)
    cut = data.index(b"\n", 1_000_000) + 1
    p = tmp_path / "ahrs.csv"
    p.write_bytes(data[:cut])
    log = AhrsLog(p, "GPST", None)
    assert log.update()
    with open(p, "ab") as f:
        f.write(data[cut:])
    assert log.update()
    ref = read_ahrs(p, data, "GPST")
    assert log.frame["line"].tolist() == ref["line"].tolist()
    assert (log.frame["time"].to_numpy() == ref["time"].to_numpy()).all()
    assert (log.frame["heading_deg"].to_numpy() == ref["heading_deg"].to_numpy()).all()
    with open(p, "ab") as f:                                          # a broken line: the file's own number
        f.write(_ahrs_bytes(60_100)[len(data):].replace(b",0.8166,", b",north,", 1))
    log.update()
    assert log.error and f"ahrs.csv:{60_002}:" in log.error, log.error


def test_a_200000_character_column_name_is_not_echoed(two, tmp_path, capsys):
    sess = Path(shutil.copytree(two, tmp_path / "s"))
    rows = (sess / "acquisitions.csv").read_text().splitlines()
    rows[0] = rows[0].replace(",colour", "," + "c" * 200_000)
    (sess / "acquisitions.csv").write_text("\n".join(rows) + "\n")
    assert main(["solve", str(sess)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and len(err) < 400 and "(200000 characters)" in err, err[:500]


@pytest.mark.slow  # end to end: solves and watches (make test-fast deselects it)
def test_watch_done_on_a_damaged_image_agrees_with_solve(two, tmp_path, capsys):
    """Done means the office can process the folder: watch's done status with one truncated colour image
    (that point rejected, the window's pan point kept) has the sigmas ``solve`` gives for the same folder."""
    sess = Path(shutil.copytree(two, tmp_path / "s"))
    img = sess / "images" / "colour" / "T05.png"
    img.write_bytes(img.read_bytes()[:1000])
    clock = iter(range(0, 10_000, 100))
    w = Watcher(sess, tmp_path / "out", {"sigma_deg": (5.0, 5.0, 5.0)}, grace_s=50.0, echo=None,
                clock=lambda: next(clock))
    w.update()
    status = w.update(force=True)
    assert status["done"] is True and status["next"] == []
    solved = _solve(sess, tmp_path, capsys)
    points = _points(solved)
    assert not points[("colour", "T05")][0] and points[("pan", "T05")][0]
    for cam in solved["cameras"]:
        watched = next(c for c in status["cameras"] if c["id"] == cam["id"])
        assert watched["n_used"] == cam["n_used"]
        for a in ("yaw", "pitch", "roll"):
            assert watched["sigma_deg"][a] == pytest.approx(cam["sigma_deg"][a], rel=1e-9)


def test_a_large_header_only_log_is_no_rows_as_a_small_one(monkeypatch):
    """In pieces as whole: a log of its header and blank lines only is NoRowsError (watch reads it as "header
    only, so far"), and a bad row's error keeps its type and its line in the whole text."""
    from boresight.errors import NoRowsError
    from boresight.formats import csvfile
    COLUMNS = ("time", "heading_deg", "pitch_deg", "roll_deg")  # noqa: N806
    monkeypatch.setattr(csvfile, "PIECE_BYTES", 1000)
    data = b"time,heading_deg,pitch_deg,roll_deg\n" + b"\n" * 5000          # five pieces of blank lines
    with pytest.raises(NoRowsError):
        list(csvfile.csv_column_pieces(Path("ahrs.csv"), COLUMNS, "AHRS", data))
    rows = b"".join(b"2026-06-15T08:30:%02d.000,1,2,3\n" % (k % 60) for k in range(200))
    with pytest.raises(InputError) as err:
        list(csvfile.csv_column_pieces(Path("ahrs.csv"), COLUMNS, "AHRS", data[:36] + rows + b"x,y\n" + rows))
    assert err.value.line == 202 and not isinstance(err.value, NoRowsError)
