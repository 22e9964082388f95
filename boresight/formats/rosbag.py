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
  The heading is the IMU's own: ``heading_reference`` says whether it is magnetic or true. The IMU's
  frame is its messages' ``header.frame_id``; when ``/tf_static`` (or ``/tf``) holds a transform from
  ``body_frame`` (``--body-frame``, default ``base_link``) to it, the attitude is rotated into the body
  frame first (:mod:`~boresight.formats.bag_frames`); the summary says which transform, or that none was
  found. ``orientation_covariance`` (rad^2), when given, is reported (the solve measures the in-window
  noise from the samples themselves).
* **GNSS** (``sensor_msgs/msg/NavSatFix``): latitude, longitude, ellipsoidal altitude (WGS-84);
  ``position_covariance`` (ENU, m^2, row-major) with ``position_covariance_type`` 3 (known) or 2
  (diagonal known: the diagonal is used); 0 (unknown) or 1 (approximated) is an ``InputError``: there is
  no RTK sigma. ``status >= 2`` (GBAS fix) is taken as RTK fixed (Q = 1), 0 or 1 as float (Q = 2);
  ``status = -1`` (no fix) messages are skipped and counted. Written with ``write_pos`` as RTKLIB ``.pos``
  (``gnss/target.pos``, ``gnss/<camera>.pos``; ns = 0: NavSatFix has no satellite count).
