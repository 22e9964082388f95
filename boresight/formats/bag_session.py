"""The session folder an ``import-rosbag`` writes, and the error sizes it writes into ``[errors]``.

Error sizes (:func:`resolve_errors`): an ``--errors FILE.toml`` with an ``[errors]`` table (validated as
session.toml's; other tables of the file, e.g. a whole session.toml, are ignored), then
``--ahrs-bias-sigma-deg`` / ``--pixel-sigma-px`` / ``--declination-sigma-deg``, which win over the file.
``ahrs_bias_sigma_deg`` and ``pixel_sigma_px`` are always written (the session format's defaults when
nothing gave them, and the import says so); the other keys only when the file or an option gave them, and
the import says where the solve takes the others from (:func:`sigma_notes`: the declination's default,
the positions' sd columns from the bag's NavSatFix covariance). The in-window AHRS noise is not an
``[errors]`` key: the solve measures it from the samples of each window.

The ``[ros]`` table (docs/session-format.md) records where the session came from: ``bag``,
``body_frame`` (the ``--body-frame``, FLU; ``export`` defaults ``--parent`` to it), ``imu_frame`` (the Imu
messages' ``header.frame_id``), ``imu_transform`` (the one-line account of the transform applied) and
``image_topics`` (camera id -> topic; Kalibr's ``rostopic``).
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from ..errors import InputError, quoted

__all__ = ["RosSource", "parse_ros_table", "resolve_errors", "write_session"]



@dataclass(frozen=True)
class RosSource:
    """session.toml ``[ros]``: the bag a session was imported from (all optional but ``body_frame``)."""

    body_frame: str
    bag: str | None = None
    imu_frame: str | None = None
    imu_transform: str | None = None
    image_topics: dict | None = None


def parse_ros_table(T, doc) -> RosSource | None:
    """The ``[ros]`` table of a session.toml (``T``: its TomlDoc), or None when absent."""
    if "ros" not in doc:
        return None
    d = T.table(doc, "ros", False)
    T.check_keys(d, ("bag", "body_frame", "imu_frame", "imu_transform", "image_topics"), ("body_frame",), "ros")
    topics = d.get("image_topics")
    if topics is not None and not (isinstance(topics, dict) and all(
            isinstance(k, str) and isinstance(v, str) and v.startswith("/") for k, v in topics.items())):
        raise T.error("must be a table of camera id = \"/topic\"", "ros", "image_topics")
    imu_frame = d.get("imu_frame")
    if imu_frame is not None and not isinstance(imu_frame, str):
        raise T.error("must be a string", "ros", "imu_frame")
    return RosSource(T.string(d, "body_frame", "ros"), T.string(d, "bag", "ros"), imu_frame,
                     T.string(d, "imu_transform", "ros"), None if topics is None else dict(topics))


def _iso(t_ns, unit="ns"):
    return [str(s) for s in np.datetime_as_string(np.asarray(t_ns, dtype=np.int64).astype("datetime64[ns]"), unit=unit)]


def resolve_errors(errors_file=None, ahrs_bias_sigma_deg=None, pixel_sigma_px=None,
                   declination_sigma_deg=None) -> tuple[dict, list[str]]:
    """``([errors] table to write, [one note per key: value and where it came from])``; ``InputError``
    for a bad file or an option out of session.toml's bounds (named as the user typed it)."""
    from .session_spec import ErrorSpec
    from .textfile import read_regular_file
    from .toml import parse_toml
    values, source = {}, {}
    if errors_file is not None:
        path = Path(errors_file)
        doc, T = parse_toml(path, read_regular_file(path, max_bytes=1_000_000, what="errors file"))
        if "errors" not in doc:
            raise InputError("no [errors] table", file=path, field="--errors")
        from .session_spec import parse_table
        spec = parse_table(T, T.table(doc, "errors", True), ErrorSpec, "errors")
        for f in fields(ErrorSpec):
            if f.name in doc["errors"]:
                values[f.name], source[f.name] = getattr(spec, f.name), f"from {path.name}"
    meta = {f.name: f.metadata for f in fields(ErrorSpec)}
    for key, option, v in (("ahrs_bias_sigma_deg", "--ahrs-bias-sigma-deg", ahrs_bias_sigma_deg),
                           ("pixel_sigma_px", "--pixel-sigma-px", pixel_sigma_px),
                           ("declination_sigma_deg", "--declination-sigma-deg", declination_sigma_deg)):
        if v is None:
            continue
        triple = meta[key]["kind"] == "triple"
        vals = list(v) if isinstance(v, (list, tuple)) else [v]
        if triple and len(vals) == 1:
            vals = vals * 3
        if len(vals) != (3 if triple else 1) or any(isinstance(x, bool) or not isinstance(x, (int, float))
                                                    for x in vals):
            raise InputError(f"{quoted(v)}: expected {'1 or 3 numbers' if triple else 'a number'}", field=option)
        lo, hi = meta[key]["lo"], meta[key]["hi"]
        for x in vals:
            if not np.isfinite(x) or not lo <= x <= hi:
                raise InputError(f"{x:g} is outside [{lo:g}, {hi:g}] {meta[key]['unit']}", field=option)
        values[key] = tuple(float(x) for x in vals) if triple else float(vals[0])
        source[key] = option
    for key in ("ahrs_bias_sigma_deg", "pixel_sigma_px"):
        if key not in values:
            values[key], source[key] = getattr(ErrorSpec(), key), "default"
    table = {k: (list(v) if isinstance(v, tuple) else v) for k, v in values.items() if v is not None}
    notes = [f"{k} = {table[k]} ({source[k]})" for k in table]
    return table, notes


