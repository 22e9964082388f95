"""Reading input files defensively: the one input door, regular files only, a size limit, UTF-8 text.

**The input door**: ``check_input(path, what=, kind=, max_bytes=)`` is what every command calls before it
reads a file or a folder -- an argument, a path named in ``session.toml`` or ``acquisitions.csv``, a file
that appears under ``watch``. It follows symbolic links with one ``os.stat`` (the kernel stops a loop with
``ELOOP``: a loop is never followed round) and refuses, with a one-line ``InputError`` naming the path as
given, what is not the ``kind`` asked for: "is a symlink loop", "is a dangling link (to 'x')", "is a FIFO
(named pipe)", "is a socket", "is a character device" (``/dev/zero``), "is a folder" (a file was asked
for), "is a file" (a folder was asked for), "not found"; and a file larger than ``max_bytes``.
``input_problem(path)`` is the same look without a refusal (what is wrong, or None), used by the output
guard on every input of a command.

``read_regular_file(path, max_bytes=..., what=...)`` refuses, with a one-line ``InputError``, a path that
does not exist, is a folder, a FIFO (named pipe), a socket or a device -- checked with ``os.stat``
*before* opening, and again with ``os.fstat`` on the descriptor opened with ``O_NONBLOCK``, so a FIFO can
never block the reader -- and a file larger than ``max_bytes`` (read at most ``max_bytes + 1`` bytes, so a
file that grows while being read is refused too).

``decode_text(data, path)`` decodes UTF-8 (a UTF-8 byte-order mark is accepted and dropped). UTF-16 and
UTF-32 text (a byte-order mark ``FF FE`` / ``FE FF`` / ``FF FE 00 00`` / ``00 00 FE FF``, or, without one,
NUL bytes at every other position -- what PowerShell's ``>`` writes) is named as such, with how to fix it;
other NUL bytes mean a binary file (``not UTF-8 text: NUL byte at byte N``). Invalid UTF-8 is ``not UTF-8
text (byte N)`` like the CSV reader of ``formats/session.py``, unless ``errors="replace"`` asks for
replacement characters.
"""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path

from ..errors import InputError, quoted

__all__ = ["read_regular_file", "open_regular_file", "decode_text", "utf16_kind", "file_kind", "check_input",
           "input_refusal", "input_problem", "INPUT_KINDS"]

#: what :func:`check_input` may be asked for: a regular file, a folder, or either
INPUT_KINDS = ("file", "folder", "any")

_BOMS = ((b"\xff\xfe\x00\x00", "UTF-32 little-endian", "FF FE 00 00"),
         (b"\x00\x00\xfe\xff", "UTF-32 big-endian", "00 00 FE FF"),
         (b"\xff\xfe", "UTF-16 little-endian", "FF FE"),
         (b"\xfe\xff", "UTF-16 big-endian", "FE FF"))
_FIX = ("re-save it as UTF-8 (PowerShell's '>' writes UTF-16: use '| Out-File -Encoding utf8', "
        "or convert with 'iconv -f UTF-16 -t UTF-8')")


