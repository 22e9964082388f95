"""Session folder format v1 (docs/session-format.md): load and validate every input into a ``Session``.

``load_session(folder)`` is a short orchestrator over per-file readers: ``session.toml`` (:func:`_config`),
``ahrs.csv`` (:func:`_read_ahrs`), the RTKLIB ``.pos`` files, the intrinsics YAML files,
``acquisitions.csv`` with every image's header (:func:`_read_acquisitions`), the optional ``pixels.csv``
(:func:`_read_pixels`), then the cross-checks (every window holds AHRS samples and target epochs) and the
declination policy (:func:`_declination`: WMM2025 for ``"wmm"``, a stated value checked against it).
Times are converted to GPST. Anything wrong raises ``InputError`` naming the file, the line and the key
or column. Inputs are only read, never modified.
"""

from __future__ import annotations

import hashlib
import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import InputError
from ..geometry import timescales
from ..geometry.camera import Intrinsics
from ..geometry.declination import decimal_year, wmm_declination_deg
from ..geometry.geodesy import ecef_to_geodetic
from .csvfile import check_increasing, parse_numbers, parse_times, read_csv
from .gnss import read_gnss
from .images import MAX_IMAGE_FILE_BYTES, image_header
from .intrinsics import read_intrinsics
from .paths import resolve_inside
from .rtklib import PosSolution
from .session_spec import ErrorSpec, QualitySpec, RequirementsSpec, parse_table
from .textfile import read_regular_file
from .toml import TomlDoc, parse_toml

__all__ = ["CameraSpec", "Declination", "PhaseCentre", "SolveOptions", "Session", "ErrorSpec", "QualitySpec",
           "RequirementsSpec", "load_session"]

_ID = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")
#: the largest text input read (session.toml, the CSV files, .pos, intrinsics YAML), bytes
MAX_TEXT_BYTES = 200_000_000


@dataclass(frozen=True)
class CameraSpec:
    """One ``[[cameras]]`` entry; paths are absolute (resolved against the session folder)."""

    id: str
    intrinsics_file: Path
    position_file: Path
    nominal_ypr_deg: tuple[float, float, float] | None = None
    nominal_sigma_deg: float = 3.0
    antenna_offset_body_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    antenna_offset_sigma_m: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Declination:
    """The declination applied to the AHRS heading (deg, east positive: true = magnetic + declination),
    its 1-sigma and where it comes from."""

    deg: float
    sigma_deg: float
    source: str


@dataclass(frozen=True)
class PhaseCentre:
    """``[target] phase_centre_offset_m``: how far (m, along the local up) the antenna's phase centre -- what
    RTK measures -- is above the target's visual centre -- what the images see; and its 1-sigma."""

    offset_m: float = 0.0
    sigma_m: float = 0.0


@dataclass(frozen=True)
class SolveOptions:
    """``[solve]``: how the cameras are solved. ``weights``: ``"error-model"`` (default: the estimate the error
    model implies -- the q-method weighted by 1 / each line of sight's modelled variance, refined to the
    generalised least-squares minimum with each point's 2x2 residual covariance; its 1-sigma is the smallest
    and the emcee posterior agrees with it) or ``"equal"`` (every point alike, the paper's q-method).
    ``estimate_position``: ``false`` (default), ``true`` or ``"auto"`` (when the targets span two distances:
    farthest / nearest >= 1.5): the camera position estimated with the rotation, the survey as its prior."""

    weights: str = "error-model"
    estimate_position: bool | str = False


@dataclass(frozen=True)
class Session:
    """A loaded, validated session. All times are datetime64[ns] GPST. See docs/session-format.md.

    ``ahrs`` columns: ``time, heading_deg`` (as logged: magnetic or true, see ``heading_reference``),
    ``pitch_deg, roll_deg, line``. ``declination`` is resolved (WMM2025 computed, a stated value checked);
    ``declination_setting`` is what session.toml says (a number or ``"wmm"``)."""

    root: Path
    name: str
    time_scale: str
    heading_reference: str
    declination_setting: float | str
    declination: Declination
    cameras: tuple[CameraSpec, ...]
    errors: ErrorSpec
    quality: QualitySpec
    requirements: RequirementsSpec
    solve: SolveOptions
    phase_centre: PhaseCentre
    acquisitions: pd.DataFrame
    ahrs: pd.DataFrame
    target: PosSolution
    camera_positions: dict[str, PosSolution]
    intrinsics: dict[str, Intrinsics]
    pixels: pd.DataFrame | None
    files: dict[str, str] = field(default_factory=dict)
    acquisitions_file: Path | None = None
    ahrs_file: Path | None = None


