"""Intrinsics files: OpenCV FileStorage YAML with ``image_width``, ``image_height``, ``camera_matrix`` (3x3)
and ``distortion_coefficients`` (k1 k2 p1 p2 k3); further keys (calibration diagnostics) are kept in
``Intrinsics.extra``.

Reading never calls OpenCV: ``cv2.FileStorage`` corrupts its heap on some garbled files (a matrix without
``cols`` overflows a buffer; the process aborts on a later read), so the file is parsed here. The dialect
is OpenCV's YAML: a ``%YAML:1.0`` (OpenCV <= 4) or ``%YAML 1.2`` (OpenCV 5) first line, ``key: value``
pairs, plain/quoted strings (OpenCV's ``\\'`` escape included), decimal numbers with ``.Nan``/``.Inf``,
``#`` comments, flow or block sequences and maps, and ``!!opencv-matrix`` maps with exactly ``rows``,
``cols``, ``dt`` (``d``, ``f``, ``u``, ``"2f"``, ...: OpenCV's type letters with an optional channel
count) and ``data: [ ... ]`` (``!!opencv-nd-matrix``: ``sizes``, ``dt``, ``data``). PyYAML's pure-Python
*event* parser does the tokenising (it builds no objects, resolves no tags and is not recursive); the tree
is built here: only these tags, no anchors or aliases, at most 16 levels of nesting, one document, keys
that are OpenCV names (letters, digits, ``_``, ``-``). A plain scalar is a number when it looks like a
decimal number, an empty one is ``None``, anything else is a string (no YAML 1.1 booleans or dates).

Everything is validated before use: the file is a regular file of at most ``MAX_INTRINSICS_BYTES``
(1 MB), UTF-8; ``image_width`` / ``image_height`` whole numbers in 1..``MAX_IMAGE_SIDE_PX`` (100000);
``camera_matrix`` exactly 3x3 ``[[fx, s, cx], [0, fy, cy], [0, 0, 1]]``, finite, fx, fy > 0;
``distortion_coefficients`` 1xN or Nx1 with N in 4, 5, 8, finite (4 are padded with k3 = 0); a matrix's
``data`` has exactly rows x cols x channels numbers, at most ``MAX_MATRIX_VALUES``, integers within
their type; when present, ``intrinsics_sigma`` has 9 finite values >= 0 and ``intrinsics_sigma_names``
is ``"fx fy cx cy k1 k2 p1 p2 k3"`` (the order the error model reads).

``write_intrinsics`` still writes with ``cv2.FileStorage`` (writing valid data is not the problem).
"""

from __future__ import annotations

import re
from pathlib import Path

import cv2
import numpy as np
import yaml

from ..errors import InputError, quoted
from ..geometry.camera import Intrinsics
from .textfile import decode_text, read_regular_file

__all__ = ["read_intrinsics", "write_intrinsics", "load_filestorage_yaml", "MAX_INTRINSICS_BYTES",
           "MAX_IMAGE_SIDE_PX", "MAX_MATRIX_VALUES"]

MAX_INTRINSICS_BYTES = 1_000_000
MAX_IMAGE_SIDE_PX = 100_000
MAX_MATRIX_VALUES = 1_000_000
SIGMA_NAMES = ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3")  # = image.calibrate.SIGMA_NAMES
_MAX_DEPTH = 16
_CORE = ("image_width", "image_height", "camera_matrix", "distortion_coefficients")

_UNREADABLE = "not a readable OpenCV FileStorage YAML file"
_DIRECTIVE = re.compile(r"%YAML[: ]\s*\d+\.\d+[ \t]*")
_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_-]{0,255}")
_DECIMAL = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")
_SPECIAL = {".nan": np.nan, ".inf": np.inf, "+.inf": np.inf, "-.inf": -np.inf}
_DT = re.compile(r"([1-9]\d{0,2})?([ucwsinIUbfdhH])")
_DTYPES = {"u": np.uint8, "c": np.int8, "w": np.uint16, "s": np.int16, "i": np.int32, "n": np.uint32,
           "I": np.int64, "U": np.uint64, "b": np.bool_, "f": np.float32, "d": np.float64, "h": np.float16,
           "H": np.float32}  # H = bfloat16, which numpy lacks
_TAG = "tag:yaml.org,2002:"
_MATRIX_TAGS = {_TAG + "opencv-matrix": ("rows", "cols", "dt", "data"),
                _TAG + "opencv-nd-matrix": ("sizes", "dt", "data")}


