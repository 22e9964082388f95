"""ROS bags -> a session folder (format v1) that ``solve_session`` reads unchanged.

Bags are read with ``rosbags`` (no ROS installation): ROS 1 ``.bag``, a ROS 2 bag folder (sqlite3 or MCAP
storage), or a bare ``.db3`` / ``.mcap`` file. What is taken from the bag:

* **AHRS** (``sensor_msgs/msg/Imu``, ``orientation``): with ``imu_frame="enu-flu"`` (REP-103/REP-145, the
  default) the quaternion ``R`` rotates body FLU vectors (x forward, y left, z up) into world ENU,
  ``v_enu = R @ v_flu``; with ``"ned-frd"`` (aerospace) it rotates body FRD vectors into NED. With::

      M_NED_ENU = [[0, 1, 0], [1, 0, 0], [0, 0, -1]]     (v_ned = M_NED_ENU @ v_enu; its own inverse)
      M_FRD_FLU = diag(1, -1, -1)                        (v_frd = M_FRD_FLU @ v_flu; its own inverse)

  the body attitude of the session is ``M_body_ned = M_FRD_FLU @ R.T @ M_NED_ENU.T`` (enu-flu) or
  ``R.T`` (ned-frd), and ``heading, pitch, roll = euler321(M_body_ned)`` (``M_body_ned = M321(...)``,
  the paper's Eq. 1), heading written in [0, 360). An ENU yaw of 0 (nose East) is a heading of 90 deg.
  The heading is the IMU's own: ``heading_reference`` says whether it is magnetic or true.
* **GNSS** (``sensor_msgs/msg/NavSatFix``): latitude, longitude, ellipsoidal altitude (WGS-84);
  ``position_covariance`` (ENU, m^2, row-major) with ``position_covariance_type`` 3 (known) or 2
  (diagonal known: the diagonal is used); 0 (unknown) or 1 (approximated) is an ``InputError``: there is
  no RTK sigma. ``status >= 2`` (GBAS fix) is taken as RTK fixed (Q = 1), 0 or 1 as float (Q = 2);
  ``status = -1`` (no fix) messages are skipped and counted. Written with ``write_pos`` as RTKLIB ``.pos``
  (``gnss/target.pos``, ``gnss/<camera>.pos``; ns = 0: NavSatFix has no satellite count).
* **Images** (``sensor_msgs/msg/Image`` mono8, mono16, bgr8, rgb8; or ``CompressedImage`` PNG, or JPEG
  with a warning: lossy compression moves the target centre): per acquisition window the frame whose
  ``header.stamp`` is nearest the window's middle, written losslessly as ``images/<camera>/<window>.png``
  (rgb8 converted to OpenCV's BGR order).

Times are the messages' ``header.stamp`` (Unix time = UTC); the session's ``time_scale`` is ``"UTC"``.
Windows come from a CSV ``id,start,end`` (UTC, ISO 8601) or are found from the target fix's still
periods (:func:`~boresight.formats.bag_windows.find_still_windows`). Every failure (a missing topic, a
topic of the wrong type, a window without a frame, no RTK sigma, a non-empty output folder without
``force``) is one-line ``InputError``; everything is read and checked before anything is written.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from ..errors import InputError
from .bag_windows import (
    ID_PATTERN,
    STILL_HALF_WIDTH_S,
    STILL_MAX_GAP_S,
    STILL_MAX_SPREAD_M,
    STILL_MIN_DURATION_S,
    find_still_windows,
    format_windows,
    read_windows_csv,
)

# OpenCV, scipy, pyproj, pandas and rosbags are imported where used: registering the CLI sub-command
# (add_parser) must not slow down every other command.

__all__ = ["IMAGE_TYPES", "IMU_FRAMES", "M_FRD_FLU", "M_NED_ENU", "STILL_HALF_WIDTH_S", "STILL_MAX_GAP_S",
           "STILL_MAX_SPREAD_M", "STILL_MIN_DURATION_S", "add_parser", "find_still_windows", "format_windows",
           "import_rosbag", "imu_to_ypr_deg", "read_windows_csv"]

M_NED_ENU = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
M_FRD_FLU = np.diag([1.0, -1.0, -1.0])
IMU_FRAMES = ("enu-flu", "ned-frd")
IMU_TYPE = "sensor_msgs/msg/Imu"
FIX_TYPE = "sensor_msgs/msg/NavSatFix"
IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
_ENCODINGS = {"mono8": (np.uint8, 1), "8UC1": (np.uint8, 1), "mono16": (np.uint16, 1), "16UC1": (np.uint16, 1),
              "bgr8": (np.uint8, 3), "rgb8": (np.uint8, 3)}
_COV_TYPES = {0: "unknown", 1: "approximated", 2: "diagonal known", 3: "known"}
_OURS = ("session.toml", "acquisitions.csv", "ahrs.csv", "gnss", "intrinsics", "images")
_MS = 10**6


def imu_to_ypr_deg(q_xyzw, frame: str = "enu-flu") -> np.ndarray:
    """IMU orientation quaternions (..., 4) as ROS writes them (x, y, z, w) -> (..., 3) heading in
    [0, 360), pitch, roll (deg): the 3-2-1 angles of the body FRD frame w.r.t. NED (module docstring)."""
    from scipy.spatial.transform import Rotation

    from ..geometry.attitude import euler321_from_matrix
    if frame not in IMU_FRAMES:
        raise ValueError(f"frame must be one of {IMU_FRAMES}, not {frame!r}")
    q = np.asarray(q_xyzw, dtype=float)
    R = Rotation.from_quat(q.reshape(-1, 4)).as_matrix()  # normalises
    Rt = np.swapaxes(R, -1, -2)
    M_body_ned = M_FRD_FLU @ Rt @ M_NED_ENU.T if frame == "enu-flu" else Rt
    yaw, pitch, roll = (np.degrees(a) for a in euler321_from_matrix(M_body_ned))
    heading = np.where(yaw < 0, yaw + 360.0, yaw)
    return np.stack([heading, pitch, roll], axis=-1).reshape(q.shape[:-1] + (3,))


def _iso(t_ns, unit="ns"):
    return [str(s) for s in np.datetime_as_string(np.asarray(t_ns, dtype=np.int64).astype("datetime64[ns]"), unit=unit)]


# ----------------------------------------------------------------------------------------- bag reading

def _open(bag: Path):
    from rosbags.highlevel import AnyReader, AnyReaderError
    from rosbags.typesys import Stores, get_typestore
    if not bag.exists():
        raise InputError("bag not found", file=bag)
    try:
        reader = AnyReader([bag], default_typestore=get_typestore(Stores.LATEST))
        reader.open()
    except (AnyReaderError, OSError, ValueError, KeyError) as e:
        raise InputError(f"not a readable ROS bag ({' '.join(str(e).split()) or type(e).__name__})", file=bag) from None
    return reader


def _connections(reader, topic, types, option, bag):
    conns = [c for c in reader.connections if c.topic == topic]
    if not conns:
        known = ", ".join(sorted({c.topic for c in reader.connections})) or "none"
        raise InputError(f"topic {topic!r} is not in the bag (its topics: {known})", file=bag, field=option)
    wrong = sorted({c.msgtype for c in conns} - set(types))
    if wrong:
        raise InputError(f"topic {topic!r} is {', '.join(wrong)}, expected {' or '.join(types)}", file=bag,
                         field=option)
    return conns


def _messages(reader, conns, bag, topic):
    """(msgtype, header.stamp in ns, message) of every message on ``conns``."""
    for conn, _, raw in reader.messages(connections=conns):
        try:
            msg = reader.deserialize(raw, conn.msgtype)
            stamp = int(msg.header.stamp.sec) * 10**9 + int(msg.header.stamp.nanosec)
        except Exception as e:  # noqa: BLE001 - any decoding failure is bad input
            raise InputError(f"cannot decode a {conn.msgtype} message ({type(e).__name__}: {e})", file=bag,
                             field=topic) from None
        if stamp <= 0:
            raise InputError("a message has header.stamp 0 (unset): the import needs the sensor times", file=bag,
                             field=topic)
        yield conn.msgtype, stamp, msg


def _sorted_unique(t_ns, *arrays):
    """Sort by time; drop repeated stamps (the first kept) -> (t, arrays..., number dropped)."""
    order = np.argsort(t_ns, kind="stable")
    t = t_ns[order]
    keep = np.concatenate([[True], np.diff(t) > 0])
    return (t[keep], *(a[order][keep] for a in arrays), int((~keep).sum()))


def _read_imu(reader, conns, bag, topic, frame):
    t, q = [], []
    for _, stamp, m in _messages(reader, conns, bag, topic):
        if float(m.orientation_covariance[0]) == -1.0:
            raise InputError("orientation_covariance[0] = -1: the IMU publishes no orientation", file=bag, field=topic)
        o = m.orientation
        t.append(stamp)
        q.append((o.x, o.y, o.z, o.w))
    if not t:
        raise InputError("no IMU message", file=bag, field=topic)
    q = np.array(q, dtype=float)
    norm = np.linalg.norm(q, axis=1)
    bad = np.flatnonzero(~(np.abs(norm - 1.0) <= 0.01))
    if bad.size:
        raise InputError(f"orientation quaternion of norm {norm[bad[0]]:.4g} at {_iso([t[bad[0]]], 'ms')[0]} UTC is "
                         "not a unit quaternion", file=bag, field=topic)
    t, q, dropped = _sorted_unique(np.array(t, dtype=np.int64), q)
    return t, imu_to_ypr_deg(q, frame), dropped


def _read_fix(reader, conns, bag, topic):
    """NavSatFix messages -> dict of arrays t_ns, lat, lon, alt, cov_enu (N, 3, 3), Q; ``no_fix`` count."""
    rows, no_fix = [], 0
    for _, stamp, m in _messages(reader, conns, bag, topic):
        lat, lon, alt = float(m.latitude), float(m.longitude), float(m.altitude)
        if int(m.status.status) < 0 or not np.isfinite([lat, lon, alt]).all():
            no_fix += 1
            continue
        ctype = int(m.position_covariance_type)
        if ctype not in (2, 3):
            raise InputError(f"position_covariance_type {ctype} ({_COV_TYPES.get(ctype, 'invalid')}) at "
                             f"{_iso([stamp], 'ms')[0]} UTC: no RTK sigma (needs 3 known or 2 diagonal known, ENU m^2)",
                             file=bag, field=topic)
        c = np.asarray(m.position_covariance, dtype=float).reshape(3, 3)
        c = np.diag(np.diag(c)) if ctype == 2 else (c + c.T) / 2
        if not np.isfinite(c).all() or abs(lat) > 90 or abs(lon) > 180:
            raise InputError(f"invalid position or covariance at {_iso([stamp], 'ms')[0]} UTC", file=bag, field=topic)
        if np.linalg.eigvalsh(c).min() < -1e-10 * max(1.0, float(np.trace(c))):
            raise InputError(f"position_covariance at {_iso([stamp], 'ms')[0]} UTC is not a covariance (not positive "
                             "semi-definite)", file=bag, field=topic)
        rows.append((stamp, lat, lon, alt, c, 1 if int(m.status.status) >= 2 else 2))
    if not rows:
        raise InputError(f"no NavSatFix message with a fix ({no_fix} without)", file=bag, field=topic)
    t, lat, lon, alt, cov, Q, dropped = _sorted_unique(
        np.array([r[0] for r in rows], dtype=np.int64), *(np.array([r[k] for r in rows]) for k in range(1, 6)))
    return {"t_ns": t, "lat": lat, "lon": lon, "alt": alt, "cov_enu": cov, "Q": Q, "no_fix": no_fix,
            "duplicates": dropped}


def _fix_ecef(fix):
    from ..geometry.geodesy import enu_cov_to_ecef, geodetic_to_ecef
    lat, lon = np.radians(fix["lat"]), np.radians(fix["lon"])
    return geodetic_to_ecef(lat, lon, fix["alt"]), enu_cov_to_ecef(fix["cov_enu"], lat, lon)


def _decode(msgtype, m, field, bag):
    """An Image / CompressedImage message -> (pixels in OpenCV order, warning or None)."""
    import cv2
    if msgtype.endswith("CompressedImage"):
        data = np.asarray(m.data, dtype=np.uint8)
        magic = data[:8].tobytes()
        kind = "png" if magic == b"\x89PNG\r\n\x1a\n" else "jpeg" if magic[:2] == b"\xff\xd8" else None
        img = cv2.imdecode(data, cv2.IMREAD_UNCHANGED) if kind else None
        if img is None or (img.ndim == 3 and img.shape[2] != 3):
            raise InputError(f"CompressedImage format {m.format!r}: not a decodable PNG or JPEG (grey or BGR)",
                             file=bag, field=field)
        note = (f"{field}: JPEG frames: lossy compression moves the target centre (record raw or PNG-compressed "
                "images)") if kind == "jpeg" else None
        return img, note
    if m.encoding not in _ENCODINGS:
        raise InputError(f"image encoding {m.encoding!r} is not one of {', '.join(_ENCODINGS)}", file=bag, field=field)
    dtype, ch = _ENCODINGS[m.encoding]
    h, w, step = int(m.height), int(m.width), int(m.step)
    row = w * ch * np.dtype(dtype).itemsize
    buf = np.asarray(m.data, dtype=np.uint8)
    if h == 0 or w == 0 or step < row or buf.size < step * h:
        raise InputError(f"image {w}x{h} {m.encoding} with step {step} holds {buf.size} bytes: inconsistent",
                         file=bag, field=field)
    pix = np.ascontiguousarray(buf[:step * h].reshape(h, step)[:, :row])
    pix = pix.view(np.dtype(dtype).newbyteorder(">" if m.is_bigendian else "<")).astype(dtype)
    pix = pix.reshape((h, w, 3) if ch == 3 else (h, w))
    if m.encoding == "rgb8":
        pix = pix[..., ::-1]
    return np.ascontiguousarray(pix), None


def _select_frames(reader, conns, windows, bag, topic, field):
    """Per window, the frame whose stamp is nearest the window's middle -> [(stamp, pixels)], warnings."""
    starts = np.array([w["start_ns"] for w in windows], dtype=np.int64)
    ends = np.array([w["end_ns"] for w in windows], dtype=np.int64)
    mids = starts + (ends - starts) // 2
    best = [None] * len(windows)
    for msgtype, stamp, m in _messages(reader, conns, bag, topic):
        for k in np.flatnonzero((starts <= stamp) & (stamp <= ends)):
            if best[k] is None or abs(stamp - mids[k]) < best[k][0]:
                best[k] = (abs(stamp - mids[k]), stamp, msgtype, m)
    frames, notes = [], set()
    for w, b in zip(windows, best):
        if b is None:
            span = " .. ".join(_iso([w["start_ns"], w["end_ns"]], "ms"))
            raise InputError(f"no frame on {topic!r} in window {w['id']} ({span} UTC)", file=bag, field=field)
        pix, note = _decode(b[2], b[3], field, bag)
        frames.append((b[1], pix))
        notes.add(note)
    return frames, sorted(n for n in notes if n)


