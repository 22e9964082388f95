"""NMEA 0183 GNSS logs (GGA + GST + ZDA/RMC) read into the same ``PosSolution`` as an RTKLIB ``.pos``.

Sentences are framed and checksum-verified with ``pynmeagps``; any talker (``GP``, ``GN``, ``GL``, ``GA``,
``GB``, ...) is accepted. Only four sentence types are used, the others are checked (checksum) and skipped:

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
  and kept in ``rejected``; a file without any GST sentence is an ``InputError`` (there would be no RTK
  sigma, and the error budget needs it), and so is a file where no RTK epoch remains.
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
step (1852 m x 10^-decimals, or the altitude's step) is larger than the file's own median GST sigma of
that axis, a warning is issued (``NmeaPrecisionWarning`` through :mod:`warnings`) and kept in
``NmeaSolution.warnings``. Errors name the file, the line and the field.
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
    "read_nmea",
]

#: GGA fix quality -> RTKLIB Q (1 fix, 2 float); any other quality rejects the epoch
FIX_QUALITY_Q = {4: 1, 5: 2}
_QUALITY_NAMES = {0: "invalid", 1: "single point", 2: "DGPS", 3: "PPS", 4: "RTK fixed", 5: "RTK float",
                  6: "dead reckoning", 7: "manual input", 8: "simulation"}
#: one arc minute of latitude (the nautical mile), for the coordinate-precision check
METRES_PER_ARC_MINUTE = 1852.0
_USED = ("GGA", "GST", "ZDA", "RMC")
_SENTENCE = re.compile(r"[$!][A-Za-z0-9]{3,}[^*]*\*[0-9A-Fa-f]{2}")
_DMM = re.compile(r"(\d{2,3})(\d{2}\.(\d+))")
_DECIMAL = re.compile(r"[+-]?\d+(\.(\d*))?")
_NS_PER_DAY = 86_400 * 10**9


class NmeaPrecisionWarning(UserWarning):
    """The file's coordinates are rounded more coarsely than its own GST sigma."""


@dataclass(frozen=True)
class NmeaSolution(PosSolution):
    """A ``PosSolution`` (layout ``"nmea"``, time scale ``"UTC"``) with what the reader had to say.

    ``rejected``: (line, reason) of every GGA epoch not used (fix quality other than RTK fixed/float, or
    no usable GST sigma).
    ``warnings``: the precision warnings also issued through :mod:`warnings`.
    ``minute_decimals``: the fewest decimals of arc minutes of any used latitude/longitude.
    ``comments``: the number of ``#`` comment lines skipped (gpsd and other loggers write them).
    The ``epochs`` columns are those of an llh ``.pos`` (``sdne_m, sdeu_m, sdun_m`` are 0; ``ratio`` is NaN,
    NMEA has none; ``age_s`` is GGA's age of differential corrections, 0 when empty).
    """

    rejected: tuple[tuple[int, str], ...] = ()
    warnings: tuple[str, ...] = ()
    minute_decimals: int | None = None
    comments: int = 0


def nmea_checksum(body: str) -> str:
    """Checksum (two upper-case hex digits) of a sentence body, the text between ``$`` and ``*``."""
    return calc_checksum(body)


def _parse_line(text: str, path: Path, n: int):
    """One line -> (msgID, pynmeagps message) for the used types, (msgID, None) for the others."""
    if not _SENTENCE.fullmatch(text):
        raise InputError("not an NMEA sentence '$...*hh' with a checksum", file=path, line=n)
    raw = text.encode("ascii", errors="replace") + b"\r\n"
    try:
        content, talker, msgid, _, checksum = get_parts(raw)
    except (NMEAParseError, NMEAMessageError, ValueError) as e:
        raise InputError(f"not an NMEA sentence ({e})", file=path, line=n) from None
    expected = calc_checksum(content)
    if checksum.upper() != expected:
        raise InputError(f"bad checksum *{checksum} (the sentence's is *{expected}): corrupted line",
                         file=path, line=n, field=f"{talker}{msgid}")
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
               h_decimals=min(dalt, dsep))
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


