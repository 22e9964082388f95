"""NMEA 0183 GNSS logs (GGA + GST + ZDA/RMC) read into the same ``PosSolution`` as an RTKLIB ``.pos``.

Sentences are framed and checksum-verified by :mod:`.nmea_scan` wherever they are in the bytes, and parsed
with ``pynmeagps``; any talker (``GP``, ``GN``, ``GL``, ``GA``, ``GB``, ...) is accepted. What is not a
sentence (UBX binary messages, RTCM 3, line noise), a sentence without a checksum and a sentence whose
checksum is wrong are skipped and counted (``NmeaSolution.skipped``, ``skipped_bytes``, ``bad_checksums``).
Only four sentence types are used, the others are skipped:

* ``GGA``: UTC time of day, latitude/longitude (``(d)ddmm.mmmm...``, WGS-84), fix quality, satellites,
  altitude above mean sea level and geoid separation. The **ellipsoidal** height is ``alt + sep``; a GGA
  without the separation is refused (the height would be off by the geoid, tens of metres). Fix quality
  4 (RTK fixed) gives Q = 1, 5 (RTK float) Q = 2; every other quality (0 invalid, 1 single, 2 DGPS, 6 dead
  reckoning, ...) rejects that epoch, and the line and reason are kept in ``NmeaSolution.rejected``.
* ``GST``: standard deviations of the latitude, longitude and altitude errors (m) -> ``sdn, sde, sdu``.
  The covariance is the ENU diagonal ``diag(sde^2, sdn^2, sdu^2)`` rotated to ECEF (``enu_cov_to_ecef``);
  the error-ellipse fields (semi-major/minor, orientation) are not used. An epoch without a usable sigma
  (its GST has empty sigma fields, as receivers print before they have a fix, e.g.
  ``$GPGST,232712.000,,,,,,,*4E``; or it has no GST while other epochs have one) is rejected with its reason
  and kept in ``rejected``. A file without any GST sentence (many receivers do not output it by default)
  is read only when the session states the sigma it lacks (``sigma_stated``: ``[errors] target_sigma_m``
  for the target, ``camera_sigma_m`` for a camera's survey): its sd columns and covariance are NaN and
  ``NmeaSolution.sigma`` is None; otherwise it is an ``InputError`` that says so. A file where no RTK
  epoch remains is an ``InputError``.
* ``ZDA`` (day, month, year) or ``RMC`` (ddmmyy) give the date; GGA has only the time of day.

Lines starting with ``#`` (the comments gpsd, gpspipe and other loggers write) are skipped and counted
(``NmeaSolution.comments``); blank lines are skipped. Epochs are the runs of consecutive GGA/GST/ZDA/RMC
sentences with the same time field. An epoch without
a date sentence takes the date of the previous dated epoch, plus one day when its time of day went back
(midnight rollover; gaps without any date sentence must be shorter than 24 h); epochs before the first
date sentence are dated backwards from it the same way. A file without any date is an ``InputError``.
NMEA times are UTC; they are converted to GPST (``PosSolution.time_scale`` is ``"UTC"``, the file's scale).

Precision: NMEA rounds latitude and longitude to a fixed number of decimals of arc minutes; one unit of
the 5th decimal is 1852 m x 1e-5 = 1.85 cm of latitude, comparable to an RTK sigma. When the coordinate
step (1852 m x 10^-decimals, or the altitude's or the geoid separation's step, each judged on its own; a
separation of 0 is exact) is larger than the file's own median GST sigma of that axis, a warning is issued
(``NmeaPrecisionWarning`` through :mod:`warnings`) and kept in ``NmeaSolution.warnings``. Errors name the
file, the line and the field.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass
from datetime import date as _date
from pathlib import Path

import numpy as np
import pandas as pd
from pynmeagps import NMEAReader
from pynmeagps.exceptions import NMEAMessageError, NMEAParseError, NMEATypeError
from pynmeagps.nmeahelpers import calc_checksum, get_parts
from pynmeagps.nmeatypes_core import VALCKSUM

from ..errors import InputError, quoted
from ..geometry import timescales
from ..geometry.geodesy import enu_cov_to_ecef, geodetic_to_ecef
from .nmea_scan import NmeaFrames, frame_nmea
from .rtklib import PosSolution
from .textfile import read_regular_file

#: the largest NMEA log read (bytes): the limit of every text input (formats.session_files.MAX_TEXT_BYTES)
MAX_NMEA_BYTES = 200_000_000

__all__ = [
    "FIX_QUALITY_Q",
    "METRES_PER_ARC_MINUTE",
    "NmeaPrecisionWarning",
    "NmeaSolution",
    "nmea_checksum",
    "date_epochs",
    "parse_nmea",
    "read_nmea",
    "MAX_NMEA_BYTES",
    "STATED_SIGMA",
]

#: GGA fix quality -> RTKLIB Q (1 fix, 2 float); any other quality rejects the epoch
FIX_QUALITY_Q = {4: 1, 5: 2}
_QUALITY_NAMES = {0: "invalid", 1: "single point", 2: "DGPS", 3: "PPS", 4: "RTK fixed", 5: "RTK float",
                  6: "dead reckoning", 7: "manual input", 8: "simulation"}
#: one arc minute of latitude (the nautical mile), for the coordinate-precision check
METRES_PER_ARC_MINUTE = 1852.0
_USED = ("GGA", "GST", "ZDA", "RMC")
#: where a session states the sigma a log without GST lacks
STATED_SIGMA = "[errors] target_sigma_m for the target, camera_sigma_m for a camera's survey"
_DMM = re.compile(r"(\d{2,3})(\d{2}\.(\d+))")
_DECIMAL = re.compile(r"[+-]?\d+(\.(\d*))?")
_NS_PER_DAY = 86_400 * 10**9
_GGA_KEY = (1, 2, 3, 4, 5, 8, 10)   # lat, N/S, lon, E/W, quality, altitude, separation (not numSV, HDOP)


class NmeaPrecisionWarning(UserWarning):
    """The file's coordinates are rounded more coarsely than its own GST sigma."""