class _Reader:
    """Reads the session's files once each, recording every file's SHA-256 (provenance)."""

    def __init__(self, root: Path):
        self.root, self.files = root, {}

    def rel(self, p: Path) -> str:
        try:
            return p.relative_to(self.root).as_posix()
        except ValueError:
            return str(p)

    def read(self, p: Path, max_bytes: int = MAX_TEXT_BYTES, what: str = "file") -> bytes:
        data = read_regular_file(p, max_bytes=max_bytes, what=what)   # regular files only (no FIFO), bounded
        self.files[self.rel(p)] = hashlib.sha256(data).hexdigest()
        return data


# ------------------------------------------------------------------------------------- session.toml

def _file_key(T: TomlDoc, root: Path, d, key, table, index=None, default=None) -> Path:
    value = T.string(d, key, table, index=index, default=default)
    name = (f"{table}[{index}]." if index is not None else f"{table}." if table else "") + key
    full = resolve_inside(root, value, file=T.path, line=T.line_of(table, key, index), field=name)
    if not full.is_file():
        raise T.error(f"file {value!r} not found in the session folder", table, key, index)
    return full


def _ahrs_table(T: TomlDoc, root: Path, doc) -> dict:
    ahrs_t = T.table(doc, "ahrs", True)
    T.check_keys(ahrs_t, ("file", "heading_reference", "declination_deg", "columns", "angle_unit", "time_format"),
                 ("file", "heading_reference"), "ahrs")
    heading_reference = T.string(ahrs_t, "heading_reference", "ahrs", choices=("magnetic", "true"))
    layout = _ahrs_layout(T, ahrs_t)
    ahrs_file = _file_key(T, root, ahrs_t, "file", "ahrs")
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
    return dict(heading_reference=heading_reference, ahrs_file=ahrs_file, declination_setting=declination,
                ahrs_layout=layout)


#: the ahrs.csv columns of format v1, and the roles a [ahrs] columns table can map
AHRS_COLUMNS = {"time": "time", "heading": "heading_deg", "pitch": "pitch_deg", "roll": "roll_deg"}
_AHRS_TIME_FORMATS = {"iso": ("time",), "unix_s": ("time",), "gps_week_tow": ("week", "tow")}


def _ahrs_layout(T: TomlDoc, ahrs_t: dict) -> dict | None:
    """The AHRS log's own layout ([ahrs] columns, angle_unit, time_format), or None for format v1's."""
    if not any(k in ahrs_t for k in ("columns", "angle_unit", "time_format")):
        return None
    unit = T.string(ahrs_t, "angle_unit", "ahrs", choices=("deg", "rad"), default="deg")
    time_format = T.string(ahrs_t, "time_format", "ahrs", choices=tuple(_AHRS_TIME_FORMATS), default="iso")
    roles = _AHRS_TIME_FORMATS[time_format] + ("heading", "pitch", "roll")
    cols = ahrs_t.get("columns", {})
    if not isinstance(cols, dict):
        raise T.error("must be a table {time = \"...\", heading = \"...\", pitch = \"...\", roll = \"...\"}",
                      "ahrs", "columns")
    T.check_keys(cols, roles, [r for r in roles if r not in AHRS_COLUMNS], "ahrs.columns")
    names = {r: T.string(cols, r, "ahrs.columns", default=AHRS_COLUMNS.get(r)) for r in roles}
    if len(set(names.values())) != len(names):
        raise T.error("two roles name the same column", "ahrs", "columns")
    return {"columns": names, "angle_unit": unit, "time_format": time_format}


