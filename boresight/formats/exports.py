"""Exports of a solved session (the result.json dict) for other tools: URDF, ROS 2 static transforms,
a Kalibr camera chain and OpenCV FileStorage extrinsics.

Frames (docs/formats.md writes them out):

* ``body`` = the AHRS frame of the session, FRD (x nose, y right wing, z down); ``M_cam_body`` from the
  result maps body vectors into the paper's ``cam`` frame (x optical axis, y right, z down in the image).
* ``cv`` = the optical frame of ROS (REP-103 ``*_optical``), OpenCV and Kalibr: x right, y down, z forward.
  ``R_cv_body = M_cv_cam @ M_cam_body`` with the one ``boresight.geometry.camera.M_cv_cam``.
* ROS ``base_link`` (the ``parent``) = the same body, FLU (x forward, y left, z up): ``M_FLU_FRD = diag(1, -1, -1)``.

Per format:

* ``urdf`` -> ``boresight.urdf``: a fixed joint ``<parent>_to_<id>_optical`` per camera whose ``<origin>``
  maps child (optical) vectors into the parent: ``R = M_FLU_FRD @ R_cv_body.T = Rz(yaw) Ry(pitch) Rx(roll)``
  (URDF rpy, radians, fixed axes); ``xyz = M_FLU_FRD @ position_body`` (m), zeros with an XML comment when
  the camera's position in the body frame is unknown.
* ``ros-tf`` -> ``static_transforms.yaml`` (``parent, child, translation {x, y, z}, rotation {x, y, z, w}``:
  the same transform as the URDF) and ``static_transforms.sh`` (``ros2 run tf2_ros
  static_transform_publisher ...`` per camera: the ``--x .. --qw --frame-id --child-frame-id`` flags, which
  exist from ROS 2 Humble on, or, when ``$ROS_DISTRO`` is dashing, eloquent, foxy or galactic, the
  positional form ``x y z qx qy qz qw frame_id child_frame_id``).
* ``kalibr`` -> ``camchain.yaml``: ``cam0, cam1, ...`` (result order; nothing else at the top level, as
  Kalibr counts cameras by its keys) with pinhole ``intrinsics [fu, fv, pu, pv]``, radtan
  ``distortion_coeffs [k1, k2, p1, p2]`` (a non-zero k3 cannot be represented: warned), ``resolution``,
  ``T_cam_imu`` (4x4: imu = the body FRD frame, cam = the optical frame; ``p_cam = T_cam_imu @ p_imu``,
  as Kalibr's ``T_cam_imu``), ``T_cn_cnm1`` for cam1 on, ``T_cam_imu_covariance_deg2`` (the yaw/pitch/roll
  covariance of ``M_cam_body``, deg^2), ``camera_id``, ``cam_overlaps`` (indices of the cameras that saw
  the target at an acquisition this one saw, from the result's points; kalibr_camera_validator, maplab),
  ``timeshift_cam_imu: 0.0`` (the static method has no time offset; msf), and ``rostopic`` (the bag's
  image topic when the session was imported from one, else ``/<id>/image_raw``).
* ``opencv`` -> ``<id>.yaml`` (cv2.FileStorage): ``R_cv_body``, its Rodrigues ``rvec``, ``tvec = -R_cv_body @
  position_body`` (m; zeros when unknown), ``covariance_ypr_deg2``, ``camera_matrix``,
  ``distortion_coefficients``, image size, so that ``cv2.projectPoints(points_body, rvec, tvec, K, dist)``
  gives the pixels of body-frame points.

Intrinsics come from the camera entries' ``intrinsics`` (``image_width, image_height, camera_matrix,
distortion_coefficients``) or the ``intrinsics={id: Intrinsics}`` override; positions from
``position_body_m`` or ``positions={id: (x, y, z)}``.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import yaml

from ..errors import InputError, quoted
from .output import atomic_write_text

if TYPE_CHECKING:
    from ..geometry.camera import Intrinsics
# OpenCV (also under geometry.camera) and scipy are imported where used: registering the CLI sub-command
# must stay cheap.

__all__ = ["FORMATS", "M_FLU_FRD", "ExportWarning", "cam_overlaps", "export", "session_ros"]

FORMATS = ("urdf", "ros-tf", "kalibr", "opencv")
M_FLU_FRD = np.diag([1.0, -1.0, -1.0])
_FRAME = re.compile(r"[A-Za-z_][A-Za-z0-9_./-]*")


class ExportWarning(UserWarning):
    """Something the target format cannot represent (k3 for Kalibr's radtan, a skewed camera matrix)."""


@dataclass(frozen=True)
class _Camera:
    id: str
    R_cv_body: np.ndarray              # (3, 3)
    position_body_m: np.ndarray | None  # (3,) FRD, or None = unknown
    intrinsics: Intrinsics | None
    covariance_deg2: np.ndarray | None  # (3, 3) yaw/pitch/roll

    @property
    def R_flu_cv(self) -> np.ndarray:
        """The optical frame in the ROS parent: maps optical (child) vectors into FLU."""
        return M_FLU_FRD @ self.R_cv_body.T

    @property
    def t_flu_m(self) -> np.ndarray:
        return M_FLU_FRD @ (np.zeros(3) if self.position_body_m is None else self.position_body_m)

    @property
    def T_cam_imu(self) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = self.R_cv_body
        if self.position_body_m is not None:
            T[:3, 3] = -self.R_cv_body @ self.position_body_m
        return T


def _matrix(value, shape, where, field):
    try:
        m = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        m = None
    if m is None or m.shape != shape or not np.isfinite(m).all():
        raise InputError(f"must be a finite {'x'.join(map(str, shape))} array", file=where, field=field)
    return m


def _intrinsics_of(entry, where, k):
    from ..geometry.camera import Intrinsics
    d = entry.get("intrinsics")
    if d is None:
        return None
    f = f"cameras[{k}].intrinsics"
    try:
        w, h = int(d["image_width"]), int(d["image_height"])
        K = _matrix(d["camera_matrix"], (3, 3), where, f + ".camera_matrix")
        dist = np.asarray(d["distortion_coefficients"], dtype=float).ravel()
    except (KeyError, TypeError, ValueError) as e:
        raise InputError(f"needs image_width, image_height, camera_matrix, distortion_coefficients ({e})",
                         file=where, field=f) from None
    return Intrinsics(w, h, K, np.concatenate([dist, np.zeros(max(0, 5 - dist.size))]))


def _cameras(result, intrinsics, positions, where) -> list[_Camera]:
    from ..geometry.camera import M_cv_cam
    cams = result.get("cameras") if isinstance(result, dict) else None
    if not isinstance(cams, list) or not cams:
        raise InputError("not a result: no 'cameras' list", file=where, field="cameras")
    out = []
    for k, e in enumerate(cams):
        cid = e.get("id") if isinstance(e, dict) else None
        if not isinstance(cid, str) or not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]*", cid):
            raise InputError(f"camera id {quoted(cid)} is not letters, digits, '_', '.', '-'", file=where,
                             field=f"cameras[{k}].id")
        M = _matrix(e.get("M_cam_body"), (3, 3), where, f"cameras[{k}].M_cam_body")
        if not np.allclose(M @ M.T, np.eye(3), atol=1e-6) or np.linalg.det(M) < 0:
            raise InputError("is not a rotation matrix", file=where, field=f"cameras[{k}].M_cam_body")
        pos = (positions or {}).get(cid, e.get("position_body_m"))
        pos = None if pos is None else _matrix(pos, (3,), where, f"cameras[{k}].position_body_m")
        cov = e.get("covariance_deg2")
        cov = None if cov is None else _matrix(cov, (3, 3), where, f"cameras[{k}].covariance_deg2")
        intr = (intrinsics or {}).get(cid) or _intrinsics_of(e, where, k)
        out.append(_Camera(cid, M_cv_cam @ M, pos, intr, cov))
    return out