@dataclass(frozen=True)
class NmeaSolution(PosSolution):
    """A ``PosSolution`` (layout ``"nmea"``, time scale ``"UTC"``) with what the reader had to say.

    ``rejected``: (line, reason) of every GGA epoch not used (fix quality other than RTK fixed/float, or
    no usable GST sigma), and of the GGA/GST sentences not used: without a time (and without a fix), or
    repeating the epoch's first for another constellation's talker (``GPGGA`` + ``GLGGA``, same position).
    ``warnings``: the precision warnings also issued through :mod:`warnings`.
    ``minute_decimals``: the fewest decimals of arc minutes of any used latitude/longitude.
    ``comments``: the number of ``#`` comment lines skipped (gpsd and other loggers write them).
    ``skipped``: (line, reason) of every line where bytes were skipped (binary, noise, bad checksums);
    ``skipped_bytes``: the bytes that were not in a sentence; ``bad_checksums``: sentences refused for it.
    ``sigma``: ``"GST"``, or None for a file without GST read with a stated sigma (sd columns NaN).
    The ``epochs`` columns are those of an llh ``.pos`` (``sdne_m, sdeu_m, sdun_m`` are 0; ``ratio`` is NaN,
    NMEA has none; ``age_s`` is GGA's age of differential corrections, 0 when empty).
    """

    rejected: tuple[tuple[int, str], ...] = ()
    warnings: tuple[str, ...] = ()
    minute_decimals: int | None = None
    comments: int = 0
    skipped: tuple[tuple[int, str], ...] = ()
    skipped_bytes: int = 0
    bad_checksums: int = 0
    sigma: str | None = "GST"


def nmea_checksum(body: str) -> str:
    """Checksum (two upper-case hex digits) of a sentence body, the text between ``$`` and ``*``."""
    return calc_checksum(body)


def _parse_sentence(text: str, path: Path, n: int):
    """A checksum-valid sentence (framed by :func:`~.nmea_scan.frame_nmea`) -> (msgID, pynmeagps message)
    for the used types, (msgID, None) for the others."""
    raw = text.encode("ascii") + b"\r\n"
    try:
        _, talker, msgid, _, _ = get_parts(raw)
    except (NMEAParseError, NMEAMessageError, ValueError) as e:
        raise InputError(f"not an NMEA sentence ({e})", file=path, line=n) from None
    if msgid not in _USED:
        return msgid, None
    try:
        msg = NMEAReader.parse(raw, validate=VALCKSUM)
    except (NMEAParseError, NMEAMessageError, NMEATypeError, ValueError) as e:
        raise InputError(f"malformed {talker}{msgid} sentence ({e})", file=path, line=n,
                         field=f"{talker}{msgid}") from None
    if msg is None:
        raise InputError(f"malformed {talker}{msgid} sentence", file=path, line=n, field=f"{talker}{msgid}")
    return msgid, msg


