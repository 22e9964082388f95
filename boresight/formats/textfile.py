"""Reading input files defensively: regular files only, a size limit, UTF-8 text with a clear message.

``read_regular_file(path, max_bytes=..., what=...)`` refuses, with a one-line ``InputError``, a path that
does not exist, is a directory, a FIFO (named pipe), a socket or a device -- checked with ``os.stat``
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

import os
import stat
from pathlib import Path

from ..errors import InputError

__all__ = ["read_regular_file", "decode_text", "utf16_kind", "file_kind"]

_BOMS = ((b"\xff\xfe\x00\x00", "UTF-32 little-endian", "FF FE 00 00"),
         (b"\x00\x00\xfe\xff", "UTF-32 big-endian", "00 00 FE FF"),
         (b"\xff\xfe", "UTF-16 little-endian", "FF FE"),
         (b"\xfe\xff", "UTF-16 big-endian", "FE FF"))
_FIX = ("re-save it as UTF-8 (PowerShell's '>' writes UTF-16: use '| Out-File -Encoding utf8', "
        "or convert with 'iconv -f UTF-16 -t UTF-8')")


def file_kind(mode: int) -> str | None:
    """What a non-regular ``st_mode`` is ("a directory", "a FIFO (named pipe)", ...); None if regular."""
    if stat.S_ISREG(mode):
        return None
    for test, name in ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
                       (stat.S_ISSOCK, "a socket"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device")):
        if test(mode):
            return name
    return "not a regular file"


def _human(n: int) -> str:
    return f"{n / 1e6:g} MB" if n >= 1_000_000 else f"{n / 1e3:g} kB" if n >= 1000 else f"{n} bytes"


def read_regular_file(path: str | Path, *, max_bytes: int, what: str = "file") -> bytes:
    """The bytes of the regular file ``path`` (symlinks followed), at most ``max_bytes``; else InputError."""
    path = Path(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise InputError(f"{what} not found", file=path) from None
    except (OSError, ValueError) as e:  # ValueError: embedded NUL byte in the path
        raise InputError(f"cannot access the {what} ({getattr(e, 'strerror', None) or e})", file=path) from None
    kind = file_kind(st.st_mode)
    if kind:
        raise InputError(f"is {kind}, not a regular {what}", file=path)
    if st.st_size > max_bytes:
        raise InputError(f"{what} is {_human(st.st_size)}, more than the {_human(max_bytes)} limit", file=path)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0) | getattr(os, "O_BINARY", 0)
    try:
        fd = os.open(path, flags)
    except OSError as e:
        raise InputError(f"cannot read ({e.strerror})", file=path) from None
    try:
        kind = file_kind(os.fstat(fd).st_mode)  # replaced between stat and open?
        if kind:
            raise InputError(f"is {kind}, not a regular {what}", file=path)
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