class _Loader(yaml.SafeLoader):
    """Pure-Python scanner/parser (never the C extension); OpenCV writes ``\\'`` inside double quotes."""

    ESCAPE_REPLACEMENTS = {**yaml.SafeLoader.ESCAPE_REPLACEMENTS, "'": "'"}


class _Matrix(dict):
    """A map tagged ``!!opencv-matrix`` while it is being read."""

    def __init__(self, tag, line):
        super().__init__()
        self.tag, self.line = tag, line


def _scalar(ev, path):
    value, line = ev.value, ev.start_mark.line + 1
    if ev.tag is None:
        if ev.style is not None:  # quoted or block: a string
            return value
        if value == "":
            return None
        return _number(value) if _is_number(value) else value
    if ev.tag in ("!", _TAG + "str"):
        return value
    if ev.tag in (_TAG + "int", _TAG + "float") and _is_number(value):
        return _number(value)
    raise InputError(f"{_UNREADABLE}: unsupported YAML tag {quoted(ev.tag)} on {value[:40]!r}", file=path, line=line)


def _is_number(text):
    return bool(_DECIMAL.fullmatch(text)) or text.lower() in _SPECIAL


def _number(text) -> float:
    return _SPECIAL[text.lower()] if text.lower() in _SPECIAL else float(text)


def load_filestorage_yaml(text: str, path) -> tuple[dict, dict]:
    """OpenCV FileStorage YAML text -> (top-level map, {top-level key: 1-based line}). Values are floats,
    strings, None, numpy arrays (matrices), lists and dicts. InputError on anything else."""
    lines = text.split("\n", 1)
    if _DIRECTIVE.fullmatch(lines[0].rstrip("\r")):
        text = "\n" + (lines[1] if len(lines) > 1 else "")  # drop the directive, keep the line numbers
    try:
        return _build(yaml.parse(text, Loader=_Loader), path)
    except yaml.MarkedYAMLError as e:
        mark = e.problem_mark or e.context_mark
        raise InputError(f"{_UNREADABLE}: {e.problem or e.context}", file=path,
                         line=None if mark is None else mark.line + 1) from None
    except yaml.YAMLError as e:
        raise InputError(f"{_UNREADABLE}: {' '.join(str(e).split())[:200]}", file=path) from None
    except (RecursionError, MemoryError):
        raise InputError(f"{_UNREADABLE}: too deeply nested or too large", file=path) from None