# ----------------------------------------------------------------------------------------- import

def _check_options(out, cameras, imu_frame, heading_reference, declination_deg, force):
    from .intrinsics import read_intrinsics
    if imu_frame not in IMU_FRAMES:
        raise InputError(f"{imu_frame!r} is not one of {', '.join(IMU_FRAMES)}", field="--imu-frame")
    if heading_reference not in ("magnetic", "true"):
        raise InputError(f"{heading_reference!r} is not magnetic or true", field="--heading-reference")
    d = declination_deg
    if heading_reference == "magnetic":
        if d is None:
            raise InputError("a magnetic heading needs the declination (deg, east positive) or 'wmm'",
                             field="--declination-deg")
        if d != "wmm" and (isinstance(d, (bool, str)) or not -180 <= float(d) <= 180):
            raise InputError(f"{d!r} is not a number in [-180, 180] or 'wmm'", field="--declination-deg")
    elif d not in (None, 0, 0.0):
        raise InputError("a true heading takes no declination", field="--declination-deg")
    if not cameras:
        raise InputError("at least one camera is needed", field="--camera")
    ids = []
    for cam in cameras:
        if len(cam) != 4:
            raise InputError(f"{cam!r}: expected (id, fix topic, image topic, intrinsics yaml)", field="--camera")
        cid = cam[0]
        if not ID_PATTERN.fullmatch(cid) or cid in ("id", "start", "end", "target") or cid in ids:
            raise InputError(f"{cid!r}: a camera id is letters, digits, '_', '.', '-', unique, not "
                             "id/start/end/target", field="--camera")
        ids.append(cid)
    if out.exists() and not out.is_dir():
        raise InputError("exists and is not a folder", file=out)
    if out.is_dir() and any(out.iterdir()) and not force:
        raise InputError("exists and is not empty (use --force to replace it)", file=out)
    return {cam[0]: read_intrinsics(cam[3]) for cam in cameras}


