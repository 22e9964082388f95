"""Session folder format v1 (docs/session-format.md): load and validate every input into a ``Session``.

``load_session(folder)`` reads ``session.toml`` (tomllib), ``acquisitions.csv``, ``ahrs.csv``, the RTKLIB
``.pos`` files, the intrinsics YAML files, checks every image file (exists, PNG header size = intrinsics
size, not truncated) and the optional ``pixels.csv``. Times are converted to GPST. Anything wrong raises
``InputError`` naming the file, the line and the key or column. Inputs are only read, never modified.
"""

from __future__ import annotations

import csv
import hashlib
import io
import math
import re
import struct
import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import InputError
from ..geometry import timescales
from ..geometry.camera import Intrinsics
from .intrinsics import read_intrinsics
from .rtklib import PosSolution, read_pos

_ID = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")
_ISO = re.compile(r"(\d{4})-(\d{2})-(\d{2})[T ](\d{2}):(\d{2}):(\d{2})(\.\d{1,9})?")
_NUMBER = r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?"
_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_PNG_IEND = b"\x00\x00\x00\x00IEND\xaeB`\x82"


@dataclass(frozen=True)
class CameraSpec:
    """One ``[[cameras]]`` entry; paths are absolute (resolved against the session folder)."""

    id: str
    intrinsics_file: Path
    position_file: Path
    nominal_ypr_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class ErrorSpec:
    """``[errors]``: 1-sigma error-model inputs. ``None`` = take it from the data (RTK sd columns, WMM)."""

    ahrs_bias_sigma_deg: tuple[float, float, float] = (0.1, 0.1, 0.1)
    declination_sigma_deg: float | None = None
    pixel_sigma_px: float = 0.2
    target_sigma_m: float | None = None
    camera_sigma_m: float | None = None


@dataclass(frozen=True)
class QualitySpec:
    """``[quality]``: thresholds that reject acquisitions/points (documented in docs/session-format.md)."""

    ahrs_max_std_deg: tuple[float, float, float] = (0.2, 0.05, 0.05)
    ahrs_max_drift_deg: tuple[float, float, float] = (0.2, 0.05, 0.05)
    min_ahrs_samples: int = 10
    min_fixed_epochs: int = 5
    max_rtk_sd_m: float = 0.05
    max_target_spread_m: float = 0.05
    min_detection_confidence: float = 0.5
    outlier_sigma: float = 4.0
    max_nominal_deviation_deg: float = 10.0
    max_declination_deviation_deg: float = 5.0
    min_points: int = 3
    min_point_spread_deg: float = 0.5
    min_spread_ratio: float = 0.05


@dataclass(frozen=True)
class Session:
    """A loaded, validated session. All times are datetime64[ns] GPST. See docs/session-format.md."""

    root: Path
    name: str
    time_scale: str
    heading_reference: str
    declination: float | str
    cameras: tuple[CameraSpec, ...]
    errors: ErrorSpec
    quality: QualitySpec
    acquisitions: pd.DataFrame
    ahrs: pd.DataFrame
    target: PosSolution
    camera_positions: dict[str, PosSolution]
    intrinsics: dict[str, Intrinsics]
    pixels: pd.DataFrame | None
    files: dict[str, str] = field(default_factory=dict)
    acquisitions_file: Path | None = None
    ahrs_file: Path | None = None


# ----------------------------------------------------------------------------------------------- TOML

class _Toml:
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
                raise self.error(f"unknown key {key!r} (allowed: {', '.join(allowed)})", table, key, index)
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
            raise self.error(f"{v!r} is not one of {', '.join(map(repr, choices))}", table, key, index)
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


# ------------------------------------------------------------------------------------------------ CSV

