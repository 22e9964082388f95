"""RTKLIB ``.pos`` solution files: reader (llh and xyz-ecef layouts) and a faithful writer.

Layouts (RTKLIB ``solution.c``): after the time, llh rows hold latitude, longitude (deg, %14.9f), height
(m, ellipsoidal, %10.4f), Q (1 fix, 2 float, 3 sbas, 4 dgps, 5 single, 6 ppp), ns, sdn sde sdu sdne sdeu
sdun (m), age (s), ratio; xyz rows hold x y z (ECEF m, %14.4f), Q, ns, sdx sdy sdz sdxy sdyz sdzx, age,
ratio. Off-diagonal sd columns are signed square roots: covariance = sign(s) * s**2. The time is either
``yyyy/mm/dd hh:mm:ss.sss`` or ``week tow``; the column-header line (the last ``%`` line naming the
columns) names the time scale: GPST, UTC or JST (= UTC + 9 h). Everything is converted to GPST.

Columns are located by their header names, so extra RTKLIB columns (velocities) are tolerated.
The reader returns a ``PosSolution`` or raises ``InputError`` naming the file, line and column.

What the reader refuses (``InputError``, one line naming the file, line and column):

* the file: not a regular file (directory, FIFO, device: checked before opening, never blocks), larger
  than ``MAX_POS_BYTES`` (200 MB), UTF-16/UTF-32 text (named as such; a UTF-8 BOM is accepted; other
  invalid UTF-8 bytes, e.g. a code-page file name in a ``%`` comment, are tolerated as U+FFFD);
* times: an invalid date, hour > 23, minute > 59, second >= 61; second 60 except the leap second itself
  (UTC: ``23:59:60.x`` on a day the leap-second table ends with a step; JST: ``08:59:60.x`` the next day),
  which is mapped to its true GPST instant; any second 60 in a GPST file; GPS week > 10000, time of week
  outside [0, 604801); epochs not strictly increasing in GPST;
* values (nan/inf refused everywhere): latitude outside [-90, 90] deg, longitude outside [-180, 360) deg,
  ellipsoidal height outside [-1000, 100000] m (xyz: the height of the ECEF point, and |r| in 1e6..1e8 m),
  Q not an integer 1..6, ns not an integer 0..255, sdn/sde/sdu (sdx/sdy/sdz) outside [0, 1000) m,
  |off-diagonal sd| >= 1000 m, age or ratio negative;
* covariances: an off-diagonal ``s_ij`` with ``s_ij**2 > s_i * s_j`` (a correlation above 1), or a 3x3
  matrix with a negative eigenvalue although each correlation is within [-1, 1]; both up to the rounding
  of RTKLIB's printed 0.1 mm (a matrix is refused only when no rounding of its digits is a covariance).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import InputError, quoted
from ..geometry import timescales
from ..geometry.geodesy import (
    M_ned_ecef,
    ecef_to_geodetic,
    enu_cov_to_ecef,
    geodetic_to_ecef,
)
from .rtklib_rows import parse_rows
from .textfile import decode_text, read_regular_file

__all__ = ["PosSolution", "read_pos", "write_pos", "MAX_POS_BYTES", "HEIGHT_RANGE_M", "MAX_SD_M", "MAX_NS"]

_LLH_COLUMNS = ("latitude(deg)", "longitude(deg)", "height(m)", "Q", "ns",
                "sdn(m)", "sde(m)", "sdu(m)", "sdne(m)", "sdeu(m)", "sdun(m)", "age(s)", "ratio")
_XYZ_COLUMNS = ("x-ecef(m)", "y-ecef(m)", "z-ecef(m)", "Q", "ns",
                "sdx(m)", "sdy(m)", "sdz(m)", "sdxy(m)", "sdyz(m)", "sdzx(m)", "age(s)", "ratio")
_SCALES = ("GPST", "UTC", "JST")
_LINE_BREAK = re.compile(r"\r\n|\r|\n")
_SD_HALF_STEP = 5e-5  # half the last digit of RTKLIB's %8.4f sd columns (m)

MAX_POS_BYTES = 200_000_000           # a .pos file larger than this is refused (~1.5 M epochs)
HEIGHT_RANGE_M = (-1000.0, 100_000.0)  # ellipsoidal height, both layouts
MAX_SD_M = 1000.0                      # sd columns: 0 <= sd < 1000 m, |signed sd| < 1000 m
MAX_NS = 255                           # satellites


@dataclass(frozen=True)
class PosSolution:
    """One RTKLIB solution file.

    ``epochs`` columns: ``time`` (datetime64[ns], GPST), ``x_m, y_m, z_m`` (ECEF), ``lat_deg, lon_deg,
    h_m`` (WGS-84 geodetic, ellipsoidal height), ``Q``, ``ns`` (int), the file's sd columns as written
    (``sdn_m, sde_m, ...`` or ``sdx_m, ...``, off-diagonals signed square roots), ``age_s``, ``ratio``,
    ``line`` (1-based line number in the file). ``cov_ecef_m2`` (N, 3, 3): per-epoch position covariance
    in ECEF axes.
    """

    path: str
    layout: str
    time_scale: str
    header: tuple[str, ...]
    epochs: pd.DataFrame
    cov_ecef_m2: np.ndarray


def _signed_square(s):
    return np.sign(s) * np.square(s)


def _covariance(s1, s2, s3, s12, s23, s31) -> np.ndarray:
    """(N, 3, 3) covariance from RTKLIB sd columns: standard deviations of axes 1-3 and the signed
    square roots of the covariances of axes (1, 2), (2, 3), (3, 1)."""
    cov = np.empty((len(s1), 3, 3))
    cov[:, 0, 0], cov[:, 1, 1], cov[:, 2, 2] = s1 ** 2, s2 ** 2, s3 ** 2
    cov[:, 0, 1] = cov[:, 1, 0] = _signed_square(s12)
    cov[:, 1, 2] = cov[:, 2, 1] = _signed_square(s23)
    cov[:, 2, 0] = cov[:, 0, 2] = _signed_square(s31)
    return cov


def _signed_sqrt(c):
    return np.sign(c) * np.sqrt(np.abs(c))


def _parse_header(path, lines):
    """Find the column-header line -> (layout, time scale, column names, its 0-based index)."""
    for i in range(len(lines) - 1, -1, -1):
        text = lines[i]
        if not text.startswith("%"):
            continue
        tokens = text[1:].split()
        if len(tokens) < 2 or tokens[0] not in _SCALES:
            continue
        names = tokens[1:]
        if names[0] == "latitude(deg)":
            layout, expected = "llh", _LLH_COLUMNS
        elif names[0] == "x-ecef(m)":
            layout, expected = "xyz", _XYZ_COLUMNS
        else:
            raise InputError(f"unsupported solution layout starting with column {quoted(names[0])} "
                             "(only llh 'latitude(deg)' and xyz 'x-ecef(m)' in decimal degrees/metres)",
                             file=path, line=i + 1)
        missing = [c for c in expected if c not in names]
        if missing:
            raise InputError(f"column header lacks {', '.join(missing)}", file=path, line=i + 1)
        if len(set(names)) != len(names):
            raise InputError("column header names a column twice", file=path, line=i + 1)
        return layout, tokens[0], names, i
    raise InputError("no RTKLIB column-header line ('%  GPST  latitude(deg) ...' or '... x-ecef(m) ...'); "
                     "write the .pos with the header option on", file=path)


def _read_lines(path: Path) -> list[str]:
    """The file's lines: a regular file of at most MAX_POS_BYTES, UTF-8 (BOM accepted; UTF-16 refused
    with its name; other invalid bytes, e.g. a code-page file name in a comment, become U+FFFD)."""
    raw = read_regular_file(path, max_bytes=MAX_POS_BYTES, what="RTKLIB .pos file")
    return _LINE_BREAK.split(decode_text(raw, path, errors="replace"))


def _epoch_times(path, lines, fields, line_numbers, scale) -> np.ndarray:
    """(N, 8) time fields in ``scale`` -> int64 ns GPST, strictly increasing (else InputError)."""
    t = np.empty(len(fields), dtype=np.int64)
    date = fields[:, 0] == 0
    if date.any():
        f = fields[date].astype(np.int64)
        try:
            g = timescales.fields_to_gpst(*f[:, 1:7].T, scale, ns=f[:, 7])
        except timescales.TimeFieldError as e:
            n = int(line_numbers[np.flatnonzero(date)[e.index]])
            stamp = " ".join(lines[n - 1].split()[:2])
            raise InputError(f"'{stamp}' is not a valid {scale} time: {e.reason}", file=path, line=n,
                             field="time") from None
        t[date] = g.astype(np.int64)
    if (~date).any():
        w = timescales.gps_week_tow_to_datetime64(fields[~date, 1].astype(np.int64), fields[~date, 2])
        t[~date] = timescales.to_gpst(w, scale).astype(np.int64)
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        k = int(bad[0]) + 1
        hint = ""
        if scale != "GPST":
            utc = timescales.from_gpst(np.array([t[k]], "datetime64[ns]"), "UTC")[0]
            since = (utc - timescales.LEAP_STEPS_UTC) / np.timedelta64(1, "s")
            if ((since >= 0) & (since < 2)).any():
                hint = (" just after a leap second: RTKLIB writes the leap second's epochs in UTC as a repeated "
                        "second; write the .pos in GPST")
        raise InputError(f"time not after the previous epoch (duplicate or out of order){hint}", file=path,
                         line=int(line_numbers[k]), field="time")
    return t


def _check_values(path, v, line_numbers, layout, wanted):
    """Bounds of every column (module docstring); nan/inf refused. Returns (xyz, lat, lon, h)."""
    def check(ok, k, what):
        ok = np.asarray(ok)
        if not ok.all():
            i = int(np.flatnonzero(~ok)[0])
            raise InputError(f"{v[i, k]:g} {what}", file=path, line=int(line_numbers[i]), field=wanted[k])

    finite = np.isfinite(v)
    if not finite.all():
        i, k = (int(a[0]) for a in np.nonzero(~finite))
        raise InputError("is not a finite number", file=path, line=int(line_numbers[i]), field=wanted[k])
    Q, ns = v[:, 3], v[:, 4]
    check((Q == np.round(Q)) & (Q >= 1) & (Q <= 6), 3, "is not a solution quality 1..6")
    check((ns == np.round(ns)) & (ns >= 0) & (ns <= MAX_NS), 4, f"is not a satellite count 0..{MAX_NS}")
    for k in (5, 6, 7):
        check(v[:, k] >= 0, k, "is a negative standard deviation")
        check(v[:, k] < MAX_SD_M, k, f"m is not a plausible standard deviation (>= {MAX_SD_M:g} m)")
    for k in (8, 9, 10):
        check(np.abs(v[:, k]) < MAX_SD_M, k, f"m is not a plausible signed sd (|s| >= {MAX_SD_M:g} m)")
    check(v[:, 11] >= 0, 11, "is a negative age")
    check(v[:, 12] >= 0, 12, "is a negative ratio")
    lo_h, hi_h = HEIGHT_RANGE_M
    if layout == "llh":
        lat, lon, h = v[:, 0], v[:, 1], v[:, 2]
        check(np.abs(lat) <= 90, 0, "is outside [-90, 90]")
        check((lon >= -180) & (lon < 360), 1, "is outside [-180, 360)")
        check((h >= lo_h) & (h <= hi_h), 2, f"m is outside [{lo_h:g}, {hi_h:g}] m")
        lon = np.where(lon >= 180, lon - 360, lon)
        return geodetic_to_ecef(np.radians(lat), np.radians(lon), h), lat, lon, h
    xyz = v[:, 0:3]
    r = np.linalg.norm(xyz, axis=1)
    check((r > 1e6) & (r < 1e8), 0, "is not a plausible ECEF position (|r| not in 1e6..1e8 m)")
    lat_r, lon_r, h = ecef_to_geodetic(xyz)
    h = np.asarray(h, float)
    ok = np.isfinite(h) & (h >= lo_h) & (h <= hi_h)
    if not ok.all():
        i = int(np.flatnonzero(~ok)[0])
        raise InputError(f"the ECEF position is {h[i]:.0f} m above the ellipsoid, outside [{lo_h:g}, {hi_h:g}] m",
                         file=path, line=int(line_numbers[i]), field=wanted[0])
    return xyz, np.degrees(lat_r), np.degrees(lon_r), h


def _check_covariance(path, sd, line_numbers, wanted):
    """The sd columns must describe a covariance: every correlation within [-1, 1] and the 3x3 matrix
    positive semi-definite, up to the rounding of the printed values (RTKLIB's %8.4f: +-0.05 mm).

    ``sd``: (N, 6) in file order (s1, s2, s3, s12, s23, s31); a value is refused only when no rounding
    of the printed digits could make it a covariance (Weyl's bound for the eigenvalues)."""
    h = _SD_HALF_STEP
    pairs = ((3, 0, 1), (4, 1, 2), (5, 2, 0))
    for k, i, j in pairs:
        s_ij, s_i, s_j = sd[:, k], sd[:, i], sd[:, j]
        bad = np.maximum(np.abs(s_ij) - h, 0.0) ** 2 > (s_i + h) * (s_j + h)
        if bad.any():
            n = int(np.flatnonzero(bad)[0])
            bound = float(np.sqrt(s_i[n] * s_j[n]))
            rho = "infinite" if bound == 0 else f"{s_ij[n] ** 2 / bound ** 2:.3g}"
            raise InputError(f"|{s_ij[n]:g}| m exceeds sqrt({wanted[5 + i]} * {wanted[5 + j]}) = {bound:.4f} m: "
                             f"correlation {rho} > 1, not a covariance", file=path,
                             line=int(line_numbers[n]), field=wanted[5 + k])
    cov = _covariance(*(sd[:, k] for k in range(6)))
    eig_min = np.linalg.eigvalsh(cov)[:, 0]
    step = 2 * np.abs(sd) * h + h * h  # bound of each entry's rounding error
    tol = np.sqrt(np.sum(step[:, :3] ** 2, axis=1) + 2 * np.sum(step[:, 3:] ** 2, axis=1))
    bad = eig_min < -tol * (1 + 1e-9) - 1e-15
    if bad.any():
        n = int(np.flatnonzero(bad)[0])
        raise InputError(f"the sd columns are not a covariance: the matrix has a negative eigenvalue "
                         f"({eig_min[n]:.3g} m^2; each correlation is within [-1, 1] but together they are "
                         f"impossible)", file=path, line=int(line_numbers[n]),
                         field="/".join(wanted[8:11]))


def read_pos(path: str | Path) -> PosSolution:
    """Read an RTKLIB ``.pos`` file (llh or xyz-ecef; date or week/tow; GPST, UTC or JST) -> GPST epochs."""
    path = Path(path)
    lines = _read_lines(path)
    layout, scale, names, head_index = _parse_header(path, lines)
    header = tuple(text for text in lines if text.startswith("%"))
    wanted = _LLH_COLUMNS if layout == "llh" else _XYZ_COLUMNS
    fields, v, line_numbers = parse_rows(path, lines, names, head_index, wanted)
    t_ns = _epoch_times(path, lines, fields, line_numbers, scale)
    xyz, lat, lon, h = _check_values(path, v, line_numbers, layout, wanted)
    sd = v[:, 5:11]
    _check_covariance(path, sd, line_numbers, wanted)
    if layout == "llh":
        n_, e_, u_, ne, eu, un = (sd[:, k] for k in range(6))
        cov = enu_cov_to_ecef(_covariance(e_, n_, u_, ne, un, eu), np.radians(lat), np.radians(lon))
        sd_names = ("sdn_m", "sde_m", "sdu_m", "sdne_m", "sdeu_m", "sdun_m")
    else:
        cov = _covariance(*(sd[:, k] for k in range(6)))  # sdx sdy sdz sdxy sdyz sdzx
        sd_names = ("sdx_m", "sdy_m", "sdz_m", "sdxy_m", "sdyz_m", "sdzx_m")
    Q, ns = v[:, 3], v[:, 4]
    epochs = pd.DataFrame({"time": t_ns.astype("datetime64[ns]"), "x_m": xyz[:, 0], "y_m": xyz[:, 1],
                           "z_m": xyz[:, 2], "lat_deg": lat, "lon_deg": lon, "h_m": np.asarray(h, float),
                           "Q": Q.astype(int), "ns": ns.astype(int),
                           **{name: sd[:, k] for k, name in enumerate(sd_names)},
                           "age_s": v[:, 11], "ratio": v[:, 12], "line": line_numbers.astype(int)})
    return PosSolution(str(path), layout, scale, header, epochs, cov)


def _ecef_cov_to_enu(cov_ecef, lat_rad, lon_rad):
    M = M_ned_ecef(lat_rad, lon_rad)
    M_enu_ecef = M[..., [1, 0, 2], :] * np.array([1.0, 1.0, -1.0])[:, None]
    return np.einsum("...ik,...kl,...jl->...ij", M_enu_ecef, cov_ecef, M_enu_ecef)


def _time_strings(t_gpst, time_scale, time_format):
    """GPST instants as written in ``time_scale``: 'week tow' or 'yyyy/mm/dd hh:mm:ss.sss'. In UTC and
    JST an instant inside a leap second is written as second 60 (RTKLIB repeats a second instead, which
    no reader can tell from a duplicate epoch); ``read_pos`` maps it back."""
    t_gpst = np.asarray(t_gpst, dtype="datetime64[ns]")
    if time_format == "week":
        week, tow = timescales.datetime64_to_gps_week_tow(timescales.from_gpst(t_gpst, time_scale))
        return [f"{w:4d} {s:10.3f}" for w, s in zip(week, tow)]
    ms = np.round(t_gpst.astype(np.int64) / 1e6).astype(np.int64).astype("datetime64[ms]").astype("datetime64[ns]")
    leap = np.zeros(len(ms), dtype=bool)
    if time_scale != "GPST":
        k = np.searchsorted(timescales.LEAP_STEPS_GPST, ms, side="right")
        nxt = timescales.LEAP_STEPS_GPST[np.minimum(k, len(timescales.LEAP_STEPS_GPST) - 1)]
        leap = (k < len(timescales.LEAP_STEPS_GPST)) & (nxt - ms <= np.timedelta64(1, "s"))
    one = np.timedelta64(1, "s")
    shown = timescales.from_gpst(np.where(leap, ms - one, ms), time_scale).astype("datetime64[ms]")
    out = [str(x).replace("-", "/").replace("T", " ") for x in shown]
    return [text[:17] + "60" + text[19:] if is_leap else text for text, is_leap in zip(out, leap)]


def write_pos(path, time_gpst, ecef_m, Q, ns, cov_ecef_m2, *, layout="llh", time_format="date",
              time_scale="GPST", age_s=None, ratio=None, program="boresight simulate") -> None:
    """Write an RTKLIB-style ``.pos`` file that RTKPOST-output readers (and ``read_pos``) accept.

    ``time_gpst`` (N,) datetime64 GPST; ``ecef_m`` (N, 3); ``Q``, ``ns`` (N,) ints; ``cov_ecef_m2``
    (N, 3, 3) written as sd columns in the layout's axes (ENU for llh, ECEF for xyz) with signed square
    roots off the diagonal. ``time_format`` "date" (yyyy/mm/dd hh:mm:ss.sss) or "week" (week tow);
    ``time_scale`` "GPST", "UTC" or "JST". Times are written to the millisecond.
    """
    if layout not in ("llh", "xyz"):
        raise ValueError(f"layout must be 'llh' or 'xyz', not {quoted(layout)}")
    if time_format not in ("date", "week"):
        raise ValueError(f"time_format must be 'date' or 'week', not {quoted(time_format)}")
    if time_scale not in _SCALES:
        raise ValueError(f"time_scale must be one of {_SCALES}, not {quoted(time_scale)}")
    t = np.asarray(time_gpst, dtype="datetime64[ns]").ravel()
    xyz = np.asarray(ecef_m, dtype=float).reshape(-1, 3)
    n = len(t)
    Q = np.broadcast_to(np.asarray(Q, dtype=int), (n,))
    ns = np.broadcast_to(np.asarray(ns, dtype=int), (n,))
    cov = np.broadcast_to(np.asarray(cov_ecef_m2, dtype=float), (n, 3, 3))
    age = np.zeros(n) if age_s is None else np.broadcast_to(np.asarray(age_s, float), (n,))
    rat = np.zeros(n) if ratio is None else np.broadcast_to(np.asarray(ratio, float), (n,))
    if xyz.shape[0] != n:
        raise ValueError(f"{n} times but {xyz.shape[0]} positions")
    if np.isnat(t).any() or not (np.isfinite(xyz).all() and np.isfinite(cov).all()):
        raise ValueError("times, positions and covariances must be finite")
    if ((Q < 1) | (Q > 6)).any() or (ns < 0).any():
        raise ValueError("Q must be in 1..6 and ns >= 0")
    stamps = _time_strings(t, time_scale, time_format)
    lines = [f"% program   : {program}"]
    if n:
        w0, s0 = timescales.datetime64_to_gps_week_tow(t[[0, -1]])
        st = _time_strings(t[[0, -1]], time_scale, "date")
        lines += [f"% obs start : {st[0][:-2]} {time_scale} (week{w0[0]:04d} {s0[0]:8.1f}s)",
                  f"% obs end   : {st[1][:-2]} {time_scale} (week{w0[1]:04d} {s0[1]:8.1f}s)"]
    lines += ["% pos mode  : Kinematic", "% solution  : Forward", "%"]
    width = 20 if time_format == "date" else 12
    if layout == "llh":
        lat, lon, h = ecef_to_geodetic(xyz)
        c = _ecef_cov_to_enu(cov, lat, lon)
        sd = np.stack([np.sqrt(np.maximum(c[:, 1, 1], 0)), np.sqrt(np.maximum(c[:, 0, 0], 0)),
                       np.sqrt(np.maximum(c[:, 2, 2], 0)), _signed_sqrt(c[:, 0, 1]),
                       _signed_sqrt(c[:, 0, 2]), _signed_sqrt(c[:, 1, 2])], axis=1)
        lines.append("% (lat/lon/height=WGS84/ellipsoidal,Q=1:fix,2:float,3:sbas,4:dgps,5:single,6:ppp,"
                     "ns=# of satellites)")
        lines.append(f"%  {time_scale:<{width}} " + "%14s %14s %10s %3s %3s %8s %8s %8s %8s %8s %8s %6s %6s"
                     % _LLH_COLUMNS)
        pos = [f"{np.degrees(a):14.9f} {np.degrees(b):14.9f} {hh:10.4f}" for a, b, hh in zip(lat, lon, h)]
    else:
        sd = np.stack([np.sqrt(np.maximum(cov[:, 0, 0], 0)), np.sqrt(np.maximum(cov[:, 1, 1], 0)),
                       np.sqrt(np.maximum(cov[:, 2, 2], 0)), _signed_sqrt(cov[:, 0, 1]),
                       _signed_sqrt(cov[:, 1, 2]), _signed_sqrt(cov[:, 2, 0])], axis=1)
        lines.append("% (x/y/z-ecef=WGS84,Q=1:fix,2:float,3:sbas,4:dgps,5:single,6:ppp,ns=# of satellites)")
        lines.append(f"%  {time_scale:<{width}} " + "%14s %14s %14s %3s %3s %8s %8s %8s %8s %8s %8s %6s %6s"
                     % _XYZ_COLUMNS)
        pos = [f"{x:14.4f} {y:14.4f} {z:14.4f}" for x, y, z in xyz]
    for k in range(n):
        s = sd[k]
        lines.append(f"{stamps[k]} {pos[k]} {Q[k]:3d} {ns[k]:3d} {s[0]:8.4f} {s[1]:8.4f} {s[2]:8.4f} "
                     f"{s[3]:8.4f} {s[4]:8.4f} {s[5]:8.4f} {age[k]:6.2f} {rat[k]:6.1f}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n", encoding="ascii")
