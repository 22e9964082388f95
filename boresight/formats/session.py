"""Session folder format v1 (docs/session-format.md): load and validate every input into a ``Session``.

``load_session(folder)`` is a short orchestrator over per-file readers: ``session.toml`` (:func:`_config`),
``ahrs.csv`` (:func:`read_ahrs`), the RTKLIB ``.pos`` files, the intrinsics YAML files,
``acquisitions.csv`` with every image's header (:func:`read_acquisitions`), the optional ``pixels.csv``
(:func:`read_pixels`), then the cross-checks (every window holds AHRS samples and target epochs) and the
declination policy (:func:`_declination`: WMM2025 for ``"wmm"``, a stated value checked against it).
Times are converted to GPST. Anything wrong raises ``InputError`` naming the file, the line and the key
or column. Inputs are only read, never modified.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import InputError, quoted
from ..geometry.camera import Intrinsics
from ..geometry.declination import decimal_year, wmm_declination_deg
from ..geometry.geodesy import ecef_to_geodetic
from .bag_session import RosSource, parse_ros_table
from .gnss import read_gnss
from .intrinsics import read_intrinsics
from .marks import MarkSpec, parse_marks, read_mark_surveys
from .paths import resolve_inside
from .rtklib import PosSolution
from .session_files import (
    AHRS_COLUMNS,
    MAX_TEXT_BYTES,
    FileReader,
    check_windows,
    read_acquisitions,
    read_ahrs,
    read_pixels,
)
from .session_spec import ErrorSpec, QualitySpec, RequirementsSpec, parse_hangar_table, parse_table
from .textfile import check_input, input_refusal, read_regular_file
from .toml import TomlDoc, parse_toml

__all__ = ["CameraSpec", "Declination", "PhaseCentre", "SolveOptions", "Session", "ErrorSpec", "QualitySpec",
           "RequirementsSpec", "SessionSetup", "load_session", "load_session_setup", "session_config",
           "session_declination", "session_of"]

_ID = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")
#: the top-level keys and tables of session.toml (read by :func:`load_session` and :func:`load_session_setup`)
SESSION_TABLES = ("name", "time_scale", "ahrs", "target", "cameras", "acquisitions", "errors", "quality",
                  "requirements", "solve", "ros", "hangar", "marks")
#: the keys of ``[target]``
TARGET_KEYS = ("file", "phase_centre_offset_m", "phase_centre_offset_sigma_m", "diameter_m")


@dataclass(frozen=True)
class CameraSpec:
    """One ``[[cameras]]`` entry; paths are absolute (resolved against the session folder)."""

    id: str
    intrinsics_file: Path
    position_file: Path | None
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
    ``declination_setting`` is what session.toml says (a number or ``"wmm"``). ``image_bytes``: each image
    file's bytes as the loader read and hashed them (keys as ``files``), decoded by the identification: every
    image is read once. ``target_diameter_m``: ``[target] diameter_m`` (None when not stated): the first
    candidate search of each image looks only for discs of about the size it gives at the RTK range."""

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
    ros: RosSource | None = None  # [ros]: the bag the session was imported from (formats.bag_session)
    target_diameter_m: float | None = None  # [target] diameter_m: the target disc's size the images see
    image_bytes: dict[str, bytes] = field(default_factory=dict, repr=False, compare=False)
    marks: tuple[MarkSpec, ...] = ()   # [[marks]]: the airframe's reference marks (formats.marks)
    mark_positions: dict[str, PosSolution] = field(default_factory=dict)   # each mark's RTK survey, by id
    # images truncated or corrupt (formats.images.DamagedImage): relative path -> what is wrong; that
    # camera's point of that acquisition is rejected with it, the session goes on
    damaged_images: dict[str, str] = field(default_factory=dict)


# ------------------------------------------------------------------------------------- session.toml

def _file_key(T: TomlDoc, root: Path, d, key, table, index=None, default=None) -> Path:
    value = T.string(d, key, table, index=index, default=default)
    name = (f"{table}[{index}]." if index is not None else f"{table}." if table else "") + key
    full = resolve_inside(root, value, file=T.path, line=T.line_of(table, key, index), field=name)
    _, why = input_refusal(full)                                   # the input door: a loop, a FIFO, a folder...
    if why:
        raise T.error(f"file {quoted(value)} {'not found in the session folder' if why == 'not found' else why}",
                      table, key, index)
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