def _windows(windows, target, bag, topic):
    """The acquisition windows: from the CSV, or the still periods of the target's fixed epochs."""
    fixed = target["Q"] == 1
    t, xyz = target["t_ns"][fixed], _fix_ecef(target)[0][fixed]
    if windows is not None:
        wins, rejected = [dict(w, source=str(windows)) for w in read_windows_csv(windows)], []
    else:
        found, rejected = find_still_windows(t, xyz)
        if not found:
            raise InputError(f"no still period of the target (>= {STILL_MIN_DURATION_S:g} s, rms spread <= "
                             f"{100 * STILL_MAX_SPREAD_M:g} cm) in its fixed epochs; give --windows", file=bag,
                             field=topic)
        # .pos times are written to the millisecond: round the window outwards so its epochs stay inside
        wins = [dict(w, id=f"W{k + 1:02d}", start_ns=w["start_ns"] // _MS * _MS, end_ns=-(-w["end_ns"] // _MS) * _MS,
                     source="still periods of the target fix") for k, w in enumerate(found)]
    for w in wins:
        inside = (t >= w["start_ns"]) & (t <= w["end_ns"])
        w["n_epochs"] = int(inside.sum())
        p = xyz[inside]
        w["spread_m"] = float(np.sqrt(np.mean(np.sum((p - p.mean(axis=0)) ** 2, axis=1)))) if len(p) else None
    return wins, rejected


