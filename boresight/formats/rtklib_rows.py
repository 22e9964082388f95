"""The solution rows of an RTKLIB .pos file (:mod:`.rtklib` reads the header and checks the values): the
two time tokens and the wanted columns of every row, as numbers, with the line of each row.

A well-formed file (RTKLIB's own output: date rows of one width, or week and time-of-week rows) is read a
column at a time; any other file, and every file with an error, row by row, which names the first bad row
and field. The column path accepts only what the row path accepts, and gives the same values
(tests/test_rtklib_columns.py)."""

from __future__ import annotations

import re

import numpy as np

from ..errors import InputError, quoted
from ..geometry import timescales
from .csvfile import all_numbers, iso_fields_fixed

__all__ = ["parse_rows"]

_NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")
_DATE = re.compile(r"(\d{4})/(\d{1,2})/(\d{1,2})")
_CLOCK = re.compile(r"(\d{1,2}):(\d{1,2}):(\d{1,2})(\.\d*)?")


def _number(text, path, line, field):
    if not _NUMBER.fullmatch(text):
        raise InputError(f"{quoted(text)} is not a number", file=path, line=line, field=field)
    return float(text)


def parse_rows(path, lines, names, head_index, wanted):
    """Solution rows -> (time fields per row, (N, 13) values of ``wanted``, line numbers).

    A date row gives (0, y, mo, d, hh, mm, s, ns) and a week row (1, week, tow, 0, ...). A well-formed file
    (fixed-width date rows, or week rows) is read a column at a time (:func:`_parse_rows_columns`); any
    other file, and every file with an error, row by row (which names the first bad row and field)."""
    fast = _parse_rows_columns(lines, names, head_index, wanted)
    if fast is not None:
        return fast
    ncol = 2 + len(names)
    col = [2 + names.index(c) for c in wanted]
    times, values, line_numbers = [], [], []
    for i, text in enumerate(lines):
        if text.startswith("%") or not text.strip():
            continue
        n = i + 1
        if i < head_index:
            raise InputError("solution row before the column-header line", file=path, line=n)
        tokens = text.split()
        if len(tokens) != ncol:
            raise InputError(f"{len(tokens)} fields, the column header announces {ncol}", file=path, line=n)
        times.append(_time_fields(tokens[0], tokens[1], path, n))
        values.append([_number(tokens[k], path, n, c) for k, c in zip(col, wanted)])
        line_numbers.append(n)
    if not times:
        raise InputError("no solution epochs", file=path)
    return np.array(times, dtype=float), np.array(values, dtype=float), np.array(line_numbers)


def _parse_rows_columns(lines, names, head_index, wanted):
    """:func:`parse_rows` for a file whose every solution row is well formed, with fixed-width date times or
    week and time-of-week (RTKLIB's own output): each column checked and converted in one pass. None for any
    other file, which is then read row by row: this path only accepts what that one accepts, and gives the
    same values."""
    ncol = 2 + len(names)
    rows, line_numbers = [], []
    for i, text in enumerate(lines):
        if text.startswith("%") or not text.strip():
            continue
        tokens = text.split()
        if i < head_index or len(tokens) != ncol:
            return None
        rows.append(tokens)
        line_numbers.append(i + 1)
    if not rows:
        return None
    columns = list(zip(*rows))
    times = _time_columns(columns[0], columns[1])
    cols = [columns[2 + names.index(c)] for c in wanted]
    if times is None or not all(all_numbers(c) for c in cols):
        return None
    return times, np.array(cols, dtype=float).T, np.array(line_numbers)


_WEEKS = re.compile(r"(?:(?>\d{1,5})\x00)*(?>\d{1,5})", re.ASCII)   # atomic: see csvfile._NUMBERS


def _time_columns(first, second) -> np.ndarray | None:
    """The time fields of :func:`_time_fields` for whole columns: every row a fixed-width date
    (yyyy/mm/dd hh:mm:ss.fff) or every row a week and a time of week within bounds; None otherwise."""
    n = len(first)
    times = np.zeros((n, 8))
    dates = "\x00".join(first)
    if dates.count("/") == 2 * n and "-" not in dates:
        fields = iso_fields_fixed([f"{d} {c}".replace("/", "-") for d, c in zip(first, second)])
        if fields is None:
            return None
        times[:, 1:] = fields
        return times
    if not _WEEKS.fullmatch(dates) or not all_numbers(second):
        return None
    week, tow = np.array(first, dtype=float), np.array(second, dtype=float)
    if (week > 10000).any() or not ((tow >= 0) & (tow < timescales.SECONDS_PER_WEEK + 1)).all():
        return None
    times[:, 0], times[:, 1], times[:, 2] = 1, week, tow
    return times


def _time_fields(t1, t2, path, line):
    """Two time tokens -> (0, y, mo, d, hh, mm, whole s, ns) or (1, week, tow, 0, 0, 0, 0, 0)."""
    if "/" in t1:
        d, c = _DATE.fullmatch(t1), _CLOCK.fullmatch(t2)
        if not d or not c:
            raise InputError(f"'{t1} {t2}' is not a time yyyy/mm/dd hh:mm:ss.sss", file=path, line=line,
                             field="time")
        frac = (c.group(4) or ".")[1:10]
        return (0, *(int(g) for g in d.groups()), int(c.group(1)), int(c.group(2)), int(c.group(3)),
                int(frac.ljust(9, "0")))
    if not t1.isdigit() or len(t1) > 5:
        raise InputError(f"'{t1} {t2}' is not a time (week tow or yyyy/mm/dd hh:mm:ss)", file=path, line=line,
                         field="time")
    if int(t1) > 10000:
        raise InputError(f"GPS week {t1} is implausible (> 10000)", file=path, line=line, field="time")
    tow = _number(t2, path, line, "time")
    if not 0 <= tow < timescales.SECONDS_PER_WEEK + 1:
        raise InputError(f"time of week {tow} s is outside [0, 604800)", file=path, line=line, field="time")
    return (1, int(t1), tow, 0, 0, 0, 0, 0)
