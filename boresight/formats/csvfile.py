"""Strict CSV files (acquisitions.csv, ahrs.csv, pixels.csv): UTF-8 (a BOM accepted), one header line, blank
lines ignored, fields stripped, as many fields per row as the header; and the field parsers (ISO 8601 naive
times, plain decimal numbers with bounds) that name the file, line and column of a bad value."""

from __future__ import annotations

import csv
import io
import re
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import InputError, NoRowsError, quoted
from ..geometry import timescales
from .textfile import decode_text

__all__ = ["read_csv", "read_csv_columns", "csv_column_pieces", "PIECE_BYTES", "parse_times", "parse_numbers",
           "check_increasing", "iso_fields_fixed", "all_numbers"]

_ISO = re.compile(r"(\d{4})-(\d{2})-(\d{2})[T ](\d{2}):(\d{2}):(\d{2})(\.\d{1,9})?")
_NUMBER = r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?"
# A NUL-joined column (text has no NUL) checked in one pass. Each value is an atomic group: "119" matches
# [+-]?(\d+\.?\d*) three ways, and without the group a bad value after n integers backtracks through all
# 3**n splits (16 integer headings then an "x" took 30 s); a valid value's first, greedy match is its only one.
_ISO_ALL = re.compile(rf"(?:(?>{_ISO.pattern})\x00)*(?>{_ISO.pattern})", re.ASCII)
_NUMBERS = re.compile(rf"(?:(?>{_NUMBER})\x00)*(?>{_NUMBER})", re.ASCII)


def read_csv(path: Path, columns, what: str, data: bytes | None = None):
    """Strict CSV -> (header, list of (line, fields)). Fields are stripped of surrounding blanks.

    ``columns``: the exact header, or a function that validates the header (raises InputError); ``data``:
    the file's bytes when already read (else the file is read)."""
    text = decode_text(path.read_bytes() if data is None else data, path)   # UTF-8 (BOM ok); UTF-16 named
    return _text_rows(text, path, columns, what)


def read_csv_columns(path: Path, columns, what: str, data: bytes | None = None):
    """:func:`read_csv` by columns: (header, line numbers of the rows, {column name: its values}), with the
    same checks and errors. A logger's file -- every line with the header's number of fields, none blank,
    no blanks to strip, no quotes -- is split in one pass (a 36 000-row AHRS log in ~10 ms, not ~100)."""
    text = decode_text(path.read_bytes() if data is None else data, path)
    split = _uniform_split(text)
    if split is None:
        header, rows = _text_rows(text, path, columns, what)
        return header, [n for n, _ in rows], dict(zip(header, (list(c) for c in zip(*(r for _, r in rows)))))
    header, flat, n_rows = split
    _check_header(header, 1, columns, path)
    if not n_rows:
        raise NoRowsError(f"{what} file has no rows", file=path)
    k = len(header)
    return header, list(range(2, n_rows + 2)), {name: flat[k + j::k] for j, name in enumerate(header)}


#: a plain CSV body larger than this is read in pieces of about this many bytes (a whole line each): its rows
#: as Python strings never exist all at once (a 190 MB AHRS log held 16 million of them, ~1 GB, when split whole)
PIECE_BYTES = 4_000_000


def _plain_bytes(data: bytes) -> bool:
    """Whether ``data`` is ASCII with no quote, NUL or lone CR: lines that a piece boundary cannot cut inside a
    field, read by :func:`read_csv_columns` exactly as a whole (bytes searches: no copy of the file)."""
    return data.isascii() and b'"' not in data and b"\x00" not in data and data.count(b"\r") == data.count(b"\r\n")