def _decimal(text: str, path, n, field, *, required=True):
    """A decimal field -> (value, number of decimals); None for an empty optional field."""
    if text == "" and not required:
        return None, None
    m = _DECIMAL.fullmatch(text)
    if not m:
        raise InputError(f"{quoted(text)} is not a number", file=path, line=n, field=field)
    return float(text), len(m.group(2) or "")


def _dmm(value: str, hemi: str, path, n, field, degree_digits, hemis, limit):
    """NMEA ``(d)ddmm.mmmm`` + hemisphere -> (signed degrees, decimals of minutes), exactly."""
    m = _DMM.fullmatch(value)
    if not m or len(m.group(1)) != degree_digits:
        raise InputError(f"{quoted(value)} is not {'d' * degree_digits}mm.mmmm", file=path, line=n, field=field)
    if hemi not in hemis:
        raise InputError(f"hemisphere {quoted(hemi)} is not {' or '.join(hemis)}", file=path, line=n, field=field)
    minutes = float(m.group(2))
    if minutes >= 60:
        raise InputError(f"{quoted(value)}: {minutes} minutes >= 60", file=path, line=n, field=field)
    deg = int(m.group(1)) + minutes / 60.0
    if deg > limit:
        raise InputError(f"{quoted(value)} is beyond {limit} deg", file=path, line=n, field=field)
    return (-deg if hemi in "SW" else deg), len(m.group(3))


def _time_of_day_ns(t) -> int:
    return ((t.hour * 60 + t.minute) * 60 + t.second) * 10**9 + t.microsecond * 1000


def _gga(msg, path, n) -> dict:
    """A GGA sentence -> a dict (quality, and the position fields when RTK fixed/float)."""
    p = msg.payload
    q = msg.quality
    out = {"line": n, "quality": q}
    if q not in FIX_QUALITY_Q:
        return out
    if len(p) < 12:
        raise InputError(f"GGA has {len(p)} fields, expected 14", file=path, line=n, field="GGA")
    lat, dlat = _dmm(p[1], p[2], path, n, "GGA.lat", 2, ("N", "S"), 90.0)
    lon, dlon = _dmm(p[3], p[4], path, n, "GGA.lon", 3, ("E", "W"), 180.0)
    alt, dalt = _decimal(p[8], path, n, "GGA.alt")
    sep, dsep = _decimal(p[10], path, n, "GGA.sep", required=False)
    if sep is None:
        raise InputError("no geoid separation: the ellipsoidal height (alt + sep) is unknown", file=path,
                         line=n, field="GGA.sep")
    for unit, name in ((p[9], "GGA.altUnit"), (p[11], "GGA.sepUnit")):
        if unit != "M":
            raise InputError(f"unit {quoted(unit)} is not metres 'M'", file=path, line=n, field=name)
    # a receiver that leaves the DGPS age and station off altogether (12 fields, not 14 with two empty ones):
    # pynmeagps then has no attribute for them; an absent or empty field is 0, as in RTKLIB's .pos
    ns, age = getattr(msg, "numSV", None), getattr(msg, "diffAge", None)
    ns = ns if isinstance(ns, int) else 0
    age = age if isinstance(age, float) else 0.0
    out.update(lat=lat, lon=lon, h=alt + sep, ns=ns, age=age, minute_decimals=min(dlat, dlon),
               alt_decimals=dalt, sep_decimals=None if sep == 0.0 else dsep)  # a separation 0 is exact
    return out


def _gst(msg, path, n) -> tuple[float, float, float] | None:
    """The GST's (sdn, sde, sdu) m; None when the receiver left a sigma field empty (before a fix)."""
    sig = []
    names = ("stdLat", "stdLong", "stdAlt")
    if any(getattr(msg, name) in ("", None) for name in names):
        return None
    for name in names:
        v = getattr(msg, name)
        if not isinstance(v, float) or not np.isfinite(v) or v < 0:
            raise InputError(f"{quoted(v)} is not a standard deviation in metres (no RTK sigma for this epoch)",
                             file=path, line=n, field=f"GST.{name}")
        sig.append(v)
    return tuple(sig)


