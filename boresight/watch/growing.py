"""Files that grow while they are read: only their complete lines count, and only the new lines are parsed.

A logger appends lines (``ahrs.csv``, RTKLIB ``.pos``); the last one may be half-written. :class:`Prefix`
is the part of a file up to its last line break, keyed by size + mtime (unchanged: not read again) and by
the SHA-256 of the part already parsed (changed: the file was rewritten, everything is parsed again).
:class:`AhrsLog` and :class:`PosLog` parse the new complete lines with the session loader's own readers
(:func:`boresight.formats.session_files.read_ahrs`, :func:`boresight.formats.gnss.read_gnss`) and append them;
line numbers and file names in their errors are those of the real file. A bad first line is bad input
(``InputError``); a later complete line that fails is kept as ``error`` (shown by watch, the log not
advanced past it) and looked at again at the next poll.
"""

from __future__ import annotations

import hashlib
import os
import re
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import InputError
from ..formats.gnss import read_gnss
from ..formats.session_files import read_ahrs
from ..formats.textfile import input_refusal, read_regular_file

__all__ = ["Prefix", "read_prefix", "AhrsLog", "PosLog", "WholeGnss", "write_scratch"]

_MAX_BYTES = 200_000_000
_NON_BLANK = re.compile(rb"\S")


@dataclass(frozen=True)
class Prefix:
    """The complete lines of a file: ``data`` (bytes up to and including the last line break), the file's
    ``size`` and ``mtime_ns`` when read, and whether a partial last line was left out (``partial``)."""

    data: bytes
    size: int
    mtime_ns: int
    partial: bool


def stat_key(path: Path) -> tuple[int, int] | None:
    """(size, mtime_ns) of a file, None when it does not exist (yet); InputError when it is there but not a
    regular file (the input door: a symlink loop, a FIFO, a folder, a device...)."""
    st, why = input_refusal(path, max_bytes=_MAX_BYTES)
    if why == "not found":
        return None
    if why:
        raise InputError(why, file=path)
    return st.st_size, st.st_mtime_ns


def read_prefix(path: Path) -> Prefix | None:
    """The complete lines of ``path`` (None when it does not exist)."""
    key = stat_key(path)
    if key is None:
        return None
    data = read_regular_file(path, max_bytes=_MAX_BYTES, what="file")
    end = data.rfind(b"\n") + 1
    return Prefix(data[:end], key[0], key[1], end < len(data))


def write_scratch(scratch: Path, name: str, data: bytes) -> Path:
    """Write ``scratch/name`` (a file of watch's own, read back by a GNSS reader) without ever following a
    symbolic link: ``scratch`` must be a real folder (made if missing; a link or a file there is refused)
    and an entry already at ``name`` is removed first, the file created anew (``O_EXCL | O_NOFOLLOW``)."""
    scratch.mkdir(parents=True, exist_ok=True)
    if os.path.islink(scratch) or not scratch.is_dir():
        raise InputError("is a symbolic link or not a folder: watch writes its scratch files only into a folder "
                         "of its own (remove it)", file=scratch, field="--out")
    path = scratch / name
    if os.path.lexists(path):
        os.unlink(path)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0), 0o644)
    with os.fdopen(fd, "wb") as f:
        f.write(data)
    return path


def _relined(err: InputError, path: Path, offset: int) -> InputError:
    """``err`` (raised on a chunk) naming the real file and line."""
    line = None if err.line is None else err.line + offset
    return InputError(err.message, file=path, line=line, field=err.field)


def _changed_prefix(log) -> Prefix | None:
    """The complete lines of ``log.path`` when the file changed since ``log.key`` (its size and mtime), with
    ``log.key`` and ``log.partial`` updated; None when it is unchanged or not there yet."""
    key = stat_key(log.path)
    if key is None or key == log.key:
        return None
    prefix = read_prefix(log.path)
    log.key, log.partial = (prefix.size, prefix.mtime_ns), prefix.partial
    return prefix


