"""The session's data files, each read once and hashed (provenance): ``ahrs.csv`` (or an AHRS logger's CSV
mapped by ``[ahrs] columns``), ``acquisitions.csv``, the optional ``pixels.csv``, and the check that every
window lies inside the AHRS and target records. :func:`boresight.formats.session.load_session` calls them;
``boresight watch`` reads a growing ``ahrs.csv`` with :func:`read_ahrs` too (docs/session-format.md)."""

from __future__ import annotations

import hashlib
import math
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import InputError, quoted
from ..geometry import timescales
from .csvfile import check_increasing, csv_column_pieces, parse_numbers, parse_times, read_csv
from .images import MAX_IMAGE_FILE_BYTES, DamagedImage, image_header
from .paths import resolve_inside
from .textfile import input_refusal, read_regular_file

__all__ = ["MAX_TEXT_BYTES", "AHRS_COLUMNS", "FileReader", "decimal_ns", "read_ahrs", "read_acquisitions",
           "acquisitions_header_rule", "check_acquisition_ids", "acquisition_times", "check_windows", "read_pixels"]

#: the largest text input read (session.toml, the CSV files, .pos, intrinsics YAML), bytes
MAX_TEXT_BYTES = 200_000_000
#: the columns of ahrs.csv (format v1), by the role each plays
AHRS_COLUMNS = {"time": "time", "heading": "heading_deg", "pitch": "pitch_deg", "roll": "roll_deg"}


class FileReader:
    """Reads the session's files once each, recording every file's SHA-256 (provenance)."""

    def __init__(self, root: Path):
        self.root, self.files, self.images = root, {}, {}
        self.damaged: dict[str, str] = {}       # image (relative path) -> what is wrong with it (DamagedImage)

    def rel(self, p: Path) -> str:
        try:
            return p.relative_to(self.root).as_posix()
        except ValueError:
            return str(p)

    def read(self, p: Path, max_bytes: int = MAX_TEXT_BYTES, what: str = "file") -> bytes:
        data = read_regular_file(p, max_bytes=max_bytes, what=what)   # regular files only (no FIFO), bounded
        self.files[self.rel(p)] = hashlib.sha256(data).hexdigest()
        return data



# ---------------------------------------------------------------------------------------- CSV files

def decimal_ns(values) -> np.ndarray:
    """Non-negative decimal strings of seconds -> int64 nanoseconds, exactly (no float rounding of 1e18 ns)."""
    out = np.empty(len(values), dtype=np.int64)
    for k, v in enumerate(values):
        if "e" in v.lower():
            out[k] = int(round(float(v) * 1e9))
            continue
        whole, _, frac = v.lstrip("+").partition(".")
        out[k] = int(whole or 0) * 10**9 + int((frac + "000000000")[:9])
    return out


def read_ahrs(path: Path, data: bytes, time_scale: str, layout: dict | None = None, *, start: int = 0,
              head: bytes | None = None) -> pd.DataFrame:
    """ahrs.csv (format v1: exactly ``time,heading_deg,pitch_deg,roll_deg``, ISO times in the session's
    time scale, degrees) or a logger's own CSV described by ``layout`` (:func:`_ahrs_layout`): any columns
    (the mapped ones are read), angles in deg or rad, times ISO (session time scale), Unix seconds (UTC) or
    GPS week + time of week (GPST). -> columns ``time`` (GPST), ``heading_deg, pitch_deg, roll_deg, line``.

    The text read is ``head + data[start:]`` (``head`` None: ``data[start:]`` holds the header); a large
    log is parsed in pieces (:func:`~boresight.formats.csvfile.csv_column_pieces`: peak memory a small
    multiple of the file, not of its 4 strings per row)."""
    names, unit, time_format, header_rule = _ahrs_columns(path, layout)
    out, n = None, 0
    for _, lines, col in csv_column_pieces(path, header_rule, "AHRS", data, start=start, head=head):
        part = _ahrs_piece(path, lines, col, names, unit, time_format, time_scale, out["time"][n - 1] if n else None)
        if out is None:                      # one array per column, filled piece by piece (no concatenation)
            rows = data.count(b"\n", start) + 1         # at least the rows of the text
            out = {k: np.empty(max(rows, len(v)), v.dtype) for k, v in part.items()}
        for k, v in part.items():
            out[k][n:n + len(v)] = v
        n += len(lines)
    return pd.DataFrame({k: v[:n] for k, v in out.items()}, copy=False)