def _date_of(msgid, msg, path, n):
    """ZDA or RMC -> datetime.date, or None when the receiver left the date empty."""
    if msgid == "ZDA":
        if msg.day == "" and msg.month == "" and msg.year == "":
            return None
        try:
            return _date(int(msg.year), int(msg.month), int(msg.day))
        except (TypeError, ValueError):
            raise InputError(f"{msg.year}-{msg.month}-{msg.day} is not a date", file=path, line=n,
                             field="ZDA") from None
    return msg.date if isinstance(msg.date, _date) else None


def _same(first: dict, msg, msgid: str) -> bool:
    """A second GGA/GST of an epoch that repeats the first's position, quality and height (or sigmas): the
    per-constellation sentences multi-GNSS receivers write (``GPGGA`` + ``GLGGA``, their numSV differ)."""
    return msg.talker != first["talker"] and first["key"] == _key(msg, msgid)


def _key(msg, msgid: str) -> tuple:
    p = msg.payload
    return tuple(p[k] for k in _GGA_KEY if k < len(p)) if msgid == "GGA" else tuple(p[5:8])


def _group(path: Path, frames: NmeaFrames) -> tuple[list[dict], list[tuple[int, str]]]:
    """Consecutive used sentences with the same time field -> (epochs {stamp, tod_ns, gga, gst, date, line},
    (line, reason) of the sentences not used: a GGA without a time and without a fix (receivers print them
    before the first fix), a GST without a time and sigmas, a GGA/GST repeating its epoch's for another
    constellation)."""
    epochs, cur, unused = [], None, []
    for n, text in frames.sentences:
        msgid, msg = _parse_sentence(text, path, n)
        if msg is None:
            continue
        stamp = msg.payload[0] if msg.payload else ""
        if stamp == "" or not hasattr(msg.time, "hour"):
            if msgid == "GGA" and msg.quality not in FIX_QUALITY_Q or msgid == "GST" and not any(_key(msg, "GST")):
                unused.append((n, f"{msgid} without a time" + (f" (fix quality {msg.quality!r}: no fix)"
                                                               if msgid == "GGA" else "")))
            elif msgid in ("GGA", "GST"):
                raise InputError(f"{msgid} without a time", file=path, line=n, field=f"{msgid}.time")
            continue
        if cur is None or cur["stamp"] != stamp:
            cur = {"stamp": stamp, "tod_ns": _time_of_day_ns(msg.time), "line": n, "gga": None, "gst": None,
                   "date": None}
            epochs.append(cur)
        if msgid == "GGA" or msgid == "GST":
            key = msgid.lower()
            if cur[key] is not None:
                first = cur[key]["line"]
                if not _same(cur[key], msg, msgid):
                    raise InputError(f"second {msgid} sentence for the epoch {stamp} (first on line {first})",
                                     file=path, line=n, field=msgid)
                unused.append((n, f"{msgid} repeating the one on line {first} (another constellation's talker)"))
                continue
            cur[key] = _gga(msg, path, n) if msgid == "GGA" else {"line": n, "sigma": _gst(msg, path, n)}
            cur[key].update(key=_key(msg, msgid), talker=msg.talker)
        else:
            d = _date_of(msgid, msg, path, n)
            if d is not None:
                cur["date"] = d
    return epochs, unused


def date_epochs(path: Path, epochs: list[dict]) -> None:
    """Give every epoch an absolute UTC time ``t_ns`` (ns since 1970) from the date sentences."""
    dated = [k for k, e in enumerate(epochs) if e["date"] is not None]
    if not dated:
        raise InputError("no date: the file has no ZDA or RMC sentence with a date (GGA has only the time of day)",
                         file=path)

    def day_ns(d):
        return int(np.datetime64(d.isoformat(), "ns").astype(np.int64))

    day, last_tod = None, None
    for e in epochs[dated[0]:]:  # forward from the first date, rolling over midnight
        if e["date"] is not None:
            day = day_ns(e["date"])
        elif e["tod_ns"] < last_tod:
            day += _NS_PER_DAY
        e["t_ns"] = day + e["tod_ns"]
        last_tod = e["tod_ns"]
    day, next_tod = day_ns(epochs[dated[0]]["date"]), epochs[dated[0]]["tod_ns"]
    for e in reversed(epochs[:dated[0]]):  # backward before the first date
        if e["tod_ns"] > next_tod:
            day -= _NS_PER_DAY
        e["t_ns"] = day + e["tod_ns"]
        next_tod = e["tod_ns"]