def _sigma3(T: TomlDoc, d, key, table, index=None) -> tuple[float, float, float]:
    """A 1-sigma per axis (m) in [0, 1]: one number for the three axes, or three."""
    if isinstance(d.get(key), (int, float)) and not isinstance(d.get(key), bool):
        v = T.number(d, key, table, 0.0, 1.0, index=index)
        return (v, v, v)
    return T.triple(d, key, table, ((0, 1, False),) * 3, (0.0, 0.0, 0.0), index)


def _cameras(T: TomlDoc, root: Path, doc) -> tuple[CameraSpec, ...]:
    cams_t = doc["cameras"]
    if not isinstance(cams_t, list) or not cams_t or not all(isinstance(c, dict) for c in cams_t):
        raise T.error("must be one or more [[cameras]] tables", None, "cameras")
    cameras = []
    for i, c in enumerate(cams_t):
        T.check_keys(c, ("id", "intrinsics", "position", "nominal_ypr_deg", "nominal_sigma_deg",
                         "antenna_offset_body_m", "antenna_offset_sigma_m"),
                     ("id", "intrinsics", "position"), "cameras", i)
        cid = T.string(c, "id", "cameras", index=i)
        if not _ID.fullmatch(cid) or cid in ("id", "start", "end"):
            raise T.error(f"{cid!r}: a camera id is letters, digits, '_', '.', '-' (and not id/start/end)",
                          "cameras", "id", i)
        if cid in (k.id for k in cameras):
            raise T.error(f"camera id {cid!r} used twice", "cameras", "id", i)
        ypr = T.triple(c, "nominal_ypr_deg", "cameras", ((-180, 360, True), (-90, 90, False), (-180, 180, False)),
                       None, i)
        nominal_sigma = T.number(c, "nominal_sigma_deg", "cameras", 0.0, 90.0, 3.0, lo_open=True, index=i)
        offset = T.triple(c, "antenna_offset_body_m", "cameras", ((-10, 10, False),) * 3, (0.0, 0.0, 0.0), i)
        sigma = _sigma3(T, c, "antenna_offset_sigma_m", "cameras", i)
        cameras.append(CameraSpec(cid, _file_key(T, root, c, "intrinsics", "cameras", i),
                                  _file_key(T, root, c, "position", "cameras", i), ypr, nominal_sigma, offset, sigma))
    return tuple(cameras)


def _config(T: TomlDoc, root: Path, doc: dict) -> dict:
    """Every key of session.toml, validated (files checked to exist), as keyword arguments."""
    T.check_keys(doc, ("name", "time_scale", "ahrs", "target", "cameras", "acquisitions", "errors", "quality",
                       "requirements", "solve"),
                 ("name", "time_scale", "ahrs", "target", "cameras"), None)
    cfg = dict(name=T.string(doc, "name", None), time_scale=T.string(doc, "time_scale", None, choices=("GPST", "UTC")))
    cfg.update(_ahrs_table(T, root, doc))
    target_t = T.table(doc, "target", True)
    T.check_keys(target_t, ("file", "phase_centre_offset_m", "phase_centre_offset_sigma_m"), ("file",), "target")
    cfg["target_file"] = _file_key(T, root, target_t, "file", "target")
    cfg["phase_centre"] = PhaseCentre(T.number(target_t, "phase_centre_offset_m", "target", -1.0, 1.0, 0.0),
                                      T.number(target_t, "phase_centre_offset_sigma_m", "target", 0.0, 1.0, 0.0))
    cfg["cameras"] = _cameras(T, root, doc)
    acq_t = T.table(doc, "acquisitions", False)
    T.check_keys(acq_t, ("file",), (), "acquisitions")
    cfg["acquisitions_file"] = _file_key(T, root, acq_t, "file", "acquisitions", default="acquisitions.csv")
    errors = parse_table(T, T.table(doc, "errors", False), ErrorSpec, "errors")
    if errors.declination_sigma_deg is None and cfg["declination_setting"] != "wmm":
        errors = replace(errors, declination_sigma_deg=0.0)
    cfg["errors"] = errors
    cfg["quality"] = parse_table(T, T.table(doc, "quality", False), QualitySpec, "quality")
    cfg["requirements"] = parse_table(T, T.table(doc, "requirements", False), RequirementsSpec, "requirements")
    solve_t = T.table(doc, "solve", False)
    T.check_keys(solve_t, ("weights", "estimate_position"), (), "solve")
    position = solve_t.get("estimate_position", SolveOptions.estimate_position)
    if position not in (True, False, "auto"):
        raise T.error("must be true, false or \"auto\"", "solve", "estimate_position")
    cfg["solve"] = SolveOptions(T.string(solve_t, "weights", "solve", choices=("equal", "error-model"),
                                         default=SolveOptions.weights), position)
    return cfg


