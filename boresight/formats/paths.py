"""Paths named by input files stay inside the session folder; outputs never overwrite the inputs.

``resolve_inside(root, value, file=, line=, field=)`` turns a path written in ``session.toml`` or
``acquisitions.csv`` into a path under ``root``. The check is *lexical* and done before the file system
is touched: the value is joined to ``root`` and normalised with ``os.path.normpath``, and must still lie
under ``root``, so ``../outside/T05.png`` or ``../../../../etc/passwd`` is refused without the target
ever being opened or stat-ed; ``a/../b.png`` (which stays inside) is accepted and becomes ``b.png``.
Symbolic links are *not* resolved for this check: a link the user placed inside the session folder is
their choice and is followed when the file is read, even if it points elsewhere (only ``..`` written in
a path is refused). Also refused: an empty value, an absolute path (``/x``, ``C:/x``, ``//server/x``),
a NUL byte or other control character, a backslash (``images\\a.png``: write ``/``, the separator that
works everywhere; a backslash is a file-name character on Linux and a separator on Windows, so such a
session would not mean the same file on both), a trailing ``/`` (a folder, not a file) and a path that
is the session folder itself. The refusal is one line naming the session file, line and key.

``check_output_path(path, inputs=, input_dirs=, what=)`` refuses an output that is an input of the run
or lies inside one (``Path.resolve()`` comparison, symlinks followed, plus ``os.path.samefile`` for an
existing output, so a hard link to an input counts as the input), or that overlaps an input folder
(is it, inside it, or contains it). The message names the path as the user gave it.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable
from pathlib import Path

from ..errors import InputError

__all__ = ["resolve_inside", "check_output_path"]

_CONTROL = re.compile(r"[\x00-\x1f\x7f]")
_DRIVE = re.compile(r"[A-Za-z]:")


def resolve_inside(root: str | Path, value: str, *, file: str | Path | None, line: int | None = None,
                   field: str | None = None) -> Path:
    """``root / value`` with ``..`` normalised away, or InputError if it would leave ``root`` (see the
    module docstring). Nothing is opened or stat-ed."""
    def refuse(why):
        return InputError(f"{value!r} {why}", file=file, line=line, field=field)

    if not isinstance(value, str) or not value.strip():
        raise InputError("empty path", file=file, line=line, field=field)
    if "\x00" in value:
        raise refuse("contains a NUL byte")
    if _CONTROL.search(value):
        raise refuse("contains a control character")
    if "\\" in value:
        raise refuse("contains a backslash: write paths with '/' (relative to the session folder)")
    if value.startswith("/") or _DRIVE.match(value) or os.path.isabs(value):
        raise refuse("is an absolute path: paths are relative to the session folder")
    if value.endswith("/"):
        raise refuse("ends with '/': it must name a file, not a folder")
    base = os.path.normpath(os.path.abspath(os.fspath(root)))
    joined = os.path.normpath(os.path.join(base, value))
    if joined == base:
        raise refuse("names the session folder itself, not a file in it")
    if os.path.commonpath([base, joined]) != base:
        raise refuse("is outside the session folder ('..' may not leave it)")
    return Path(root) / os.path.relpath(joined, base)


def _inside(child: Path, parent: Path) -> bool:
    return child == parent or parent in child.parents


def check_output_path(path: str | Path, *, inputs: Iterable[str | Path],
                      input_dirs: Iterable[str | Path] = (), what: str = "output") -> Path:
    """Refuse (InputError naming ``path`` as given) an output that is, or is inside, any of ``inputs``
    (files or folders; hard links count), or that is inside or contains any of ``input_dirs``.
    Returns ``path`` as a Path."""
    shown = os.fspath(path)  # as the user wrote it (Path would drop a './')
    given = Path(path)
    out = given.resolve()
    exists = os.path.lexists(given)

    def refuse(why, other):
        return InputError(f"{why} {other} (outputs must never overwrite or sit inside the inputs)",
                          file=shown, field=what)

    for inp in inputs:
        ip = Path(inp)
        res = ip.resolve()
        if out == res or (exists and ip.exists() and _samefile(given, ip)):
            raise refuse("is an input of this run:", ip)
        if _inside(out, res):
            raise refuse("is inside the input", ip)
    for d in input_dirs:
        dp = Path(d)
        res = dp.resolve()
        if _inside(out, res):
            raise refuse("is inside the input folder", dp)
        if _inside(res, out):
            raise refuse("contains the input folder", dp)
    return given


def _samefile(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False