def _precision_warnings(path, used, sdn, sde, sdu) -> list[str]:
    """The fields rounded more coarsely than the file's own GST sigma, each judged on its own: the latitude
    and longitude (their fewest decimals of arc minutes) against the median of min(sdn, sde), the altitude
    and the geoid separation each against the median sdu (a separation of 0 is exact: no step)."""
    out = []
    dmin = min(e["minute_decimals"] for e in used)
    step = METRES_PER_ARC_MINUTE * 10.0 ** -dmin
    sigma = float(np.median(np.minimum(sdn, sde)))
    if step > sigma:
        out.append(f"{path}: latitude/longitude have {dmin} decimals of arc minutes, a step of {100 * step:.2f} cm, "
                   f"coarser than the file's own GST sigma (median {100 * sigma:.2f} cm): the rounding adds up to "
                   f"+-{50 * step:.2f} cm; set the receiver to output more decimals (7 or 8)")
    hsigma = float(np.median(sdu))
    for key, name in (("alt_decimals", "altitude"), ("sep_decimals", "geoid separation")):
        decimals = [e[key] for e in used if e[key] is not None]
        if decimals and 10.0 ** -min(decimals) > hsigma:
            hmin = min(decimals)
            out.append(f"{path}: {name} has {hmin} decimals, a step of {100 * 10.0 ** -hmin:.2f} cm, coarser than "
                       f"the file's own GST altitude sigma (median {100 * hsigma:.2f} cm)")
    return out


def parse_nmea(path: str | Path, data: bytes | None = None):
    """Frame an NMEA log (``data``: its bytes, else read from ``path``) and group its used sentences into
    epochs (not dated) -> (frames, epochs, unused (line, reason)). ``InputError`` on a malformed
    checksum-valid GGA/GST/ZDA/RMC."""
    path = Path(path)
    if data is None:
        data = read_regular_file(path, max_bytes=MAX_NMEA_BYTES, what="NMEA file")
    frames = frame_nmea(data)
    return (frames, *_group(path, frames))


def _select(path: Path, epochs: list[dict], sigma_stated: bool):
    """The RTK fixed/float epochs with their sigma (NaN without any GST, when ``sigma_stated``) -> (used,
    rejected); ``InputError`` when the file has no GST and the sigma is not stated."""
    any_gst = any(e["gst"] is not None for e in epochs)
    used, rejected = [], []
    for e in epochs:
        g = e["gga"]
        if g is None:
            continue
        if g["quality"] not in FIX_QUALITY_Q:
            q = g["quality"]
            reason = f"GGA fix quality {q} ({_QUALITY_NAMES.get(q, 'unknown')}) is not RTK fixed (4) or float (5)"
            rejected.append((g["line"], reason))
            continue
        if not any_gst and not sigma_stated:
            raise InputError(f"the epoch {e['stamp']} has a GGA but the file has no GST sentence: no position "
                             f"sigma (set the receiver to output GST, or state it in the session: {STATED_SIGMA})",
                             file=path, line=g["line"], field="GST")
        if not any_gst:
            used.append({**g, "sigma": (np.nan,) * 3, "t_ns": e["t_ns"]})
            continue
        if e["gst"] is None or e["gst"]["sigma"] is None:
            rejected.append((g["line"], "no GST sentence for this epoch: no position sigma" if e["gst"] is None else
                             f"GST on line {e['gst']['line']} has empty sigma fields: no position sigma"))
            continue
        used.append({**g, "sigma": e["gst"]["sigma"], "t_ns": e["t_ns"]})
    if not used:
        raise InputError(f"no RTK fixed or float epoch ({len(rejected)} GGA epochs rejected, first: "
                         f"line {rejected[0][0]}: {rejected[0][1]})" if rejected else "no GGA epoch", file=path)
    return used, rejected, any_gst


