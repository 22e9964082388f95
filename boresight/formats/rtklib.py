"""RTKLIB ``.pos`` solution files: reader (llh and xyz-ecef layouts) and a faithful writer.

Layouts (RTKLIB ``solution.c``): after the time, llh rows hold latitude, longitude (deg, %14.9f), height
(m, ellipsoidal, %10.4f), Q (1 fix, 2 float, 3 sbas, 4 dgps, 5 single, 6 ppp), ns, sdn sde sdu sdne sdeu
sdun (m), age (s), ratio; xyz rows hold x y z (ECEF m, %14.4f), Q, ns, sdx sdy sdz sdxy sdyz sdzx, age,
ratio. Off-diagonal sd columns are signed square roots: covariance = sign(s) * s**2. The time is either
``yyyy/mm/dd hh:mm:ss.sss`` or ``week tow``; the column-header line (the last ``%`` line naming the
columns) names the time scale: GPST, UTC or JST (= UTC + 9 h). Everything is converted to GPST.

Columns are located by their header names, so extra RTKLIB columns (velocities) are tolerated.
The reader returns a ``PosSolution`` or raises ``InputError`` naming the file, line and column.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import InputError
from ..geometry import timescales
from ..geometry.geodesy import (
    M_ned_ecef,
    ecef_to_geodetic,
    enu_cov_to_ecef,
    geodetic_to_ecef,
)

_LLH_COLUMNS = ("latitude(deg)", "longitude(deg)", "height(m)", "Q", "ns",
                "sdn(m)", "sde(m)", "sdu(m)", "sdne(m)", "sdeu(m)", "sdun(m)", "age(s)", "ratio")
_XYZ_COLUMNS = ("x-ecef(m)", "y-ecef(m)", "z-ecef(m)", "Q", "ns",
                "sdx(m)", "sdy(m)", "sdz(m)", "sdxy(m)", "sdyz(m)", "sdzx(m)", "age(s)", "ratio")
_SCALES = ("GPST", "UTC", "JST")
_NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")
_DATE = re.compile(r"(\d{4})/(\d{1,2})/(\d{1,2})")
_CLOCK = re.compile(r"(\d{1,2}):(\d{1,2}):(\d{1,2}(\.\d*)?)")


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
            raise InputError(f"unsupported solution layout starting with column {names[0]!r} "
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


def _number(text, path, line, field):
    if not _NUMBER.fullmatch(text):
        raise InputError(f"{text!r} is not a number", file=path, line=line, field=field)
    return float(text)


def _parse_time(t1, t2, path, line):
    """Two time tokens -> (int64 ns since 1970 in the file's scale)."""
    if "/" in t1:
        d, c = _DATE.fullmatch(t1), _CLOCK.fullmatch(t2)
        if not d or not c:
            raise InputError(f"'{t1} {t2}' is not a time yyyy/mm/dd hh:mm:ss.sss", file=path, line=line,
                             field="time")
        y, mo, dd = (int(g) for g in d.groups())
        hh, mm, ss = int(c.group(1)), int(c.group(2)), float(c.group(3))
        if not (1900 <= y <= 2200 and 1 <= mo <= 12 and 1 <= dd <= 31 and hh < 24 and mm < 60 and ss < 61):
            raise InputError(f"'{t1} {t2}' is not a valid date and time", file=path, line=line, field="time")
        try:
            day = np.datetime64(f"{y:04d}-{mo:02d}-{dd:02d}", "ns")
        except ValueError:
            raise InputError(f"'{t1} {t2}' is not a valid date", file=path, line=line, field="time") from None
        if str(day.astype("datetime64[D]")) != f"{y:04d}-{mo:02d}-{dd:02d}":
            raise InputError(f"'{t1} {t2}' is not a valid date", file=path, line=line, field="time")
        return int(day.astype(np.int64)) + (hh * 3600 + mm * 60) * 10**9 + int(round(ss * 1e9))
    if not t1.isdigit() or len(t1) > 5:
        raise InputError(f"'{t1} {t2}' is not a time (week tow or yyyy/mm/dd hh:mm:ss)", file=path, line=line,
                         field="time")
    if int(t1) > 10000:
        raise InputError(f"GPS week {t1} is implausible (> 10000)", file=path, line=line, field="time")
    tow = _number(t2, path, line, "time")
    if not 0 <= tow < timescales.SECONDS_PER_WEEK + 1:
        raise InputError(f"time of week {tow} s is outside [0, 604800)", file=path, line=line, field="time")
    t = timescales.gps_week_tow_to_datetime64(int(t1), tow)
    return int(t.astype(np.int64))


def read_pos(path: str | Path) -> PosSolution:
    """Read an RTKLIB ``.pos`` file (llh or xyz-ecef; date or week/tow; GPST, UTC or JST) -> GPST epochs."""
    path = Path(path)
    if not path.is_file():
        raise InputError("RTKLIB .pos file not found", file=path)
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise InputError(f"cannot read ({e.strerror})", file=path) from None
    lines = raw.decode("utf-8", errors="replace").splitlines()
    layout, scale, names, head_index = _parse_header(path, lines)
    header = tuple(text for text in lines if text.startswith("%"))
    ncol = 2 + len(names)
    col = {name: 2 + k for k, name in enumerate(names)}
    wanted = _LLH_COLUMNS if layout == "llh" else _XYZ_COLUMNS
    times, values, line_numbers = [], [], []
    for i, text in enumerate(lines):
        if text.startswith("%") or not text.strip():
            continue
        n = i + 1
        if i < head_index:
            raise InputError("solution row before the column-header line", file=path, line=n)
        tokens = text.split()
        if len(tokens) != ncol:
            raise InputError(f"{len(tokens)} fields, the column header announces {ncol}", file=path, line=n)
        times.append(_parse_time(tokens[0], tokens[1], path, n))
        values.append([_number(tokens[col[c]], path, n, c) for c in wanted])
        line_numbers.append(n)
    if not times:
        raise InputError("no solution epochs", file=path)
    v = np.array(values, dtype=float)
    t_ns = np.array(times, dtype=np.int64)
    lines_arr = np.array(line_numbers)
    bad = np.flatnonzero(np.diff(t_ns) <= 0)
    if bad.size:
        k = bad[0] + 1
        raise InputError("time not after the previous epoch (duplicate or out of order)", file=path,
                         line=int(lines_arr[k]), field="time")

    def check(ok, field, what):
        ok = np.asarray(ok)
        if not ok.all():
            k = int(np.flatnonzero(~ok)[0])
            raise InputError(f"{v[k, wanted.index(field)]:g} {what}", file=path, line=int(lines_arr[k]),
                             field=field)

    finite = np.isfinite(v)
    if not finite.all():
        k, j = (int(a[0]) for a in np.nonzero(~finite))
        raise InputError("is not a finite number", file=path, line=int(lines_arr[k]), field=wanted[j])
    Q, ns = v[:, 3], v[:, 4]
    check((Q == np.round(Q)) & (Q >= 1) & (Q <= 6), "Q", "is not a solution quality 1..6")
    check((ns == np.round(ns)) & (ns >= 0) & (ns < 1000), "ns", "is not a satellite count")
    for k in (5, 6, 7):
        check(v[:, k] >= 0, wanted[k], "is a negative standard deviation")
    check(v[:, 11] >= 0, "age(s)", "is a negative age")
    check(v[:, 12] >= 0, "ratio", "is a negative ratio")
    sd = v[:, 5:11]
    if layout == "llh":
        lat, lon, h = v[:, 0], v[:, 1], v[:, 2]
        check(np.abs(lat) <= 90, "latitude(deg)", "is outside [-90, 90]")
        check(np.abs(lon) <= 180, "longitude(deg)", "is outside [-180, 180]")
        check(np.abs(h) < 1e7, "height(m)", "is not a plausible height")
        xyz = geodetic_to_ecef(np.radians(lat), np.radians(lon), h)
        n_, e_, u_, ne, eu, un = (sd[:, k] for k in range(6))
        cov = enu_cov_to_ecef(_covariance(e_, n_, u_, ne, un, eu), np.radians(lat), np.radians(lon))
        sd_names = ("sdn_m", "sde_m", "sdu_m", "sdne_m", "sdeu_m", "sdun_m")
    else:
        xyz = v[:, 0:3]
        r = np.linalg.norm(xyz, axis=1)
        check((r > 1e6) & (r < 1e8), "x-ecef(m)", "is not a plausible ECEF position (|r| not in 1e6..1e8 m)")
        lat_r, lon_r, h = ecef_to_geodetic(xyz)
        lat, lon = np.degrees(lat_r), np.degrees(lon_r)
        cov = _covariance(*(sd[:, k] for k in range(6)))  # sdx sdy sdz sdxy sdyz sdzx
        sd_names = ("sdx_m", "sdy_m", "sdz_m", "sdxy_m", "sdyz_m", "sdzx_m")
    t = timescales.to_gpst(t_ns.astype("datetime64[ns]"), scale)
    epochs = pd.DataFrame({"time": t, "x_m": xyz[:, 0], "y_m": xyz[:, 1], "z_m": xyz[:, 2],
                           "lat_deg": lat, "lon_deg": lon, "h_m": np.asarray(h, float),
                           "Q": Q.astype(int), "ns": ns.astype(int),
                           **{name: sd[:, k] for k, name in enumerate(sd_names)},
                           "age_s": v[:, 11], "ratio": v[:, 12], "line": lines_arr.astype(int)})
    return PosSolution(str(path), layout, scale, header, epochs, cov)


def _ecef_cov_to_enu(cov_ecef, lat_rad, lon_rad):
    M = M_ned_ecef(lat_rad, lon_rad)
    M_enu_ecef = M[..., [1, 0, 2], :] * np.array([1.0, 1.0, -1.0])[:, None]
    return np.einsum("...ik,...kl,...jl->...ij", M_enu_ecef, cov_ecef, M_enu_ecef)


def _time_strings(t_scale, time_format):
    if time_format == "week":
        week, tow = timescales.datetime64_to_gps_week_tow(t_scale)
        return [f"{w:4d} {s:10.3f}" for w, s in zip(week, tow)]
    ms = np.round(t_scale.astype(np.int64) / 1e6).astype(np.int64).astype("datetime64[ms]")
    return [str(x).replace("-", "/").replace("T", " ") for x in ms]


def write_pos(path, time_gpst, ecef_m, Q, ns, cov_ecef_m2, *, layout="llh", time_format="date",
              time_scale="GPST", age_s=None, ratio=None, program="boresight simulate") -> None:
    """Write an RTKLIB-style ``.pos`` file that RTKPOST-output readers (and ``read_pos``) accept.

    ``time_gpst`` (N,) datetime64 GPST; ``ecef_m`` (N, 3); ``Q``, ``ns`` (N,) ints; ``cov_ecef_m2``
    (N, 3, 3) written as sd columns in the layout's axes (ENU for llh, ECEF for xyz) with signed square
    roots off the diagonal. ``time_format`` "date" (yyyy/mm/dd hh:mm:ss.sss) or "week" (week tow);
    ``time_scale`` "GPST", "UTC" or "JST". Times are written to the millisecond.
    """
    if layout not in ("llh", "xyz"):
        raise ValueError(f"layout must be 'llh' or 'xyz', not {layout!r}")
    if time_format not in ("date", "week"):
        raise ValueError(f"time_format must be 'date' or 'week', not {time_format!r}")
    if time_scale not in _SCALES:
        raise ValueError(f"time_scale must be one of {_SCALES}, not {time_scale!r}")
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
    t_scale = timescales.from_gpst(t, time_scale)
    stamps = _time_strings(t_scale, time_format)
    lines = [f"% program   : {program}"]
    if n:
        w0, s0 = timescales.datetime64_to_gps_week_tow(t[[0, -1]])
        st = _time_strings(t_scale[[0, -1]], "date")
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
