"""The numeric tables of session.toml (``[errors]``, ``[quality]``), each key declared once: its default,
its physical bounds, its unit and its meaning. Validation (:func:`parse_table`), the defaults and the
tables of docs/session-format.md (:func:`markdown_table`, checked by a test) all come from these fields.

A key's metadata: ``kind`` "number" | "integer" | "triple" (three numbers: heading/yaw, pitch, roll),
``lo``/``hi`` (inclusive bounds unless ``lo_open``), ``unit``, ``doc``; ``optional`` keys default to
``None`` (= take the value from the data).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

__all__ = ["ErrorSpec", "QualitySpec", "RequirementsSpec", "parse_table", "markdown_table", "bounds_text"]


def _key(default, kind, lo, hi, unit, doc, *, lo_open=False, optional=False, axes="heading, pitch, roll"):
    return field(default=default, metadata=dict(kind=kind, lo=lo, hi=hi, lo_open=lo_open, unit=unit, doc=doc,
                                                 optional=optional, axes=axes))


@dataclass(frozen=True)
class ErrorSpec:
    """``[errors]``: 1-sigma error-model inputs. ``None`` = take it from the data (RTK sd columns, WMM)."""

    ahrs_bias_sigma_deg: tuple[float, float, float] = _key(
        (0.1, 0.1, 0.1), "triple", 0.0, 10.0, "deg", "AHRS bias (constant over the session) of heading, pitch, roll")
    declination_sigma_deg: float | None = _key(
        None, "number", 0.0, 30.0, "deg",
        "error of the declination applied (WMM's own uncertainty with `\"wmm\"`, else 0; none with a true heading)",
        optional=True)
    pixel_sigma_px: float = _key(0.2, "number", 0.0, 100.0, "px", "target centre error in the image, per axis")
    target_sigma_m: float | None = _key(
        None, "number", 0.0, 10.0, "m", "overrides the target position error (isotropic, per axis); omitted = the "
        "RTK sd columns (required for an NMEA log without GST)", optional=True)
    camera_sigma_m: float | None = _key(
        None, "number", 0.0, 10.0, "m", "overrides the camera survey error (isotropic, per axis); omitted = the "
        "RTK sd columns (required for an NMEA log without GST)", optional=True)


@dataclass(frozen=True)
class QualitySpec:
    """``[quality]``: thresholds that reject acquisitions/points or refuse a camera."""

    ahrs_max_std_deg: tuple[float, float, float] = _key(
        (0.2, 0.05, 0.05), "triple", 0.0, 90.0, "deg",
        "max sample std of the AHRS angles in a window (the paper saw ~0.1 deg heading, ~0.01 deg pitch/roll "
        "variation)", lo_open=True)
    ahrs_max_drift_deg: tuple[float, float, float] = _key(
        (0.2, 0.05, 0.05), "triple", 0.0, 90.0, "deg",
        "max trend across a window: \\|slope\\| of a straight line fitted to the samples x window duration",
        lo_open=True)
    min_ahrs_samples: int = _key(10, "integer", 1, 10_000_000, "", "AHRS samples needed in a window")
    min_fixed_epochs: int = _key(5, "integer", 1, 10_000_000, "", "fixed (Q = 1) target RTK epochs needed in a window")
    max_rtk_sd_m: float = _key(
        0.05, "number", 0.0, 100.0, "m",
        "max RTK sd of a window: largest per-axis sd (ECEF axes) of the fixed epochs' mean covariance", lo_open=True)
    max_target_spread_m: float = _key(
        0.05, "number", 0.0, 100.0, "m",
        "max scatter of the fixed target positions in a window (rms along their widest axis): a larger one means "
        "the target moved — a mistimed window or a wrong `time_scale`", lo_open=True)
    min_detection_confidence: float = _key(
        0.5, "number", 0.0, 1.0, "", "automatic target detections below it are not used")
    outlier_sigma: float = _key(
        4.0, "number", 0.0, 1000.0, "",
        "a point whose normalised residual exceeds it is rejected (iterated, worst first)", lo_open=True)
    max_nominal_deviation_deg: float = _key(
        10.0, "number", 0.0, 180.0, "deg",
        "a solution further than this (rotation angle) from `nominal_ypr_deg` is refused", lo_open=True)
    max_declination_deviation_deg: float = _key(
        5.0, "number", 0.0, 180.0, "deg",
        "a numeric `declination_deg` further than this from WMM2025 at the site and date is refused (not checked "
        "outside WMM2025's 2025-2030 validity)", lo_open=True)
    min_points: int = _key(3, "integer", 2, 1_000_000, "", "used points a camera needs to be solved")
    min_point_spread_deg: float = _key(
        0.5, "number", 0.0, 90.0, "deg",
        "the used points' rms angular spread about their mean direction (along their widest axis) must reach it; "
        "0 = off")
    min_spread_ratio: float = _key(
        0.05, "number", 0.0, 1.0, "",
        "rms spread across the points' best-fit image line / spread along it must reach it; 0 = off")


@dataclass(frozen=True)
class RequirementsSpec:
    """``[requirements]``: what a camera's result must meet to pass (``None``: not required). The verdict of
    each camera and of the session is in result.json ``verdict``."""

    sigma_deg: tuple[float, float, float] | None = _key(
        None, "triple", 0.0, 90.0, "deg", "largest acceptable 1-sigma of yaw, pitch, roll", lo_open=True,
        optional=True, axes="yaw, pitch, roll")
    max_rms_deg: float | None = _key(None, "number", 0.0, 90.0, "deg", "largest acceptable rms residual",
                                     lo_open=True, optional=True)
    min_points: int | None = _key(None, "integer", 2, 1_000_000, "", "fewest acceptable used points", optional=True)
    nominal_tolerance_deg: float | None = _key(
        None, "number", 0.0, 180.0, "deg", "largest acceptable rotation angle between the result and "
        "`nominal_ypr_deg`", lo_open=True, optional=True)


def _number_text(x) -> str:
    return str(int(x)) if float(x).is_integer() else f"{x:g}"


def bounds_text(meta) -> str:
    """``[lo, hi]`` / ``(lo, hi]`` of a key's metadata."""
    return f"{'(' if meta['lo_open'] else '['}{_number_text(meta['lo'])}, {_number_text(meta['hi'])}]"