def _num(x) -> str:
    return repr(float(x))


def _urdf(cams, out_dir, parent, imu=None, **_):
    from scipy.spatial.transform import Rotation
    lines = ['<?xml version="1.0"?>',
             "<!-- boresight export: camera mountings. Parent = the AHRS body frame in ROS axes (FLU: x forward,",
             "     y left, z up); child <id>_optical = the camera's optical frame (x right, y down, z forward). -->",
             '<robot name="boresight">', f'  <link name="{parent}"/>']
    if imu is not None:
        lines.insert(3, "<!-- frame datum: the parent is the airframe's body axes from its reference marks, not the "
                        "AHRS's; imu_link = the AHRS. -->")
    for c in cams:
        rpy = Rotation.from_matrix(c.R_flu_cv).as_euler("xyz")  # fixed axes: R = Rz(yaw) Ry(pitch) Rx(roll)
        child = f"{c.id}_optical"
        lines.append(f'  <link name="{child}"/>')
        if c.position_body_m is None:
            lines.append(f"  <!-- {c.id}: projection centre not known in the body frame: xyz = 0 0 0 -->")
        lines += [f'  <joint name="{parent}_to_{child}" type="fixed">', f'    <parent link="{parent}"/>',
                  f'    <child link="{child}"/>',
                  f'    <origin xyz="{" ".join(map(_num, c.t_flu_m))}" rpy="{" ".join(map(_num, rpy))}"/>',
                  "  </joint>"]
    if imu is not None:         # --frame datum: the parent is the airframe's body axes, the AHRS one more child
        rpy = Rotation.from_matrix(imu).as_euler("xyz")
        lines += ['  <link name="imu_link"/>', "  <!-- imu_link: the AHRS (FLU) in the body axes; position not known: "
                  "xyz = 0 0 0 -->", f'  <joint name="{parent}_to_imu_link" type="fixed">',
                  f'    <parent link="{parent}"/>', '    <child link="imu_link"/>',
                  f'    <origin xyz="0.0 0.0 0.0" rpy="{" ".join(map(_num, rpy))}"/>', "  </joint>"]
    lines.append("</robot>")
    path = Path(out_dir) / "boresight.urdf"
    atomic_write_text(path, "\n".join(lines) + "\n")
    return [path]


