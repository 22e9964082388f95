"""Reading a result JSON (schema ``boresight.result/1``) defensively: the one reader of a result.json, at the
edge of every command that reads one (``export``, ``compare``, ``combine``; ``report`` and ``batch`` read the
report's result.json back through it).

``read_result_json(path)`` returns the validated dict or raises a one-line ``InputError`` naming the file
and the JSON path of the offending value (``field="cameras[1].covariance_deg2"``). Checked, before any
use of the content:

* the file: a regular file (a FIFO, device or folder is refused before it is opened, so nothing blocks)
  of at most ``MAX_RESULT_BYTES`` holding at most ``MAX_CONTAINERS`` objects and arrays (so that the
  parsed file stays within a few hundred MB whatever it holds), UTF-8 text (UTF-16 and NUL bytes refused), valid JSON;
* the structure: at most ``MAX_DEPTH`` levels of nesting (a deeply nested file is refused, not a
  RecursionError), no duplicate key in an object, no ``NaN``/``Infinity`` (JSON has none; Python's json
  reads them), no number beyond ``MAX_ABS_NUMBER`` in magnitude (a 301-digit integer, ``1e999``);
* the top level an object with ``schema`` ``boresight.result/<n>``; ``cameras`` a non-empty list of at
  most ``MAX_CAMERAS`` objects, each with a unique ``id`` (letters, digits, ``_``, ``.``, ``-``, as the
  session loader asks), finite ``yaw_deg``, ``pitch_deg`` (within +-90) and ``roll_deg`` (within +-360);
* when present (``null`` is accepted where the result format allows it): ``M_cam_body`` a 3x3 rotation
  (orthonormal to 1e-6, determinant +1) that agrees with the three angles; ``sigma_deg`` and
  ``mc_sigma_deg`` {yaw, pitch, roll} in [0, 180]; ``covariance_deg2`` a symmetric positive-definite 3x3
  (a zero or indefinite matrix cannot weight a comparison or a combination); ``position_body_m`` three
  numbers within +-``MAX_POSITION_M``; ``intrinsics`` with integer (not boolean) ``image_width`` and
  ``image_height`` in 1..``MAX_IMAGE_SIDE_PX`` (the session loader's bound), a finite 3x3
  ``camera_matrix`` with positive focal lengths and 4 to 14 finite ``distortion_coefficients``;
  ``session_covariance_deg2`` a symmetric positive-definite 3K x 3K matrix (K cameras); ``relative`` a list
  of objects, each naming two different cameras of the result (``from``, ``to``) with finite angles, an
  optional rotation ``M_to_from`` and ``sigma_deg``, and a symmetric positive-definite 3x3 ``covariance_deg2``
  (a 1x1 or 2x2 one is refused, never broadcast); ``acquisitions`` a list of objects (``start`` text,
  ``used`` true or false) and ``verdict`` (the session's and each camera's) an object whose ``pass`` is true,
  false or null.

Everything else in the file is kept as read (only its numbers are checked). ``check_result(data, file)``
runs the same checks on a dict already in memory.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np

from ..errors import InputError
from .intrinsics import MAX_IMAGE_SIDE_PX
from .textfile import decode_text, read_regular_file

__all__ = ["MAX_RESULT_BYTES", "MAX_CONTAINERS", "MAX_DEPTH", "MAX_CAMERAS", "MAX_ABS_NUMBER", "MAX_POSITION_M",
           "read_result_json", "check_result"]

MAX_RESULT_BYTES = 5_000_000   # a real result.json is far smaller; the worst 5 MB filling peaks ~200 MB
MAX_CONTAINERS = 500_000        # JSON objects + arrays (each costs ~100 bytes of memory once parsed)
MAX_DEPTH = 32
MAX_CAMERAS = 1000
MAX_ABS_NUMBER = 1e15
MAX_POSITION_M = 1000.0
_ID = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,99}")      # the session loader's camera id, at most 100 characters
_ANGLES = ("yaw", "pitch", "roll")
_ANGLE_BOUND = {"yaw": 360.0, "pitch": 90.0 + 1e-9, "roll": 360.0}


class _Bad:
    """A value the parser could not accept, kept to be reported with its JSON path."""

    def __init__(self, why: str):
        self.why = why


class _DupDict(dict):
    duplicate: str | None = None


def _pairs(pairs):
    d = _DupDict()
    for k, v in pairs:
        if k in d and d.duplicate is None:
            d.duplicate = k
        d[k] = v
    return d


def read_result_json(path: str | Path, *, what: str = "result.json") -> dict:
    """The validated result dict of the result JSON file ``path`` (module docstring); else InputError."""
    raw = read_regular_file(path, max_bytes=MAX_RESULT_BYTES, what=what)
    containers = raw.count(b"{") + raw.count(b"[")          # an upper bound (brackets in strings count too)
    if containers > MAX_CONTAINERS:
        raise InputError(f"not a {what}: {containers} JSON objects and arrays, more than the {MAX_CONTAINERS} "
                         "limit", file=path)
    text = decode_text(raw, path)
    del raw
    try:
        data = json.loads(text, object_pairs_hook=_pairs,
                          parse_constant=lambda c: _Bad(f"{c} is not a JSON number (every number must be finite)"))
    except RecursionError:
        raise InputError(f"not a {what}: nested more than {MAX_DEPTH} levels deep", file=path) from None
    except json.JSONDecodeError as e:
        raise InputError(f"not a {what}: invalid JSON ({e.msg}, line {e.lineno} column {e.colno})", file=path) from None
    except ValueError as e:      # an integer of more than 4300 digits (Python's int limit)
        raise InputError(f"not a {what}: a number with more than 4300 digits ({str(e).split(':')[0]})",
                         file=path) from None
    return check_result(data, path, what=what)


def _walk(v, where: str, depth: int, file) -> None:
    if depth > MAX_DEPTH:
        raise InputError(f"nested more than {MAX_DEPTH} levels deep", file=file, field=where or None)
    if isinstance(v, _Bad):
        raise InputError(v.why, file=file, field=where or None)
    if isinstance(v, float) and not (math.isfinite(v) and abs(v) <= MAX_ABS_NUMBER):
        raise InputError(f"{v!r}: every number must be finite and within +-{MAX_ABS_NUMBER:g}", file=file,
                         field=where or None)
    if isinstance(v, int) and not isinstance(v, bool) and abs(v) > MAX_ABS_NUMBER:
        shown = str(v) if v.bit_length() < 200 else f"an integer of {len(str(v))} digits"
        raise InputError(f"{shown}: every number must be within +-{MAX_ABS_NUMBER:g}", file=file, field=where or None)
    if isinstance(v, dict):
        if getattr(v, "duplicate", None) is not None:
            raise InputError(f"duplicate key {v.duplicate!r}", file=file, field=where or None)
        for k, x in v.items():
            if depth >= MAX_DEPTH or not _plain(x):
                _walk(x, f"{where}.{k}" if where else str(k), depth + 1, file)
    elif isinstance(v, list):
        if len(v) > 64 and {type(x) for x in v} <= {int, float}:     # a long list of plain numbers: at once
            try:
                a = np.abs(np.asarray(v, dtype=float))
            except OverflowError:                                       # an integer beyond any float: one by one
                a = None
            if a is not None:
                bad = np.flatnonzero(~(a <= MAX_ABS_NUMBER))
                if bad.size:
                    _walk(v[int(bad[0])], f"{where}[{int(bad[0])}]", depth + 1, file)
                return
        for k, x in enumerate(v):
            if depth >= MAX_DEPTH or not _plain(x):
                _walk(x, f"{where}[{k}]", depth + 1, file)


def _plain(x) -> bool:
    """True for a value :func:`_walk` has nothing to say about: text, true/false/null, a number within bounds
    (checked here without a call per value: most of a result.json is such values)."""
    t = type(x)
    if t is float or t is int:
        return -MAX_ABS_NUMBER <= x <= MAX_ABS_NUMBER
    return t is str or t is bool or x is None


def _number(v, file, field, lo=-math.inf, hi=math.inf, integer=False):
    ok = isinstance(v, int) if integer else isinstance(v, (int, float))
    if isinstance(v, bool) or not ok:
        raise InputError(f"{v!r:.40} is not {'a whole number' if integer else 'a number'}", file=file, field=field)
    if not lo <= v <= hi:
        raise InputError(f"{v!r} is outside [{lo:g}, {hi:g}]", file=file, field=field)
    return float(v)


def _matrix(v, shape, file, field, bound=MAX_ABS_NUMBER) -> np.ndarray:
    rows = v if isinstance(v, list) else None
    if rows is None or len(rows) != shape[0] or any(not isinstance(r, list) or len(r) != shape[1] for r in rows):
        raise InputError(f"must be a {shape[0]}x{shape[1]} array of numbers", file=file, field=field)
    for i, r in enumerate(rows):
        for j, x in enumerate(r):
            _number(x, file, f"{field}[{i}][{j}]", -bound, bound)
    return np.array(rows, dtype=float)


def check_result(data, file=None, *, what: str = "result.json") -> dict:
    """``data`` (a parsed result JSON) checked as :func:`read_result_json` does; returns it."""
    if not isinstance(data, dict):
        raise InputError(f"not a {what}: the top level is a JSON {type(data).__name__}, not an object", file=file)
    _walk(data, "", 0, file)
    schema = data.get("schema")
    if not isinstance(schema, str) or not schema.startswith("boresight.result/"):
        raise InputError(f"not a {what}: schema {schema!r:.40} is not boresight.result/1", file=file, field="schema")
    if data.get("session") is not None and (not isinstance(data["session"], str) or len(data["session"]) > 1000):
        raise InputError("must be a session name (text of at most 1000 characters)", file=file, field="session")
    cams = data.get("cameras")
    if not isinstance(cams, list) or not cams:
        raise InputError(f"must be a non-empty list of cameras, got {type(cams).__name__}", file=file, field="cameras")
    if len(cams) > MAX_CAMERAS:
        raise InputError(f"{len(cams)} cameras: at most {MAX_CAMERAS}", file=file, field="cameras")
    seen = {}
    for k, cam in enumerate(cams):
        _camera(cam, f"cameras[{k}]", file)
        if cam["id"] in seen:
            raise InputError(f"camera id {cam['id']!r} repeats cameras[{seen[cam['id']]}]", file=file,
                             field=f"cameras[{k}].id")
        seen[cam["id"]] = k
    cov = data.get("session_covariance_deg2")
    if cov is not None:
        n = 3 * len(cams)
        _covariance(cov, file, "session_covariance_deg2", n=n, bound=MAX_ABS_NUMBER)
    _relative(data.get("relative"), seen, file)
    _records(data, file)
    return data


def _relative(rel, ids: dict, file) -> None:
    """``relative[]``: each an object naming two different cameras of the result, its angles, an optional
    rotation and a symmetric positive-definite 3x3 ``covariance_deg2`` (or null)."""
    if rel is None:
        return
    if not isinstance(rel, list) or len(rel) > MAX_CAMERAS * (MAX_CAMERAS - 1):
        raise InputError("must be a list of relative rotations {from, to, yaw_deg, ...} or null", file=file,
                         field="relative")
    for k, r in enumerate(rel):
        at = f"relative[{k}]"
        if not isinstance(r, dict):
            raise InputError(f"a relative rotation must be an object, got {type(r).__name__}", file=file, field=at)
        for key in ("from", "to"):
            if not isinstance(r.get(key), str) or r[key] not in ids:
                raise InputError(f"{r.get(key)!r:.60} is not a camera id of this result", file=file,
                                 field=f"{at}.{key}")
        if r["from"] == r["to"]:
            raise InputError(f"a camera relative to itself ({r['from']!r})", file=file, field=at)
        for a in _ANGLES:
            _number(r.get(f"{a}_deg"), file, f"{at}.{a}_deg", -_ANGLE_BOUND[a], _ANGLE_BOUND[a])
        if r.get("M_to_from") is not None:
            M = _matrix(r["M_to_from"], (3, 3), file, f"{at}.M_to_from", bound=1.5)
            if not np.allclose(M @ M.T, np.eye(3), atol=1e-6) or np.linalg.det(M) < 0:
                raise InputError("is not a rotation matrix (orthonormal, determinant +1)", file=file,
                                 field=f"{at}.M_to_from")
        if r.get("sigma_deg") is not None:
            _sigmas(r["sigma_deg"], file, f"{at}.sigma_deg")
        if r.get("covariance_deg2") is not None:
            _covariance(r["covariance_deg2"], file, f"{at}.covariance_deg2")


def _records(data: dict, file) -> None:
    """``acquisitions[]`` (objects; ``start`` text, ``used`` true/false) and ``verdict`` (an object, ``pass``
    true/false/null), as the batch index reads them."""
    acq = data.get("acquisitions")
    if acq is not None and not isinstance(acq, list):
        raise InputError("must be a list of acquisitions", file=file, field="acquisitions")
    for k, a in enumerate(acq or []):
        if not isinstance(a, dict):
            raise InputError(f"an acquisition must be an object, got {type(a).__name__}", file=file,
                             field=f"acquisitions[{k}]")
        if a.get("start") is not None and (not isinstance(a["start"], str) or len(a["start"]) > 100):
            raise InputError("must be a time (text of at most 100 characters)", file=file,
                             field=f"acquisitions[{k}].start")
        if a.get("used") is not None and not isinstance(a["used"], bool):
            raise InputError("must be true or false", file=file, field=f"acquisitions[{k}].used")
    for at, v in [("verdict", data.get("verdict"))] + [(f"cameras[{k}].verdict", c.get("verdict"))
                                                       for k, c in enumerate(data["cameras"])]:
        if v is None:
            continue
        if not isinstance(v, dict) or not (v.get("pass") is None or isinstance(v["pass"], bool)):
            raise InputError("must be an object whose pass is true, false or null", file=file, field=at)


def _camera(cam, at: str, file) -> None:
    if not isinstance(cam, dict):
        raise InputError(f"a camera must be an object, got {type(cam).__name__}", file=file, field=at)
    cid = cam.get("id")
    if not isinstance(cid, str) or not _ID.fullmatch(cid):
        raise InputError(f"camera id {cid!r:.40} is not 1 to 100 letters, digits, '_', '.', '-' (starting with a "
                         "letter or digit)", file=file, field=f"{at}.id")
    ypr = [_number(cam.get(f"{a}_deg"), file, f"{at}.{a}_deg", -_ANGLE_BOUND[a], _ANGLE_BOUND[a]) for a in _ANGLES]
    if cam.get("M_cam_body") is not None:
        from ..geometry.attitude import M321
        M = _matrix(cam["M_cam_body"], (3, 3), file, f"{at}.M_cam_body", bound=1.5)
        if not np.allclose(M @ M.T, np.eye(3), atol=1e-6) or np.linalg.det(M) < 0:
            raise InputError("is not a rotation matrix (orthonormal, determinant +1)", file=file,
                             field=f"{at}.M_cam_body")
        if not np.allclose(M, M321(*np.radians(ypr)), atol=1e-5):
            raise InputError("disagrees with yaw_deg, pitch_deg, roll_deg (M_cam_body = M321(yaw, pitch, roll))",
                             file=file, field=f"{at}.M_cam_body")
    for key in ("sigma_deg", "mc_sigma_deg"):
        if cam.get(key) is not None:
            _sigmas(cam[key], file, f"{at}.{key}")
    if cam.get("covariance_deg2") is not None:
        _covariance(cam["covariance_deg2"], file, f"{at}.covariance_deg2")
    pos = cam.get("position_body_m")
    if pos is not None:
        if not isinstance(pos, list) or len(pos) != 3:
            raise InputError("must be [x, y, z] (m) or null", file=file, field=f"{at}.position_body_m")
        for j, x in enumerate(pos):
            _number(x, file, f"{at}.position_body_m[{j}]", -MAX_POSITION_M, MAX_POSITION_M)
    if cam.get("intrinsics") is not None:
        _intrinsics(cam["intrinsics"], file, f"{at}.intrinsics")


def _sigmas(s, file, at) -> None:
    if not isinstance(s, dict):
        raise InputError("must be an object {yaw, pitch, roll}", file=file, field=at)
    for a in _ANGLES:
        if s.get(a) is not None:
            _number(s[a], file, f"{at}.{a}", 0.0, 180.0)


def _covariance(v, file, field, *, n: int = 3, bound: float = 180.0 ** 2) -> None:
    """An ``n`` x ``n`` symmetric positive-definite covariance (a zero, singular or indefinite one cannot weight
    a comparison or a combination: its smallest eigenvalue must exceed 1e-12 of its largest)."""
    C = _matrix(v, (n, n), file, field, bound=bound)
    if not np.allclose(C, C.T, rtol=1e-6, atol=1e-12 * max(1e-3, float(np.abs(C).max()))):
        raise InputError("is not symmetric", file=file, field=field)
    eig = np.linalg.eigvalsh((C + C.T) / 2)
    if eig.max() <= 0 or eig.min() <= 1e-12 * eig.max():
        shown = ", ".join(f"{e:.3g}" for e in (eig if n <= 3 else eig[[0, -1]]))
        raise InputError(f"is not positive definite (eigenvalues {'' if n <= 3 else 'from '}"
                         f"{shown.replace(', ', ' to ') if n > 3 else shown} deg^2)", file=file, field=field)


def _intrinsics(d, file, at) -> None:
    if not isinstance(d, dict):
        raise InputError("must be an object", file=file, field=at)
    for key in ("image_width", "image_height"):
        _number(d.get(key), file, f"{at}.{key}", 1, MAX_IMAGE_SIDE_PX, integer=True)
    K = _matrix(d.get("camera_matrix"), (3, 3), file, f"{at}.camera_matrix")
    if not (K[0, 0] > 0 and K[1, 1] > 0):
        raise InputError("focal lengths fx, fy must be positive", file=file, field=f"{at}.camera_matrix")
    dist = d.get("distortion_coefficients")
    if not isinstance(dist, list) or not 4 <= len(dist) <= 14:
        raise InputError("must be a list of 4 to 14 numbers", file=file, field=f"{at}.distortion_coefficients")
    for j, x in enumerate(dist):
        _number(x, file, f"{at}.distortion_coefficients[{j}]", -1e6, 1e6)