# ---------------------------------------------------------------------------------------- CSV files

def _decimal_ns(values) -> np.ndarray:
    """Non-negative decimal strings of seconds -> int64 nanoseconds, exactly (no float rounding of 1e18 ns)."""
    out = np.empty(len(values), dtype=np.int64)
    for k, v in enumerate(values):
        if "e" in v.lower():
            out[k] = int(round(float(v) * 1e9))
            continue
        whole, _, frac = v.lstrip("+").partition(".")
        out[k] = int(whole or 0) * 10**9 + int((frac + "000000000")[:9])
    return out


def _read_ahrs(path: Path, data: bytes, time_scale: str, layout: dict | None = None) -> pd.DataFrame:
    """ahrs.csv (format v1: exactly ``time,heading_deg,pitch_deg,roll_deg``, ISO times in the session's
    time scale, degrees) or a logger's own CSV described by ``layout`` (:func:`_ahrs_layout`): any columns
    (the mapped ones are read), angles in deg or rad, times ISO (session time scale), Unix seconds (UTC) or
    GPS week + time of week (GPST). -> columns ``time`` (GPST), ``heading_deg, pitch_deg, roll_deg, line``."""
    if layout is None:
        names, unit, time_format = dict(AHRS_COLUMNS), "deg", "iso"
        header_rule = tuple(AHRS_COLUMNS.values())
    else:
        names, unit, time_format = layout["columns"], layout["angle_unit"], layout["time_format"]

        def header_rule(header):
            missing = [n for n in names.values() if n not in header]
            if missing:
                raise InputError(f"no column {missing[0]!r} ([ahrs] columns) in the header ({','.join(header)})",
                                 file=path, line=1, field=missing[0])
            if len(set(header)) != len(header):
                raise InputError("a column appears twice in the header", file=path, line=1)
    header, rows = read_csv(path, header_rule, "AHRS", data)
    lines = [n for n, _ in rows]
    col = dict(zip(header, zip(*(r for _, r in rows))))
    if time_format == "iso":
        t = parse_times(col[names["time"]], lines, path, names["time"], time_scale)
    elif time_format == "unix_s":
        parse_numbers(col[names["time"]], lines, path, names["time"], 0.0, 1e10)
        t = timescales.utc_to_gpst(_decimal_ns(col[names["time"]]).astype("datetime64[ns]"))
    else:
        week = parse_numbers(col[names["week"]], lines, path, names["week"], 0, 10000)
        parse_numbers(col[names["tow"]], lines, path, names["tow"], 0.0, 604800.0)
        t = (timescales.GPS_EPOCH + (week.astype(np.int64) * timescales.SECONDS_PER_WEEK * 10**9
                                     + _decimal_ns(col[names["tow"]])).astype("timedelta64[ns]"))
    check_increasing(t, lines, path, names.get("time", names.get("tow")))
    k = 1.0 if unit == "deg" else 180.0 / np.pi
    bounds = {"heading": (-180.0, 360.0, True), "pitch": (-90.0, 90.0, False), "roll": (-180.0, 180.0, False)}
    out = {"time": t}
    for role, (lo, hi, lo_open) in bounds.items():
        v = parse_numbers(col[names[role]], lines, path, names[role], lo / k, hi / k, lo_open=lo_open)
        out[f"{role}_deg"] = v * k if unit == "rad" else v
    return pd.DataFrame({**out, "line": np.array(lines, dtype=int)})