def _ros_tf(cams, out_dir, parent, imu=None, **_):
    from scipy.spatial.transform import Rotation
    entries, flags, positional = [], [], []
    children = [(f"{c.id}_optical", c.R_flu_cv, c.t_flu_m) for c in cams]
    if imu is not None:         # --frame datum: the AHRS (imu_link, FLU) a child of the airframe's body axes
        children.append(("imu_link", imu, np.zeros(3)))
    for child, R, t in children:
        q = Rotation.from_matrix(R).as_quat()  # x, y, z, w
        q = q if q[3] >= 0 else -q
        entries.append({"parent": parent, "child": child, "translation": dict(zip("xyz", map(float, t))),
                        "rotation": dict(zip("xyzw", map(float, q)))})
        cmd = "ros2 run tf2_ros static_transform_publisher "
        named = " ".join(f"--{k} {_num(v)}" for k, v in zip(("x", "y", "z", "qx", "qy", "qz", "qw"), (*t, *q)))
        flags.append(cmd + named + f" --frame-id {parent} --child-frame-id {child} &")
        positional.append(cmd + " ".join(map(_num, (*t, *q))) + f" {parent} {child} &")
    head = ("# boresight export: static transforms parent (AHRS body, FLU) -> child (optical frame, x right,\n"
            "# y down, z forward); rotation maps child vectors into the parent, translation = the child origin\n"
            "# in the parent.\n")
    head += "".join(f"# {c.id}: projection centre not known in the body frame: translation = 0.\n"
                    for c in cams if c.position_body_m is None)
    if imu is not None:
        head += ("# --frame datum: the parent is the airframe's body axes from its reference marks, not the AHRS's;\n"
                 "# imu_link = the AHRS (FLU), its position not known: translation = 0.\n")
    y = Path(out_dir) / "static_transforms.yaml"
    atomic_write_text(y, head + yaml.safe_dump(entries, sort_keys=False))
    sh = Path(out_dir) / "static_transforms.sh"
    script = ("#!/usr/bin/env bash\n" + head +
              "# The --x ... --frame-id ... --child-frame-id flags exist from ROS 2 Humble on; older distributions\n"
              "# (Dashing .. Galactic) take the positional form x y z qx qy qz qw frame_id child_frame_id, chosen\n"
              "# here from $ROS_DISTRO.\n"
              'case "${ROS_DISTRO:-}" in\n  dashing|eloquent|foxy|galactic)\n'
              + "".join(f"    {ln}\n" for ln in positional) + "    ;;\n  *)\n"
              + "".join(f"    {ln}\n" for ln in flags) + "    ;;\nesac\nwait\n")
    atomic_write_text(sh, script)
    sh.chmod(sh.stat().st_mode | 0o111)
    return [y, sh]