def sigma_notes(errors: dict, fixes: dict, heading_reference: str, declination_deg) -> list[str]:
    """The error sizes :func:`resolve_errors` did not write, with where the solve will take them from: the
    declination's (WMM's own with ``'wmm'``, 0 with a number unless ``--declination-sigma-deg``) and each
    position's (the bag's NavSatFix ``position_covariance``, written as the .pos sd columns, unless
    ``[errors] target_sigma_m`` / ``camera_sigma_m``)."""
    notes = []
    if heading_reference == "magnetic" and "declination_sigma_deg" not in errors:
        notes.append("[errors] declination_sigma_deg not written: WMM's own uncertainty (default with 'wmm')"
                     if declination_deg == "wmm" else
                     "[errors] declination_sigma_deg not written: 0 (default with a numeric --declination-deg; "
                     "state it with --declination-sigma-deg)")
    for key, fix in fixes.items():
        stated = "target_sigma_m" if key == "target" else "camera_sigma_m"
        if stated in errors:
            continue
        sd = np.sqrt(np.mean(np.diagonal(fix["cov_enu"], axis1=1, axis2=2), axis=0))   # rms over the epochs
        notes.append(f"{'target' if key == 'target' else f'camera {key}'} position sigma: gnss/{key}.pos sd columns "
                     f"from the bag's NavSatFix position_covariance (rms sd east {sd[0]:.4g}, north {sd[1]:.4g}, "
                     f"up {sd[2]:.4g} m) (bag; [errors] {stated} overrides it)")
    return notes


def write_session(out, *, name, heading_reference, declination_deg, cameras, ahrs, fixes, fix_ecef, wins, frames,
                  errors, ros):
    """Write the session folder ``out``: ahrs.csv, gnss/*.pos, intrinsics/, images/<camera>/<window>.png
    (a window without a frame of a camera leaves its cell empty), acquisitions.csv and session.toml with
    ``[errors]`` and ``[ros]``."""
    import cv2
    import tomli_w

    from ..geometry import timescales
    from .rtklib import write_pos
    out = Path(out)   # a fresh folder (formats.paths.replacing_folder swaps it in)
    t, ypr = ahrs
    lines = ["time,heading_deg,pitch_deg,roll_deg"]
    lines += [f"{s},{h:.6f},{p:.6f},{r:.6f}" for s, (h, p, r) in zip(_iso(t), ypr)]
    (out / "ahrs.csv").write_text("\n".join(lines) + "\n")
    for key, fix in fixes.items():
        xyz, cov = fix_ecef(fix)
        write_pos(out / "gnss" / f"{key}.pos", timescales.utc_to_gpst(fix["t_ns"].astype("datetime64[ns]")), xyz,
                  fix["Q"], 0, cov, time_scale="UTC", program="boresight import-rosbag")
    cells = {}
    for cam in cameras:
        (out / "intrinsics").mkdir(exist_ok=True)
        shutil.copyfile(cam[3], out / "intrinsics" / f"{cam[0]}.yaml")
        (out / "images" / cam[0]).mkdir(parents=True, exist_ok=True)
        for w, frame in zip(wins, frames[cam[0]]):
            if frame is None:
                cells[cam[0], w["id"]] = ""
                continue
            rel = f"images/{cam[0]}/{w['id']}.png"
            if not cv2.imwrite(str(out / rel), frame[1]):
                raise OSError(f"cannot write {out / rel}")
            cells[cam[0], w["id"]] = rel
    rows = [",".join(["id", "start", "end"] + [c[0] for c in cameras])]
    for w in wins:
        rows.append(",".join([w["id"], *_iso([w["start_ns"], w["end_ns"]])] + [cells[c[0], w["id"]] for c in cameras]))
    (out / "acquisitions.csv").write_text("\n".join(rows) + "\n")
    ahrs_t = {"file": "ahrs.csv", "heading_reference": heading_reference}
    if heading_reference == "magnetic":
        ahrs_t["declination_deg"] = declination_deg if declination_deg == "wmm" else float(declination_deg)
    toml = {"name": name, "time_scale": "UTC", "ahrs": ahrs_t, "target": {"file": "gnss/target.pos"},
            "cameras": [{"id": c[0], "intrinsics": f"intrinsics/{c[0]}.yaml", "position": f"gnss/{c[0]}.pos"}
                        for c in cameras],
            "errors": errors, "ros": ros}
    (out / "session.toml").write_bytes(tomli_w.dumps(toml).encode())
