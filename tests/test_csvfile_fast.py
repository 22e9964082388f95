"""The fast checks of csvfile (plain text, blanks, uniform lines, fixed-width ISO times) against the
regex-based implementations they replaced, kept here verbatim as ``_reference_*``: the same results (values
and types) and the same exceptions, on edge cases, exhaustive short inputs and random ones (fixed seeds)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from boresight.errors import InputError
from boresight.formats import csvfile
from boresight.formats.csvfile import (
    _has_blank,
    _needs_csv_module,
    _plain_rows,
    _uniform_split,
    iso_fields_fixed,
    parse_times,
    read_csv_columns,
)

P = Path("x.csv")

# ---- the implementations replaced (verbatim but for the names) --------------------------------------------

_REF_ISO = re.compile(r"(\d{4})-(\d{2})-(\d{2})[T ](\d{2}):(\d{2}):(\d{2})(\.\d{1,9})?")
_REF_ISO_ALL = re.compile(rf"(?:(?>{_REF_ISO.pattern})\x00)*(?>{_REF_ISO.pattern})", re.ASCII)
_REF_NOT_PLAIN = re.compile(r'["\x00]|\r(?!\n)')
_REF_BLANK = re.compile(r"[^\S\n]")


def _reference_uniform_split(text: str):
    if _REF_NOT_PLAIN.search(text) or _REF_BLANK.search(text):
        return None
    body = text[:-1] if text.endswith("\n") else text
    lines = body.split("\n")
    c = lines[0].count(",")
    if not all(len(line) > c and line.count(",") == c for line in lines):
        return None
    flat = body.replace("\n", ",").split(",")
    return flat[:c + 1], flat, len(lines) - 1


def _reference_plain_rows(text: str) -> list | None:
    if _REF_NOT_PLAIN.search(text):
        return None
    strip = _REF_BLANK.search(text) is not None
    rows = []
    for n, line in enumerate(text.split("\n"), start=1):
        if strip:
            if line.replace(",", "").strip():
                rows.append((n, [f.strip() for f in line.split(",")]))
        elif line.replace(",", ""):
            rows.append((n, line.split(",")))
    return rows


def _reference_text_rows(text: str, path: Path, columns, what: str):
    lines = _reference_plain_rows(text)
    if lines is None:
        lines = csvfile._csv_module_rows(text, path)
    it = iter(lines)
    first = next(it, None)
    if first is None:
        raise InputError(f"empty {what} file (no header)", file=path)
    header_line, header = first
    csvfile._check_header(header, header_line, columns, path)
    rows = []
    for n, fields_ in it:
        if len(fields_) != len(header):
            raise InputError(f"{len(fields_)} fields, the header has {len(header)}", file=path, line=n)
        rows.append((n, fields_))
    if not rows:
        raise InputError(f"{what} file has no rows", file=path)
    return header, rows


def _reference_read_csv_columns(path: Path, columns, what: str, data: bytes | None = None):
    text = csvfile.decode_text(path.read_bytes() if data is None else data, path)
    split = _reference_uniform_split(text)
    if split is None:
        header, rows = _reference_text_rows(text, path, columns, what)
        return header, [n for n, _ in rows], dict(zip(header, (list(c) for c in zip(*(r for _, r in rows)))))
    header, flat, n_rows = split
    csvfile._check_header(header, 1, columns, path)
    if not n_rows:
        raise InputError(f"{what} file has no rows", file=path)
    k = len(header)
    return header, list(range(2, n_rows + 2)), {name: flat[k + j::k] for j, name in enumerate(header)}


def _reference_iso_fields_fixed(values) -> np.ndarray | None:
    n = len(values)
    width = len(values[0]) if n else 0
    if width < 19 or any(len(v) != width for v in values) or not _REF_ISO_ALL.fullmatch("\x00".join(values)):
        return None
    digits = np.frombuffer("".join(values).encode("ascii"), np.uint8).reshape(n, width).astype(np.int64) - 48
    fields = np.zeros((n, 7), dtype=np.int64)
    for j, (a, b) in enumerate(((0, 4), (5, 7), (8, 10), (11, 13), (14, 16), (17, 19), (20, width))):
        fields[:, j] = digits[:, a:b] @ (10 ** np.arange(b - a - 1, -1, -1, dtype=np.int64))
    if width > 20:
        fields[:, 6] *= 10 ** (29 - width)
    return fields


# ---- comparing outcomes --------------------------------------------------------------------------------------

def _outcome(f, *args):
    """What a call gives, comparable with ==: its result (arrays as dtype, shape and bytes) or its exception
    (type, message and, for an InputError, file, line and field)."""
    try:
        return "ok", _comparable(f(*args))
    except InputError as e:
        return "raised", InputError, e.message, e.file, e.line, e.field
    except Exception as e:   # noqa: BLE001 - any exception must be the same one
        return "raised", type(e), str(e)


def _comparable(x):
    if isinstance(x, np.ndarray):
        return "array", x.dtype.str, x.shape, x.tobytes()
    if isinstance(x, (list, tuple)):
        return type(x), tuple(_comparable(v) for v in x)
    if isinstance(x, dict):
        return dict, tuple((k, _comparable(v)) for k, v in x.items())
    return type(x), x


def _same(f, ref, *args):
    got, want = _outcome(f, *args), _outcome(ref, *args)
    assert got == want, args
    return want


# ---- plain text and blanks ----------------------------------------------------------------------------------

_UNICODE = ["\xa0", "\u2028", "\u2029", "\x85", "\u3000", "\u200b", "\ufeff", "é", "°", "١", "\U0001f600",
            "\ud800"]   # a lone surrogate: a str may hold one


def test_the_ascii_blanks_are_the_regexs():
    ascii_blanks = {c for c in map(chr, range(128)) if _REF_BLANK.match(c)}
    assert set(csvfile._ASCII_BLANKS) == ascii_blanks
    assert ascii_blanks == set("\t\x0b\x0c\r\x1c\x1d\x1e\x1f ")


@pytest.mark.parametrize("context", ["", "a,b\n1,2", "a,é\n1,2"])
def test_every_ascii_and_some_unicode_character_is_classed_as_by_the_regexes(context):
    for c in [*map(chr, range(128)), *_UNICODE, "\r\n", "\r\r\n", "\n\r", "\r\n\r"]:
        for text in (c, context + c, c + context, context[:3] + c + context[3:]):
            assert _needs_csv_module(text) == (_REF_NOT_PLAIN.search(text) is not None), repr(text)
            assert _has_blank(text) == (_REF_BLANK.search(text) is not None), repr(text)


def test_plain_and_blank_checks_are_the_regexes_on_20000_random_texts():
    rng = np.random.default_rng(1)
    alphabet = ["a", "1", ",", "\n", "\n", "\r", '"', "\x00", " ", "\t", "\x0b", "\x0c", "\x1c", "\x1f", *_UNICODE]
    hits = [0, 0]
    for _ in range(20000):
        text = "".join(rng.choice(alphabet, int(rng.integers(0, 13))))
        plain, blank = _REF_NOT_PLAIN.search(text) is not None, _REF_BLANK.search(text) is not None
        assert _needs_csv_module(text) == plain, repr(text)
        assert _has_blank(text) == blank, repr(text)
        hits[0] += plain
        hits[1] += blank
    assert min(hits) > 1000 and max(hits) < 19000   # both answers were exercised


# ---- uniform split, plain rows, read_csv_columns --------------------------------------------------------------

def _random_csv_text(rng) -> str:
    """Mostly uniform logger-like files, with every kind of irregularity now and then."""
    k = int(rng.integers(1, 5))
    fields = ["1.5", "-2", "2026-06-15T08:30:00.050", "x", "", "7e3", "é", "°C"]
    lines = [",".join(f"c{j}" for j in range(k))]
    for _ in range(int(rng.integers(0, 7))):
        n = k if rng.random() < 0.85 else int(rng.integers(1, 6))
        lines.append(",".join(rng.choice(fields, n)))
    if len(lines) > 1 and rng.random() < 0.5:
        i = int(rng.integers(0, len(lines)))
        damage = str(rng.choice(["", "," * (k - 1), "," * k, " ", "\t", "\xa0", '"q"', "\r", "\u2028", "\x1e",
                                 "\x00", "a,b", ",,", "\ud800"]))
        if rng.random() < 0.5:
            lines.insert(i, damage)
        else:
            j = int(rng.integers(0, len(lines[i]) + 1))
            lines[i] = lines[i][:j] + damage + lines[i][j:]
    newline = "\r\n" if rng.random() < 0.15 else "\n"
    return newline.join(lines) + (newline if rng.random() < 0.5 else "") + ("\n" if rng.random() < 0.05 else "")


@pytest.mark.parametrize("text", ["", "\n", "\n\n", ",", ",\n", "a", "a\n", "a\n\n", "a\n1", "a,b", "a,b\n",
                                  "a,b\n1,2", "a,b\n1,2\n", "a,b\n,\n", "a,b\n1,\n", "a,b\n,2", "a,b\n1,2,3",
                                  "a,b\n1", "a\n\n1", "a,b\n\n1,2", "\na,b\n1,2", "a,b\n1,2\n\n", "é,b\n1,°",
                                  "a,b\r\n1,2\r\n", ",,\n,,\n", ",,\n1,,\n", "a,b\n1,2\n,", "a,\ud800\n1,2",
                                  "a,\udcff\n1,2\n"])
def test_uniform_split_and_plain_rows_are_the_old_ones_on_edge_cases(text):
    _same(_uniform_split, _reference_uniform_split, text)
    _same(_plain_rows, _reference_plain_rows, text)


def test_uniform_split_and_plain_rows_are_the_old_ones_on_5000_random_texts():
    rng = np.random.default_rng(2)
    split = 0
    for _ in range(5000):
        text = _random_csv_text(rng)
        split += _same(_uniform_split, _reference_uniform_split, text)[1] != (type(None), None)
        _same(_plain_rows, _reference_plain_rows, text)
    assert 1000 < split < 4000   # both the one-pass split and its refusal were exercised


def test_read_csv_columns_is_the_old_one_on_3000_random_files():
    rng = np.random.default_rng(3)
    for _ in range(3000):
        text = _random_csv_text(rng)
        data = text.encode("utf-16" if rng.random() < 0.01 else "utf-8", "surrogatepass")
        k = text.partition("\n")[0].count(",") + 1
        columns = [f"c{j}" for j in range(k)] if rng.random() < 0.8 else (lambda h: None)
        _same(read_csv_columns, _reference_read_csv_columns, P, columns, "test", data)


def test_a_large_uniform_file_is_read_as_before():
    rng = np.random.default_rng(4)
    rows = [f"2026-06-15T08:30:{i % 60:02d}.{i % 1000:03d},{h:.3f},{p:.3f},{r:.3f}"
            for i, (h, p, r) in enumerate(rng.uniform(-90, 90, (3000, 3)))]
    data = ("time,heading_deg,pitch_deg,roll_deg\n" + "\n".join(rows) + "\n").encode()
    want = _same(read_csv_columns, _reference_read_csv_columns, P, None, "AHRS", data)   # header error
    assert want[0] == "raised"
    columns = ["time", "heading_deg", "pitch_deg", "roll_deg"]
    assert _same(read_csv_columns, _reference_read_csv_columns, P, columns, "AHRS", data)[0] == "ok"
    assert _uniform_split(data.decode()) is not None


# ---- iso_fields_fixed ----------------------------------------------------------------------------------------

def _iso(rng, width: int) -> str:
    d = "".join(rng.choice(list("0123456789"), 14))
    s = f"{d[:4]}-{d[4:6]}-{d[6:8]}{rng.choice(['T', ' '])}{d[8:10]}:{d[10:12]}:{d[12:14]}"
    if width > 19:
        s += "." + "".join(rng.choice(list("0123456789"), width - 20))
    return s


_MUTATIONS = list("0589/:-T t.x+e") + ["\x00", "\x7f", "١", "٥", "é", "０", "\xa0"]


def test_iso_fields_fixed_is_the_regexs_for_every_width_position_and_character():
    rng = np.random.default_rng(8)
    for width in range(18, 32):
        column = [_iso(rng, width) for _ in range(4)]
        _same(iso_fields_fixed, _reference_iso_fields_fixed, column)
        for pos in range(width):
            for c in _MUTATIONS:
                for row in (0, 3):
                    bad = column.copy()
                    bad[row] = bad[row][:pos] + c + bad[row][pos + 1:]
                    _same(iso_fields_fixed, _reference_iso_fields_fixed, bad)


def test_iso_fields_fixed_is_the_regexs_on_random_columns():
    rng = np.random.default_rng(9)
    accepted = 0
    for _ in range(3000):
        width = int(rng.choice([19, 20, 21, 23, 26, 29, 30]))
        column = [_iso(rng, width) for _ in range(int(rng.integers(1, 6)))]
        if rng.random() < 0.5:
            row, pos = int(rng.integers(0, len(column))), int(rng.integers(0, width))
            column[row] = column[row][:pos] + str(rng.choice(_MUTATIONS)) + column[row][pos + 1:]
        accepted += _same(iso_fields_fixed, _reference_iso_fields_fixed, column)[1][0] == "array"
    assert accepted > 800


@pytest.mark.parametrize("values", [
    [], [""], ["2026-06-15T08:30:00"], ["2026-06-15T08:30:00", "2026-06-15T08:30:01.5"],
    ["2026-06-15T08:30:00.5", "2026-06-15T08:30:01"], ["9999-99-99 99:99:99.999999999"],
    ["2026-06-15T08:30:00.", "2026-06-15T08:30:01."], ["2026-06-15T08:30:00.1234567890"],
    ["2026-06-15T08:30:00\x002026-06-15T08:30:01"],            # a NUL inside: two times to the regex
    ["2026-06-15T08:30:00.5\x002026-06-15T08:30:01.25"],
    ["2026-06-15T08:30:00\x00", "2026-06-15T08:30:01\x00"], ["\x002026-06-15T08:30:00"],
    ["٢٠٢٦-06-15T08:30:00"], ["2026-06-15T08:30:00.١"], ["２０２６-06-15T08:30:00"],
    ["2026-06-15t08:30:00"], ["2026-06-15T08:30:00Z"], ["2026-06-15T08:30:00+0"],
    [None], ["2026-06-15T08:30:00", None], ["2026-06-15T08:30:00", "x", None], [b"2026-06-15T08:30:00"],
    ["2026-06-15T08:30:00", b"2026-06-15T08:30:01"], np.array(["2026-06-15T08:30:00.000"] * 3),
    ("2026-06-15T08:30:00.000", "2026-06-15T08:30:00.001"),
])
def test_iso_fields_fixed_is_the_regexs_on_odd_columns(values):
    _same(iso_fields_fixed, _reference_iso_fields_fixed, values)


def test_parse_times_reads_a_long_column_as_before():
    rng = np.random.default_rng(10)
    base = np.datetime64("2026-06-15T08:30:00.000", "ms")
    values = [str(base + np.timedelta64(int(k), "ms")) for k in np.sort(rng.integers(0, 10**8, 36000))]
    fields = iso_fields_fixed(values)
    assert fields is not None
    np.testing.assert_array_equal(fields, _reference_iso_fields_fixed(values))
    got = parse_times(values, list(range(2, 36002)), P, "time", "GPST")
    np.testing.assert_array_equal(got, np.array(values, dtype="datetime64[ns]"))



class _NoRegex:
    """Stands for a regex the fast paths must not need."""

    def __getattr__(self, name):
        raise AssertionError(f"regex .{name} used")


def test_a_logger_file_is_read_without_the_regexes(monkeypatch):
    """The fast checks, not their regex fallbacks, read an ASCII logger file (else it would be no faster)."""
    for name in ("_NOT_PLAIN", "_BLANK", "_ISO_ALL"):
        monkeypatch.setattr(csvfile, name, _NoRegex())
    data = b"time,heading_deg\n2026-06-15T08:30:00.000,1.5\n2026-06-15T08:30:00.010,-2e1\n"
    header, lines, col = read_csv_columns(P, ["time", "heading_deg"], "AHRS", data)
    assert lines == [2, 3] and col["heading_deg"] == ["1.5", "-2e1"]
    assert iso_fields_fixed(col["time"]) is not None and iso_fields_fixed(["2026-06-15T08:30:00.0x0"]) is None
    assert _plain_rows("a, b\n1,2\n") == [(1, ["a", "b"]), (2, ["1", "2"])]