def _cameras(T: TomlDoc, root: Path, doc, need_data: bool = True) -> tuple[CameraSpec, ...]:
    """The ``[[cameras]]`` tables; ``need_data`` False (planning before the test): ``position`` may be
    omitted or name a file not yet recorded (``position_file`` None), the intrinsics file must exist."""
    cams_t = doc.get("cameras")
    if not isinstance(cams_t, list) or not cams_t or not all(isinstance(c, dict) for c in cams_t):
        raise T.error("must be one or more [[cameras]] tables", None, "cameras")
    cameras = []
    for i, c in enumerate(cams_t):
        T.check_keys(c, ("id", "intrinsics", "position", "nominal_ypr_deg", "nominal_sigma_deg",
                         "antenna_offset_body_m", "antenna_offset_sigma_m"),
                     ("id", "intrinsics", "position") if need_data else ("id", "intrinsics"), "cameras", i)
        cid = T.string(c, "id", "cameras", index=i)
        if not _ID.fullmatch(cid) or cid in ("id", "start", "end"):
            raise T.error(f"{quoted(cid)}: a camera id is letters, digits, '_', '.', '-' (and not id/start/end)",
                          "cameras", "id", i)
        if cid in (k.id for k in cameras):
            raise T.error(f"camera id {quoted(cid)} used twice", "cameras", "id", i)
        ypr = T.triple(c, "nominal_ypr_deg", "cameras", ((-180, 360, True), (-90, 90, False), (-180, 180, False)),
                       None, i)
        nominal_sigma = T.number(c, "nominal_sigma_deg", "cameras", 0.0, 90.0, 3.0, lo_open=True, index=i)
        offset = T.triple(c, "antenna_offset_body_m", "cameras", ((-10, 10, False),) * 3, (0.0, 0.0, 0.0), i)
        sigma = _sigma3(T, c, "antenna_offset_sigma_m", "cameras", i)
        if need_data:
            position = _file_key(T, root, c, "position", "cameras", i)
        elif "position" in c:        # planning: inside the folder, None until recorded
            position = resolve_inside(root, T.string(c, "position", "cameras", index=i), file=T.path,
                                      line=T.line_of("cameras", "position", i), field=f"cameras[{i}].position")
            position = position if os.path.lexists(position) else None    # else read through the door
        else:
            position = None
        cameras.append(CameraSpec(cid, _file_key(T, root, c, "intrinsics", "cameras", i),
                                  position, ypr, nominal_sigma, offset, sigma))
    return tuple(cameras)


def _phase_centre(T: TomlDoc, target_t: dict) -> PhaseCentre:
    """``[target] phase_centre_offset_m`` and its sigma (m; 0 when not stated)."""
    return PhaseCentre(T.number(target_t, "phase_centre_offset_m", "target", -1.0, 1.0, 0.0),
                       T.number(target_t, "phase_centre_offset_sigma_m", "target", 0.0, 1.0, 0.0))


def _target_diameter_m(T: TomlDoc, target_t: dict) -> float | None:
    """``[target] diameter_m`` (None when not stated)."""
    return T.number(target_t, "diameter_m", "target", 0.0, 5.0, None, lo_open=True)


def session_config(T: TomlDoc, root: Path, doc: dict) -> dict:
    """Every key of session.toml, validated (files checked to exist), as keyword arguments."""
    T.check_keys(doc, SESSION_TABLES, ("name", "time_scale", "ahrs", "target", "cameras"), None)
    cfg = dict(name=T.string(doc, "name", None), time_scale=T.string(doc, "time_scale", None, choices=("GPST", "UTC")))
    cfg.update(_ahrs_table(T, root, doc))
    target_t = T.table(doc, "target", True)
    T.check_keys(target_t, TARGET_KEYS, ("file",), "target")
    cfg["target_file"] = _file_key(T, root, target_t, "file", "target")
    cfg["target_diameter_m"] = _target_diameter_m(T, target_t)
    cfg["phase_centre"] = _phase_centre(T, target_t)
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
    cfg["ros"] = parse_ros_table(T, doc)
    cfg["hangar"] = parse_hangar_table(T, doc)
    cfg["marks"] = parse_marks(T, root, doc)
    solve_t = T.table(doc, "solve", False)
    T.check_keys(solve_t, ("weights", "estimate_position"), (), "solve")
    position = solve_t.get("estimate_position", SolveOptions.estimate_position)
    if position not in (True, False, "auto"):
        raise T.error("must be true, false or \"auto\"", "solve", "estimate_position")
    cfg["solve"] = SolveOptions(T.string(solve_t, "weights", "solve", choices=("equal", "error-model"),
                                         default=SolveOptions.weights), position)
    return cfg