class _Log:
    """A growing text file parsed incrementally: ``header`` lines kept, new complete lines appended."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.key, self.parsed, self.digest, self.lines_before = None, 0, hashlib.sha256(b"").hexdigest(), 0
        self.head = b""
        self.sha256 = None
        self.partial = False
        self.error = None

    def _reset(self):
        self.parsed, self.digest, self.lines_before, self.head = 0, hashlib.sha256(b"").hexdigest(), 0, b""
        self._clear()

    def update(self) -> bool:
        """Parse the lines added since the last call; True when something new was parsed. The new lines are
        read from the file's bytes by offset (no copy of a large log's old part)."""
        prefix = _changed_prefix(self)
        if prefix is None:
            return False
        data = prefix.data
        if len(data) < self.parsed or _sha256(data, self.parsed) != self.digest:
            self._reset()                                          # rewritten: parse it all again
        if self.parsed == 0:
            self.head, body_start = self._split_head(data)
            if body_start is None:
                return False
            self.parsed, self.lines_before = body_start, data.count(b"\n", 0, body_start)
        start = self.parsed
        if _NON_BLANK.search(data, start) is None:
            self._remember(data, len(data))
            return False
        try:
            self._parse(data, start, len(data))
        except InputError as err:
            cut = self._before_line(data, start, err.line)
            if cut is None:
                raise                             # the file's first lines: its format is wrong
            if cut > start:                       # the complete lines before the broken one count
                self._parse(data, start, cut)
                self.lines_before += data.count(b"\n", start, cut)
                self._remember(data, cut)
            self.error, self.key = str(err), None   # a complete line that is broken: shown, looked at again
            return cut > start
        self.error = None
        self.lines_before += data.count(b"\n", start)
        self._remember(data, len(data))
        return True

    def _before_line(self, data: bytes, start: int, line: int | None) -> int | None:
        """Where the file's line ``line`` (the broken one) starts in ``data``, the new lines beginning at
        ``start``: ``start`` when none is before it but earlier lines were parsed (the log waits at it), None
        when the broken line is the file's first data line, or has no number (the file's format is wrong: bad
        input). The same whether the broken line arrives while watch runs or is there when watch starts."""
        first = self.lines_before + 1                   # the first new line, 1-based in the file
        if line is None or line < first:
            return None if self.last_time is None else start
        cut = start
        for _ in range(line - first):
            cut = data.index(b"\n", cut) + 1
        if self.last_time is None and _NON_BLANK.search(data, start, cut) is None:
            return None
        return cut

    def _remember(self, data: bytes, end: int) -> None:
        self.parsed = end
        self.digest = _sha256(data, end)
        self.sha256 = self.digest


def _sha256(data: bytes, end: int) -> str:
    """The SHA-256 of ``data[:end]`` (through a view: no copy)."""
    return hashlib.sha256(memoryview(data)[:end]).hexdigest()


class AhrsLog(_Log):
    """``ahrs.csv`` growing: ``frame`` is what :func:`~boresight.formats.session_files.read_ahrs` returns for the
    complete lines so far (columns ``time, heading_deg, pitch_deg, roll_deg, line``)."""

    def __init__(self, path: Path, time_scale: str, layout: dict | None):
        super().__init__(path)
        self.time_scale, self.layout = time_scale, layout
        self._clear()

    def _clear(self):
        self.frame = pd.DataFrame({"time": np.array([], "datetime64[ns]"), "heading_deg": [], "pitch_deg": [],
                                   "roll_deg": [], "line": np.array([], int)})

    def _split_head(self, data: bytes):
        k = 0
        while True:                                                # the header: the first non-blank line
            end = data.find(b"\n", k)
            if end < 0:
                return b"", None
            if data[k:end].strip():
                return data[:end + 1], end + 1
            k = end + 1

    def _parse(self, data: bytes, start: int, end: int) -> None:
        offset = self.lines_before - self.head.count(b"\n")
        try:                                  # the new lines read in place, in pieces (formats.csvfile)
            new = read_ahrs(self.path, data if end == len(data) else data[:end], self.time_scale, self.layout,
                            start=start, head=self.head)
        except InputError as err:
            raise _relined(err, self.path, offset) from None
        new["line"] = new["line"] + offset
        if len(self.frame) and len(new) and new["time"].iloc[0] <= self.frame["time"].iloc[-1]:
            raise InputError("time not after the previous row (duplicate or out of order)", file=self.path,
                             line=int(new["line"].iloc[0]), field=(self.layout or {}).get("columns", {}).get(
                                 "time", "time"))
        self.frame = new if not len(self.frame) else pd.concat([self.frame, new], ignore_index=True)

    @property
    def last_time(self):
        return self.frame["time"].iloc[-1] if len(self.frame) else None


class PosLog(_Log):
    """An RTKLIB ``.pos`` file growing: the ``%`` header lines kept, the new epochs read by
    :func:`~boresight.formats.gnss.read_gnss` (through a chunk file in ``scratch``) and appended;
    ``solution`` is the :class:`~boresight.formats.rtklib.PosSolution` so far (None before the first epoch)."""

    def __init__(self, path: Path, scratch: Path):
        super().__init__(path)
        self.scratch = Path(scratch)
        self._clear()

    def _clear(self):
        self.solution = None

    def _split_head(self, data: bytes):
        k = 0
        while k < len(data):
            end = data.find(b"\n", k)
            line = data[k:end]
            if line.strip() and not line.startswith(b"%"):
                return data[:k], k
            k = end + 1
        return data, None                                          # header only (so far)

    def _parse(self, data: bytes, start: int, end: int) -> None:
        chunk = data[start:end]
        offset = self.lines_before - self.head.count(b"\n")
        tmp = write_scratch(self.scratch, "chunk-" + self.path.name, self.head + chunk)
        try:
            new = read_gnss(tmp)
        except InputError as err:
            raise _relined(err, self.path, offset) from None
        epochs = new.epochs.assign(line=new.epochs["line"] + offset)
        old = self.solution
        if old is not None and epochs["time"].iloc[0] <= old.epochs["time"].iloc[-1]:
            raise InputError("epoch time not after the previous epoch", file=self.path,
                             line=int(epochs["line"].iloc[0]))
        if old is None:
            self.solution = replace(new, path=str(self.path), epochs=epochs)
        else:
            self.solution = replace(old, epochs=pd.concat([old.epochs, epochs], ignore_index=True),
                                    cov_ecef_m2=np.concatenate([old.cov_ecef_m2, new.cov_ecef_m2]))

    @property
    def last_time(self):
        return None if self.solution is None else self.solution.epochs["time"].iloc[-1]


class WholeGnss:
    """A small or NMEA GNSS file read whole (its complete lines) whenever it changes. ``sigma_stated``: the
    session states this file's sigma (an NMEA log without GST is then read, as the session loader reads it)."""

    def __init__(self, path: Path, scratch: Path, sigma_stated: bool = False):
        self.path, self.scratch, self.sigma_stated = Path(path), Path(scratch), sigma_stated
        self.key, self.solution, self.sha256, self.partial, self.error = None, None, None, False, None

    def update(self) -> bool:
        prefix = _changed_prefix(self)
        if prefix is None:
            return False
        body = [ln for ln in prefix.data.splitlines() if ln.strip() and not ln.startswith((b"%", b"#"))]
        if not body:
            return False
        tmp = write_scratch(self.scratch, "whole-" + self.path.name, prefix.data)
        try:
            sol = read_gnss(tmp, sigma_stated=self.sigma_stated)
        except InputError as err:
            err = _relined(err, self.path, 0)
            if self.solution is None:
                raise err from None
            self.error, self.key = str(err), None     # an epoch still being written, or broken: looked at again
            return False
        self.error = None
        self.solution = replace(sol, path=str(self.path))
        self.sha256 = hashlib.sha256(prefix.data).hexdigest()
        return True

    @property
    def last_time(self):
        return None if self.solution is None else self.solution.epochs["time"].iloc[-1]