def _build(events, path) -> tuple[dict, dict]:
    """The event stream -> the document's top-level map, built with an explicit stack."""
    stack: list[list] = []  # [container, pending key or None, dotted name of the container]
    root, key_lines, documents = None, {}, 0

    def add(value, line):
        nonlocal root
        if not stack:
            root = value
            return
        frame = stack[-1]
        container = frame[0]
        if isinstance(container, list):
            container.append(value)
        elif frame[1] is None:
            raise InputError(f"{_UNREADABLE}: a map key must be a plain name", file=path, line=line)
        else:
            container[frame[1]] = value
            frame[1] = None

    for ev in events:
        line = ev.start_mark.line + 1
        if isinstance(ev, yaml.DocumentStartEvent):
            documents += 1
            if documents > 1:
                raise InputError(f"{_UNREADABLE}: more than one YAML document", file=path, line=line)
        if isinstance(ev, yaml.AliasEvent) or getattr(ev, "anchor", None):
            raise InputError(f"{_UNREADABLE}: YAML anchors and aliases are not part of OpenCV's format",
                             file=path, line=line)
        if isinstance(ev, yaml.ScalarEvent):
            frame = stack[-1] if stack else None
            if frame is not None and isinstance(frame[0], dict) and frame[1] is None:  # a key
                if ev.tag not in (None, "!") or not _KEY.fullmatch(ev.value):
                    raise InputError(f"{_UNREADABLE}: {ev.value[:40]!r} is not a valid key (letters, digits, '_', '-')",
                                     file=path, line=line)
                if ev.value in frame[0]:
                    raise InputError("key given twice", file=path, line=line, field=ev.value)
                frame[1] = ev.value
                if len(stack) == 1:
                    key_lines[ev.value] = line
            else:
                add(_scalar(ev, path), line)
        elif isinstance(ev, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
            if stack and isinstance(stack[-1][0], dict) and stack[-1][1] is None:
                raise InputError(f"{_UNREADABLE}: a map key must be a plain name", file=path, line=line)
            if len(stack) >= _MAX_DEPTH:
                raise InputError(f"{_UNREADABLE}: nested more than {_MAX_DEPTH} levels deep", file=path, line=line)
            if isinstance(ev, yaml.MappingStartEvent):
                if ev.tag in _MATRIX_TAGS:
                    container = _Matrix(ev.tag, line)
                elif ev.tag in (None, "!", _TAG + "map"):
                    container = {}
                else:
                    raise InputError(f"{_UNREADABLE}: unsupported YAML tag {quoted(ev.tag)}", file=path, line=line)
            elif ev.tag in (None, "!", _TAG + "seq"):
                container = []
            else:
                raise InputError(f"{_UNREADABLE}: unsupported YAML tag {quoted(ev.tag)}", file=path, line=line)
            name = stack[-1][1] if stack and isinstance(stack[-1][0], dict) else None
            if stack and stack[-1][2] and name:
                name = f"{stack[-1][2]}.{name}"
            stack.append([container, None, name])
        elif isinstance(ev, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
            container, _, name = stack.pop()
            if isinstance(container, _Matrix):
                container = _matrix(container, path, name)
            add(container, line)
    if not isinstance(root, dict):
        raise InputError(f"{_UNREADABLE}: empty, or not a map of keys", file=path)
    return root, key_lines


def _matrix(m: _Matrix, path, name) -> np.ndarray:
    """A validated ``!!opencv-matrix`` / ``!!opencv-nd-matrix`` map -> numpy array."""
    where = {"file": path, "line": m.line, "field": name}
    keys = _MATRIX_TAGS[m.tag]
    if set(m) != set(keys):
        raise InputError(f"an !!{m.tag[len(_TAG):]} needs exactly {', '.join(keys)} (found "
                         f"{', '.join(m) or 'nothing'})", **where)
    if "sizes" in m:
        sizes = m["sizes"] if isinstance(m["sizes"], list) else [m["sizes"]]
        if not 1 <= len(sizes) <= 32:
            raise InputError("matrix sizes must list 1 to 32 sizes", **where)
    else:
        sizes = [m["rows"], m["cols"]]
    count = 1
    for s in sizes:
        if not (isinstance(s, float) and s.is_integer() and 0 <= s <= MAX_MATRIX_VALUES):
            raise InputError(f"matrix size {quoted(s)} is not a whole number in 0..{MAX_MATRIX_VALUES}", **where)
        count *= int(s)
    dt = m["dt"]
    match = _DT.fullmatch(dt) if isinstance(dt, str) else None
    channels = int(match[1] or 1) if match else 0
    if not match or channels > 512:
        raise InputError(f"matrix dt {quoted(dt)} is not an OpenCV element type (d, f, u, \"2f\", ...)", **where)
    count *= channels
    data = m["data"] if isinstance(m["data"], list) else [m["data"]]
    if count > MAX_MATRIX_VALUES:
        raise InputError(f"matrix of {count} values is larger than {MAX_MATRIX_VALUES}", **where)
    if len(data) != count:
        raise InputError(f"matrix data has {len(data)} values, its sizes and dt announce {count}", **where)
    if not all(isinstance(x, float) for x in data):
        raise InputError("matrix data must be numbers", **where)
    values = np.array(data, dtype=np.float64)
    dtype = np.dtype(_DTYPES[match[2]])
    if dtype.kind in "iub":
        lo, hi = (0, 1) if dtype.kind == "b" else (np.iinfo(dtype).min, np.iinfo(dtype).max)
        if not (np.all(np.isfinite(values)) and np.all(values == np.round(values))
                and np.all(values >= lo) and np.all(values <= hi)):
            raise InputError(f"matrix data are not all integers of type {quoted(dt)}", **where)
    shape = [int(s) for s in sizes] + ([channels] if channels > 1 else [])
    with np.errstate(over="ignore"):
        return values.astype(dtype).reshape(shape)


def read_intrinsics(path: str | Path) -> Intrinsics:
    """Read an OpenCV FileStorage YAML intrinsics file, validating every field (module docstring). Any
    bytes give either the intrinsics or an ``InputError``; OpenCV is not involved."""
    path = Path(path)
    data = read_regular_file(path, max_bytes=MAX_INTRINSICS_BYTES, what="intrinsics file")
    try:
        text = decode_text(data, path)
    except InputError as e:
        raise InputError(f"{_UNREADABLE} ({e.message})", file=path, line=e.line) from None
    if text.lstrip().startswith("<"):
        raise InputError(f"{_UNREADABLE}: it is XML (only OpenCV's YAML form is read)", file=path)
    doc, lines = load_filestorage_yaml(text, path)

    def err(message, key):
        return InputError(message, file=path, line=lines.get(key), field=key)

    size = {}
    for key in ("image_width", "image_height"):
        value = doc.get(key)
        if not isinstance(value, float):
            raise err("missing or not a number", key)
        if not (value.is_integer() and 0 < value <= MAX_IMAGE_SIDE_PX):
            raise err(f"{value:g} is not a whole number of pixels in 1..{MAX_IMAGE_SIDE_PX}", key)
        size[key] = int(value)
    K = _float_matrix(doc, "camera_matrix", err)
    if K.shape != (3, 3):
        raise err(f"is {'x'.join(map(str, K.shape))}, expected 3x3", "camera_matrix")
    if not (K[0, 0] > 0 and K[1, 1] > 0 and K[2, 2] == 1.0 and K[1, 0] == 0 and K[2, 0] == 0 and K[2, 1] == 0):
        raise err("must be [[fx, s, cx], [0, fy, cy], [0, 0, 1]] with fx, fy > 0", "camera_matrix")
    dist = _float_matrix(doc, "distortion_coefficients", err)
    if dist.ndim != 2 or min(dist.shape) != 1 or dist.size not in (4, 5, 8):
        raise err(f"is {'x'.join(map(str, dist.shape))}, expected 1x5 (or 1x4, 1x8, 5x1)",
                  "distortion_coefficients")
    dist = dist.ravel()
    if dist.size == 4:
        dist = np.concatenate([dist, [0.0]])
    if "intrinsics_sigma" in doc:
        sigma = _float_matrix(doc, "intrinsics_sigma", err)
        if sigma.size != len(SIGMA_NAMES) or sigma.ndim != 2 or min(sigma.shape) != 1 or np.any(sigma < 0):
            raise err(f"must be 1x{len(SIGMA_NAMES)} standard deviations >= 0 ({' '.join(SIGMA_NAMES)})",
                      "intrinsics_sigma")
    if "intrinsics_sigma_names" in doc:
        names = doc["intrinsics_sigma_names"]
        if not isinstance(names, str) or tuple(names.split()) != SIGMA_NAMES:
            raise err(f"must be {' '.join(SIGMA_NAMES)!r} (the order of intrinsics_sigma)",
                      "intrinsics_sigma_names")
    extra = {key: value for key, value in doc.items() if key not in _CORE}
    return Intrinsics(size["image_width"], size["image_height"], K, dist, str(path), extra)


def _float_matrix(doc, key, err) -> np.ndarray:
    m = doc.get(key)
    if m is None:
        raise err("missing", key)
    if not isinstance(m, np.ndarray):
        raise err("is not an OpenCV matrix (!!opencv-matrix)", key)
    if m.ndim > 2 or m.dtype.kind not in "fiu":
        raise err("must be a one-channel numeric matrix", key)
    m = m.astype(float)
    if not np.all(np.isfinite(m)):
        raise err("contains NaN or infinite values", key)
    return m


def write_intrinsics(path: str | Path, intr: Intrinsics, extra: dict | None = None) -> None:
    """Write ``intr`` as OpenCV FileStorage YAML; ``extra`` maps names to numbers, strings or arrays."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp.yaml")
    fs = cv2.FileStorage(str(tmp), cv2.FILE_STORAGE_WRITE | cv2.FILE_STORAGE_FORMAT_YAML)
    fs.write("image_width", int(intr.width))
    fs.write("image_height", int(intr.height))
    fs.write("camera_matrix", np.asarray(intr.K, dtype=float))
    fs.write("distortion_coefficients", np.asarray(intr.dist, dtype=float).reshape(1, -1))
    for key, value in (extra or {}).items():
        if isinstance(value, str):
            fs.write(key, value)
        elif np.ndim(value) == 0:
            fs.write(key, float(value))
        else:
            fs.write(key, np.atleast_2d(np.asarray(value, dtype=float)))
    fs.release()
    tmp.replace(path)