def _read_acquisitions(R: _Reader, path: Path, time_scale: str, cameras, intrinsics) -> pd.DataFrame:
    """acquisitions.csv: ids, windows (GPST) and one image column per camera; every image's header is
    checked against its camera's intrinsics."""
    cam_ids = [c.id for c in cameras]

    def check_header(header):
        if header[:3] != ["id", "start", "end"]:
            raise InputError(f"header must start with id,start,end (found {','.join(header[:3])})", file=path, line=1)
        for h in header[3:]:
            if h not in cam_ids:
                raise InputError(f"column {h!r} is not a camera id of session.toml ({', '.join(cam_ids)})",
                                 file=path, line=1, field=h)
        if len(set(header)) != len(header):
            raise InputError("a column appears twice in the header", file=path, line=1)
        for cid in cam_ids:
            if cid not in header:
                raise InputError(f"camera {cid!r} has no column", file=path, line=1, field=cid)

    header, rows = read_csv(path, check_header, "acquisitions", R.read(path))
    lines = [n for n, _ in rows]
    col = dict(zip(header, zip(*(r for _, r in rows))))
    seen = {}
    for n, a in zip(lines, col["id"]):
        if not a:
            raise InputError("empty acquisition id", file=path, line=n, field="id")
        if a in seen:
            raise InputError(f"acquisition id {a!r} already used on line {seen[a]}", file=path, line=n, field="id")
        seen[a] = n
    start = parse_times(col["start"], lines, path, "start", time_scale)
    end = parse_times(col["end"], lines, path, "end", time_scale)
    bad = np.flatnonzero(start >= end)
    if bad.size:
        raise InputError("start is not before end", file=path, line=lines[bad[0]], field="end")
    acquisitions = pd.DataFrame({"id": list(col["id"]), "start": start, "end": end, "line": np.array(lines, dtype=int)})
    for c in cameras:
        images = list(col[c.id])
        if not any(images):
            raise InputError(f"camera {c.id!r} has no image in any acquisition", file=path, field=c.id)
        intr = intrinsics[c.id]
        for n, image in zip(lines, images):
            if not image:
                continue
            p = resolve_inside(R.root, image, file=path, line=n, field=c.id)   # before any access to it
            if not p.is_file():
                raise InputError(f"image {image!r} not found in the session folder", file=path, line=n, field=c.id)
            ih = image_header(R.read(p, MAX_IMAGE_FILE_BYTES, "image"), p)    # the header only: no pixel decoded
            if (ih.width, ih.height) != (intr.width, intr.height):
                raise InputError(f"image is {ih.width}x{ih.height} px but the intrinsics ({R.rel(c.intrinsics_file)}) "
                                 f"are for {intr.width}x{intr.height}", file=p, field=c.id)
        acquisitions[c.id] = images
    return acquisitions


def _check_windows(R: _Reader, acq_file: Path, acquisitions, ahrs, ahrs_file, target, target_file) -> None:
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


def _read_pixels(R: _Reader, path: Path, acquisitions, cam_ids, intrinsics) -> pd.DataFrame:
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
            raise InputError(f"{a!r} is not an acquisition id", file=path, line=n, field="acquisition")
        if c not in cam_ids:
            raise InputError(f"{c!r} is not a camera id", file=path, line=n, field="camera")
        if not images.at[a, c]:
            raise InputError(f"camera {c!r} has no image in acquisition {a!r}", file=path, line=n, field="camera")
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

def _site_and_date(camera_positions: dict, acquisitions: pd.DataFrame):
    cam = next(iter(camera_positions.values())).epochs
    lat, lon, h = ecef_to_geodetic(cam[["x_m", "y_m", "z_m"]].to_numpy().mean(axis=0))
    return float(lat), float(lon), float(h), acquisitions["start"].min()