def read_nmea(path: str | Path, *, sigma_stated: bool = False, data: bytes | None = None) -> NmeaSolution:
    """Read an NMEA 0183 log (GGA + GST + ZDA/RMC, any talker) -> ``NmeaSolution`` (a ``PosSolution``:
    layout ``"nmea"``, time scale ``"UTC"``, epochs in GPST, covariance in ECEF, m^2).

    ``sigma_stated``: the session states the sigma this file would give (``[errors] target_sigma_m`` for
    the target, ``camera_sigma_m`` for a camera's survey): a file without any GST sentence is then read,
    its sd columns and covariance NaN (``sigma`` None). ``data``: the file's bytes, already read.
    Raises ``InputError`` (file, line, field) on a malformed used sentence, a file without GST (unless
    ``sigma_stated``), without a date or without any RTK fixed/float epoch, or times not increasing.
    Issues ``NmeaPrecisionWarning`` when the coordinates are rounded more coarsely than the GST sigma.
    """
    path = Path(path)
    frames, epochs, unused = parse_nmea(path, data)
    if not any(e["gga"] for e in epochs):
        untimed = [(n, r) for n, r in unused if r.startswith("GGA")]
        note = f" with a time: {len(untimed)} without a time and a fix (first: line {untimed[0][0]})" if untimed else ""
        raise InputError(f"no GGA sentence (positions){note}{_skipped_note(frames)}", file=path)
    date_epochs(path, epochs)
    used, rejected, any_gst = _select(path, epochs, sigma_stated)
    rejected = sorted(rejected + unused)
    t_ns = np.array([e["t_ns"] for e in used], dtype=np.int64)
    bad = np.flatnonzero(np.diff(t_ns) <= 0)
    if bad.size:
        raise InputError("time not after the previous epoch (duplicate, out of order, or a gap of more than 24 h "
                         "without a date sentence)", file=path, line=used[bad[0] + 1]["line"], field="GGA.time")
    col = {k: np.array([e[k] for e in used]) for k in ("lat", "lon", "h", "ns", "age", "line")}
    sdn, sde, sdu = (np.array([e["sigma"][k] for e in used]) for k in range(3))
    lat_r, lon_r = np.radians(col["lat"]), np.radians(col["lon"])
    xyz = geodetic_to_ecef(lat_r, lon_r, col["h"])
    cov_enu = np.zeros((len(used), 3, 3))
    cov_enu[:, 0, 0], cov_enu[:, 1, 1], cov_enu[:, 2, 2] = sde ** 2, sdn ** 2, sdu ** 2
    cov = enu_cov_to_ecef(cov_enu, lat_r, lon_r)
    zeros = np.zeros(len(used))
    frame = pd.DataFrame({"time": timescales.to_gpst(t_ns.astype("datetime64[ns]"), "UTC"),
                          "x_m": xyz[:, 0], "y_m": xyz[:, 1], "z_m": xyz[:, 2],
                          "lat_deg": col["lat"], "lon_deg": col["lon"], "h_m": col["h"].astype(float),
                          "Q": np.array([FIX_QUALITY_Q[e["quality"]] for e in used]), "ns": col["ns"].astype(int),
                          "sdn_m": sdn, "sde_m": sde, "sdu_m": sdu, "sdne_m": zeros, "sdeu_m": zeros,
                          "sdun_m": zeros, "age_s": col["age"].astype(float), "ratio": np.full(len(used), np.nan),
                          "line": col["line"].astype(int)})
    notes = _precision_warnings(path, used, sdn, sde, sdu) if any_gst else []
    for note in notes:
        warnings.warn(note, NmeaPrecisionWarning, stacklevel=2)
    return NmeaSolution(str(path), "nmea", "UTC", (), frame, cov, rejected=tuple(rejected), warnings=tuple(notes),
                        minute_decimals=min(e["minute_decimals"] for e in used), comments=frames.comments,
                        skipped=tuple(frames.skipped), skipped_bytes=frames.skipped_bytes,
                        bad_checksums=frames.bad_checksums, sigma="GST" if any_gst else None)


def _skipped_note(frames: NmeaFrames) -> str:
    """``"; N lines skipped (first: line L: reason)"`` when the framing skipped lines, else ``""``."""
    if not frames.skipped:
        return ""
    n, reason = frames.skipped[0]
    return f"; {len(frames.skipped)} lines skipped (first: line {n}: {reason})"
