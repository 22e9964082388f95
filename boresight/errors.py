"""Input errors with a one-line message that names the file, the line and the field."""

from __future__ import annotations

from pathlib import Path

__all__ = ["InputError", "FileChangedError", "NoRowsError", "SolveError", "quoted", "QUOTE_CHARS"]

#: the most characters of a value quoted in a message (a longer one is cut, its length said)
QUOTE_CHARS = 60


def quoted(value, limit: int = QUOTE_CHARS) -> str:
    """``repr(value)`` for a message, cut to about ``limit`` characters with the value's length said: a
    200 000-character field is shown as ``'1111...' (200000 characters)``, never echoed whole. A value whose
    repr is short enough is returned exactly as ``repr`` gives it."""
    text = repr(value)
    if len(text) <= limit:
        return text
    if not isinstance(value, (str, bytes)):
        return f"{text[:limit]}... ({len(text)} characters)"
    head = value[:limit - 2]
    while len(repr(head)) > limit and len(head) > 1:     # escapes (\x01) take several characters each
        head = head[:len(head) * 2 // 3]
    r = repr(head)
    return f"{r[:-1]}...{r[-1]} ({len(value)} {'bytes' if isinstance(value, bytes) else 'characters'})"


class InputError(Exception):
    """Bad input: the CLI prints ``str(err)`` on one line and exits with code 2.

    ``file`` is the offending file (or folder), ``line`` a 1-based line number, ``field`` a column,
    TOML key or parameter name. All are optional; the message says what is wrong.
    """

    def __init__(self, message: str, *, file: str | Path | None = None, line: int | None = None,
                 field: str | None = None):
        self.message = " ".join(str(message).split())  # always one line
        self.file = None if file is None else str(file)
        self.line = line
        self.field = field
        super().__init__(str(self))

    def __str__(self) -> str:
        where = ""
        if self.file is not None:
            where = self.file + (f":{self.line}" if self.line is not None else "") + ": "
        elif self.line is not None:
            where = f"line {self.line}: "
        field = self.field or ""
        if len(field) > QUOTE_CHARS:           # a column name taken from a file's header: cut like a value
            field = f"{field[:QUOTE_CHARS - 3]}... ({len(field)} characters)"
        field = f"{field}: " if field else ""
        return f"{where}{field}{self.message}"


class FileChangedError(InputError):
    """An input file changed after it was read and hashed (e.g. an image rewritten while a session is
    watched): reading it again later may succeed."""


class NoRowsError(InputError):
    """A table file (CSV) holds its header but no row (e.g. a log a test day has only begun to write)."""


class SolveError(Exception):
    """The data are valid but no trustworthy answer exists (too few points, degenerate geometry,
    an estimate implausibly far from the nominal mounting). Also exit code 2, one line.

    ``camera``: the id of the camera refused (None: not one camera's); ``code`` and ``values``: the
    refusal's code and values (:mod:`boresight.estimate.reasons`), when it is one."""

    def __init__(self, message: str, *, camera: str | None = None, code: str | None = None,
                 values: dict | None = None):
        super().__init__(message)
        self.camera, self.code, self.values = camera, code, dict(values or {})