def _write_session(out, name, heading_reference, declination_deg, cameras, ahrs, fixes, wins, frames):
    import cv2
    import tomli_w

    from ..geometry import timescales
    from .rtklib import write_pos
    out.mkdir(parents=True, exist_ok=True)
    for entry in _OURS:  # only what an import writes; anything else in the folder is left alone
        p = out / entry
        if p.is_dir():
            shutil.rmtree(p)
        elif p.exists():
            p.unlink()
    t, ypr, _ = ahrs
    lines = ["time,heading_deg,pitch_deg,roll_deg"]
    lines += [f"{s},{h:.6f},{p:.6f},{r:.6f}" for s, (h, p, r) in zip(_iso(t), ypr)]
    (out / "ahrs.csv").write_text("\n".join(lines) + "\n")
    for key, fix in fixes.items():
        xyz, cov = _fix_ecef(fix)
        write_pos(out / "gnss" / f"{key}.pos", timescales.utc_to_gpst(fix["t_ns"].astype("datetime64[ns]")), xyz,
                  fix["Q"], 0, cov, time_scale="UTC", program="boresight import-rosbag")
    for cam in cameras:
        (out / "intrinsics").mkdir(exist_ok=True)
        shutil.copyfile(cam[3], out / "intrinsics" / f"{cam[0]}.yaml")
        (out / "images" / cam[0]).mkdir(parents=True, exist_ok=True)
        for w, (_, pix) in zip(wins, frames[cam[0]]):
            if not cv2.imwrite(str(out / "images" / cam[0] / f"{w['id']}.png"), pix):
                raise OSError(f"cannot write {out / 'images' / cam[0] / (w['id'] + '.png')}")
    rows = [",".join(["id", "start", "end"] + [c[0] for c in cameras])]
    for w in wins:
        rows.append(",".join([w["id"], *_iso([w["start_ns"], w["end_ns"]])] + [f"images/{c[0]}/{w['id']}.png"
                                                                                 for c in cameras]))
    (out / "acquisitions.csv").write_text("\n".join(rows) + "\n")
    ahrs_t = {"file": "ahrs.csv", "heading_reference": heading_reference}
    if heading_reference == "magnetic":
        ahrs_t["declination_deg"] = declination_deg if declination_deg == "wmm" else float(declination_deg)
    toml = {"name": name, "time_scale": "UTC", "ahrs": ahrs_t, "target": {"file": "gnss/target.pos"},
            "cameras": [{"id": c[0], "intrinsics": f"intrinsics/{c[0]}.yaml", "position": f"gnss/{c[0]}.pos"}
                        for c in cameras]}
    (out / "session.toml").write_bytes(tomli_w.dumps(toml).encode())


