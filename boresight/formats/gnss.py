"""GNSS solution files by extension: RTKLIB ``.pos`` (:mod:`.rtklib`) or NMEA 0183 ``.nmea`` (:mod:`.nmea`).

Both readers return a ``PosSolution`` with epochs in GPST and the per-epoch covariance in ECEF axes, so
whatever takes a ``.pos`` takes either.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import InputError, quoted
from .nmea import read_nmea
from .rtklib import PosSolution, read_pos

__all__ = ["GNSS_READERS", "read_gnss"]

#: accepted file extensions (lower case) and their readers
GNSS_READERS = {".pos": read_pos, ".nmea": read_nmea}


def read_gnss(path: str | Path, *, sigma_stated: bool = False) -> PosSolution:
    """Read a GNSS solution file, dispatching on its extension (case-insensitive): ``.pos`` ->
    :func:`~boresight.formats.rtklib.read_pos`, ``.nmea`` -> :func:`~boresight.formats.nmea.read_nmea`.
    Any other extension is an ``InputError`` listing the accepted ones. ``sigma_stated``: the session states
    this file's sigma (``[errors] target_sigma_m`` / ``camera_sigma_m``): an NMEA log without GST is then
    read (a .pos always has its sd columns)."""
    path = Path(path)
    reader = GNSS_READERS.get(path.suffix.lower())
    if reader is None:
        raise InputError(f"unknown GNSS file type {quoted(path.suffix or '(no extension)')}: accepted "
                         f"{', '.join(GNSS_READERS)} (RTKLIB solution, NMEA 0183 GGA+GST+ZDA)", file=path)
    if reader is read_nmea:
        return read_nmea(path, sigma_stated=sigma_stated)
    return reader(path)