def _ahrs_columns(path: Path, layout: dict | None):
    """(column names by role, angle unit, time format, header rule) of ahrs.csv v1 or of ``layout``."""
    if layout is None:
        return dict(AHRS_COLUMNS), "deg", "iso", tuple(AHRS_COLUMNS.values())
    names = layout["columns"]

    def header_rule(header):
        missing = [n for n in names.values() if n not in header]
        if missing:
            raise InputError(f"no column {quoted(missing[0])} ([ahrs] columns) in the header "
                             f"({quoted(','.join(header))})", file=path, line=1, field=missing[0])
        if len(set(header)) != len(header):
            raise InputError("a column appears twice in the header", file=path, line=1)
    return names, layout["angle_unit"], layout["time_format"], header_rule


def _ahrs_piece(path, lines, col, names, unit, time_format, time_scale, before) -> dict:
    """The arrays of one piece of the AHRS log (``before``: the last time of the piece before, or None)."""
    if time_format == "iso":
        t = parse_times(col[names["time"]], lines, path, names["time"], time_scale)
    elif time_format == "unix_s":
        parse_numbers(col[names["time"]], lines, path, names["time"], 0.0, 1e10)
        t = timescales.utc_to_gpst(decimal_ns(col[names["time"]]).astype("datetime64[ns]"))
    else:
        week = parse_numbers(col[names["week"]], lines, path, names["week"], 0, 10000)
        parse_numbers(col[names["tow"]], lines, path, names["tow"], 0.0, 604800.0)
        t = (timescales.GPS_EPOCH + (week.astype(np.int64) * timescales.SECONDS_PER_WEEK * 10**9
                                     + decimal_ns(col[names["tow"]])).astype("timedelta64[ns]"))
    check_increasing(t, lines, path, names.get("time", names.get("tow")), before=before)
    k = 1.0 if unit == "deg" else 180.0 / np.pi
    bounds = {"heading": (-180.0, 360.0, True), "pitch": (-90.0, 90.0, False), "roll": (-180.0, 180.0, False)}
    out = {"time": t}
    for role, (lo, hi, lo_open) in bounds.items():
        v = parse_numbers(col[names[role]], lines, path, names[role], lo / k, hi / k, lo_open=lo_open)
        out[f"{role}_deg"] = v * k if unit == "rad" else v
    out["line"] = np.array(lines, dtype=int)
    return out


def acquisitions_header_rule(path: Path, cam_ids):
    """The check of acquisitions.csv's header: ``id,start,end`` then one column per camera id, each once."""
    def check(header):
        if header[:3] != ["id", "start", "end"]:
            raise InputError(f"header must start with id,start,end (found {quoted(','.join(header[:3]))})",
                             file=path, line=1)
        for h in header[3:]:
            if h not in cam_ids:
                raise InputError(f"column {quoted(h)} is not a camera id of session.toml ({', '.join(cam_ids)})",
                                 file=path, line=1, field=h)
        if len(set(header)) != len(header):
            raise InputError("a column appears twice in the header", file=path, line=1)
        for cid in cam_ids:
            if cid not in header:
                raise InputError(f"camera {quoted(cid)} has no column", file=path, line=1, field=cid)
    return check


def check_acquisition_ids(path: Path, lines, ids) -> None:
    """Every acquisition id of acquisitions.csv (rows on ``lines``) given, and once."""
    seen = {}
    for n, a in zip(lines, ids):
        if not a:
            raise InputError("empty acquisition id", file=path, line=n, field="id")
        if a in seen:
            raise InputError(f"acquisition id {quoted(a)} already used on line {seen[a]}", file=path, line=n,
                             field="id")
        seen[a] = n


def acquisition_times(path: Path, lines, starts, ends, time_scale: str) -> tuple[np.ndarray, np.ndarray]:
    """(start, end) GPST of acquisitions.csv's rows on ``lines``, each start before its end."""
    start = parse_times(starts, lines, path, "start", time_scale)
    end = parse_times(ends, lines, path, "end", time_scale)
    bad = np.flatnonzero(start >= end)
    if bad.size:
        raise InputError("start is not before end", file=path, line=lines[bad[0]], field="end")
    return start, end