def _read_csv(path: Path, columns, what: str):
    """Strict CSV -> (header, list of (line, fields)). Fields are stripped of surrounding blanks.

    ``columns``: the exact header, or a function that validates the header (raises InputError)."""
    try:
        text = path.read_bytes().decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise InputError(f"not UTF-8 text (byte {e.start})", file=path) from None
    reader = csv.reader(io.StringIO(text, newline=""))
    header, rows = None, []
    try:
        for fields_ in reader:
            if not fields_ or all(not f.strip() for f in fields_):
                continue
            fields_ = [f.strip() for f in fields_]
            if header is None:
                header = fields_
                if callable(columns):
                    columns(header)
                elif header != list(columns):
                    raise InputError(f"header must be exactly {','.join(columns)} (found {','.join(header)})",
                                     file=path, line=reader.line_num)
                continue
            if len(fields_) != len(header):
                raise InputError(f"{len(fields_)} fields, the header has {len(header)}", file=path,
                                 line=reader.line_num)
            rows.append((reader.line_num, fields_))
    except csv.Error as e:
        raise InputError(f"not valid CSV ({e})", file=path, line=reader.line_num) from None
    if header is None:
        raise InputError(f"empty {what} file (no header)", file=path)
    if not rows:
        raise InputError(f"{what} file has no rows", file=path)
    return header, rows


def _times(values, lines, path, column, scale):
    """ISO 8601 naive strings -> datetime64[ns] GPST (from ``scale``)."""
    out = np.empty(len(values), dtype=np.int64)
    for k, s in enumerate(values):
        m = _ISO.fullmatch(s)
        if m:
            try:
                day = np.datetime64(f"{m[1]}-{m[2]}-{m[3]}", "ns")
            except ValueError:
                day = None
            hh, mm, ss = int(m[4]), int(m[5]), int(m[6])
            if (day is not None and 1900 <= int(m[1]) <= 2200 and str(day.astype("datetime64[D]")) == f"{m[1]}-{m[2]}-{m[3]}"
                    and hh < 24 and mm < 60 and ss < 60):
                frac = int((m[7] or ".")[1:].ljust(9, "0"))
                out[k] = int(day.astype(np.int64)) + (hh * 3600 + mm * 60 + ss) * 10**9 + frac
                continue
        raise InputError(f"{s!r} is not a naive ISO 8601 time (yyyy-mm-ddThh:mm:ss[.fff], no time zone)",
                         file=path, line=lines[k], field=column)
    return timescales.to_gpst(out.astype("datetime64[ns]"), scale)


def _numbers(values, lines, path, column, lo, hi, lo_open=False):
    ok = pd.Series(values, dtype=object).str.fullmatch(_NUMBER).to_numpy(dtype=bool)
    if not ok.all():
        k = int(np.flatnonzero(~ok)[0])
        raise InputError(f"{values[k]!r} is not a number", file=path, line=lines[k], field=column)
    v = np.array(values, dtype=float)
    bad = ~np.isfinite(v) | (v < lo) | (v > hi) | ((v == lo) if lo_open else False)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        lb = "(" if lo_open else "["
        raise InputError(f"{values[k]} is outside {lb}{lo:g}, {hi:g}]", file=path, line=lines[k], field=column)
    return v


def _increasing(t, lines, path, column):
    bad = np.flatnonzero(np.diff(t.astype(np.int64)) <= 0)
    if bad.size:
        raise InputError("time not after the previous row (duplicate or out of order)", file=path,
                         line=lines[bad[0] + 1], field=column)


# --------------------------------------------------------------------------------------------- images

def _image_size(data: bytes, path: Path) -> tuple[int, int]:
    """(width, height) of a PNG from its IHDR (checks signature, bit depth 8/16 and the IEND trailer);
    other formats are decoded with OpenCV."""
    if data[:8] == _PNG_SIGNATURE:
        if len(data) < 33 or data[12:16] != b"IHDR":
            raise InputError("corrupt PNG (no IHDR chunk)", file=path)
        width, height, depth = *struct.unpack(">II", data[16:24]), data[24]
        if depth not in (8, 16):
            raise InputError(f"PNG bit depth {depth}: expected 8-bit visible or 16-bit infrared", file=path)
        if not data.endswith(_PNG_IEND) or width == 0 or height == 0:
            raise InputError("corrupt or truncated PNG (no IEND chunk)", file=path)
        return width, height
    import cv2
    try:
        img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED) if data else None
    except cv2.error:
        img = None
    if img is None:
        raise InputError("not a readable image", file=path)
    return img.shape[1], img.shape[0]


