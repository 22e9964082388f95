"""The column-at-a-time reading of a .pos file gives what the row-by-row reading gives (the reader every
other RTKLIB test pins: tests/test_rtklib*.py), on RTKLIB's real output in both time layouts and on 300
corruptions of it: the same epochs and sigmas, or the same error with the same line and field."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from boresight.errors import InputError
from boresight.formats import rtklib, rtklib_rows

DATA = Path(__file__).parent / "data" / "rtklib"
REAL = {"date": DATA / "demo5_b34f_f.head400.pos", "week": DATA / "py_0315f.head200.pos"}
BAD_TOKENS = ["nan", "inf", "1.2.3", "x", "-", "1e400", "2026/06/15", "2026-06-15", "08:30:00", "99999",
              "10001", "604801.0", "-1.0", "7", "0.5", "2026/6/15", "08:30:00.", "08:30:00.1234567890"]


def _read(path: Path, columns: bool, monkeypatch):
    with monkeypatch.context() as m:
        if not columns:
            m.setattr(rtklib_rows, "_parse_rows_columns", lambda *a: None)
        try:
            return rtklib.read_pos(path)
        except InputError as e:
            return ("InputError", str(e), e.line, e.field)


def _same(a, b) -> bool:
    if isinstance(a, tuple) or isinstance(b, tuple):
        return a == b
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if hasattr(x, "equals"):
            if not x.equals(y):
                return False
        elif isinstance(x, np.ndarray):
            if not np.array_equal(x, y):
                return False
        elif x != y:
            return False
    return True


@pytest.mark.parametrize("layout", sorted(REAL))
def test_real_files_read_alike_and_take_the_column_path(layout, monkeypatch):
    path = REAL[layout]
    lines = rtklib._read_lines(path)
    _, _, names, head = rtklib._parse_header(path, lines)
    wanted = rtklib._LLH_COLUMNS
    assert rtklib_rows._parse_rows_columns(lines, names, head, wanted) is not None
    assert _same(_read(path, True, monkeypatch), _read(path, False, monkeypatch))


def _corrupt(text: str, rng) -> str:
    lines = text.splitlines()
    rows = [i for i, t in enumerate(lines) if t.strip() and not t.startswith("%")]
    for _ in range(rng.integers(1, 3)):
        i = int(rng.choice(rows))
        tokens = lines[i].split()
        kind = rng.integers(0, 4)
        if kind == 0:
            tokens[rng.integers(0, len(tokens))] = str(rng.choice(BAD_TOKENS))
        elif kind == 1:
            del tokens[rng.integers(0, len(tokens))]
        elif kind == 2:
            tokens.insert(rng.integers(0, len(tokens)), "0.0")
        else:
            lines.insert(int(rng.integers(0, rows[0] + 1)), lines[i])   # a row before the column header
            continue
        lines[i] = "  ".join(tokens)
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("layout", sorted(REAL))
def test_150_corruptions_read_alike(layout, monkeypatch, tmp_path):
    rng = np.random.default_rng({"date": 1, "week": 2}[layout])
    text = REAL[layout].read_text()
    kinds = set()
    for k in range(150):
        path = tmp_path / f"{k}.pos"
        path.write_text(_corrupt(text, rng))
        a, b = _read(path, True, monkeypatch), _read(path, False, monkeypatch)
        assert _same(a, b), (k, a if isinstance(a, tuple) else "read", b if isinstance(b, tuple) else "read")
        kinds.add(a[1].split(": ", 1)[-1][:25] if isinstance(a, tuple) else "read")
    assert len(kinds) >= 5, kinds    # the corruptions reach several checks, not one