def import_rosbag(bag, out, *, imu_topic, target_fix_topic, cameras, imu_frame="enu-flu",
                  heading_reference="magnetic", declination_deg=None, windows=None, force=False) -> dict:
    """Convert a ROS bag into a session folder ``out`` (format v1, ``time_scale = "UTC"``).

    ``cameras``: ``[(camera_id, fix_topic, image_topic, intrinsics_yaml_path), ...]``; ``imu_frame``
    ``"enu-flu"`` or ``"ned-frd"``; ``heading_reference`` ``"magnetic"`` (then ``declination_deg``, deg
    east positive, or ``"wmm"``, is required) or ``"true"``; ``windows`` the path of a CSV ``id,start,end``
    (UTC) or None to find the target's still periods. Returns a summary dict: ``windows`` (id, start,
    end (UTC ISO), n_epochs, spread_m, frames {camera: stamp}), ``rejected_windows``, ``counts``,
    ``warnings``, ``out``; :func:`format_windows` prints it. Raises ``InputError``.
    """
    bag, out = Path(bag), Path(out)
    intrinsics = _check_options(out, cameras, imu_frame, heading_reference, declination_deg, force)
    reader = _open(bag)
    try:
        imu_c = _connections(reader, imu_topic, (IMU_TYPE,), "--imu", bag)
        fix_c = _connections(reader, target_fix_topic, (FIX_TYPE,), "--target-fix", bag)
        cam_c = {c[0]: (_connections(reader, c[1], (FIX_TYPE,), f"--camera {c[0]}", bag),
                        _connections(reader, c[2], IMAGE_TYPES, f"--camera {c[0]}", bag)) for c in cameras}
        ahrs = _read_imu(reader, imu_c, bag, imu_topic, imu_frame)
        fixes = {"target": _read_fix(reader, fix_c, bag, target_fix_topic)}
        fixes.update({c[0]: _read_fix(reader, cam_c[c[0]][0], bag, c[1]) for c in cameras})
        wins, rejected = _windows(windows, fixes["target"], bag, target_fix_topic)
        frames, notes = {}, []
        for c in cameras:
            frames[c[0]], n = _select_frames(reader, cam_c[c[0]][1], wins, bag, c[2], f"--camera {c[0]}")
            notes += n
    finally:
        reader.close()
    for c in cameras:
        intr, (_, pix) = intrinsics[c[0]], frames[c[0]][0]
        if (pix.shape[1], pix.shape[0]) != (intr.width, intr.height):
            raise InputError(f"frames on {c[2]!r} are {pix.shape[1]}x{pix.shape[0]} px but the intrinsics are for "
                             f"{intr.width}x{intr.height}", file=c[3], field=f"--camera {c[0]}")
    name = bag.stem if bag.is_file() else bag.resolve().name
    _write_session(out, name, heading_reference, declination_deg, cameras, ahrs, fixes, wins, frames)
    if ahrs[2]:
        notes.append(f"{imu_topic}: {ahrs[2]} IMU messages with a repeated header.stamp dropped")
    for key, fix in fixes.items():
        if fix["no_fix"] or fix["duplicates"]:
            notes.append(f"{key} fix: {fix['no_fix']} messages without a fix and {fix['duplicates']} with a repeated "
                         "header.stamp skipped")
    return {"bag": str(bag), "out": str(out), "name": name, "time_scale": "UTC",
            "windows": [{"id": w["id"], "start": _iso([w["start_ns"]])[0], "end": _iso([w["end_ns"]])[0],
                         "source": w["source"], "n_epochs": w["n_epochs"], "spread_m": w["spread_m"],
                         "frames": {c[0]: _iso([frames[c[0]][k][0]])[0] for c in cameras}} for k, w in enumerate(wins)],
            "rejected_windows": [{"start": _iso([r["start_ns"]])[0], "end": _iso([r["end_ns"]])[0],
                                  "reason": r["reason"]} for r in rejected],
            "counts": {"imu": len(ahrs[0]), **{k: len(f["t_ns"]) for k, f in fixes.items()}},
            "warnings": notes}