def _need_intrinsics(c, fmt):
    if c.intrinsics is None:
        raise InputError(f"camera {c.id}: the result has no intrinsics, which {fmt} needs (export from the session "
                         "folder, or pass intrinsics=)", field=f"cameras.{c.id}.intrinsics")
    return c.intrinsics


def cam_overlaps(result, ids) -> dict:
    """``{camera id: [index of each other camera that saw an acquisition it saw]}`` (Kalibr's
    ``cam_overlaps``, indices in ``ids`` order), from the result's ``cameras[].points`` (a point with a
    pixel = the camera saw the target at that acquisition); ``[]`` for a camera without points."""
    seen = {cid: set() for cid in ids}
    for e in result.get("cameras", []) if isinstance(result, dict) else []:
        if isinstance(e, dict) and e.get("id") in seen and isinstance(e.get("points"), list):
            seen[e["id"]] = {p.get("acquisition") for p in e["points"]
                             if isinstance(p, dict) and p.get("u_px") is not None and p.get("acquisition") is not None}
    return {a: [n for n, b in enumerate(ids) if b != a and seen[a] & seen[b]] for a in ids}


def _kalibr(cams, out_dir, parent, overlaps=None, image_topics=None, M_ahrs_datum=None):
    chain = {}
    overlaps, image_topics = overlaps or {}, image_topics or {}
    for n, c in enumerate(cams):
        intr = _need_intrinsics(c, "kalibr")
        K, d = intr.K, intr.dist
        if d[4] != 0:
            warnings.warn(f"camera {c.id}: k3 = {d[4]:g} dropped: Kalibr's radtan model has k1 k2 p1 p2 only",
                          ExportWarning, stacklevel=3)
        if K[0, 1] != 0:
            warnings.warn(f"camera {c.id}: camera matrix skew {K[0, 1]:g} dropped: Kalibr's pinhole has none",
                          ExportWarning, stacklevel=3)
        cam = {"camera_id": c.id, "rostopic": image_topics.get(c.id, f"/{c.id}/image_raw"), "camera_model": "pinhole",
               "intrinsics": [float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2])],
               "distortion_model": "radtan", "distortion_coeffs": [float(v) for v in d[:4]],
               "resolution": [int(intr.width), int(intr.height)], "T_cam_imu": c.T_cam_imu.tolist(),
               "T_cam_imu_covariance_deg2": None if c.covariance_deg2 is None else c.covariance_deg2.tolist(),
               "cam_overlaps": list(overlaps.get(c.id, [])), "timeshift_cam_imu": 0.0}
        if n:
            cam["T_cn_cnm1"] = (c.T_cam_imu @ np.linalg.inv(cams[n - 1].T_cam_imu)).tolist()
        chain[f"cam{n}"] = cam
    head = ("# boresight export: Kalibr camera chain. imu = the AHRS body frame of the session (FRD: x nose,\n"
            "# y right wing, z down); cam = the optical frame (x right, y down, z forward);\n"
            "# p_cam = T_cam_imu @ p_imu. T_cam_imu_covariance_deg2: yaw/pitch/roll covariance (deg^2) of the\n"
            "# rotation M_cam_body = M321(y, p, r). cam_overlaps: the cameras that saw the target at an acquisition\n"
            "# this one saw; timeshift_cam_imu = 0.0: a static boresight has no camera-IMU time offset.\n")
    for c in cams:
        if c.position_body_m is None:
            head += f"# {c.id}: projection centre not known in the body frame: T_cam_imu translation = 0.\n"
    if M_ahrs_datum is not None:
        head += ("# --frame datum: the IMU in the airframe's body axes (FRD) that the reference marks define:\n"
                 f"# M_ahrs_datum = {np.asarray(M_ahrs_datum).tolist()}\n")
    path = Path(out_dir) / "camchain.yaml"
    atomic_write_text(path, head + yaml.safe_dump(chain, sort_keys=False, default_flow_style=None))
    return [path]