def csv_column_pieces(path: Path, columns, what: str, data: bytes, *, start: int = 0, head: bytes | None = None):
    """:func:`read_csv_columns` of ``head + data[start:]`` in successive pieces of about :data:`PIECE_BYTES`
    (each the header line and whole lines): yields (header, line numbers, {column: values}) per piece, the
    line numbers and those of every error as in the whole text. Without ``head`` the header is the first
    line of ``data[start:]``. Bounded memory (peak: the bytes plus one piece's strings); a body up to
    PIECE_BYTES, or a text that is not plain ASCII (quotes, NULs, lone CRs, UTF-8 or UTF-16), is one piece,
    read whole as before."""
    if head is None:
        end = data.find(b"\n", start) + 1
        head, start = (data[start:end], end) if end and data[start:end].strip() else (b"", start)
    if len(data) - start <= PIECE_BYTES or not head or not _plain_bytes(data) or not _plain_bytes(head):
        yield read_csv_columns(path, columns, what, head + data[start:])
        return
    head_lines, done, pos, n_rows = head.count(b"\n"), 0, start, 0   # done: the body lines of the earlier pieces
    while pos < len(data):
        end = data.find(b"\n", pos + PIECE_BYTES) + 1 or len(data)
        try:
            header, lines, cols = read_csv_columns(path, columns, what, head + data[pos:end])
        except NoRowsError:
            lines = None                                     # blank lines only: nothing in this piece
        except InputError as err:
            line = err.line + done if err.line is not None and err.line > head_lines else err.line
            raise type(err)(err.message, file=err.file, line=line, field=err.field) from None
        if lines is not None:
            n_rows += len(lines)
            yield header, [n + done for n in lines], cols
        done += data.count(b"\n", pos, end)
        pos = end
    if not n_rows:
        raise NoRowsError(f"{what} file has no rows", file=path)


def _uniform_split(text: str):
    """(header, every row's fields in one flat list, number of rows) of a plain file whose lines all have
    the header's number of fields, with no blank line (one final newline allowed) and nothing to strip;
    None for any other file (it is read row by row)."""
    if _needs_csv_module(text) or _has_blank(text):
        return None
    body = text[:-1] if text.endswith("\n") else text
    c = body.partition("\n")[0].count(",")
    if not _lines_have_commas(body, c):
        return None
    flat = body.replace("\n", ",").split(",")
    return flat[:c + 1], flat, len(flat) // (c + 1) - 1


_KEEP_SEPARATORS = bytes(b for b in range(256) if b not in b",\n")   # bytes.translate deletes these


def _lines_have_commas(body: str, c: int) -> bool:
    """``all(len(line) > c and line.count(",") == c for line in body.split("\\n"))``: every line has c
    commas and something else (a line of c commas is a blank row), without a string per line. The commas
    and newlines, kept in order (in UTF-8 no other character has their bytes; "surrogatepass": a str may
    hold a lone surrogate, which is no error here), must be c commas per line."""
    separators = body.encode("utf-8", "surrogatepass").translate(None, _KEEP_SEPARATORS)
    n_lines = (len(separators) + 1) // (c + 1)
    if separators != ((b"," * c + b"\n") * n_lines)[:-1]:
        return False
    blank = "," * c
    return f"\n{blank}\n" not in f"\n{body}\n"


def _check_header(header, header_line, columns, path) -> None:
    if callable(columns):
        columns(header)
    elif header != list(columns):
        raise InputError(f"header must be exactly {','.join(columns)} (found {quoted(','.join(header))})",
                         file=path, line=header_line)


def _text_rows(text: str, path: Path, columns, what: str):
    lines = _plain_rows(text)
    if lines is None:
        lines = _csv_module_rows(text, path)
    it = iter(lines)
    first = next(it, None)
    if first is None:
        raise InputError(f"empty {what} file (no header)", file=path)
    header_line, header = first
    _check_header(header, header_line, columns, path)
    rows = []
    for n, fields_ in it:   # checked as they are read: an error names the first bad line, whichever reader
        if len(fields_) != len(header):
            raise InputError(f"{len(fields_)} fields, the header has {len(header)}", file=path, line=n)
        rows.append((n, fields_))
    if not rows:
        raise NoRowsError(f"{what} file has no rows", file=path)
    return header, rows


