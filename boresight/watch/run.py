"""The watch loop: poll the folder, and after each change solve, suggest, write DIR/status.json and
DIR/index.html, print one line per window that closed and a short per-camera status.

Nothing is kept but caches: the state is rebuilt from the folder at every poll (:mod:`boresight.watch.folder`),
so a watch stopped and started again picks up where the folder is. The output folder is refused when it is,
or is inside, the session folder (watch never writes into SESSION).
"""

from __future__ import annotations

import json
import os
import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..errors import FileChangedError, InputError, SolveError
from ..formats.output import atomic_write_text
from ..formats.paths import check_output_path
from ..formats.textfile import check_input
from ..planning.hangar import hangar_from
from .folder import GRACE_S, Folder
from .page import page_html
from .predict import next_placements
from .solve import new_cache, solve_ready
from .status import status_dict
from .verdicts import requirements, verdict_word

__all__ = ["Watcher", "watch"]

#: the folder of watch's own chunk files, inside --out (a real folder: never a link)
SCRATCH = ".scratch"


def _sigma_text(s) -> str:
    return "-" if s is None else "/".join(f"{s[a]:.3f}" for a in ("yaw", "pitch", "roll"))


@dataclass
class Watcher:
    """One session folder watched into ``out`` (see the module docstring). ``overrides``: the
    ``--require-*`` values ({requirement key: value}); ``echo``: where the terminal lines go (None: quiet)."""

    session: Path
    out: Path
    overrides: dict = field(default_factory=dict)
    grace_s: float = GRACE_S
    n_next: int = 3
    echo: object = sys.stdout
    clock: object = time.monotonic
    status: dict | None = None
    outcome: object = None
    snapshot: object = None

    def __post_init__(self):
        self.session, self.out = Path(self.session), Path(self.out)
        check_output_path(self.out, inputs=[], input_dirs=[self.session], what="--out")
        scratch = self.out / SCRATCH
        if os.path.islink(scratch) or (os.path.lexists(scratch) and not scratch.is_dir()):
            raise InputError(f"{SCRATCH} is a symbolic link or not a folder: watch writes its scratch files only "
                             "into a folder of its own, never through a link (remove it)", file=self.out,
                             field="--out")
        check_output_path(scratch, inputs=[], input_dirs=[self.session], what="--out")
        self.out.mkdir(parents=True, exist_ok=True)
        self.folder = Folder(self.session, scratch, grace_s=self.grace_s, clock=self.clock)
        self.cache = new_cache()
        self.printed: set[str] = set()
        self.last_seconds, self.timings = None, {}

    def _say(self, line: str) -> None:
        if self.echo is not None:
            print(line, file=self.echo, flush=True)

    def update(self, force: bool = False) -> dict | None:
        """Look at the folder; when it changed (or ``force``), recompute and write the status. Returns the
        new status, or None when nothing changed."""
        t0, c0 = time.perf_counter(), time.process_time()
        snap = self.folder.refresh()
        self.snapshot = snap
        self.timings = {"refresh_s": time.perf_counter() - t0}
        if not snap.changed and not force and self.status is not None:
            return None
        session = snap.session
        cfg = self.folder.cfg
        req = requirements(cfg["requirements"], self.overrides)
        outcome, nxt, pixels = None, {}, {}
        if session is not None:
            session = replace(session, requirements=req)
            t1 = time.perf_counter()
            try:
                outcome = solve_ready(session, self.cache)
            except FileChangedError as err:
                self.folder.last_key = None              # an image rewritten while being read: next poll
                self._say(f"retrying: {err}")
                return None
            t2 = time.perf_counter()
            self.timings.update(solve_s=t2 - t1)
        ids = [c.id for c in cfg["cameras"]]
        status = status_dict(cfg["name"], snap, outcome, nxt, req, ids)
        if session is not None and not status["done"]:     # once done, no more placements
            t2 = time.perf_counter()
            from threadpoolctl import threadpool_limits
            try:
                with threadpool_limits(limits=1):       # small linear algebra, many calls: threads only spin
                    nxt, pixels = next_placements(session, outcome.result, n_next=self.n_next,
                                                  requirement_deg=req.sigma_deg, acquisitions=outcome.acquisitions,
                                                  hangar=hangar_from(cfg.get("hangar")))
            except (np.linalg.LinAlgError, SolveError) as err:   # a geometry the model cannot take, no survey fix
                self._say(f"warning: no next placements this time ({err})")
            self.timings.update(next_s=time.perf_counter() - t2)
            status = status_dict(cfg["name"], snap, outcome, nxt, req, ids)
        self._write(status, outcome, pixels)
        self.last_seconds = time.perf_counter() - t0
        self.timings.update(total_s=self.last_seconds, cpu_s=time.process_time() - c0)
        self._print(status, snap)
        self.status, self.outcome = status, outcome
        return status

    def _write(self, status, outcome, pixels) -> None:
        atomic_write_text(self.out / "status.json", json.dumps(status, indent=1) + "\n")
        views = {}
        solved = {c["id"]: c for c in (outcome.data["cameras"] if outcome is not None and outcome.data else [])}
        for cid, intr in self.folder.intrinsics.items():
            points = solved.get(cid, {}).get("points", [])
            views[cid] = (intr.width, intr.height, points, pixels.get(cid, []))
        atomic_write_text(self.out / "index.html", page_html(status, views))

    def _print(self, status, snap) -> None:
        new = [w for w in status["windows"] if w["id"] not in self.printed]
        for w in new:
            self.printed.add(w["id"])
            self._say(f"window {w['id']}: " + ("used" if w["used"] else "rejected")
                      + (f": {w['reason']}" if w["reason"] else ""))
        for note in snap.notes:
            self._say(f"waiting: {note}")
        if new or self.status is None:
            for c in status["cameras"]:
                v = verdict_word(c["verdict"])
                if c["sigma_deg"] is None:
                    why = (c.get("not_solved") or "").removeprefix(f"camera {c['id']}: ")
                    self._say(f"  {c['id']}: {c['n_used']} points used, not solved yet" + (f": {why}" if why else ""))
                else:
                    self._say(f"  {c['id']}: {c['n_used']} points used, sigma y/p/r {_sigma_text(c['sigma_deg'])} deg, "
                              f"{v}")
            for k, p in enumerate(status["next"], 1):
                h = f", {p['height_above_floor_m']:.2f} m above the floor" if "height_above_floor_m" in p else ""
                self._say(f"  next {k}: {p['x_m']:+.2f} ahead {p['y_m']:+.2f} right {p['z_m']:+.2f} down m{h} "
                          f"(seen by {', '.join(p['seen_by'])})")
            self._say(("DONE: " if status["done"] else "") + status["why"])