def _opencv(cams, out_dir, parent, frame="body", **_):
    import cv2
    paths = []
    for c in cams:
        intr = _need_intrinsics(c, "opencv")
        path = Path(out_dir) / f"{c.id}.yaml"
        tmp = path.with_name(path.name + ".tmp.yaml")
        fs = cv2.FileStorage(str(tmp), cv2.FILE_STORAGE_WRITE | cv2.FILE_STORAGE_FORMAT_YAML)
        fs.writeComment("boresight export: body = AHRS frame (FRD); cv = optical frame (x right, y down, z forward)."
                        if frame == "body" else "boresight export --frame datum: body = the airframe's body axes "
                        "from its reference marks (FRD), not the AHRS's; cv = optical frame.")
        fs.writeComment("p_cv = R_cv_body @ p_body + tvec; cv2.projectPoints(points_body, rvec, tvec, K, dist).")
        fs.write("camera_id", c.id)
        fs.write("image_width", int(intr.width))
        fs.write("image_height", int(intr.height))
        fs.write("camera_matrix", np.asarray(intr.K, float))
        fs.write("distortion_coefficients", np.asarray(intr.dist, float).reshape(1, -1))
        fs.write("R_cv_body", c.R_cv_body)
        fs.write("rvec", cv2.Rodrigues(c.R_cv_body)[0])
        fs.write("tvec", c.T_cam_imu[:3, 3].reshape(3, 1))
        fs.write("position_known", int(c.position_body_m is not None))
        if c.covariance_deg2 is not None:
            fs.write("covariance_ypr_deg2", c.covariance_deg2)
        fs.release()
        tmp.replace(path)
        paths.append(path)
    return paths


_WRITERS = {"urdf": _urdf, "ros-tf": _ros_tf, "kalibr": _kalibr, "opencv": _opencv}


def export(result: dict, fmt: str, out_dir, *, parent: str = "base_link", intrinsics: dict | None = None,
           positions: dict | None = None, image_topics: dict | None = None, frame: str = "body") -> list[Path]:
    """Write ``result`` (the result.json dict) in format ``fmt`` (urdf, ros-tf, kalibr, opencv) into
    ``out_dir``; returns the files written. ``intrinsics={id: Intrinsics}`` and ``positions={id: (x, y, z)}``
    (body frame, m) override or complete the result's camera entries; ``image_topics={id: topic}`` gives
    Kalibr's ``rostopic`` (default ``/<id>/image_raw``; a session imported from a bag records its topics in
    ``[ros] image_topics``, :func:`session_ros`). Raises ``InputError``; issues ``ExportWarning`` for what
    the format cannot represent. ``frame``: ``"body"`` (the AHRS's axes) or ``"datum"`` (the airframe's body axes
    of the reference marks, :mod:`boresight.formats.export_datum`)."""
    if fmt not in _WRITERS:
        raise InputError(f"{quoted(fmt)} is not one of {', '.join(FORMATS)}", field="--format")
    if not _FRAME.fullmatch(parent or ""):
        raise InputError(f"{quoted(parent)} is not a ROS frame name", field="--parent")
    from .export_datum import FRAMES, R_flu_imu, datum_frame
    if frame not in FRAMES:
        raise InputError(f"{quoted(frame)} is not one of {', '.join(FRAMES)}", field="--frame")
    M_ahrs = None
    if frame == "datum":
        in_datum, M_ahrs = datum_frame(result)
        result = result if fmt == "kalibr" else in_datum     # Kalibr's T_cam_imu: the camera to the IMU, unchanged
    cams = _cameras(result, intrinsics, positions, None)
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    if fmt == "kalibr":
        return _kalibr(cams, out_dir, parent, cam_overlaps(result, [c.id for c in cams]), image_topics, M_ahrs)
    return _WRITERS[fmt](cams, out_dir, parent, imu=None if M_ahrs is None else R_flu_imu(M_ahrs), frame=frame)


def session_ros(path) -> dict:
    """The ``[ros]`` table (docs/session-format.md) of a session folder's session.toml (``{}`` for a
    result file or a session without one): ``body_frame``, ``image_topics``, ... of the bag it came from."""
    import tomllib
    p = Path(path) / "session.toml"
    if not Path(path).is_dir() or not p.is_file():
        return {}
    try:
        ros = tomllib.loads(p.read_text(encoding="utf-8-sig")).get("ros", {})
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return {}  # the solve that came first has already refused a bad session.toml
    return ros if isinstance(ros, dict) else {}