# ------------------------------------------------------------------------------------------------ load

def load_session(path: str | Path) -> Session:
    """Load and validate a session folder (or its ``session.toml``). Raises ``InputError``."""
    root = Path(path)
    if root.is_file() and root.name == "session.toml":
        root = root.parent
    if not root.is_dir():
        raise InputError("session folder not found", file=root)
    files: dict[str, str] = {}

    def rel(p: Path) -> str:
        try:
            return p.relative_to(root).as_posix()
        except ValueError:
            return str(p)

    def read(p: Path) -> bytes:
        try:
            data = p.read_bytes()
        except OSError as e:
            raise InputError(f"cannot read ({e.strerror})", file=p) from None
        files[rel(p)] = hashlib.sha256(data).hexdigest()
        return data

    toml_path = root / "session.toml"
    if not toml_path.is_file():
        raise InputError("session.toml not found in the session folder", file=root)
    try:
        text = read(toml_path).decode("utf-8")
    except UnicodeDecodeError as e:
        raise InputError(f"not UTF-8 text (byte {e.start})", file=toml_path) from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        m = re.search(r"\(at line (\d+), column (\d+)\)", str(e))
        line = int(m[1]) if m else None
        msg = re.sub(r"\s*\(at line \d+, column \d+\)", "", str(e)) + (f" (column {m[2]})" if m else "")
        raise InputError(f"TOML syntax error: {msg}", file=toml_path, line=line) from None
    T = _Toml(toml_path, text)

    T.check_keys(doc, ("name", "time_scale", "ahrs", "target", "cameras", "acquisitions", "errors", "quality"),
                 ("name", "time_scale", "ahrs", "target", "cameras"), None)
    name = T.string(doc, "name", None)
    time_scale = T.string(doc, "time_scale", None, choices=("GPST", "UTC"))

    def file_key(d, key, table, index=None, default=None) -> Path:
        value = T.string(d, key, table, index=index, default=default)
        p = Path(value)
        if p.is_absolute():
            raise T.error(f"{value!r} must be relative to the session folder", table, key, index)
        full = root / p
        if not full.is_file():
            raise T.error(f"file {value!r} not found in the session folder", table, key, index)
        return full

    # [ahrs]
    ahrs_t = T.table(doc, "ahrs", True)
    T.check_keys(ahrs_t, ("file", "heading_reference", "declination_deg"), ("file", "heading_reference"), "ahrs")
    heading_reference = T.string(ahrs_t, "heading_reference", "ahrs", choices=("magnetic", "true"))
    ahrs_file = file_key(ahrs_t, "file", "ahrs")
    if heading_reference == "magnetic":
        if "declination_deg" not in ahrs_t:
            raise T.error("missing: heading_reference = 'magnetic' needs declination_deg (degrees east, or 'wmm')",
                          "ahrs", None)
        if isinstance(ahrs_t["declination_deg"], str):
            declination = T.string(ahrs_t, "declination_deg", "ahrs", choices=("wmm",))
        else:
            declination = T.number(ahrs_t, "declination_deg", "ahrs", -180.0, 180.0)
    else:
        if ahrs_t.get("declination_deg", 0) != 0 or isinstance(ahrs_t.get("declination_deg"), (str, bool)):
            raise T.error("heading_reference = 'true' takes no declination (omit it or set 0)", "ahrs",
                          "declination_deg")
        declination = 0.0

    # [target]
    target_t = T.table(doc, "target", True)
    T.check_keys(target_t, ("file",), ("file",), "target")
    target_file = file_key(target_t, "file", "target")

    # [[cameras]]
    cams_t = doc["cameras"]
    if not isinstance(cams_t, list) or not cams_t or not all(isinstance(c, dict) for c in cams_t):
        raise T.error("must be one or more [[cameras]] tables", None, "cameras")
    cameras = []
    for i, c in enumerate(cams_t):
        T.check_keys(c, ("id", "intrinsics", "position", "nominal_ypr_deg"), ("id", "intrinsics", "position"),
                     "cameras", i)
        cid = T.string(c, "id", "cameras", index=i)
        if not _ID.fullmatch(cid) or cid in ("id", "start", "end"):
            raise T.error(f"{cid!r}: a camera id is letters, digits, '_', '.', '-' (and not id/start/end)",
                          "cameras", "id", i)
        if cid in (k.id for k in cameras):
            raise T.error(f"camera id {cid!r} used twice", "cameras", "id", i)
        ypr = T.triple(c, "nominal_ypr_deg", "cameras", ((-180, 360, True), (-90, 90, False), (-180, 180, False)),
                       (0.0, 0.0, 0.0), i)
        cameras.append(CameraSpec(cid, file_key(c, "intrinsics", "cameras", i), file_key(c, "position", "cameras", i),
                                  ypr))
    cam_ids = [c.id for c in cameras]

    # [acquisitions]
    acq_t = T.table(doc, "acquisitions", False)
    T.check_keys(acq_t, ("file",), (), "acquisitions")
    acq_file = file_key(acq_t, "file", "acquisitions", default="acquisitions.csv")

    # [errors]
    err_t = T.table(doc, "errors", False)
    names = [f.name for f in fields(ErrorSpec)]
    T.check_keys(err_t, names, (), "errors")
    d = ErrorSpec()
    positive = ((0, math.inf, False),) * 3
    decl_sigma = T.number(err_t, "declination_sigma_deg", "errors", 0.0, 180.0)
    if decl_sigma is None and declination != "wmm":
        decl_sigma = 0.0
    errors = ErrorSpec(
        ahrs_bias_sigma_deg=T.triple(err_t, "ahrs_bias_sigma_deg", "errors", positive, d.ahrs_bias_sigma_deg),
        declination_sigma_deg=decl_sigma,
        pixel_sigma_px=T.number(err_t, "pixel_sigma_px", "errors", 0.0, 1000.0, d.pixel_sigma_px),
        target_sigma_m=T.number(err_t, "target_sigma_m", "errors", 0.0, 1000.0),
        camera_sigma_m=T.number(err_t, "camera_sigma_m", "errors", 0.0, 1000.0))

    # [quality]
    q_t = T.table(doc, "quality", False)
    T.check_keys(q_t, [f.name for f in fields(QualitySpec)], (), "quality")
    q = QualitySpec()
    pos3 = ((0, math.inf, True),) * 3
    quality = QualitySpec(
        ahrs_max_std_deg=T.triple(q_t, "ahrs_max_std_deg", "quality", pos3, q.ahrs_max_std_deg),
        ahrs_max_drift_deg=T.triple(q_t, "ahrs_max_drift_deg", "quality", pos3, q.ahrs_max_drift_deg),
        min_ahrs_samples=T.number(q_t, "min_ahrs_samples", "quality", 1, 10**9, q.min_ahrs_samples, integer=True),
        min_fixed_epochs=T.number(q_t, "min_fixed_epochs", "quality", 1, 10**9, q.min_fixed_epochs, integer=True),
        max_rtk_sd_m=T.number(q_t, "max_rtk_sd_m", "quality", 0.0, math.inf, q.max_rtk_sd_m, lo_open=True),
        max_target_spread_m=T.number(q_t, "max_target_spread_m", "quality", 0.0, math.inf, q.max_target_spread_m,
                                     lo_open=True),
        min_detection_confidence=T.number(q_t, "min_detection_confidence", "quality", 0.0, 1.0,
                                          q.min_detection_confidence),
        outlier_sigma=T.number(q_t, "outlier_sigma", "quality", 0.0, math.inf, q.outlier_sigma, lo_open=True),
        max_nominal_deviation_deg=T.number(q_t, "max_nominal_deviation_deg", "quality", 0.0, 180.0,
                                           q.max_nominal_deviation_deg, lo_open=True),
        max_declination_deviation_deg=T.number(q_t, "max_declination_deviation_deg", "quality", 0.0, 360.0,
                                               q.max_declination_deviation_deg, lo_open=True),
        min_points=T.number(q_t, "min_points", "quality", 2, 10**9, q.min_points, integer=True),
        min_point_spread_deg=T.number(q_t, "min_point_spread_deg", "quality", 0.0, 90.0, q.min_point_spread_deg),
        min_spread_ratio=T.number(q_t, "min_spread_ratio", "quality", 0.0, 1.0, q.min_spread_ratio))

    # ahrs.csv
    read(ahrs_file)
    _, rows = _read_csv(ahrs_file, ("time", "heading_deg", "pitch_deg", "roll_deg"), "AHRS")
    lines = [n for n, _ in rows]
    col = list(zip(*(r for _, r in rows)))
    t_ahrs = _times(col[0], lines, ahrs_file, "time", time_scale)
    _increasing(t_ahrs, lines, ahrs_file, "time")
    ahrs = pd.DataFrame({
        "time": t_ahrs,
        "heading_deg": _numbers(col[1], lines, ahrs_file, "heading_deg", -180.0, 360.0, lo_open=True),
        "pitch_deg": _numbers(col[2], lines, ahrs_file, "pitch_deg", -90.0, 90.0),
        "roll_deg": _numbers(col[3], lines, ahrs_file, "roll_deg", -180.0, 180.0),
        "line": np.array(lines, dtype=int)})

    # GNSS and intrinsics
    read(target_file)
    target = read_pos(target_file)
    camera_positions, intrinsics = {}, {}
    for c in cameras:
        read(c.position_file)
        camera_positions[c.id] = read_pos(c.position_file)
        read(c.intrinsics_file)
        try:
            intrinsics[c.id] = read_intrinsics(c.intrinsics_file)
        except InputError:
            raise
        except Exception as e:  # OpenCV's parser can raise cv2.error / SystemError on garbled YAML
            raise InputError(f"not a readable OpenCV FileStorage YAML file ({type(e).__name__})",
                             file=c.intrinsics_file) from None

    # acquisitions.csv
    def check_header(header):
        if header[:3] != ["id", "start", "end"]:
            raise InputError(f"header must start with id,start,end (found {','.join(header[:3])})",
                             file=acq_file, line=1)
        for h in header[3:]:
            if h not in cam_ids:
                raise InputError(f"column {h!r} is not a camera id of session.toml ({', '.join(cam_ids)})",
                                 file=acq_file, line=1, field=h)
        if len(set(header)) != len(header):
            raise InputError("a column appears twice in the header", file=acq_file, line=1)
        for cid in cam_ids:
            if cid not in header:
                raise InputError(f"camera {cid!r} has no column", file=acq_file, line=1, field=cid)

    read(acq_file)
    header, rows = _read_csv(acq_file, check_header, "acquisitions")
    lines = [n for n, _ in rows]
    col = dict(zip(header, zip(*(r for _, r in rows))))
    seen = {}
    for n, a in zip(lines, col["id"]):
        if not a:
            raise InputError("empty acquisition id", file=acq_file, line=n, field="id")
        if a in seen:
            raise InputError(f"acquisition id {a!r} already used on line {seen[a]}", file=acq_file, line=n,
                             field="id")
        seen[a] = n
    start = _times(col["start"], lines, acq_file, "start", time_scale)
    end = _times(col["end"], lines, acq_file, "end", time_scale)
    bad = np.flatnonzero(start >= end)
    if bad.size:
        raise InputError("start is not before end", file=acq_file, line=lines[bad[0]], field="end")
    acquisitions = pd.DataFrame({"id": list(col["id"]), "start": start, "end": end,
                                 "line": np.array(lines, dtype=int)})
    for c in cameras:
        images = list(col[c.id])
        if not any(images):
            raise InputError(f"camera {c.id!r} has no image in any acquisition", file=acq_file, field=c.id)
        intr = intrinsics[c.id]
        for n, image in zip(lines, images):
            if not image:
                continue
            p = root / image
            if Path(image).is_absolute() or not p.is_file():
                raise InputError(f"image {image!r} not found in the session folder", file=acq_file, line=n,
                                 field=c.id)
            width, height = _image_size(read(p), p)
            if (width, height) != (intr.width, intr.height):
                raise InputError(f"image is {width}x{height} px but the intrinsics ({rel(c.intrinsics_file)}) "
                                 f"are for {intr.width}x{intr.height}", file=p, field=c.id)
        acquisitions[c.id] = images

    # cross-checks: every window must hold AHRS samples and target epochs
    for name_, times, f in (("AHRS sample", ahrs["time"].to_numpy(), ahrs_file),
                            ("target RTK epoch", target.epochs["time"].to_numpy(), target_file)):
        lo = np.searchsorted(times, start, side="left")
        hi = np.searchsorted(times, end, side="right")
        empty = np.flatnonzero(hi == lo)
        if empty.size:
            k = empty[0]
            span = " .. ".join(np.datetime_as_string(np.array([start[k], end[k]]), unit="ms"))
            raise InputError(f"no {name_} in window {span} GPST ({rel(f)}): the files or time "
                             "scales do not match", file=acq_file, line=lines[k], field="start")

    # pixels.csv (optional)
    pixels = None
    pix_file = root / "pixels.csv"
    if pix_file.is_file():
        read(pix_file)
        _, rows = _read_csv(pix_file, ("acquisition", "camera", "u_px", "v_px"), "pixels")
        lines = [n for n, _ in rows]
        col = list(zip(*(r for _, r in rows)))
        u = _numbers(col[2], lines, pix_file, "u_px", -math.inf, math.inf)
        v = _numbers(col[3], lines, pix_file, "v_px", -math.inf, math.inf)
        images = acquisitions.set_index("id")
        done = {}
        for k, (n, a, c) in enumerate(zip(lines, col[0], col[1])):
            if a not in seen:
                raise InputError(f"{a!r} is not an acquisition id", file=pix_file, line=n, field="acquisition")
            if c not in cam_ids:
                raise InputError(f"{c!r} is not a camera id", file=pix_file, line=n, field="camera")
            if not images.at[a, c]:
                raise InputError(f"camera {c!r} has no image in acquisition {a!r}", file=pix_file, line=n,
                                 field="camera")
            if (a, c) in done:
                raise InputError(f"pixel for ({a}, {c}) already given on line {done[a, c]}", file=pix_file, line=n)
            done[a, c] = n
            intr = intrinsics[c]
            for value, size, fname in ((u[k], intr.width, "u_px"), (v[k], intr.height, "v_px")):
                if not -0.5 <= value <= size - 0.5:
                    raise InputError(f"{value} is outside the image [-0.5, {size - 0.5}]", file=pix_file, line=n,
                                     field=fname)
        pixels = pd.DataFrame({"acquisition": list(col[0]), "camera": list(col[1]), "u_px": u, "v_px": v,
                               "line": np.array(lines, dtype=int)})

    return Session(root=root, name=name, time_scale=time_scale, heading_reference=heading_reference,
                   declination=declination, cameras=tuple(cameras), errors=errors, quality=quality,
                   acquisitions=acquisitions, ahrs=ahrs, target=target, camera_positions=camera_positions,
                   intrinsics=intrinsics, pixels=pixels, files=files, acquisitions_file=acq_file,
                   ahrs_file=ahrs_file)