def _wait_for_toml(session: Path, timeout_s, poll_s, echo, sleep, clock, t0) -> bool:
    """Wait until ``session``/session.toml exists (the folder may be created with it: watch and the loggers
    are started together); False when ``timeout_s`` ran out first (said on ``echo``)."""
    toml = session / "session.toml"
    said = False
    while not os.path.lexists(toml):                          # a link is judged by the loader, not waited on
        if not said and echo is not None:
            print(f"waiting: {toml} is not there yet", file=echo, flush=True)
        said = True
        if timeout_s is not None and clock() - t0 >= timeout_s:
            if echo is not None:
                print(f"timeout: {timeout_s:g} s passed before {toml} appeared", file=echo)
            return False
        sleep(poll_s)
    return True


def watch(session, out, *, until_done: bool = False, timeout_s: float | None = None, poll_s: float = 1.0,
          overrides: dict | None = None, grace_s: float = GRACE_S, n_next: int = 3, echo=sys.stdout,
          sleep=time.sleep, clock=time.monotonic) -> bool:
    """Watch ``session`` into ``out`` until interrupted, or with ``until_done`` until every camera meets the
    requirements (returns True), or until ``timeout_s`` runs out (returns whether they are met then: False, a
    stated requirement not met in time; the exit codes are the CLI's, :mod:`boresight.cli.exit_codes`). A
    session folder without its session.toml yet (watch started with the loggers) is waited for, within
    ``timeout_s`` (False when it runs out first). Bad input raises ``InputError``."""
    if poll_s <= 0 or poll_s > 3600:
        raise InputError(f"{poll_s:g}: expected a poll period in (0, 3600] s", field="--poll-s")
    if timeout_s is not None and timeout_s <= 0:
        raise InputError(f"{timeout_s:g}: expected a positive number of seconds", field="--timeout")
    t0 = clock()
    if os.path.lexists(session):                      # there, it must be a folder; absent, it is waited for
        check_input(session, what="session folder", kind="folder")
    if not _wait_for_toml(Path(session), timeout_s, poll_s, echo, sleep, clock, t0):
        return False
    w = Watcher(Path(session), Path(out), dict(overrides or {}), grace_s, n_next, echo, clock)
    while True:
        status = w.update() or w.status
        if until_done and status is not None and status["done"]:
            return True
        if timeout_s is not None and clock() - t0 >= timeout_s:
            if status is not None and status["done"]:
                return True
            if echo is not None:
                print(f"timeout: {timeout_s:g} s passed before every camera met the requirements", file=echo)
            return False
        sleep(poll_s)