def add_parser(subparsers):
    """Register ``boresight import-rosbag`` on an argparse sub-parsers object (sets ``func``)."""
    p = subparsers.add_parser("import-rosbag", help="convert a ROS bag (IMU, NavSatFix, images) into a session folder")
    p.add_argument("bag", metavar="BAG", help="ROS 1 .bag, ROS 2 bag folder, .db3 or .mcap")
    p.add_argument("out", metavar="OUT", help="output session folder")
    p.add_argument("--imu", required=True, metavar="TOPIC", help="sensor_msgs/Imu topic (the AHRS)")
    p.add_argument("--target-fix", required=True, metavar="TOPIC", help="NavSatFix topic of the target antenna")
    p.add_argument("--camera", action="append", nargs=4, required=True,
                   metavar=("ID", "FIX_TOPIC", "IMAGE_TOPIC", "INTRINSICS_YAML"),
                   help="a camera: id, NavSatFix topic of its projection centre survey, image topic, intrinsics")
    p.add_argument("--imu-frame", choices=IMU_FRAMES, default="enu-flu",
                   help="what the IMU quaternion rotates: body FLU into ENU (ROS, default) or FRD into NED")
    p.add_argument("--heading-reference", choices=("magnetic", "true"), default="magnetic")
    p.add_argument("--declination-deg", metavar="X|wmm", help="magnetic declination (deg, east +) or 'wmm'")
    p.add_argument("--windows", metavar="FILE", help="CSV id,start,end (UTC); default: the target's still periods")
    p.add_argument("--force", action="store_true", help="replace an existing session in OUT")

    def run(args):
        d = args.declination_deg
        if d is not None and d != "wmm":
            try:
                d = float(d)
            except ValueError:
                raise InputError(f"{d!r} is not a number or 'wmm'", field="--declination-deg") from None
        summary = import_rosbag(args.bag, args.out, imu_topic=args.imu, target_fix_topic=args.target_fix,
                                cameras=[tuple(c) for c in args.camera], imu_frame=args.imu_frame,
                                heading_reference=args.heading_reference, declination_deg=d, windows=args.windows,
                                force=args.force)
        print(format_windows(summary))
        print(f"wrote session {args.out}")
    p.set_defaults(func=run)
    return p
