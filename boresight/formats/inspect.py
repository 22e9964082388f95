"""What a file is and what this tool would make of it, without building a session: ``boresight inspect``.

:func:`inspect_files` -> the document of schema ``boresight.inspect/1``: ``{schema, files: [{path, format,
...}]}``, one entry per file, in the order given. The format is recognised from the content first (an image
by its signature, an NMEA log by a sentence (with or without its checksum) in its first 64 kB, an RTKLIB ``.pos`` by its
``%`` header), then by the extension (``.pos``, ``.csv`` AHRS, ``.yaml``/``.yml`` intrinsics, ``.bag``,
``.db3``, ``.mcap`` or a ROS 2 bag folder). A file of no known format is an ``InputError`` naming it; a
file of a known format that this tool would refuse is summarised, ``why`` saying why (``usable`` False).

Per format (``format``):

* ``"nmea"`` and ``"rtklib-pos"``: ``epochs`` (GGA sentences / .pos rows), ``first_time``, ``last_time``
  (ISO, in ``time_scale``: UTC for NMEA, the file's for a .pos), ``fix_quality_counts`` (GGA quality /
  .pos Q as a string -> number of epochs; an empty or non-numeric GGA quality as written),
  ``sigma`` (``"GST"``, ``"sd columns"`` or None), ``skipped_lines`` and the first
  :data:`MAX_SKIPPED_LISTED` ``skipped`` ({line, reason}), ``usable_as_rtk`` (at least one RTK fixed epoch
  read; with ``needs_stated_sigma`` True when the log has no GST: the session must state
  ``[errors] target_sigma_m`` / ``camera_sigma_m``) and ``why``. NMEA adds ``sentences`` (type -> count),
  ``bad_checksums``, ``skipped_bytes``, ``comments``, ``rtk_epochs`` ({fixed, float}) and ``warnings``.
* ``"ahrs-csv"`` (ahrs.csv v1): ``samples``, ``rate_hz`` (1 / median step), ``first_time``, ``last_time``,
  ``gaps`` (steps longer than 2 median steps), ``largest_gap_s``, ``angle_ranges_deg`` ({heading, pitch,
  roll}: [min, max]).
* ``"intrinsics-yaml"``: ``size_px`` [width, height], ``model``, ``fov_deg``.
* ``"image"``: ``image_format``, ``size_px``, ``channels``, ``bit_depth``.
* ``"ros-bag"``: ``topics`` [{topic, type, messages}], ``duration_s``.

Bounded: a text file is read up to :data:`MAX_INSPECT_BYTES`, an image up to the session's image limit.
"""

from __future__ import annotations

import warnings
from collections import Counter
from pathlib import Path

import numpy as np

from ..errors import InputError
from .nmea_scan import frame_nmea

__all__ = ["SCHEMA", "MAX_INSPECT_BYTES", "MAX_SKIPPED_LISTED", "detect_format", "inspect_file", "inspect_files",
           "format_inspect"]

SCHEMA = "boresight.inspect/1"
#: the largest text file inspected (a day of 10 Hz NMEA with every sentence is less)
MAX_INSPECT_BYTES = 200_000_000
#: how many skipped lines are listed (all are counted)
MAX_SKIPPED_LISTED = 10
_SNIFF_BYTES = 65_536
_BAGS = (".bag", ".db3", ".mcap")
KNOWN = "NMEA 0183 log, RTKLIB .pos, AHRS .csv, intrinsics .yaml, image, ROS bag"


def _read(path: Path, limit: int = MAX_INSPECT_BYTES) -> bytes:
    from .textfile import read_regular_file
    return read_regular_file(path, max_bytes=limit, what="file")


def detect_format(path: str | Path) -> str:
    """The format of ``path`` (module docstring); ``InputError`` naming the file when it is none known."""
    path = Path(path)
    if path.is_dir():
        if (path / "metadata.yaml").is_file():
            return "ros-bag"
        raise InputError(f"a folder that is not a ROS 2 bag (no metadata.yaml): not a known format ({KNOWN})",
                         file=path)
    if not path.exists():
        raise InputError("file not found", file=path)
    suffix = path.suffix.lower()
    if suffix in _BAGS:
        return "ros-bag"
    from .textfile import file_kind
    kind = file_kind(path.stat().st_mode)
    if kind:                                   # a FIFO or a device is never opened (it could block or not end)
        raise InputError(f"is {kind}, not a regular file: not a known format ({KNOWN})", file=path)
    try:
        with open(path, "rb") as f:
            head = f.read(_SNIFF_BYTES)
    except OSError as e:
        raise InputError(f"cannot read ({e.strerror})", file=path) from None
    from .image_headers import HeaderError
    from .images import _sniff
    try:
        _sniff(head)
        return "image"
    except HeaderError:
        pass
    if suffix == ".pos" or (head.startswith(b"%") and b"% (" in head[:4096]):   # RTKLIB's column header line
        return "rtklib-pos"
    if suffix in (".yaml", ".yml"):
        return "intrinsics-yaml"
    if suffix == ".csv":
        return "ahrs-csv"
    frames = frame_nmea(head)
    if frames.sentences or frames.no_checksum:   # sentences, even without their checksums (HP 58534A)
        return "nmea"
    raise InputError(f"not a known format ({KNOWN})", file=path)