def _check_number(T, v, meta, table, key, what=""):
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise T.error(f"{what}must be a number", table, key)
    if not math.isfinite(v) or v < meta["lo"] or v > meta["hi"] or (meta["lo_open"] and v == meta["lo"]):
        unit = f" {meta['unit']}" if meta["unit"] else ""
        raise T.error(f"{what}{v} is outside {bounds_text(meta)}{unit}", table, key)
    return float(v)


def parse_table(T, d: dict, spec, table: str):
    """An instance of the dataclass ``spec`` from the TOML table ``d`` (``T``: the session's
    :class:`~boresight.formats.toml.TomlDoc`, for messages naming the line): unknown keys, wrong types and
    values outside the declared bounds raise ``InputError``; missing keys take their defaults."""
    names = [f.name for f in fields(spec)]
    T.check_keys(d, names, (), table)
    values = {}
    for f in fields(spec):
        if f.name not in d:
            continue
        v, meta = d[f.name], f.metadata
        if meta["kind"] == "integer":
            if isinstance(v, bool) or not isinstance(v, int):
                raise T.error("must be an integer", table, f.name)
            values[f.name] = int(_check_number(T, v, meta, table, f.name))
        elif meta["kind"] == "triple":
            if not (isinstance(v, list) and len(v) == 3 and
                    all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)):
                raise T.error("must be a list of 3 numbers", table, f.name)
            values[f.name] = tuple(_check_number(T, x, meta, table, f.name, f"{what} value ")
                                   for x, what in zip(v, ("first", "second", "third")))
        else:
            values[f.name] = _check_number(T, v, meta, table, f.name)
    return spec(**values)


def markdown_table(spec) -> str:
    """The rows of docs/session-format.md for the keys of ``spec``: key, type and bounds, default, meaning."""
    rows = []
    for f in fields(spec):
        m = f.metadata
        unit = f" ({m['unit']})" if m["unit"] else ""
        kind = {"integer": "integer in ", "number": "number in ",
                "triple": f"[{m['axes']}], each in "}[m["kind"]]
        if f.default is None:
            default = "omitted"
        else:
            default = str(list(f.default)) if isinstance(f.default, tuple) else f"{f.default:g}"
        rows.append(f"| `{f.name}` | {kind}{bounds_text(m)}{unit} | {default} | {m['doc']} |")
    return "\n".join(rows)


if __name__ == "__main__":   # python -m boresight.formats.session_spec: the tables of docs/session-format.md
    for spec in (ErrorSpec, QualitySpec, RequirementsSpec):
        print(f"<!-- {spec.__name__}: generated by python -m boresight.formats.session_spec -->")
        print(markdown_table(spec))
        print()
