"""The session folder as it is being filled: which windows have closed, and the
:class:`~boresight.formats.session.Session` of those that are complete.

Rebuilt from the folder alone (nothing is kept that the folder does not say), incrementally: session.toml
and the intrinsics are read with the session loader's own parsers when they change; ``ahrs.csv`` and the
target ``.pos`` are parsed line by line as they grow (:mod:`boresight.watch.growing`); every image's header
and SHA-256 are read once per size + mtime. A window *closes* when its ``acquisitions.csv`` row is complete
(its line break written) and the AHRS log and the target RTK file both hold data up to its end. It is
*ready* when every image it lists is complete (a PNG still being written fails its header check and is
looked at again at the next poll). A window whose image stays unreadable ``grace_s`` seconds after it
closed, or whose window holds no AHRS sample or target epoch, is rejected with that reason. The ready
windows form the Session the solve is run on, exactly as :func:`~boresight.formats.session.load_session`
would build it from a folder holding only them.
"""

from __future__ import annotations

import hashlib
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import InputError, NoRowsError, quoted
from ..formats.csvfile import read_csv
from ..formats.images import MAX_IMAGE_FILE_BYTES, DamagedImage, image_header
from ..formats.intrinsics import read_intrinsics
from ..formats.paths import resolve_inside
from ..formats.session import Session, session_config, session_declination, session_of
from ..formats.session_files import (
    FileReader,
    acquisition_times,
    acquisitions_header_rule,
    check_acquisition_ids,
    read_pixels,
)
from ..formats.textfile import input_refusal, read_regular_file
from ..formats.toml import parse_toml
from .growing import AhrsLog, PosLog, WholeGnss, read_prefix, stat_key

__all__ = ["Window", "Snapshot", "Folder", "GRACE_S"]

#: seconds a closed window's image may stay unreadable before it becomes the window's rejection
GRACE_S = 30.0


@dataclass(frozen=True)
class Window:
    """One ``acquisitions.csv`` row: ``state`` "open" (its data are still coming), "waiting" (closed, an
    image still incomplete), "ready" or "rejected" (``reason``)."""

    id: str
    line: int
    start: np.datetime64
    end: np.datetime64
    images: dict
    state: str
    reason: str | None = None


@dataclass(frozen=True)
class Snapshot:
    """What the folder holds now: the windows in file order, the Session of the ready ones (None before
    the first), notes (files waited for, broken lines, stalled loggers) and whether anything the status
    shows changed since the last refresh."""

    windows: tuple[Window, ...]
    session: Session | None
    notes: tuple[str, ...] = ()
    changed: bool = True


class _Image:
    """One image file: its header checked and its SHA-256, per size + mtime."""

    def __init__(self):
        self.cache = {}

    def check(self, path: Path, rel: str, size: tuple[int, int]):
        """(sha256 or None, error message or None, whether the error is a damaged file: truncated or corrupt,
        :class:`~boresight.formats.images.DamagedImage`)."""
        st, why = input_refusal(path, what="image", max_bytes=MAX_IMAGE_FILE_BYTES)   # the input door
        if why:
            why = "not found in the session folder" if why == "not found" else why
            return None, f"image {quoted(rel)} {why}", False
        key = st.st_size, st.st_mtime_ns
        hit = self.cache.get((path, key))
        if hit is None:
            try:
                data = read_regular_file(path, max_bytes=MAX_IMAGE_FILE_BYTES, what="image")
                image_header(data, path, expected_size=size)
                hit = (hashlib.sha256(data).hexdigest(), None, False)
            except DamagedImage as err:          # still being written, or written damaged: told apart by grace_s
                hit = (hashlib.sha256(data).hexdigest(), str(err), err.message)
            except InputError as err:
                hit = (None, str(err), False)
            self.cache[(path, key)] = hit
        return hit