def _gga_quality(text: str) -> str:
    fields = text[1:-3].split(",")
    q = fields[6] if len(fields) > 6 else ""
    return str(int(q)) if q.isdigit() else q


def _iso_utc(t_ns) -> str:
    return str(np.datetime_as_string(np.int64(t_ns).astype("datetime64[ns]"), unit="ms"))


def _nmea_times(path, data) -> tuple[str | None, str | None, str | None]:
    """(first_time, last_time, None) of the GGA epochs, or (None, None, why) when they cannot be dated."""
    from .nmea import date_epochs, parse_nmea
    try:
        _, epochs, _ = parse_nmea(path, data)
        if not any(e["gga"] is not None for e in epochs):
            return None, None, None
        date_epochs(path, epochs)          # every epoch: a date sentence may be in one without a GGA
        epochs = [e for e in epochs if e["gga"] is not None]
    except InputError as e:
        return None, None, e.message if e.line is None else f"line {e.line}: {e.message}"
    return _iso_utc(epochs[0]["t_ns"]), _iso_utc(epochs[-1]["t_ns"]), None


def _inspect_nmea(path: Path) -> dict:
    from .nmea import STATED_SIGMA, read_nmea
    data = _read(path)
    frames = frame_nmea(data)
    addresses = [text[1:].split(",", 1)[0] for _, text in frames.sentences]
    types = Counter(a[2:] if len(a) == 5 else a for a in addresses)        # talker + type; proprietary as written
    quality = Counter(_gga_quality(text) for (_, text), a in zip(frames.sentences, addresses)
                      if len(a) == 5 and a.endswith("GGA"))
    first, last, time_why = _nmea_times(path, data)
    out = {"epochs": sum(quality.values()), "time_scale": "UTC", "first_time": first, "last_time": last,
           "fix_quality_counts": dict(sorted(quality.items())), "sentences": dict(sorted(types.items())),
           "sigma": None, "skipped_lines": len(frames.skipped),
           "skipped": [{"line": n, "reason": r} for n, r in frames.skipped[:MAX_SKIPPED_LISTED]],
           "skipped_bytes": frames.skipped_bytes, "bad_checksums": frames.bad_checksums, "comments": frames.comments,
           "rtk_epochs": {"fixed": 0, "float": 0}, "usable_as_rtk": False, "needs_stated_sigma": False,
           "warnings": []}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            sol = read_nmea(path, sigma_stated=True, data=data)
        except InputError as e:
            where = f"line {e.line}: " if e.line is not None else ""
            out["why"] = f"{where}{e.message}" if time_why is None else time_why
            out["sigma"] = "GST" if types.get("GST") else None
            return out
    out["warnings"] = [str(w.message) for w in caught]
    q = sol.epochs["Q"].to_numpy()
    fixed, flt = int((q == 1).sum()), int((q == 2).sum())
    out.update(sigma=sol.sigma, rtk_epochs={"fixed": fixed, "float": flt}, usable_as_rtk=fixed > 0,
               needs_stated_sigma=sol.sigma is None)
    what = f"{fixed} RTK fixed and {flt} float epochs"
    if fixed == 0:
        out["why"] = f"{what}: a window needs fixed epochs (GGA quality 4)"
    elif sol.sigma is None:
        out["why"] = f"{what}, no GST sentence: usable when the session states the sigma ({STATED_SIGMA})"
    else:
        out["why"] = f"{what} with their GST sigma"
    return out


def _inspect_pos(path: Path) -> dict:
    from .rtklib import read_pos
    out = {"epochs": None, "time_scale": None, "first_time": None, "last_time": None, "fix_quality_counts": {},
           "sigma": None, "skipped_lines": 0, "skipped": [], "usable_as_rtk": False}
    try:
        sol = read_pos(path)
    except InputError as e:
        out["why"] = f"line {e.line}: {e.message}" if e.line is not None else e.message
        return out
    from ..geometry import timescales
    q = sol.epochs["Q"].to_numpy()
    t = timescales.from_gpst(sol.epochs["time"].to_numpy(), sol.time_scale) if len(q) else []
    counts = Counter(str(int(x)) for x in q)
    fixed = counts.get("1", 0)
    out.update(epochs=len(q), time_scale=sol.time_scale, fix_quality_counts=dict(sorted(counts.items())),
               first_time=str(np.datetime_as_string(t[0], unit="ms")) if len(q) else None,
               last_time=str(np.datetime_as_string(t[-1], unit="ms")) if len(q) else None,
               sigma="sd columns", usable_as_rtk=fixed > 0,
               why=f"{fixed} fixed (Q = 1) epochs with sd columns" if fixed else "no fixed (Q = 1) epoch")
    return out