def file_kind(mode: int) -> str | None:
    """What a non-regular ``st_mode`` is ("a folder", "a FIFO (named pipe)", ...); None if regular."""
    if stat.S_ISREG(mode):
        return None
    for test, name in ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
                       (stat.S_ISSOCK, "a socket"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device")):
        if test(mode):
            return name
    return "not a regular file"


def _human(n: int) -> str:
    return f"{n / 1e6:g} MB" if n >= 1_000_000 else f"{n / 1e3:g} kB" if n >= 1000 else f"{n} bytes"


def _stat(path: str | Path) -> tuple[os.stat_result | None, str | None]:
    """(``os.stat`` of ``path``, None) or (None, what is wrong: "missing", "is a symlink loop", ...)."""
    try:
        return os.stat(path), None
    except FileNotFoundError:
        if os.path.islink(path):
            try:
                return None, f"is a dangling link (to {quoted(os.readlink(path))})"
            except OSError:
                return None, "is a dangling link"
        return None, "missing"
    except OSError as e:
        if e.errno == errno.ELOOP:
            return None, "is a symlink loop"
        if e.errno == errno.ENOTDIR:
            return None, "missing"
        if e.errno == errno.ENAMETOOLONG:
            return None, "is a path too long for the file system"
        return None, f"cannot be accessed ({e.strerror})"
    except ValueError:                                   # an embedded NUL byte
        return None, "cannot be accessed (a NUL byte in the path)"


def input_problem(path: str | Path) -> str | None:
    """What makes ``path`` unreadable as an input ("is a symlink loop", "is a FIFO (named pipe)", ...), or
    None for a regular file, a folder, or nothing there (a reader says "not found" in its own words)."""
    st, problem = _stat(path)
    if st is None:
        return None if problem == "missing" else problem
    kind = file_kind(st.st_mode)
    return None if kind in (None, "a folder") else f"is {kind}"


def input_refusal(path: str | Path, *, what: str = "file", kind: str = "file",
                  max_bytes: int | None = None) -> tuple[os.stat_result | None, str | None]:
    """(the ``os.stat`` of ``path``, None) when it passes the door (:func:`check_input`), else (None, why it
    does not: "not found", "is a symlink loop, not a regular image", ...)."""
    if kind not in INPUT_KINDS:
        raise ValueError(kind)
    st, problem = _stat(path)
    wanted = {"file": f"a regular {what}", "folder": "a folder", "any": f"a regular {what} or a folder"}[kind]
    if st is None:
        return None, "not found" if problem == "missing" else f"{problem}, not {wanted}"
    found = file_kind(st.st_mode)
    if found is None and kind == "folder":
        return None, f"is a file, not {wanted}"
    if found is not None and not (found == "a folder" and kind != "file"):
        return None, f"is {found}, not {wanted}"
    if max_bytes is not None and found is None and st.st_size > max_bytes:
        return None, f"{what} is {_human(st.st_size)}, more than the {_human(max_bytes)} limit"
    return st, None


def check_input(path: str | Path, *, what: str = "file", kind: str = "file",
                max_bytes: int | None = None) -> os.stat_result:
    """The input door (module docstring): the ``os.stat`` of ``path`` when it is a ``kind`` ("file": a
    regular file, "folder", "any": either) of at most ``max_bytes`` bytes (files); else ``InputError``
    naming ``path`` and what it is, in one line, without opening it. ``what`` names it ("image", ...)."""
    st, why = input_refusal(path, what=what, kind=kind, max_bytes=max_bytes)
    if why:
        raise InputError(f"{what} not found" if why == "not found" else why, file=path)
    return st


def open_regular_file(path: str | Path, *, max_bytes: int, what: str = "file") -> tuple[int, os.stat_result]:
    """A descriptor (``O_NONBLOCK``: a FIFO put in between can never block) on the regular file ``path``
    that passed the door, and its ``os.stat``; the caller closes it."""
    st = check_input(path, what=what, max_bytes=max_bytes)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0) | getattr(os, "O_BINARY", 0)
    try:
        fd = os.open(path, flags)
    except OSError as e:
        raise InputError(f"cannot read ({e.strerror})", file=path) from None
    kind = file_kind(os.fstat(fd).st_mode)  # replaced between stat and open?
    if kind:
        os.close(fd)
        raise InputError(f"is {kind}, not a regular {what}", file=path)
    return fd, st


def read_regular_file(path: str | Path, *, max_bytes: int, what: str = "file") -> bytes:
    """The bytes of the regular file ``path`` (through the door: links followed, never round a loop), at
    most ``max_bytes``; else InputError."""
    path = Path(path)
    fd, st = open_regular_file(path, max_bytes=max_bytes, what=what)
    try:
        chunks, total = [], 0
        step = max(st.st_size + 1, 1 << 16)    # the whole file in one read (a single chunk is joined without a copy)
        while total <= max_bytes:
            chunk = os.read(fd, min(step, max_bytes + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
    except OSError as e:
        raise InputError(f"cannot read ({e.strerror})", file=path) from None
    finally:
        os.close(fd)
    if total > max_bytes:
        raise InputError(f"{what} is more than the {_human(max_bytes)} limit", file=path)
    return b"".join(chunks)


def utf16_kind(data: bytes) -> str | None:
    """"UTF-16 little-endian (byte-order mark FF FE)" etc. when ``data`` looks like UTF-16/32 text."""
    for bom, name, hexa in _BOMS:
        if data.startswith(bom):
            return f"{name}, byte-order mark {hexa}"
    sample = data[:4096]
    half = len(sample) // 2
    if half >= 2:
        even, odd = sample[0:2 * half:2].count(0), sample[1:2 * half:2].count(0)
        if odd >= 0.4 * half and even <= 0.05 * half:
            return "UTF-16 little-endian, no byte-order mark: NUL bytes every other byte"
        if even >= 0.4 * half and odd <= 0.05 * half:
            return "UTF-16 big-endian, no byte-order mark: NUL bytes every other byte"
    return None


def decode_text(data: bytes, path: str | Path, *, errors: str = "strict") -> str:
    """UTF-8 text (BOM accepted) -> str; UTF-16/32, NUL bytes and (with ``errors="strict"``) invalid
    UTF-8 raise InputError."""
    kind = utf16_kind(data)
    if kind:
        raise InputError(f"not UTF-8 text: it is {kind}; {_FIX}", file=path)
    skip = 3 if data.startswith(b"\xef\xbb\xbf") else 0  # byte offsets below count from the file's start
    nul = data.find(b"\x00", skip)
    if nul >= 0:
        raise InputError(f"not UTF-8 text: NUL byte at byte {nul} (a binary file?)", file=path,
                         line=data.count(b"\n", 0, nul) + 1)
    try:
        return data[skip:].decode("utf-8", errors=errors)
    except UnicodeDecodeError as e:
        at = e.start + skip
        raise InputError(f"not UTF-8 text (byte {at})", file=path, line=data.count(b"\n", 0, at) + 1) from None