def _group(path: Path, lines) -> tuple[list[dict], int]:
    """Consecutive used sentences with the same time field -> (epochs {tod_ns, gga, gst, date, line},
    number of ``#`` comment lines skipped)."""
    epochs, cur, comments = [], None, 0
    for i, text in enumerate(lines):
        text = text.strip()
        n = i + 1
        if not text:
            continue
        if text.startswith("#"):  # gpsd, gpspipe and other loggers' comment lines
            comments += 1
            continue
        msgid, msg = _parse_line(text, path, n)
        if msg is None:
            continue
        stamp = msg.payload[0] if msg.payload else ""
        if stamp == "" or not hasattr(msg.time, "hour"):
            if msgid in ("GGA", "GST"):
                raise InputError(f"{msgid} without a time", file=path, line=n, field=f"{msgid}.time")
            continue
        if cur is None or cur["stamp"] != stamp:
            cur = {"stamp": stamp, "tod_ns": _time_of_day_ns(msg.time), "line": n, "gga": None, "gst": None,
                   "date": None}
            epochs.append(cur)
        if msgid == "GGA" or msgid == "GST":
            key = msgid.lower()
            if cur[key] is not None:
                raise InputError(f"second {msgid} sentence for the epoch {stamp} (first on line "
                                 f"{cur[key]['line']})", file=path, line=n, field=msgid)
            cur[key] = _gga(msg, path, n) if msgid == "GGA" else {"line": n, "sigma": _gst(msg, path, n)}
        else:
            d = _date_of(msgid, msg, path, n)
            if d is not None:
                cur["date"] = d
    return epochs, comments


def _date_epochs(path: Path, epochs: list[dict]) -> None:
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
    out = []
    dmin = min(e["minute_decimals"] for e in used)
    step = METRES_PER_ARC_MINUTE * 10.0 ** -dmin
    sigma = float(np.median(np.minimum(sdn, sde)))
    if step > sigma:
        out.append(f"{path}: latitude/longitude have {dmin} decimals of arc minutes, a step of {100 * step:.2f} cm, "
                   f"coarser than the file's own GST sigma (median {100 * sigma:.2f} cm): the rounding adds up to "
                   f"+-{50 * step:.2f} cm; set the receiver to output more decimals (7 or 8)")
    hmin = min(e["h_decimals"] for e in used)
    hstep, hsigma = 10.0 ** -hmin, float(np.median(sdu))
    if hstep > hsigma:
        out.append(f"{path}: altitude/geoid separation have {hmin} decimals, a step of {100 * hstep:.2f} cm, coarser "
                   f"than the file's own GST altitude sigma (median {100 * hsigma:.2f} cm)")
    return out


def read_nmea(path: str | Path) -> NmeaSolution:
    """Read an NMEA 0183 log (GGA + GST + ZDA/RMC, any talker) -> ``NmeaSolution`` (a ``PosSolution``:
    layout ``"nmea"``, time scale ``"UTC"``, epochs in GPST, covariance in ECEF, m^2).

    Raises ``InputError`` (file, line, field) on a bad checksum, a malformed used sentence, an accepted
    epoch without GST, a file without a date or without any RTK fixed/float epoch, or times not increasing.
    Issues ``NmeaPrecisionWarning`` when the coordinates are rounded more coarsely than the GST sigma.
    """
    path = Path(path)
    text = read_regular_file(path, max_bytes=MAX_NMEA_BYTES, what="NMEA file").decode("ascii", errors="replace")
    epochs, comments = _group(path, text.splitlines())
    any_gst = any(e["gst"] is not None for e in epochs)
    if not any(e["gga"] for e in epochs):
        raise InputError("no GGA sentence (positions)", file=path)
    _date_epochs(path, epochs)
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
        if e["gst"] is None and not any_gst:
            raise InputError(f"the epoch {e['stamp']} has a GGA but no GST sentence: no position sigma (set the "
                             "receiver to output GST)", file=path, line=g["line"], field="GST")
        if e["gst"] is None or e["gst"]["sigma"] is None:
            rejected.append((g["line"], "no GST sentence for this epoch: no position sigma" if e["gst"] is None else
                             f"GST on line {e['gst']['line']} has empty sigma fields: no position sigma"))
            continue
        used.append({**g, "sigma": e["gst"]["sigma"], "t_ns": e["t_ns"]})
    if not used:
        raise InputError(f"no RTK fixed or float epoch ({len(rejected)} GGA epochs rejected, first: "
                         f"line {rejected[0][0]}: {rejected[0][1]})" if rejected else "no GGA epoch", file=path)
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
    notes = _precision_warnings(path, used, sdn, sde, sdu)
    for note in notes:
        warnings.warn(note, NmeaPrecisionWarning, stacklevel=2)
    return NmeaSolution(str(path), "nmea", "UTC", (), frame, cov, rejected=tuple(rejected), warnings=tuple(notes),
                        minute_decimals=min(e["minute_decimals"] for e in used), comments=comments)