def _inspect_ahrs(path: Path) -> dict:
    from .session_files import read_ahrs
    try:
        ahrs = read_ahrs(path, _read(path), "GPST")
    except InputError as e:
        return {"usable": False, "why": f"line {e.line}: {e.message}" if e.line is not None else e.message}
    t = ahrs["time"].to_numpy().astype("datetime64[ns]")
    dt = np.diff(t.astype(np.int64)) / 1e9
    step = float(np.median(dt)) if len(dt) else None
    gap = np.flatnonzero(dt > 2 * step) if step else np.array([], int)
    ranges = {k: [float(ahrs[f"{k}_deg"].min()), float(ahrs[f"{k}_deg"].max())] for k in ("heading", "pitch", "roll")}
    return {"samples": len(t), "rate_hz": 1.0 / step if step else None,
            "first_time": str(np.datetime_as_string(t[0], unit="ms")),
            "last_time": str(np.datetime_as_string(t[-1], unit="ms")), "gaps": len(gap),
            "largest_gap_s": float(dt.max()) if len(gap) else None, "angle_ranges_deg": ranges, "usable": True,
            "why": f"{len(t)} samples at {1.0 / step:.4g} Hz, {len(gap)} gaps" if step else "a single sample"}


def _inspect_intrinsics(path: Path) -> dict:
    from .intrinsics import read_intrinsics
    try:
        intr = read_intrinsics(path)
    except InputError as e:
        return {"usable": False, "why": f"line {e.line}: {e.message}" if e.line is not None else e.message}
    model = str(intr.extra.get("distortion_model", "plumb_bob"))
    return {"size_px": [intr.width, intr.height], "model": f"pinhole, {model} (k1 k2 p1 p2 k3)",
            "fov_deg": [round(x, 6) for x in intr.fov_deg], "usable": True,
            "why": f"{intr.width} x {intr.height} px intrinsics"}


def _inspect_image(path: Path) -> dict:
    from .images import MAX_IMAGE_FILE_BYTES, image_header
    try:
        h = image_header(_read(path, MAX_IMAGE_FILE_BYTES), path)
    except InputError as e:
        return {"usable": False, "why": e.message}
    return {"image_format": h.format, "size_px": [h.width, h.height], "channels": h.channels,
            "bit_depth": h.bit_depth, "usable": True,
            "why": f"{h.width} x {h.height} px, {h.channels} channel(s) of {h.bit_depth} bits"}


def _inspect_bag(path: Path) -> dict:
    from .rosbag import _open
    try:
        reader = _open(path)
    except InputError as e:
        return {"usable": False, "why": e.message}
    try:
        topics = [{"topic": c.topic, "type": c.msgtype, "messages": int(getattr(c, "msgcount", 0) or 0)}
                  for c in sorted(reader.connections, key=lambda c: (c.topic, c.msgtype))]
        duration = (reader.end_time - reader.start_time) / 1e9 if topics else 0.0
    finally:
        reader.close()
    return {"topics": topics, "duration_s": float(duration), "usable": bool(topics),
            "why": f"{len(topics)} topics, {sum(t['messages'] for t in topics)} messages" if topics else "no topic"}


_INSPECTORS = {"nmea": _inspect_nmea, "rtklib-pos": _inspect_pos, "ahrs-csv": _inspect_ahrs,
               "intrinsics-yaml": _inspect_intrinsics, "image": _inspect_image, "ros-bag": _inspect_bag}


def inspect_file(path: str | Path, fmt: str | None = None) -> dict:
    """One file's entry ``{path, format, ...}`` (module docstring); ``fmt`` as :func:`detect_format` gives it."""
    fmt = fmt or detect_format(path)
    return {"path": str(path), "format": fmt, **_INSPECTORS[fmt](Path(path))}


def inspect_files(paths) -> dict:
    """The ``boresight.inspect/1`` document of ``paths``; every format is recognised before any is read
    (``InputError`` naming the first of no known format)."""
    formats = [detect_format(p) for p in paths]
    return {"schema": SCHEMA, "files": [inspect_file(p, f) for p, f in zip(paths, formats)]}


def _line(entry: dict) -> str:
    usable = entry.get("usable_as_rtk", entry.get("usable"))
    head = f"{entry['path']}: {entry['format']}, {'usable' if usable else 'NOT usable'}: {entry.get('why', '')}"
    if entry["format"] in ("nmea", "rtklib-pos") and entry.get("epochs") is not None:
        q = ", ".join(f"{k or '(empty)'}: {v}" for k, v in entry["fix_quality_counts"].items()) or "none"
        span = (f"{entry['first_time']} .. {entry['last_time']} {entry['time_scale']}" if entry["first_time"]
                else "not dated")
        head += (f"\n  {entry['epochs']} epochs {span}; fix quality {q}; sigma {entry['sigma'] or 'none'}; "
                 f"{entry['skipped_lines']} lines skipped")
        head += "".join(f"\n  line {s['line']}: {s['reason']}" for s in entry["skipped"][:3])
    return head


def format_inspect(doc: dict) -> str:
    """The document as text: a line per file, and the epochs and skipped lines of a GNSS log."""
    return "\n".join(_line(e) for e in doc["files"])
