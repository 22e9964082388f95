"""The one number parser of the command line: every numeric option of every sub-command is read by a
:class:`Number` given as its argparse ``type=`` (or, for an option whose value holds several numbers in one
text, ``--distances 2,4,5``, ``--move ID:DYAW,DPITCH,DROLL``, ``--camera ID H V IFOV``, by
:meth:`Number.parse`).

A :class:`Number` has finite bounds: ``nan``, ``inf``, ``1e308`` and anything outside the bounds is refused
before any work, in one line naming the option as the user typed it (``--poll-s: nan: expected a number in
[0.01, 3600] s``, exit 2; :class:`NumberError` is turned into that line by the command parser in
``boresight.cli``). The bounds are what the option can mean: a tiny positive (``1e-300``) is accepted only where
zero is accepted too (it then means about zero), so that a rate or a period never turns into an overflow or a
busy loop (``simulate --rate``, ``watch --poll-s`` start at 0.01).
Imports nothing heavy (the parsers are built in a fraction of a second)."""

from __future__ import annotations

import argparse
import dataclasses
import math

from ..errors import InputError

__all__ = ["Number", "NumberError", "integer", "real", "spec_number", "number_list", "shown", "SEED", "ALPHA",
           "FOV_DEG", "IFOV_DEG", "NOMINAL_DEG", "POSITIVE_FLOOR"]


class NumberError(argparse.ArgumentTypeError):
    """A numeric option's value refused (the message without the option's name: argparse adds it)."""


def shown(text: str, limit: int = 60) -> str:
    """``text`` quoted for a message, cut to ``limit`` characters with its length said."""
    text = str(text)
    if len(text) <= limit:
        return text
    return f"{text[:limit]}... ({len(text)} characters)"


def _fmt(x) -> str:
    return str(int(x)) if float(x).is_integer() and abs(x) < 1e15 else f"{x:g}"


@dataclasses.dataclass(frozen=True)
class Number:
    """A numeric option's value: ``kind`` "integer" or "real", within ``lo``..``hi`` (inclusive unless
    ``lo_open``/``hi_open``), ``unit`` said in the message; ``off``: an integer accepted outside the range
    with the meaning "off" (``--posterior-steps 0``); ``words``: texts accepted as themselves (``wmm``)."""

    kind: str
    lo: float
    hi: float
    lo_open: bool = False
    hi_open: bool = False
    unit: str = ""
    off: int | None = None
    words: tuple[str, ...] = ()

    def __post_init__(self):
        if self.kind not in ("integer", "real") or not (math.isfinite(self.lo) and math.isfinite(self.hi)):
            raise ValueError(f"a Number needs a kind and finite bounds: {self}")

    @property
    def range_text(self) -> str:
        unit = f" {self.unit}" if self.unit else ""
        if self.kind == "integer":
            off = f"{self.off} (off) or " if self.off is not None else ""
            return f"a whole number {off}{_fmt(self.lo)} to {_fmt(self.hi)}{unit}"
        return (f"a number in {'(' if self.lo_open else '['}{_fmt(self.lo)}, {_fmt(self.hi)}"
                f"{')' if self.hi_open else ']'}{unit}")

    def accepts(self, v) -> bool:
        """True when the number ``v`` is within the bounds (or is the ``off`` value)."""
        if self.off is not None and v == self.off:
            return True
        if not math.isfinite(v):
            return False
        above = v > self.lo if self.lo_open else v >= self.lo
        below = v < self.hi if self.hi_open else v <= self.hi
        return above and below

    def __call__(self, text):
        """The value of ``text`` (argparse ``type=``); a refusal raises :class:`NumberError`."""
        text = str(text)
        if text.strip() in self.words:
            return text.strip()
        try:
            v = int(text) if self.kind == "integer" else float(text)
        except (ValueError, OverflowError):
            words = "".join(f" or {w!r}" for w in self.words)
            raise NumberError(f"{shown(text)}: expected {self.range_text}{words}") from None
        if not self.accepts(v):
            raise NumberError(f"{shown(text)}: expected {self.range_text}")
        return v

    def parse(self, text, option: str):
        """:meth:`__call__` for a number inside an option's text: a refusal is an ``InputError`` naming
        ``option``."""
        try:
            return self(text)
        except NumberError as err:
            raise InputError(str(err), field=option) from None


def integer(lo: int, hi: int, *, unit: str = "", off: int | None = None) -> Number:
    """A whole number in ``lo`` to ``hi`` (or ``off``)."""
    return Number("integer", lo, hi, unit=unit, off=off)


def real(lo: float, hi: float, *, lo_open: bool = False, hi_open: bool = False, unit: str = "",
         words: tuple[str, ...] = ()) -> Number:
    """A finite number in ``[lo, hi]`` (``lo_open``/``hi_open``: that end excluded)."""
    return Number("real", lo, hi, lo_open=lo_open, hi_open=hi_open, unit=unit, words=words)


#: the smallest value of a key declared positive, ``(0, hi]``, typed on the command line
POSITIVE_FLOOR = 1e-6


def spec_number(spec, key: str) -> Number:
    """The :class:`Number` of a key declared in a ``formats.session_spec`` dataclass (its bounds and unit),
    one value of a "triple"; a key declared positive, ``(0, hi]``, starts at :data:`POSITIVE_FLOOR`."""
    meta = {f.name: f.metadata for f in dataclasses.fields(spec)}[key]
    kind = "integer" if meta["kind"] == "integer" else "real"
    if kind == "real" and meta["lo_open"] and meta["lo"] == 0:
        return Number(kind, POSITIVE_FLOOR, meta["hi"], unit=meta["unit"])
    return Number(kind, meta["lo"], meta["hi"], lo_open=meta["lo_open"], unit=meta["unit"])


@dataclasses.dataclass(frozen=True)
class number_list:  # noqa: N801  (used as a type, like int)
    """argparse ``type=`` of comma-separated numbers, each read by ``number``, ``1..most`` of them."""

    number: Number
    most: int

    def __call__(self, text):
        parts = [p for p in str(text).split(",") if p.strip()]
        if not parts or len(parts) > self.most:
            raise NumberError(f"{shown(text)}: expected 1 to {self.most} comma-separated values, each "
                              f"{self.number.range_text}")
        try:
            return [self.number(p.strip()) for p in parts]
        except NumberError as err:
            raise NumberError(f"{err} (in {shown(text)!r})") from None


#: ``--seed``: numpy's generators take any non-negative integer; 32 bits say every seed anyone types
SEED = integer(0, 2**32 - 1)
#: ``--alpha`` of compare and combine: a family-wise false-alarm probability
ALPHA = real(1e-6, 0.5)
#: a camera's field of view and one pixel's (``plan --fov-deg``, ``--ifov-deg``, ``--camera``), within
#: ``planning.single.LIMITS``; a FOV of 180 deg has no finite width
FOV_DEG = real(0.01, 180, hi_open=True, unit="deg")
IFOV_DEG = real(1e-5, 10, unit="deg")
#: a nominal mounting angle (``plan --camera ID H V IFOV YAW PITCH ROLL``)
NOMINAL_DEG = real(-360, 360, unit="deg")
