"""A simulated session written the way a test day writes it: ``boresight simulate OUT --live [--rate R]``.

The session is drawn and written whole into a scratch folder (:func:`~boresight.simulate.write.simulate_session`),
then replayed into ``OUT`` in time order: session.toml, the intrinsics and every file's header first; then
each AHRS and RTK line at its epoch, each image when its window ends (written in two halves a second
apart, as a recorder writes it) and each ``acquisitions.csv`` row half a second after its window ends.
At every step the next line of each log is left half-written (its line break comes with the next step),
so a reader sees what it sees from a logger still writing. ``truth.json`` is written last.
:class:`LiveSession` replays step by step (for tests); :func:`simulate_live` replays at ``rate`` times
real time.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..formats.paths import check_folder_output, write_marker
from .write import SESSION_ENTRIES, simulate_session

__all__ = ["LiveSession", "simulate_live"]

_ROW_DELAY_S, _IMAGE_HALF_S = 0.5, 1.0


def _iso(text: str) -> np.datetime64:
    return np.datetime64(text.strip().replace("/", "-").replace(" ", "T"), "ns")


class LiveSession:
    """The files of a complete session folder ``full`` as events in time order, written into ``out`` by
    :meth:`advance` (data time, GPST-or-UTC as the files are written: one scale per simulated session)."""

    def __init__(self, full, out):
        self.full, self.out = Path(full), Path(out)
        self.events = []          # (time, order, relative path, bytes, mode) mode "a" append
        self.start_files = []
        self._collect()
        self.events.sort(key=lambda e: (e[0], e[1]))
        self.k = 0
        self.pending = {}         # path -> bytes of a line left half-written

    def _log(self, rel: str, comment: bytes | None, time_of):
        lines = (self.full / rel).read_bytes().splitlines(keepends=True)
        head = []
        for n, line in enumerate(lines):
            if (comment and line.startswith(comment)) or (comment is None and n == 0):
                head.append(line)
                continue
            self.events.append((time_of(line), len(self.events), rel, line, "line"))
        self.start_files.append((rel, b"".join(head)))

    def _collect(self) -> None:
        import tomllib
        doc = tomllib.loads((self.full / "session.toml").read_text())
        self._log(doc["ahrs"]["file"], None, lambda ln: _iso(ln.split(b",")[0].decode()))
        pos_time = lambda ln: _iso(" ".join(ln.decode().split()[:2]))  # noqa: E731
        self._log(doc["target"]["file"], b"%", pos_time)
        for c in doc["cameras"]:
            self._log(c["position"], b"%", pos_time)
            self.start_files.append((c["intrinsics"], (self.full / c["intrinsics"]).read_bytes()))
        acq = doc.get("acquisitions", {}).get("file", "acquisitions.csv")
        rows = (self.full / acq).read_bytes().splitlines(keepends=True)
        self.start_files.append((acq, rows[0]))
        header = rows[0].decode().strip().split(",")
        for row in rows[1:]:
            fields = row.decode().strip().split(",")
            end = _iso(fields[2])
            self.events.append((end + np.timedelta64(int(_ROW_DELAY_S * 1e9), "ns"), len(self.events), acq, row, "row"))
            for image in fields[3:]:
                if image:
                    data = (self.full / image).read_bytes()
                    self.events.append((end, len(self.events), image, data[:len(data) // 2], "new"))
                    self.events.append((end + np.timedelta64(int(_IMAGE_HALF_S * 1e9), "ns"), len(self.events),
                                        image, data[len(data) // 2:], "append"))
        self.header = header

    @property
    def first_time(self) -> np.datetime64:
        return self.events[0][0]

    @property
    def last_time(self) -> np.datetime64:
        return self.events[-1][0]

    def begin(self) -> None:
        """The files that exist from the start: every header, the intrinsics, session.toml last."""
        for rel, data in self.start_files:
            p = self.out / rel
            p.parent.mkdir(parents=True, exist_ok=True)
            p.write_bytes(data)
        tmp = self.out / ".session.toml.part"                   # whole or absent to a reader (watch)
        shutil.copyfile(self.full / "session.toml", tmp)
        os.replace(tmp, self.out / "session.toml")

    def advance(self, t) -> bool:
        """Write every event up to data time ``t`` (the next line of each log half-written); False when
        everything has been written (truth.json too)."""
        t = np.datetime64(t, "ns")
        for rel, rest in list(self.pending.items()):              # finish the half-written lines
            with open(self.out / rel, "ab") as f:
                f.write(rest)
            del self.pending[rel]
        while self.k < len(self.events) and self.events[self.k][0] <= t:
            _, _, rel, data, mode = self.events[self.k]
            p = self.out / rel
            p.parent.mkdir(parents=True, exist_ok=True)
            with open(p, "wb" if mode == "new" else "ab") as f:
                f.write(data)
            self.k += 1
        started = set()
        for j in range(self.k, min(self.k + 200, len(self.events))):   # the next line of each log, half
            _, _, rel, data, mode = self.events[j]
            if mode == "line" and rel not in started and rel not in self.pending:
                started.add(rel)
                cut = max(1, len(data) // 2)
                with open(self.out / rel, "ab") as f:
                    f.write(data[:cut])
                self.pending[rel] = data[cut:]
                self.events[j] = self.events[j][:3] + (b"", "line")
        if self.k >= len(self.events):
            for rel, rest in list(self.pending.items()):
                with open(self.out / rel, "ab") as f:
                    f.write(rest)
            self.pending.clear()
            shutil.copyfile(self.full / "truth.json", self.out / "truth.json")
            return False
        return True


def _remove_ours(out: Path, keep: list[str]) -> None:
    """Remove from ``out`` what boresight simulate wrote there (every entry but the user's ``keep``; a link
    is removed, never followed)."""
    for e in out.iterdir():
        if e.name in keep:
            continue
        if e.is_dir() and not e.is_symlink():
            shutil.rmtree(e)
        else:
            e.unlink()


def simulate_live(out, *, rate: float = 1.0, step_s: float = 1.0, preset: str = "paper", seed: int = 0,
                  overwrite: bool = False, echo=None, sleep=time.sleep, **overrides) -> dict:
    """Draw a session and write it into ``out`` as it would be written on the day, ``rate`` times faster
    than real time, in steps of ``step_s`` data seconds; returns the truth. ``echo``: a file for one line
    per window written (None: quiet)."""
    if not 0 < rate <= 1e6:
        raise InputError(f"{rate:g}: expected a rate in (0, 1e6]", field="--rate")
    out = Path(out)
    # the rule of plain --force (formats.paths.check_folder_output): only a folder boresight simulate wrote
    # is replaced, never one holding a session's files it did not write; the user's other files are kept
    keep = check_folder_output(out, command="simulate", force=overwrite, option="OUT", names=SESSION_ENTRIES)
    with tempfile.TemporaryDirectory(prefix="boresight-live-") as tmp:
        truth = simulate_session(Path(tmp) / "full", preset=preset, seed=seed, **overrides)
        if out.is_dir() and overwrite:
            _remove_ours(out, keep)
        out.mkdir(parents=True, exist_ok=True)
        write_marker(out, command="simulate", keep=keep)   # the folder grows in place (watch reads it): marked first
        live = LiveSession(Path(tmp) / "full", out)
        live.begin()
        t, step = live.first_time, np.timedelta64(int(step_s * 1e9), "ns")
        rows = 0
        while live.advance(t):
            written = sum(1 for e in live.events[:live.k] if e[4] == "row")
            if echo is not None and written > rows:
                print(f"window {written} of {sum(1 for e in live.events if e[4] == 'row')} written", file=echo,
                      flush=True)
            rows = written
            t = t + step
            sleep(step_s / rate)
        write_marker(out, command="simulate", keep=keep)   # its entries, now that all are written
    return truth