def _site_and_date(camera_positions: dict, acquisitions: pd.DataFrame):
    cam = next(iter(camera_positions.values())).epochs
    lat, lon, h = ecef_to_geodetic(cam[["x_m", "y_m", "z_m"]].to_numpy().mean(axis=0))
    return float(lat), float(lon), float(h), acquisitions["start"].min()


def session_declination(T: TomlDoc, cfg: dict, camera_positions: dict, acquisitions: pd.DataFrame) -> Declination:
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

@dataclass(frozen=True)
class SessionSetup:
    """What a session states before (or without) its data: session.toml's cameras (``position_file`` None
    when not given or not recorded yet), each camera's intrinsics, ``[errors]`` (``declination_sigma_deg`` 0
    unless stated or the declination is ``"wmm"``), ``[quality]``, ``[solve]``, ``[target]``'s phase centre,
    its ``file`` (None when not recorded yet) and its ``diameter_m`` (None when not stated), the line of each
    ``[[cameras]]`` table; ``recorded``: the acquisitions file, the target's and every camera's GNSS file exist
    (the session can be loaded); ``hangar``: the ``[hangar]`` keys stated. :func:`load_session_setup` reads it;
    the planner uses it."""

    root: Path
    cameras: tuple[CameraSpec, ...]
    intrinsics: dict[str, Intrinsics]
    errors: ErrorSpec
    quality: QualitySpec
    solve: SolveOptions
    phase_centre: PhaseCentre
    target_file: Path | None
    declination_setting: float | str | None
    camera_lines: tuple[int | None, ...] = ()
    recorded: bool = False
    hangar: dict = field(default_factory=dict)
    target_diameter_m: float | None = None


def load_session_setup(path: str | Path) -> SessionSetup:
    """session.toml of a session folder (or the file itself) with the intrinsics files: the keys of
    :func:`load_session` that exist before the test (the same key tables and checks), without requiring
    the AHRS log, the acquisitions, the images or the GNSS files. Raises ``InputError``."""
    p = Path(path)
    toml_path = p / "session.toml" if p.is_dir() else p
    if not os.path.lexists(toml_path):                            # there: read through the door
        raise InputError("neither a session folder (with session.toml) nor a session.toml", file=p)
    doc, T = parse_toml(toml_path, read_regular_file(toml_path, max_bytes=MAX_TEXT_BYTES, what="session.toml"))
    root = toml_path.parent
    T.check_keys(doc, SESSION_TABLES, ("cameras",), None)
    cameras = _cameras(T, root, doc, need_data=False)
    ahrs_t, target_t = T.table(doc, "ahrs", False), T.table(doc, "target", False)
    setting = ahrs_t.get("declination_deg", None if ahrs_t.get("heading_reference") == "magnetic" else 0.0)
    errors = parse_table(T, T.table(doc, "errors", False), ErrorSpec, "errors")
    if errors.declination_sigma_deg is None and setting != "wmm":
        errors = replace(errors, declination_sigma_deg=0.0)
    target = None
    if isinstance(target_t.get("file"), str):
        target = resolve_inside(root, target_t["file"], file=toml_path, line=T.line_of("target", "file"),
                                field="target.file")
    acq_t = T.table(doc, "acquisitions", False)
    acq = resolve_inside(root, T.string(acq_t, "file", "acquisitions", default="acquisitions.csv"), file=toml_path,
                         line=T.line_of("acquisitions", "file"), field="acquisitions.file")
    recorded = (os.path.lexists(acq) and target is not None and os.path.lexists(target)
                and all(c.position_file is not None for c in cameras))
    solve_t = T.table(doc, "solve", False)
    solve = SolveOptions(T.string(solve_t, "weights", "solve", choices=("equal", "error-model"),
                                  default=SolveOptions.weights))
    return SessionSetup(root, cameras, {c.id: read_intrinsics(c.intrinsics_file) for c in cameras}, errors,
                        parse_table(T, T.table(doc, "quality", False), QualitySpec, "quality"), solve,
                        _phase_centre(T, target_t),
                        target if target is not None and os.path.lexists(target) else None,
                        setting if isinstance(setting, (int, float, str)) else None,
                        tuple(T.line_of("cameras", None, i) for i in range(len(cameras))), recorded,
                        hangar=parse_hangar_table(T, doc), target_diameter_m=_target_diameter_m(T, target_t))


