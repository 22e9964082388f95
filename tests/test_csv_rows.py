"""Rows of a strict CSV file: the fast split of a plain file (no quotes, NULs or lone CRs) gives what the
standard library's csv module gives for the same text (the module is the authority), blank lines, blank
fields, surrounding blanks, CRLF and a BOM included; the same errors with the same line numbers."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np
import pytest

from boresight.errors import InputError
from boresight.formats.csvfile import _plain_rows, read_csv

P = Path("x.csv")


def _csv_module_rows(text: str):
    """What read_csv returned before the fast path: csv.reader, blank rows skipped, fields stripped."""
    reader = csv.reader(io.StringIO(text, newline=""))
    out = []
    for fields in reader:
        if fields and not all(not f.strip() for f in fields):
            out.append((reader.line_num, [f.strip() for f in fields]))
    return out


def _random_text(rng) -> str:
    pieces = ["a", "1.5", "-2e3", "", " ", "\t", "x y", "\u00a0", "T01", ","]
    lines = []
    for _ in range(rng.integers(1, 12)):
        kind = rng.integers(0, 6)
        if kind == 0:
            lines.append("")
        elif kind == 1:
            lines.append(" , ,\t")
        else:
            lines.append(",".join(rng.choice(pieces) for _ in range(rng.integers(1, 5))))
    return ("\r\n" if rng.integers(0, 2) else "\n").join(lines) + ("\n" if rng.integers(0, 2) else "")


def test_plain_split_is_the_csv_modules_on_500_random_files():
    rng = np.random.default_rng(7)
    for _ in range(500):
        text = _random_text(rng)
        got = _plain_rows(text)
        assert got is not None, repr(text)
        assert got == _csv_module_rows(text), repr(text)


@pytest.mark.parametrize("text", ['a,"b,c"\n1,2\n', "a,b\n1,\x002\n", "a,b\r1,2\r"])
def test_quotes_nuls_and_lone_crs_go_to_the_csv_module(text):
    assert _plain_rows(text) is None


def test_a_quoted_field_is_still_read_by_the_csv_module():
    header, rows = read_csv(P, ["a", "b"], "test", data=b'a,b\n"1,5",2\n')
    assert rows == [(2, ["1,5", "2"])]


def test_errors_name_the_same_lines_on_both_paths():
    plain = b"a,b\n\n1,2\n3\n"
    quoted = b'a,b\n\n"1",2\n3\n'
    for data in (plain, quoted):
        with pytest.raises(InputError, match="1 fields, the header has 2") as e:
            read_csv(P, ["a", "b"], "test", data=data)
        assert e.value.line == 4
    for data in (b"b,a\n1,2\n", b'"b",a\n1,2\n'):
        with pytest.raises(InputError, match="header must be exactly a,b") as e:
            read_csv(P, ["a", "b"], "test", data=data)
        assert e.value.line == 1
    for data in (b"a,b\n\n", b'"a",b\n'):
        with pytest.raises(InputError, match="has no rows"):
            read_csv(P, ["a", "b"], "test", data=data)
    for data in (b"\n , \n", b""):
        with pytest.raises(InputError, match="no header"):
            read_csv(P, ["a", "b"], "test", data=data)


def test_a_bom_and_crlf_are_read_as_the_header():
    header, rows = read_csv(P, ["a", "b"], "test", data="\ufeffa,b\r\n1,2\r\n".encode())
    assert header == ["a", "b"] and rows == [(2, ["1", "2"])]


def _columns_from_rows(path, columns, data):
    """What read_ahrs built from read_csv's rows before read_csv_columns: the authority."""
    header, rows = read_csv(path, columns, "test", data=data)
    return header, [n for n, _ in rows], dict(zip(header, (list(c) for c in zip(*(r for _, r in rows)))))


def _outcome(f, *args):
    try:
        return f(*args)
    except InputError as e:
        return ("error", str(e))


def test_columns_in_one_split_are_read_csvs_on_1000_random_files():
    """Uniform logger files (split in one pass) and every irregularity that sends a file to the row reader
    (a blank or all-comma line, a short or long row, blanks, CRLF, quotes, a header only, an empty file, a
    wrong header): the same header, line numbers and values, or the same error at the same line."""
    from boresight.formats.csvfile import read_csv_columns
    rng = np.random.default_rng(11)
    values = ["1.5", "-2", "2026-06-15T08:30:00.050", "x", "", "7e3"]
    uniform = 0
    for _ in range(1000):
        k = int(rng.integers(1, 5))
        names = [f"c{j}" for j in range(k)]
        lines = [",".join(names)] + [",".join(rng.choice(values, k)) for _ in range(rng.integers(0, 8))]
        damage = int(rng.integers(0, 9))
        if damage == 1 and len(lines) > 1:
            lines.insert(int(rng.integers(1, len(lines) + 1)), "")
        elif damage == 2 and len(lines) > 1:
            lines[int(rng.integers(1, len(lines)))] += ",9"
        elif damage == 3 and len(lines) > 1 and k > 1:
            lines[int(rng.integers(1, len(lines)))] = "1"
        elif damage == 4:
            lines.append("," * (k - 1))
        elif damage == 5 and len(lines) > 1:
            lines[-1] = " " + lines[-1]
        elif damage == 6:
            lines[0] = lines[0].replace("c0", "z0")
        text = ("\r\n" if damage == 7 else "\n").join(lines) + ("\n" if rng.integers(0, 2) else "")
        if damage == 8:
            text = ""
        data = text.encode()
        columns = names if rng.integers(0, 2) else (lambda h: None)
        expected = _outcome(_columns_from_rows, P, columns, data)
        got = _outcome(read_csv_columns, P, columns, "test", data)
        assert got == expected, repr(text)
        uniform += damage in (0, 6) and len(lines) > 1
    assert uniform > 150   # the one-pass split itself was exercised, not only the fallback