def read_acquisitions(R: FileReader, path: Path, time_scale: str, cameras, intrinsics) -> pd.DataFrame:
    """acquisitions.csv: ids, windows (GPST) and one image column per camera; every image's header is
    checked against its camera's intrinsics."""
    cam_ids = [c.id for c in cameras]
    header, rows = read_csv(path, acquisitions_header_rule(path, cam_ids), "acquisitions", R.read(path))
    lines = [n for n, _ in rows]
    col = dict(zip(header, zip(*(r for _, r in rows))))
    check_acquisition_ids(path, lines, col["id"])
    start, end = acquisition_times(path, lines, col["start"], col["end"], time_scale)
    acquisitions = pd.DataFrame({"id": list(col["id"]), "start": start, "end": end, "line": np.array(lines, dtype=int)})
    for c in cameras:
        images = list(col[c.id])
        if not any(images):
            raise InputError(f"camera {quoted(c.id)} has no image in any acquisition", file=path, field=c.id)
        intr = intrinsics[c.id]
        for n, image in zip(lines, images):
            if not image:
                continue
            p = resolve_inside(R.root, image, file=path, line=n, field=c.id)   # before any access to it
            _, why = input_refusal(p, what="image", max_bytes=MAX_IMAGE_FILE_BYTES)   # the input door
            if why:
                why = "not found in the session folder" if why == "not found" else why
                raise InputError(f"image {quoted(image)} {why}", file=path, line=n, field=c.id)
            data = R.images[R.rel(p)] = R.read(p, MAX_IMAGE_FILE_BYTES, "image")   # kept: decoded when solved
            try:
                ih = image_header(data, p)                                # the header only: no pixel decoded
            except DamagedImage as err:           # half a frame written: that camera's point is rejected
                R.damaged[R.rel(p)] = err.message
                del R.images[R.rel(p)]
                continue
            if (ih.width, ih.height) != (intr.width, intr.height):
                raise InputError(f"image is {ih.width}x{ih.height} px but the intrinsics ({R.rel(c.intrinsics_file)}) "
                                 f"are for {intr.width}x{intr.height}", file=p, field=c.id)
        acquisitions[c.id] = images
    return acquisitions


def check_windows(R: FileReader, acq_file: Path, acquisitions, ahrs, ahrs_file, target, target_file) -> None:
    """Every window must hold AHRS samples and target epochs (else the files or time scales disagree)."""
    start, end, lines = (acquisitions[k].to_numpy() for k in ("start", "end", "line"))
    for name_, times, f in (("AHRS sample", ahrs["time"].to_numpy(), ahrs_file),
                            ("target RTK epoch", target.epochs["time"].to_numpy(), target_file)):
        lo = np.searchsorted(times, start, side="left")
        hi = np.searchsorted(times, end, side="right")
        empty = np.flatnonzero(hi == lo)
        if empty.size:
            k = empty[0]
            span = " .. ".join(np.datetime_as_string(np.array([start[k], end[k]]), unit="ms"))
            raise InputError(f"no {name_} in window {span} GPST ({R.rel(f)}): the files or time "
                             "scales do not match", file=acq_file, line=int(lines[k]), field="start")


def read_pixels(R: FileReader, path: Path, acquisitions, cam_ids, intrinsics) -> pd.DataFrame:
    """pixels.csv: target centres picked by hand (acquisition, camera, u_px, v_px)."""
    _, rows = read_csv(path, ("acquisition", "camera", "u_px", "v_px"), "pixels", R.read(path))
    lines = [n for n, _ in rows]
    col = list(zip(*(r for _, r in rows)))
    u = parse_numbers(col[2], lines, path, "u_px", -math.inf, math.inf)
    v = parse_numbers(col[3], lines, path, "v_px", -math.inf, math.inf)
    images = acquisitions.set_index("id")
    done = {}
    for k, (n, a, c) in enumerate(zip(lines, col[0], col[1])):
        if a not in images.index:
            raise InputError(f"{quoted(a)} is not an acquisition id", file=path, line=n, field="acquisition")
        if c not in cam_ids:
            raise InputError(f"{quoted(c)} is not a camera id", file=path, line=n, field="camera")
        if not images.at[a, c]:
            raise InputError(f"camera {quoted(c)} has no image in acquisition {quoted(a)}",
                             file=path, line=n, field="camera")
        if (a, c) in done:
            raise InputError(f"pixel for ({a}, {c}) already given on line {done[a, c]}", file=path, line=n)
        done[a, c] = n
        intr = intrinsics[c]
        for value, size, fname in ((u[k], intr.width, "u_px"), (v[k], intr.height, "v_px")):
            if not -0.5 <= value <= size - 0.5:
                raise InputError(f"{value} is outside the image [-0.5, {size - 0.5}]", file=path, line=n, field=fname)
    return pd.DataFrame({"acquisition": list(col[0]), "camera": list(col[1]), "u_px": u, "v_px": v,
                         "line": np.array(lines, dtype=int)})


# -------------------------------------------------------------------------------------- declination

