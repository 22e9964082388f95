"""session.toml ``[[marks]]``: the airframe's reference marks (docs/session-format.md, "Reference marks").

Each mark is a point at known coordinates in the airframe's body axes (``body_m``: x nose, y right wing, z
down, any fixed origin: levelling points, jig points, datum marks from the manufacturer's drawings) on which
the RTK rover's antenna was held; ``position`` names that survey (``.pos`` or ``.nmea``, read like the
cameras' surveys by :func:`boresight.formats.gnss.read_gnss`). ``antenna_height_m``: the antenna's phase
centre this far above the mark along the local up (default 0); ``body_sigma_m``: the 1-sigma per axis of
``body_m`` (drawing tolerance, mark size; default 0.001 m). Two or more marks, or none.
:mod:`boresight.estimate.datum` turns them into the body axes' attitude.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from .gnss import read_gnss
from .paths import resolve_inside
from .rtklib import PosSolution
from .toml import TomlDoc

__all__ = ["MARK_KEYS", "MarkSpec", "parse_marks", "read_mark_surveys"]

#: the keys of one ``[[marks]]`` table
MARK_KEYS = ("id", "body_m", "position", "antenna_height_m", "body_sigma_m")
_ID = re.compile(r"[A-Za-z0-9_.-]+")


@dataclass(frozen=True)
class MarkSpec:
    """One ``[[marks]]`` table: ``position_file`` absolute; ``line``: the table's line in session.toml."""

    id: str
    body_m: tuple[float, float, float]
    position_file: Path
    antenna_height_m: float = 0.0
    body_sigma_m: float = 0.001
    line: int | None = None


def parse_marks(T: TomlDoc, root: Path, doc: dict) -> tuple[MarkSpec, ...]:
    """The ``[[marks]]`` tables of session.toml (``()`` when there is none): ids unique, two or more marks,
    every survey file inside the session folder and present. Raises ``InputError`` naming the key."""
    if "marks" not in doc:
        return ()
    marks_t = doc["marks"]
    if not isinstance(marks_t, list) or not all(isinstance(m, dict) for m in marks_t):
        raise T.error("must be [[marks]] tables", None, "marks")
    if len(marks_t) < 2:
        raise T.error(f"{len(marks_t)} mark: the body axes need two or more [[marks]] (three or more for roll "
                      "without the AHRS)", None, "marks")
    out: list[MarkSpec] = []
    for i, m in enumerate(marks_t):
        T.check_keys(m, MARK_KEYS, ("id", "body_m", "position"), "marks", i)
        mid = T.string(m, "id", "marks", index=i)
        if not _ID.fullmatch(mid):
            shown = mid if len(mid) <= 60 else f"{mid[:60]}... ({len(mid)} characters)"
            raise T.error(f"{shown!r}: a mark id is letters, digits, '_', '.', '-'", "marks", "id", i)
        if mid in (k.id for k in out):
            raise T.error(f"mark id {mid!r} used twice", "marks", "id", i)
        body = T.triple(m, "body_m", "marks", ((-200.0, 200.0, False),) * 3, None, i)
        value = T.string(m, "position", "marks", index=i)
        full = resolve_inside(root, value, file=T.path, line=T.line_of("marks", "position", i),
                              field=f"marks[{i}].position")
        if not full.is_file():
            raise T.error(f"file {value!r} not found in the session folder", "marks", "position", i)
        out.append(MarkSpec(mid, body, full, T.number(m, "antenna_height_m", "marks", -5.0, 5.0, 0.0, index=i),
                            T.number(m, "body_sigma_m", "marks", 0.0, 1.0, 0.001, lo_open=True, index=i),
                            T.line_of("marks", None, i)))
    return tuple(out)


def read_mark_surveys(marks, read) -> dict[str, PosSolution]:
    """{mark id: its RTK survey}; ``read(path)``: the session loader's reader (each file read once, hashed)."""
    out = {}
    for m in marks:
        read(m.position_file)
        out[m.id] = read_gnss(m.position_file)
    return out
