"""NMEA 0183 framing: the checksum-valid sentences of a byte stream, and an account of everything skipped.

Receivers' serial ports carry more than NMEA: u-blox interleaves UBX binary messages, RTK rovers carry
RTCM 3 corrections, a logger started mid-byte writes line noise. As gpsd and pynmeagps do, a sentence is
found wherever it is in a line (``$`` or ``!``, an address of 3 or more letters/digits, printable ASCII
fields, ``*hh``); its checksum (XOR of the bytes between ``$`` and ``*``) is verified. Every other byte is
skipped and counted, and each line where something was skipped is kept as ``(line, reason)``: bytes that
are no sentence (binary or noise), a sentence without a checksum, a sentence whose checksum is wrong.
Lines starting with ``#`` (gpsd, gpspipe) are comments, counted; blank lines are ignored. Line numbers
count ``\\n`` in the bytes, so that they match what an editor shows for the text lines.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from functools import reduce

__all__ = ["NmeaFrames", "frame_nmea", "sentence_checksum"]

# printable ASCII fields, without the '$', '!' and '*' that delimit a sentence
_FIELDS = rb"[^$!*\x00-\x1f\x7f-\xff]*"
_SENTENCE = re.compile(rb"[$!]([A-Za-z0-9]{3,}" + _FIELDS + rb")\*([0-9A-Fa-f]{2})")
_NO_CHECKSUM = re.compile(rb"[$!][A-Za-z0-9]{3,}," + _FIELDS + rb"$")
_SPACE = b" \t\r\n\x00"


def sentence_checksum(body: bytes) -> str:
    """The checksum (two upper-case hex digits) of a sentence body, the bytes between ``$`` and ``*``."""
    return f"{reduce(lambda a, b: a ^ b, body, 0):02X}"


@dataclass
class NmeaFrames:
    """What :func:`frame_nmea` found. ``sentences``: (line, text) of every checksum-valid sentence, in order
    (text from ``$`` to the checksum, ASCII). ``skipped``: (line, reason) of every line where bytes were
    skipped. ``skipped_bytes``: bytes skipped that were not in a sentence (whitespace not counted).
    ``bad_checksums``: sentences refused for a wrong checksum; ``no_checksum``: sentences without one.
    ``comments``: ``#`` lines."""

    sentences: list[tuple[int, str]] = field(default_factory=list)
    skipped: list[tuple[int, str]] = field(default_factory=list)
    skipped_bytes: int = 0
    bad_checksums: int = 0
    no_checksum: int = 0
    comments: int = 0


def _noise(line: bytes, spans) -> int:
    """Bytes of ``line`` outside the ``spans`` (start, end), whitespace not counted."""
    n, pos = 0, 0
    for start, end in spans + [(len(line), len(line))]:
        n += len(line[pos:start].translate(None, _SPACE))
        pos = end
    return n


def _line(out: NmeaFrames, n: int, line: bytes) -> None:
    spans, bad = [], []
    for m in _SENTENCE.finditer(line):
        spans.append(m.span())
        body, given = m.group(1), m.group(2).decode().upper()
        expected = sentence_checksum(body)
        if given == expected:
            out.sentences.append((n, m.group(0).decode("ascii")))
        else:
            address = body.split(b",", 1)[0].decode("ascii")
            bad.append(f"{address}: bad checksum *{given} (the sentence's is *{expected}): corrupted sentence")
    out.bad_checksums += len(bad)
    noise = _noise(line, spans)
    if noise and not spans and _NO_CHECKSUM.fullmatch(line.strip(_SPACE)):
        out.no_checksum += 1
        out.skipped.append((n, "a sentence without a checksum '*hh'"))
        return
    out.skipped_bytes += noise
    reasons = bad
    if noise:
        what = "no NMEA sentence" if not spans else "bytes outside the sentences"
        reasons = [f"{noise} bytes skipped: {what} (binary data, RTCM or line noise)"] + bad
    if reasons:
        out.skipped.append((n, "; ".join(reasons)))


def frame_nmea(data: bytes) -> NmeaFrames:
    """Frame the NMEA sentences of ``data`` (a log's bytes) -> :class:`NmeaFrames`."""
    out = NmeaFrames()
    for i, line in enumerate(data.split(b"\n")):
        stripped = line.strip(_SPACE)
        if not stripped:
            continue
        if stripped.startswith(b"#"):
            out.comments += 1
            continue
        _line(out, i + 1, line)
    return out