* **Images** (``sensor_msgs/msg/Image`` mono8, mono16, bgr8, rgb8; or ``CompressedImage`` PNG, or JPEG
  with a warning: lossy compression moves the target centre): per acquisition window the frame whose
  ``header.stamp`` is nearest the window's middle, written losslessly as ``images/<camera>/<window>.png``
  (rgb8 converted to OpenCV's BGR order); a window without a frame of a camera leaves its cell empty, said
  once per camera (:mod:`~boresight.formats.bag_images`). Every frame's size is checked against the
  intrinsics from its header, before decoding.

Times are the messages' ``header.stamp`` (Unix time = UTC); the session's ``time_scale`` is ``"UTC"``.
Windows come from a CSV ``id,start,end`` (UTC, ISO 8601) or are found from the target fix's still
periods (:func:`~boresight.formats.bag_windows.find_still_windows`). Every failure (a missing topic, a
topic of the wrong type, a camera without a frame in any window, no RTK sigma, a height the session
loader would refuse, a message the reader cannot decode (unless ``skip_corrupt``: counted and reported),
an exception inside the bag library, a non-empty output folder without ``force``) is one-line
``InputError``; everything is read and checked before anything is written. The session is written
into a temporary sibling of ``out`` and swapped in (``formats.paths.replacing_folder``): ``force`` replaces
only a folder ``import-rosbag`` wrote (its marker), and a failure leaves it untouched. The session's
``[errors]`` and ``[ros]`` tables are written by :mod:`~boresight.formats.bag_session`.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..errors import InputError, quoted
from .bag_images import select_frames
from .bag_windows import (
    ID_PATTERN,
    MAX_WINDOWS_BYTES,
    STILL_MAX_SPREAD_M,
    STILL_MIN_DURATION_S,
    find_still_windows,
    read_windows_csv,
)
from .textfile import check_input

# OpenCV, scipy, pyproj, pandas and rosbags are imported where used: registering the CLI sub-command
# (add_parser) must not slow down every other command.

__all__ = ["IMAGE_TYPES", "IMU_FRAMES", "M_FRD_FLU", "M_NED_ENU", "import_rosbag", "imu_to_ypr_deg"]

M_NED_ENU = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
M_FRD_FLU = np.diag([1.0, -1.0, -1.0])
IMU_FRAMES = ("enu-flu", "ned-frd")
IMU_TYPE = "sensor_msgs/msg/Imu"
FIX_TYPE = "sensor_msgs/msg/NavSatFix"
IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
_COV_TYPES = {0: "unknown", 1: "approximated", 2: "diagonal known", 3: "known"}
_FRAME_ID = re.compile(r"[A-Za-z_][A-Za-z0-9_./-]*")
_MS = 10**6
_WRITES = ("session.toml", "acquisitions.csv", "ahrs.csv", "gnss", "intrinsics", "images")  # what an import writes


def imu_to_ypr_deg(q_xyzw, frame: str = "enu-flu") -> np.ndarray:
    """IMU orientation quaternions (..., 4) as ROS writes them (x, y, z, w) -> (..., 3) heading in
    [0, 360), pitch, roll (deg): the 3-2-1 angles of the body FRD frame w.r.t. NED (module docstring)."""
    from scipy.spatial.transform import Rotation

    from ..geometry.attitude import euler321_from_matrix
    if frame not in IMU_FRAMES:
        raise ValueError(f"frame must be one of {IMU_FRAMES}, not {quoted(frame)}")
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
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    check_input(bag, what="bag", kind="any")                      # the input door: a loop, a FIFO, a device...
    try:
        reader = AnyReader([bag], default_typestore=get_typestore(Stores.LATEST))
        reader.open()
    except Exception as e:  # noqa: BLE001 - anything the bag library raises on a bad bag is one line
        raise InputError(f"not a readable ROS bag ({' '.join(str(e).split()) or type(e).__name__})", file=bag) from None
    return reader


def _connections(reader, topic, types, option, bag):
    conns = [c for c in reader.connections if c.topic == topic]
    if not conns:
        known = ", ".join(sorted({c.topic for c in reader.connections})) or "none"
        raise InputError(f"topic {quoted(topic)} is not in the bag (its topics: {known})", file=bag, field=option)
    wrong = sorted({c.msgtype for c in conns} - set(types))
    if wrong:
        raise InputError(f"topic {quoted(topic)} is {', '.join(wrong)}, expected {' or '.join(types)}", file=bag,
                         field=option)
    return conns


class _Counter:
    """Messages the bag library could not read or decode, skipped with ``--skip-corrupt``: {topic: count}."""

    def __init__(self, skip: bool):
        self.skip, self.skipped = skip, {}

    def corrupt(self, bag, topic, what, n=1):
        if not self.skip:
            raise InputError(f"{what} (--skip-corrupt skips and counts such messages)", file=bag, field=topic)
        self.skipped[topic] = self.skipped.get(topic, 0) + n


def _decoded(reader, conns, bag, topic, counter=None):
    """(msgtype, message) of every message on ``conns``, deserialised. A message the reader cannot decode
    refuses the import naming the topic, its number on the topic and its log time; an exception inside the
    bag library (a corrupt chunk) is one line naming the messages read before it; fewer messages than the
    bag's index counts (a chunk silently skipped) likewise. With ``counter.skip`` each is counted instead
    (a broken chunk ends the topic: the reader cannot resume after it)."""
    counter = counter or _Counter(False)
    expected = sum(int(getattr(c, "msgcount", 0) or 0) for c in conns)
    it, k, last = iter(reader.messages(connections=conns)), 0, None
    after = lambda: f"after message {k}" + (f" (log time {_iso([last], 'ms')[0]} UTC)" if last else "")  # noqa: E731
    while True:
        try:
            conn, logtime, raw = next(it)
        except StopIteration:
            if k < expected:
                counter.corrupt(bag, topic, f"{expected - k} of the {expected} messages the bag's index lists could "
                                f"not be read, {after()}: a corrupt chunk", expected - k)
            return
        except Exception as e:  # noqa: BLE001 - the bag library failed: a corrupt chunk or index
            said = " ".join(str(e).split())[:200]
            counter.corrupt(bag, topic, f"the bag library failed {after()} ({type(e).__name__}: {said}): a corrupt "
                            "chunk", max(1, expected - k))
            return
        k, last = k + 1, logtime
        try:
            yield conn.msgtype, reader.deserialize(raw, conn.msgtype)
        except Exception as e:  # noqa: BLE001 - any decoding failure is bad input
            said = " ".join(str(e).split())[:120]
            counter.corrupt(bag, topic, f"cannot decode message {k} (log time {_iso([logtime], 'ms')[0]} UTC, "
                            f"{len(raw)} bytes) as {conn.msgtype} ({type(e).__name__}: {said})")


def _messages(reader, conns, bag, topic, counter=None):
    """(msgtype, header.stamp in ns, message) of every message on ``conns`` (see :func:`_decoded`)."""
    for msgtype, msg in _decoded(reader, conns, bag, topic, counter):
        try:
            stamp = int(msg.header.stamp.sec) * 10**9 + int(msg.header.stamp.nanosec)
        except (AttributeError, TypeError, ValueError) as e:
            raise InputError(f"a {msgtype} message without a header.stamp ({e})", file=bag, field=topic) from None
        if stamp <= 0:
            raise InputError("a message has header.stamp 0 (unset): the import needs the sensor times", file=bag,
                             field=topic)
        yield msgtype, stamp, msg


def _sorted_unique(t_ns, *arrays):
    """Sort by time; drop repeated stamps (the first kept) -> (t, arrays..., number dropped)."""
    order = np.argsort(t_ns, kind="stable")
    t = t_ns[order]
    keep = np.concatenate([[True], np.diff(t) > 0])
    return (t[keep], *(a[order][keep] for a in arrays), int((~keep).sum()))


def _read_imu(reader, conns, bag, topic, counter):
    """Imu messages -> (t_ns, quaternions xyzw, frame_id, orientation sigma (3,) rad or None, duplicates)."""
    t, q, frames, var = [], [], set(), []
    for _, stamp, m in _messages(reader, conns, bag, topic, counter):
        c = np.asarray(m.orientation_covariance, dtype=float)
        if float(c[0]) == -1.0:
            raise InputError("orientation_covariance[0] = -1: the IMU publishes no orientation", file=bag, field=topic)
        o = m.orientation
        t.append(stamp)
        q.append((o.x, o.y, o.z, o.w))
        frames.add(str(m.header.frame_id).lstrip("/"))
        var.append(c[[0, 4, 8]])
    if not t:
        raise InputError("no IMU message", file=bag, field=topic)
    if len(frames) > 1:
        raise InputError(f"the IMU messages name several frames ({', '.join(sorted(frames))})", file=bag, field=topic)
    q = np.array(q, dtype=float)
    norm = np.linalg.norm(q, axis=1)
    bad = np.flatnonzero(~(np.abs(norm - 1.0) <= 0.01))
    if bad.size:
        raise InputError(f"orientation quaternion of norm {norm[bad[0]]:.4g} at {_iso([t[bad[0]]], 'ms')[0]} UTC is "
                         "not a unit quaternion", file=bag, field=topic)
    var = np.array(var)
    sigma = np.sqrt(np.median(var, axis=0)) if np.isfinite(var).all() and (var > 0).all() else None
    t, q, dropped = _sorted_unique(np.array(t, dtype=np.int64), q)
    return t, q, frames.pop(), sigma, dropped


def _read_tf(reader, bag, counter):
    """The transforms of /tf_static and /tf (bag_frames.collect_transforms); {} when the bag has neither."""
    from .bag_frames import TF_TOPICS, TF_TYPES, collect_transforms
    msgs = []
    for topic in TF_TOPICS:
        conns = [c for c in reader.connections if c.topic == topic and c.msgtype in TF_TYPES]
        if conns:
            msgs += [(topic, m) for _, m in _decoded(reader, conns, bag, topic, counter)]
    return collect_transforms(msgs, bag)


def _body_attitude(q, imu_frame, frame_id, edges, body_frame, bag=None):
    """IMU quaternions -> body (heading, pitch, roll) deg and the one-line account of the transform."""
    from scipy.spatial.transform import Rotation

    from .bag_frames import body_rotation
    R_bi, note = body_rotation(edges, body_frame, frame_id, bag)
    if R_bi is not None:
        q = (Rotation.from_quat(q) * R_bi.inv()).as_quat()
    return imu_to_ypr_deg(q, imu_frame), note


def _read_fix(reader, conns, bag, topic, counter):
    """NavSatFix messages -> dict of arrays t_ns, lat, lon, alt, cov_enu (N, 3, 3), Q; ``no_fix`` count.
    Positions and sigmas the session loader would refuse (height outside HEIGHT_RANGE_M, sd >= MAX_SD_M)
    are refused here, before anything is written."""
    from .rtklib import HEIGHT_RANGE_M, MAX_SD_M
    rows, no_fix = [], 0
    for _, stamp, m in _messages(reader, conns, bag, topic, counter):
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
        if not HEIGHT_RANGE_M[0] <= alt <= HEIGHT_RANGE_M[1]:
            raise InputError(f"altitude {alt:g} m at {_iso([stamp], 'ms')[0]} UTC is outside [{HEIGHT_RANGE_M[0]:g}, "
                             f"{HEIGHT_RANGE_M[1]:g}] m (ellipsoidal)", file=bag, field=topic)
        if np.diag(c).max() >= MAX_SD_M ** 2:
            raise InputError(f"position_covariance at {_iso([stamp], 'ms')[0]} UTC has a sd >= {MAX_SD_M:g} m",
                             file=bag, field=topic)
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


# ----------------------------------------------------------------------------------------- import

def _check_options(out, cameras, imu_frame, heading_reference, declination_deg, force, body_frame="base_link"):
    from .intrinsics import read_intrinsics
    if not isinstance(body_frame, str) or not _FRAME_ID.fullmatch(body_frame):
        raise InputError(f"{quoted(body_frame)} is not a tf frame name", field="--body-frame")
    if imu_frame not in IMU_FRAMES:
        raise InputError(f"{quoted(imu_frame)} is not one of {', '.join(IMU_FRAMES)}", field="--imu-frame")
    if heading_reference not in ("magnetic", "true"):
        raise InputError(f"{quoted(heading_reference)} is not magnetic or true", field="--heading-reference")
    d = declination_deg
    if heading_reference == "magnetic":
        if d is None:
            raise InputError("a magnetic heading needs the declination (deg, east positive) or 'wmm'",
                             field="--declination-deg")
        if d != "wmm" and (isinstance(d, (bool, str)) or not -180 <= float(d) <= 180):
            raise InputError(f"{quoted(d)} is not a number in [-180, 180] or 'wmm'", field="--declination-deg")
    elif d not in (None, 0, 0.0):
        raise InputError("a true heading takes no declination", field="--declination-deg")
    if not cameras:
        raise InputError("at least one camera is needed", field="--camera")
    ids = []
    for cam in cameras:
        if len(cam) != 4:
            raise InputError(f"{quoted(cam)}: expected (id, fix topic, image topic, intrinsics yaml)", field="--camera")
        cid = cam[0]
        if not ID_PATTERN.fullmatch(cid) or cid in ("id", "start", "end", "target") or cid in ids:
            raise InputError(f"{quoted(cid)}: a camera id is letters, digits, '_', '.', '-', unique, not "
                             "id/start/end/target", field="--camera")
        ids.append(cid)
    from .paths import check_folder_output
    check_folder_output(out, command="import-rosbag", force=force, option="OUT", names=_WRITES)  # ours only, --force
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


def _check_window_data(wins, imu_t, fix_t, windows, bag, imu_topic, fix_topic):
    """Every window holds IMU samples and target epochs (the session loader refuses it otherwise)."""
    for w in wins:
        for t, what, topic in ((imu_t, "IMU message", imu_topic), (fix_t, "target fix", fix_topic)):
            if not ((t >= w["start_ns"]) & (t <= w["end_ns"])).any():
                span = " .. ".join(_iso([w["start_ns"], w["end_ns"]], "ms"))
                raise InputError(f"window {w['id']} ({span} UTC) holds no {what} on {quoted(topic)}: the windows "
                                 "and the bag do not match", file=windows or bag, line=w.get("line"), field="--windows")


def _read_bag(bag, reader, imu_topic, target_fix_topic, cameras, intrinsics, windows, counter):
    """Everything the session needs, read and checked: (imu, fixes, windows, rejected, frames, edges, notes)."""
    imu_c = _connections(reader, imu_topic, (IMU_TYPE,), "--imu", bag)
    fix_c = _connections(reader, target_fix_topic, (FIX_TYPE,), "--target-fix", bag)
    cam_c = {c[0]: (_connections(reader, c[1], (FIX_TYPE,), f"--camera {c[0]}", bag),
                    _connections(reader, c[2], IMAGE_TYPES, f"--camera {c[0]}", bag)) for c in cameras}
    imu = _read_imu(reader, imu_c, bag, imu_topic, counter)
    fixes = {"target": _read_fix(reader, fix_c, bag, target_fix_topic, counter)}
    fixes.update({c[0]: _read_fix(reader, cam_c[c[0]][0], bag, c[1], counter) for c in cameras})
    wins, rejected = _windows(windows, fixes["target"], bag, target_fix_topic)
    _check_window_data(wins, imu[0], fixes["target"]["t_ns"], windows, bag, imu_topic, target_fix_topic)
    edges = _read_tf(reader, bag, counter)
    frames, notes = {}, []
    for c in cameras:
        intr, field = intrinsics[c[0]], f"--camera {c[0]}"
        frames[c[0]], n = select_frames(_messages(reader, cam_c[c[0]][1], bag, c[2], counter), wins, bag, c[2], field,
                                        size=(intr.width, intr.height), intrinsics_file=c[3])
        notes += n
    return imu, fixes, wins, rejected, frames, edges, notes


def import_rosbag(bag, out, *, imu_topic, target_fix_topic, cameras, imu_frame="enu-flu",
                  heading_reference="magnetic", declination_deg=None, windows=None, force=False,
                  body_frame="base_link", ahrs_bias_sigma_deg=None, pixel_sigma_px=None, errors_file=None,
                  skip_corrupt=False, declination_sigma_deg=None) -> dict:
    """Convert a ROS bag into a session folder ``out`` (format v1, ``time_scale = "UTC"``).

    ``cameras``: ``[(camera_id, fix_topic, image_topic, intrinsics_yaml_path), ...]``; ``imu_frame``
    ``"enu-flu"`` or ``"ned-frd"``; ``heading_reference`` ``"magnetic"`` (then ``declination_deg``, deg
    east positive, or ``"wmm"``, is required) or ``"true"``; ``windows`` the path of a CSV ``id,start,end``
    (UTC) or None to find the target's still periods. ``body_frame``: the tf frame of the body; the IMU
    attitude is rotated into it when /tf_static or /tf hold a transform (:mod:`.bag_frames`).
    ``ahrs_bias_sigma_deg`` (1 or 3 numbers), ``pixel_sigma_px``, ``declination_sigma_deg`` (magnetic heading
    only), ``errors_file`` (a TOML file with an ``[errors]`` table): the error sizes written into ``[errors]``
    (:func:`.bag_session.resolve_errors`); the notes list each with its source (option, file, default, bag).
    ``skip_corrupt``: count and skip messages the reader cannot decode instead of refusing the import.
    Returns a summary dict: ``windows`` (id, start, end (UTC ISO), n_epochs, spread_m, frames {camera:
    stamp or None}), ``rejected_windows``, ``counts``, ``skipped_corrupt``, ``errors``, ``ros``,
    ``warnings``, ``notes``, ``out``; :func:`format_windows` prints it. Raises ``InputError``.
    """
    from .bag_session import resolve_errors, sigma_notes, write_session
    bag, out = Path(bag), Path(out)
    intrinsics = _check_options(out, cameras, imu_frame, heading_reference, declination_deg, force, body_frame)
    if declination_sigma_deg is not None and heading_reference != "magnetic":
        raise InputError("a true heading takes no declination sigma", field="--declination-sigma-deg")
    errors, error_notes = resolve_errors(errors_file, ahrs_bias_sigma_deg, pixel_sigma_px, declination_sigma_deg)
    counter = _Counter(skip_corrupt)
    if windows is not None:                                        # through the door before the bag is opened
        check_input(windows, what="windows file", max_bytes=MAX_WINDOWS_BYTES)
    reader = _open(bag)
    try:
        imu, fixes, wins, rejected, frames, edges, notes = _read_bag(bag, reader, imu_topic, target_fix_topic,
                                                                    cameras, intrinsics, windows, counter)
    finally:
        reader.close()
    t, q, frame_id, imu_sigma, dup = imu
    ypr, transform = _body_attitude(q, imu_frame, frame_id, edges, body_frame, bag)
    name = bag.stem if bag.is_file() else bag.resolve().name
    ros = {"bag": bag.name, "body_frame": body_frame, "imu_frame": frame_id, "imu_transform": transform,
           "image_topics": {c[0]: c[2] for c in cameras}}
    from .paths import replacing_folder
    with replacing_folder(out, command="import-rosbag", force=force, option="OUT", names=_WRITES) as tmp:  # all or none
        write_session(tmp, name=name, heading_reference=heading_reference, declination_deg=declination_deg,
                      cameras=cameras, ahrs=(t, ypr), fixes=fixes, fix_ecef=_fix_ecef, wins=wins, frames=frames,
                      errors=errors, ros=ros)
    info = [transform] + [f"[errors] {n}" for n in error_notes] + sigma_notes(errors, fixes, heading_reference,
                                                                              declination_deg)
    if imu_sigma is not None:
        info.append(f"{imu_topic}: orientation_covariance gives 1-sigma x {np.degrees(imu_sigma[0]):.3g}, y "
                    f"{np.degrees(imu_sigma[1]):.3g}, z {np.degrees(imu_sigma[2]):.3g} deg per sample (the solve "
                    "measures the in-window AHRS noise from the samples)")
    if dup:
        notes.append(f"{imu_topic}: {dup} IMU messages with a repeated header.stamp dropped")
    for key, fix in fixes.items():
        if fix["no_fix"] or fix["duplicates"]:
            notes.append(f"{key} fix: {fix['no_fix']} messages without a fix and {fix['duplicates']} with a repeated "
                         "header.stamp skipped")
    notes += [f"{topic}: {n} corrupt messages skipped (--skip-corrupt)" for topic, n in counter.skipped.items()]
    stamp = lambda f: None if f is None else _iso([f[0]])[0]  # noqa: E731
    return {"bag": str(bag), "out": str(out), "name": name, "time_scale": "UTC",
            "windows": [{"id": w["id"], "start": _iso([w["start_ns"]])[0], "end": _iso([w["end_ns"]])[0],
                         "source": w["source"], "n_epochs": w["n_epochs"], "spread_m": w["spread_m"],
                         "frames": {c[0]: stamp(frames[c[0]][k]) for c in cameras}} for k, w in enumerate(wins)],
            "rejected_windows": [{"start": _iso([r["start_ns"]])[0], "end": _iso([r["end_ns"]])[0],
                                  "reason": r["reason"]} for r in rejected],
            "counts": {"imu": len(t), **{k: len(f["t_ns"]) for k, f in fixes.items()}},
            "skipped_corrupt": dict(counter.skipped), "errors": errors, "ros": ros,
            "imu_orientation_sigma_deg": None if imu_sigma is None else [float(v) for v in np.degrees(imu_sigma)],
            "notes": info, "warnings": notes}