def _csv_module_rows(text: str, path: Path):
    """The non-blank rows of any CSV text as (line, stripped fields), read by the csv module (quotes, NULs,
    lone CRs); a malformed row is an InputError at its line, raised when the reading reaches it."""
    reader = csv.reader(io.StringIO(text, newline=""))
    try:
        for fields_ in reader:
            if fields_ and not all(not f.strip() for f in fields_):
                yield reader.line_num, [f.strip() for f in fields_]
    except csv.Error as e:
        raise InputError(f"not valid CSV ({e})", file=path, line=reader.line_num) from None


_NOT_PLAIN = re.compile(r'["\x00]|\r(?!\n)')   # a quote, a NUL or a lone CR: the csv module reads it
_BLANK = re.compile(r"[^\S\n]")                # whitespace other than a newline: fields to strip
# The ASCII characters _BLANK matches: its \s (a str pattern, no re.ASCII) is str.isspace().
_ASCII_BLANKS = tuple(c for c in map(chr, range(128)) if c.isspace() and c != "\n")


def _needs_csv_module(text: str) -> bool:
    """``_NOT_PLAIN.search(text) is not None`` without a regex pass over the text: a quote, a NUL, or a lone
    CR -- every CRLF holds one CR and CRLFs cannot overlap, so the lone CRs are the CRs less the CRLFs."""
    return '"' in text or "\x00" in text or ("\r" in text and text.count("\r") != text.count("\r\n"))


def _has_blank(text: str) -> bool:
    """``_BLANK.search(text) is not None``: whether the text holds whitespace other than a newline. An ASCII
    text (``isascii`` costs nothing) is searched for each of the few ASCII blanks; any other by the regex,
    which also knows the Unicode ones (NBSP, U+2028, ...)."""
    if text.isascii():
        return any(c in text for c in _ASCII_BLANKS)
    return _BLANK.search(text) is not None


def _plain_rows(text: str) -> list | None:
    """A file with no quotes, NULs or lone CRs (every logger's CSV) split on newlines and commas: the
    non-blank rows as (line, stripped fields), the header first, which is what the csv module returns for
    it (:func:`_csv_module_rows`), several times faster; None for any other file."""
    if _needs_csv_module(text):
        return None
    strip = _has_blank(text)
    rows = []
    for n, line in enumerate(text.split("\n"), start=1):
        if strip:
            if line.replace(",", "").strip():
                rows.append((n, [f.strip() for f in line.split(",")]))
        elif line.replace(",", ""):
            rows.append((n, line.split(",")))
    return rows


def iso_fields_fixed(values) -> np.ndarray | None:
    """The (n, 7) fields (y, mo, d, h, mi, s, ns) of ISO times that all have one length and the pattern
    (a logger's column), read as digit columns in one pass; None otherwise (then each is parsed alone).

    Accepts exactly what ``_ISO_ALL.fullmatch("\\x00".join(values))`` accepts: the values are checked by
    character position (:func:`_iso_layout_ok`) unless one holds a NUL (then it may be several times,
    which only the regex can split)."""
    n = len(values)
    width = len(values[0]) if n else 0
    if width < 19 or any(len(v) != width for v in values):
        return None
    joined = "".join(values)
    if not joined.isascii():
        return None                 # _ISO_ALL (re.ASCII, an ASCII pattern) matches ASCII text only
    chars = np.frombuffer(joined.encode("ascii"), np.uint8).reshape(n, width)
    if "\x00" in joined:
        if not _ISO_ALL.fullmatch("\x00".join(values)):
            return None
    elif not _iso_layout_ok(chars):
        return None
    digits = chars.astype(np.int64) - 48
    fields = np.zeros((n, 7), dtype=np.int64)
    for j, (a, b) in enumerate(((0, 4), (5, 7), (8, 10), (11, 13), (14, 16), (17, 19), (20, width))):
        fields[:, j] = digits[:, a:b] @ (10 ** np.arange(b - a - 1, -1, -1, dtype=np.int64))
    if width > 20:
        fields[:, 6] *= 10 ** (29 - width)     # the fraction's digits -> ns
    return fields


