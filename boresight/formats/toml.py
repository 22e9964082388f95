"""session.toml: parsed with tomllib (TOML 1.0) and read through :class:`TomlDoc`, which gives typed,
range-checked values and the line of each key for the messages (``file:line: table.key: ...``)."""

from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path

from ..errors import InputError, quoted
from .textfile import decode_text

__all__ = ["TomlDoc", "parse_toml"]


def parse_toml(path: Path, data: bytes) -> tuple[dict, "TomlDoc"]:
    """(document, TomlDoc) of the bytes of a TOML file; a UTF-8 byte-order mark is accepted. Syntax
    errors are ``InputError`` with the line (and column)."""
    text = decode_text(data, path)  # UTF-8, a BOM accepted; UTF-16/32 named as such
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        m = re.search(r"\(at line (\d+), column (\d+)\)", str(e))
        line = int(m[1]) if m else None
        msg = re.sub(r"\s*\(at line \d+, column \d+\)", "", str(e)) + (f" (column {m[2]})" if m else "")
        raise InputError(f"TOML syntax error: {msg}", file=path, line=line) from None
    return doc, TomlDoc(path, text)


class TomlDoc:
    """Typed, range-checked access to the parsed TOML with line numbers for the messages."""

    def __init__(self, path: Path, text: str):
        self.path = path
        self.lines = text.splitlines()

    def line_of(self, table: str | None, key: str | None, index: int | None = None) -> int | None:
        """Best-effort 1-based line of ``key`` in ``[table]`` (``index``-th ``[[table]]``)."""
        start, end = 0, len(self.lines)
        if table is not None:
            header = re.compile(r"\s*\[\[\s*" + re.escape(table) + r"\s*\]\]" if index is not None
                                else r"\s*\[\s*" + re.escape(table) + r"\s*\]")
            hits = [i for i, text in enumerate(self.lines) if header.match(text)]
            k = index or 0
            if len(hits) <= k:
                return None
            start = hits[k]
            if key is None:
                return start + 1
            start += 1
        for i in range(start, end):
            text = self.lines[i]
            if re.match(r"\s*\[", text):
                break
            if key is not None and re.match(r"\s*[\"']?" + re.escape(key) + r"[\"']?\s*=", text):
                return i + 1
        return None

    def error(self, message, table, key, index=None):
        name = (f"{table}[{index}]." if index is not None else f"{table}." if table else "") + (key or "")
        return InputError(message, file=self.path, line=self.line_of(table, key, index),
                          field=name.rstrip(".") or None)

    def check_keys(self, d: dict, allowed, required, table, index=None):
        for key in d:
            if key not in allowed:
                raise self.error(f"unknown key {quoted(key)} (allowed: {', '.join(allowed)})", table, key, index)
        for key in required:
            if key not in d:
                raise InputError("missing required key", file=self.path,
                                 line=self.line_of(table, None, index) if table else None,
                                 field=(f"{table}[{index}]." if index is not None else
                                        f"{table}." if table else "") + key)

    def table(self, d, key, required):
        if key not in d:
            if required:
                raise InputError(f"missing required table [{key}]", file=self.path, field=key)
            return {}
        if not isinstance(d[key], dict):
            raise self.error("must be a table", None, key)
        return d[key]

    def string(self, d, key, table, index=None, choices=None, default=None):
        if key not in d:
            return default
        v = d[key]
        if not isinstance(v, str) or not v.strip():
            raise self.error("must be a non-empty string", table, key, index)
        if choices is not None and v not in choices:
            raise self.error(f"{quoted(v)} is not one of {', '.join(map(repr, choices))}", table, key, index)
        return v

    def number(self, d, key, table, lo=-math.inf, hi=math.inf, default=None, integer=False, lo_open=False,
               index=None):
        if key not in d:
            return default
        v = d[key]
        ok = isinstance(v, int) if integer else isinstance(v, (int, float))
        if isinstance(v, bool) or not ok:
            raise self.error("must be " + ("an integer" if integer else "a number"), table, key, index)
        if not math.isfinite(v) or v < lo or v > hi or (lo_open and v == lo):
            lb = "(" if lo_open else "["
            raise self.error(f"{v} is outside {lb}{lo:g}, {hi:g}]", table, key, index)
        return v if integer else float(v)

    def triple(self, d, key, table, bounds, default, index=None):
        if key not in d:
            return default
        v = d[key]
        if not (isinstance(v, list) and len(v) == 3 and
                all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)):
            raise self.error("must be a list of 3 numbers", table, key, index)
        for x, (lo, hi, lo_open), what in zip(v, bounds, ("first", "second", "third")):
            if not math.isfinite(x) or x < lo or x > hi or (lo_open and x == lo):
                lb = "(" if lo_open else "["
                raise self.error(f"{what} value {x} is outside {lb}{lo:g}, {hi:g}]", table, key, index)
        return tuple(float(x) for x in v)