class Folder:
    """The state of a session folder rebuilt at each :meth:`refresh` (``scratch``: a folder of watch's own
    output for the chunk files of the GNSS readers; ``clock``: seconds, monotonic)."""

    def __init__(self, root, scratch, *, grace_s: float = GRACE_S, clock=time.monotonic):
        self.root, self.scratch, self.grace_s, self.clock = Path(root), Path(scratch), float(grace_s), clock
        self.toml_sha, self.cfg, self.T = None, None, None
        self.images = _Image()
        self.closed_at: dict[str, float] = {}
        self.listed_at: dict[str, float] = {}
        self.rows: dict = {}
        self.declination = None
        self.last_key = None
        self.damaged: dict[str, str] = {}      # images damaged past grace_s -> what is wrong (Session.damaged_images)

    # ------------------------------------------------------------------------------------ session.toml

    def _load_config(self) -> None:
        toml_path = self.root / "session.toml"
        if not os.path.lexists(toml_path):                        # there: read through the door
            raise InputError("session.toml not found in the session folder", file=self.root)
        data = read_regular_file(toml_path, max_bytes=1_000_000, what="session.toml")
        sha = hashlib.sha256(data).hexdigest()
        if sha == self.toml_sha:
            return
        R = FileReader(self.root)
        doc, T = parse_toml(toml_path, R.read(toml_path))
        cfg = session_config(T, self.root, doc)
        intrinsics = {}
        for c in cfg["cameras"]:
            R.read(c.intrinsics_file)
            intrinsics[c.id] = read_intrinsics(c.intrinsics_file)
        self.cfg, self.T, self.intrinsics, self.toml_sha, self.files = cfg, T, intrinsics, sha, dict(R.files)
        self.ahrs = AhrsLog(cfg["ahrs_file"], cfg["time_scale"], cfg["ahrs_layout"])
        target = cfg["target_file"]
        errors = cfg["errors"]
        self.target = (PosLog(target, self.scratch) if target.suffix.lower() == ".pos"
                       else WholeGnss(target, self.scratch, errors.target_sigma_m is not None))
        self.surveys = {c.id: WholeGnss(c.position_file, self.scratch, errors.camera_sigma_m is not None)
                        for c in cfg["cameras"]}
        self.declination, self.rows, self.closed_at = None, {}, {}

    # ---------------------------------------------------------------------------------- acquisitions

    def _header_rule(self, path):
        return acquisitions_header_rule(path, [c.id for c in self.cfg["cameras"]])   # the loader's own rule

    def _rows(self) -> list[tuple[int, dict]]:
        path = self.cfg["acquisitions_file"]
        prefix = read_prefix(path)
        if prefix is None or not prefix.data.strip():
            return []
        try:
            header, rows = read_csv(path, self._header_rule(path), "acquisitions", prefix.data)
        except NoRowsError:                                   # the header only, so far
            return []
        self.files[path.relative_to(self.root).as_posix()] = hashlib.sha256(prefix.data).hexdigest()
        return [(n, dict(zip(header, r))) for n, r in rows]

    def _window(self, path: Path, n: int, row: dict):
        """A row's id, start, end and images, checked by the loader's own rules (cached per row)."""
        key = (n, tuple(row.items()))
        if key not in self.rows:
            (start,), (end,) = acquisition_times(path, [n], [row["start"]], [row["end"]], self.cfg["time_scale"])
            images = {}
            for c in self.cfg["cameras"]:
                if row[c.id]:
                    images[c.id] = (row[c.id], resolve_inside(self.root, row[c.id], file=path, line=n, field=c.id))
            self.rows[key] = (row["id"], start, end, images)
        return self.rows[key]

    def _state(self, a, n, start, end, images, now) -> Window:
        logs = (self.ahrs, self.target)
        late = [log for log in logs if log.last_time is None or log.last_time < end]
        if late:
            self.listed_at.setdefault(a, now)
            why = None
            if now - self.listed_at[a] >= self.grace_s:        # its row is there, the data do not come
                why = "; ".join(f"{log.path.name} ends at "
                                f"{str(log.last_time)[:23] if log.last_time is not None else '-'} "
                                f"GPST, before the window's end {str(end)[:23]}: is its logger running?"
                                for log in late)
            return Window(a, n, start, end, images, "open", why)
        self.closed_at.setdefault(a, now)
        errors, damaged = [], {}
        for cid, (rel, p) in images.items():
            sha, err, damage = self.images.check(p, rel, (self.intrinsics[cid].width, self.intrinsics[cid].height))
            if err:
                errors.append(f"camera {cid}: {err}")
                if damage:
                    damaged[p.relative_to(self.root).as_posix()] = (sha, damage)
            else:
                self.files[p.relative_to(self.root).as_posix()] = sha
                self.damaged.pop(p.relative_to(self.root).as_posix(), None)   # rewritten whole since
        if errors:
            if now - self.closed_at[a] < self.grace_s:
                return Window(a, n, start, end, images, "waiting", "; ".join(errors))
            if len(damaged) < len(errors):
                return Window(a, n, start, end, images, "rejected",
                              "; ".join(errors) + ": the file stayed unreadable - check the camera's recorder")
            for key, (sha, damage) in damaged.items():   # damaged for good: that camera's point is rejected
                self.files[key], self.damaged[key] = sha, damage
        for what, times in (("AHRS sample", self.ahrs.frame["time"].to_numpy()),
                            ("target RTK epoch", self.target.solution.epochs["time"].to_numpy())):
            if np.searchsorted(times, end, "right") == np.searchsorted(times, start, "left"):
                return Window(a, n, start, end, images, "rejected",
                              f"no {what} in the window: the files or time scales do not match")
        return Window(a, n, start, end, images, "ready")

    # ---------------------------------------------------------------------------------------- refresh

    def refresh(self) -> Snapshot:
        """Read what changed and return the folder's :class:`Snapshot`. Raises ``InputError`` on bad input
        (a malformed line once it is complete, a bad session.toml)."""
        self._load_config()
        self.ahrs.update()
        self.target.update()
        for s in self.surveys.values():
            s.update()
        logs = (self.ahrs, self.target, *self.surveys.values())
        notes = [f"waiting for the first complete line of {log.path.name}" for log in logs if log.last_time is None]
        errors = [f"{log.error} (the windows after it wait; looked at again at the next poll)"
                  for log in logs if log.error]
        path = self.cfg["acquisitions_file"]
        now = self.clock()
        windows, rows = [], self._rows()
        check_acquisition_ids(path, [n for n, _ in rows], [row["id"] for _, row in rows])
        for n, row in rows:
            a, start, end, images = self._window(path, n, row)
            windows.append(self._state(a, n, start, end, images, now))
        self.pixels_note = None
        session = self._session(windows) if not notes else None
        notes += errors + ([self.pixels_note] if self.pixels_note else [])
        notes += [f"window {w.id}: {w.reason}" for w in windows if w.state == "open" and w.reason]
        # the logs growing inside an open window change nothing the status shows: only the windows' states
        key = (tuple((w.id, w.state, w.reason) for w in windows), self.toml_sha, stat_key(self.root / "pixels.csv"),
               tuple(notes), tuple(sorted(self.damaged)))
        changed, self.last_key = key != self.last_key, key
        return Snapshot(tuple(windows), session, tuple(notes), changed)

    def _session(self, windows) -> Session | None:
        ready = [w for w in windows if w.state == "ready"]
        if not ready:
            return None
        cfg = self.cfg
        acq = pd.DataFrame({"id": [w.id for w in ready], "start": np.array([w.start for w in ready], "datetime64[ns]"),
                            "end": np.array([w.end for w in ready], "datetime64[ns]"),
                            "line": np.array([w.line for w in ready], int)})
        for c in cfg["cameras"]:
            acq[c.id] = [w.images[c.id][0] if c.id in w.images else "" for w in ready]
        positions = {cid: s.solution for cid, s in self.surveys.items()}
        # the loader's site (the first survey) and date (the earliest window)
        key = (acq["start"].min(), tuple(s.key for s in self.surveys.values()))
        if self.declination is None or self.declination[0] != key:
            self.declination = (key, session_declination(self.T, cfg, positions, acq))
        files = dict(self.files)
        for log in (self.ahrs, self.target, *self.surveys.values()):
            files[log.path.relative_to(self.root).as_posix()] = log.sha256
        pixels, self.pixels_note = None, None
        if os.path.lexists(self.root / "pixels.csv"):
            R = FileReader(self.root)
            try:
                pixels = read_pixels(R, self.root / "pixels.csv", acq, [c.id for c in cfg["cameras"]],
                                      self.intrinsics)
                files.update(R.files)
            except InputError as err:                   # e.g. a pixel of a window not in yet: said, not used
                self.pixels_note = f"{err} (pixels.csv not used until it matches the windows in)"
        return session_of(cfg, root=self.root, declination=self.declination[1], acquisitions=acq, ahrs=self.ahrs.frame,
                          target=self.target.solution, camera_positions=positions, intrinsics=self.intrinsics,
                          pixels=pixels, files=files,
                          damaged_images={k: v for k, v in self.damaged.items() if k in files})