_ISO_DIGITS = [0, 1, 2, 3, 5, 6, 8, 9, 11, 12, 14, 15, 17, 18]   # yyyy-mm-ddThh:mm:ss
_ISO_SEPARATORS = {4: b"-", 7: b"-", 10: b"T ", 13: b":", 16: b":"}


def _iso_layout_ok(chars: np.ndarray) -> bool:
    """Whether every row of ``chars`` (n values of one width, as ASCII codes, no NUL) is a whole ``_ISO``
    match, i.e. ``yyyy-mm-dd[T ]hh:mm:ss`` then, past 19 characters, a point and 1 to 9 digits (widths 19 and
    21 to 29; no other width can match)."""
    width = chars.shape[1]
    if width == 20 or width > 29:
        return False
    if not (chars[:, _ISO_DIGITS] - 48 <= 9).all():   # uint8: a code below "0" wraps round, above 9
        return False
    for j, allowed in _ISO_SEPARATORS.items():
        if not np.isin(chars[:, j], np.frombuffer(allowed, np.uint8)).all():
            return False
    return width == 19 or bool((chars[:, 19] == ord(".")).all() and (chars[:, 20:] - 48 <= 9).all())


def parse_times(values, lines, path, column, scale):
    """ISO 8601 naive strings -> datetime64[ns] GPST; UTC 23:59:60[.f] only for the leap second itself."""
    what = "is not a naive ISO 8601 time (yyyy-mm-ddThh:mm:ss[.fff], no time zone)"
    fields = iso_fields_fixed(values)
    if fields is None:
        fields = np.zeros((len(values), 7), dtype=np.int64)
        for k, s in enumerate(values):
            m = _ISO.fullmatch(s)
            if not m:
                raise InputError(f"{quoted(s)} {what}", file=path, line=lines[k], field=column)
            fields[k, :6] = [int(g) for g in m.groups()[:6]]
            fields[k, 6] = int((m[7] or ".")[1:].ljust(9, "0"))
    try:
        return timescales.fields_to_gpst(*fields[:, :6].T, scale, ns=fields[:, 6])
    except timescales.TimeFieldError as e:
        raise InputError(f"{quoted(values[e.index])} {what}: {e.reason}", file=path, line=lines[e.index],
                         field=column) from None


def all_numbers(values) -> bool:
    """Whether every string is a plain decimal number (``[+-]digits[.digits][e[+-]digits]``), in one pass."""
    return bool(len(values)) and _NUMBERS.fullmatch("\x00".join(values)) is not None


def parse_numbers(values, lines, path, column, lo, hi, lo_open=False):
    ok = (np.ones(len(values), bool) if all_numbers(values)
          else pd.Series(values, dtype=object).str.fullmatch(_NUMBER).to_numpy(dtype=bool))
    if not ok.all():
        k = int(np.flatnonzero(~ok)[0])
        raise InputError(f"{quoted(values[k])} is not a number", file=path, line=lines[k], field=column)
    v = np.array(values, dtype=float)
    bad = ~np.isfinite(v) | (v < lo) | (v > hi) | ((v == lo) if lo_open else False)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        lb = "(" if lo_open else "["
        raise InputError(f"{quoted(values[k])} is outside {lb}{lo:g}, {hi:g}]", file=path, line=lines[k], field=column)
    return v


def check_increasing(t, lines, path, column, before=None):
    """Each time after the one before (``before``: the time of the row before the first, or None)."""
    if before is not None and len(t) and t[0] <= before:
        bad = np.array([-1])
    else:
        bad = np.flatnonzero(np.diff(t.astype(np.int64)) <= 0)
    if bad.size:
        raise InputError("time not after the previous row (duplicate or out of order)", file=path,
                         line=lines[bad[0] + 1], field=column)