def _declination(T: TomlDoc, cfg: dict, camera_positions: dict, acquisitions: pd.DataFrame) -> Declination:
    """The declination applied to the heading: none with a true heading; WMM2025 (with WMM's own sigma,
    unless ``[errors] declination_sigma_deg`` says otherwise) for ``"wmm"``; a stated number, refused when
    it is further than ``[quality] max_declination_deviation_deg`` from WMM2025 (a sign error -- east is
    positive --, a value for another place or epoch, or degrees/radians)."""
    errors, setting = cfg["errors"], cfg["declination_setting"]
    if cfg["heading_reference"] == "true":
        return Declination(0.0, 0.0, "none (AHRS heading is true)")
    lat, lon, h, t = _site_and_date(camera_positions, acquisitions)
    if setting == "wmm":
        decl, sigma = wmm_declination_deg(np.degrees(lat), np.degrees(lon), float(h), decimal_year(t))
        if errors.declination_sigma_deg is not None:
            sigma = errors.declination_sigma_deg
        return Declination(decl, sigma, f"WMM2025 at {np.degrees(lat):.5f}, {np.degrees(lon):.5f} on {str(t)[:10]}")
    decl = float(setting)
    try:
        wmm, wmm_sigma = wmm_declination_deg(np.degrees(lat), np.degrees(lon), float(h), decimal_year(t))
    except InputError:  # outside WMM2025's validity: nothing to compare with
        wmm = None
    limit = cfg["quality"].max_declination_deviation_deg
    off = abs((decl - wmm + 180.0) % 360.0 - 180.0) if wmm is not None else 0.0
    if off > limit:
        raise T.error(
            f"{decl:g} deg differs from the World Magnetic Model (WMM2025: {wmm:.2f} +- {wmm_sigma:.2f} deg at "
            f"{np.degrees(lat):.4f}, {np.degrees(lon):.4f} on {str(t)[:10]}) by {off:.1f} deg "
            f"> [quality] max_declination_deviation_deg {limit:g}: wrong sign (east is positive), place, epoch "
            "or unit?", "ahrs", "declination_deg")
    return Declination(decl, float(errors.declination_sigma_deg), "session.toml")


# ------------------------------------------------------------------------------------------- load

def load_session(path: str | Path) -> Session:
    """Load and validate a session folder (or its ``session.toml``). Raises ``InputError``."""
    root = Path(path)
    if root.is_file() and root.name == "session.toml":
        root = root.parent
    if not root.is_dir():
        raise InputError("session folder not found", file=root)
    R = _Reader(root)
    toml_path = root / "session.toml"
    if not toml_path.is_file():
        raise InputError("session.toml not found in the session folder", file=root)
    doc, T = parse_toml(toml_path, R.read(toml_path))
    cfg = _config(T, root, doc)
    ahrs = _read_ahrs(cfg["ahrs_file"], R.read(cfg["ahrs_file"]), cfg["time_scale"], cfg["ahrs_layout"])
    R.read(cfg["target_file"])
    target = read_gnss(cfg["target_file"])
    camera_positions, intrinsics = {}, {}
    for c in cfg["cameras"]:
        R.read(c.position_file)
        camera_positions[c.id] = read_gnss(c.position_file)
        R.read(c.intrinsics_file)
        intrinsics[c.id] = read_intrinsics(c.intrinsics_file)
    acquisitions = _read_acquisitions(R, cfg["acquisitions_file"], cfg["time_scale"], cfg["cameras"], intrinsics)
    _check_windows(R, cfg["acquisitions_file"], acquisitions, ahrs, cfg["ahrs_file"], target, cfg["target_file"])
    pixels = None
    if (root / "pixels.csv").is_file():
        pixels = _read_pixels(R, root / "pixels.csv", acquisitions, [c.id for c in cfg["cameras"]], intrinsics)
    declination = _declination(T, cfg, camera_positions, acquisitions)
    return Session(root=root, name=cfg["name"], time_scale=cfg["time_scale"],
                   heading_reference=cfg["heading_reference"], declination_setting=cfg["declination_setting"],
                   declination=declination, cameras=cfg["cameras"], errors=cfg["errors"], quality=cfg["quality"],
                   requirements=cfg["requirements"], solve=cfg["solve"], phase_centre=cfg["phase_centre"],
                   acquisitions=acquisitions, ahrs=ahrs, target=target, camera_positions=camera_positions,
                   intrinsics=intrinsics, pixels=pixels, files=R.files, acquisitions_file=cfg["acquisitions_file"],
                   ahrs_file=cfg["ahrs_file"])