def load_session(path: str | Path) -> Session:
    """Load and validate a session folder (or its ``session.toml``). Raises ``InputError``."""
    root = Path(path)
    if root.name == "session.toml" and root.is_file():
        root = root.parent
    check_input(root, what="session folder", kind="folder")
    R = FileReader(root)
    toml_path = root / "session.toml"
    if not os.path.lexists(toml_path):
        raise InputError("session.toml not found in the session folder", file=root)
    doc, T = parse_toml(toml_path, R.read(toml_path))
    cfg = session_config(T, root, doc)
    ahrs = read_ahrs(cfg["ahrs_file"], R.read(cfg["ahrs_file"]), cfg["time_scale"], cfg["ahrs_layout"])
    R.read(cfg["target_file"])
    target = read_gnss(cfg["target_file"], sigma_stated=cfg["errors"].target_sigma_m is not None)
    camera_positions, intrinsics = {}, {}
    for c in cfg["cameras"]:
        R.read(c.position_file)
        camera_positions[c.id] = read_gnss(c.position_file, sigma_stated=cfg["errors"].camera_sigma_m is not None)
        R.read(c.intrinsics_file)
        intrinsics[c.id] = read_intrinsics(c.intrinsics_file)
    mark_positions = read_mark_surveys(cfg["marks"], R.read)
    acquisitions = read_acquisitions(R, cfg["acquisitions_file"], cfg["time_scale"], cfg["cameras"], intrinsics)
    check_windows(R, cfg["acquisitions_file"], acquisitions, ahrs, cfg["ahrs_file"], target, cfg["target_file"])
    pixels = None
    if os.path.lexists(root / "pixels.csv"):                       # there: read through the door
        pixels = read_pixels(R, root / "pixels.csv", acquisitions, [c.id for c in cfg["cameras"]], intrinsics)
    declination = session_declination(T, cfg, camera_positions, acquisitions)
    return session_of(cfg, root=root, declination=declination, acquisitions=acquisitions, ahrs=ahrs, target=target,
                      camera_positions=camera_positions, intrinsics=intrinsics, pixels=pixels, files=R.files,
                      image_bytes=R.images, mark_positions=mark_positions, damaged_images=R.damaged)


def session_of(cfg: dict, *, root: Path, declination: Declination, acquisitions, ahrs, target, camera_positions,
               intrinsics, pixels, files: dict, image_bytes: dict | None = None,
               mark_positions: dict | None = None, damaged_images: dict | None = None) -> Session:
    """The one constructor of a :class:`Session`: session.toml's settings ``cfg`` (:func:`session_config`) with
    the data read from the folder (``image_bytes``: each image's bytes as read and hashed, or None: read again
    when decoded, checked against ``files``; ``mark_positions``: each ``[[marks]]`` survey by id, or None: the
    marks left out, as by ``boresight watch``; ``damaged_images``: each truncated or corrupt image's relative
    path -> what is wrong, its point rejected). :func:`load_session` and ``boresight watch`` (the Session of
    the ready windows) build it here."""
    return Session(root=root, name=cfg["name"], time_scale=cfg["time_scale"],
                   heading_reference=cfg["heading_reference"], declination_setting=cfg["declination_setting"],
                   declination=declination, cameras=cfg["cameras"], errors=cfg["errors"], quality=cfg["quality"],
                   requirements=cfg["requirements"], solve=cfg["solve"], phase_centre=cfg["phase_centre"],
                   acquisitions=acquisitions, ahrs=ahrs, target=target, camera_positions=camera_positions,
                   intrinsics=intrinsics, pixels=pixels, files=files, acquisitions_file=cfg["acquisitions_file"],
                   ahrs_file=cfg["ahrs_file"], ros=cfg["ros"], target_diameter_m=cfg["target_diameter_m"],
                   image_bytes={} if image_bytes is None else image_bytes,
                   marks=cfg["marks"] if mark_positions is not None else (), mark_positions=mark_positions or {},
                   damaged_images=dict(damaged_images or {}))
