"""Why data were rejected and why a camera was refused: typed reasons (a code plus values), turned into
English only when shown, so that rewording a message cannot change what the code does with it.

A :class:`Reason` is what a gate, the target identification or the outlier test records against an
acquisition or a point; ``str(reason)`` is its sentence. A refusal (:func:`refusal`) is a
:class:`~boresight.errors.SolveError` whose message is built here from a code and values, with the hints
(radians, time scale, nominal mounting) chosen from the codes of the rejected points.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from ..errors import SolveError, quoted

__all__ = ["Reason", "reason", "text", "has", "damaged_image", "refusal", "too_few_points", "rejection_summary",
           "TEMPLATES"]

#: code -> sentence template (``str.format`` with the reason's values)
TEMPLATES = {
    # acquisition windows (estimate.windows)
    "ahrs_samples": "{n} AHRS samples in window < {limit}",
    "ahrs_std": "AHRS {angle} std {value:.2f} deg > {limit:.2f} deg",
    "ahrs_drift": "AHRS {angle} drift {value:.2f} deg > {limit:.2f} deg",
    "no_fixed_epoch": "no fixed RTK epoch in window ({n_epochs} epochs of {file}, none with Q=1)",
    "fixed_epochs": "{n} fixed RTK epochs in window < {limit}",
    "rtk_sd": "RTK sd {value_cm:.1f} cm > {limit_cm:.1f} cm",
    "target_moved": ("target moved during the window: RTK positions spread {value_cm:.1f} cm > {limit_cm:.1f} cm "
                     "(window mistimed? check time_scale)"),
    # target identification (estimate.identify)
    "damaged_image": "image {file} is damaged: {detail} (did the camera write half a frame?)",
    "not_found": "target not extracted: {detail}",
    "not_identified": "target not identified: {detail}",
    "ambiguous": "target not extracted: {detail}",
    "low_confidence": "detection confidence {value:.2f} < {limit:.2f}",
    "cut_by_border": ("target disc cut by the image border: the session's rotation puts it at ({u:.1f}, {v:.1f}) px, "
                      "{outside:.1f} px of its {radius:.1f} px radius outside the frame, and no disc was found there"),
    # alignment (estimate.align)
    "outlier": "outlier: normalised residual {value:.1f} > {limit:.1f} sigma of the error model",
    # reference marks (estimate.datum)
    "mark_no_fix": "no fixed (Q=1) RTK epoch in the mark's survey ({n_epochs} epochs of {file})",
    "mark_alone": "the only mark with a fixed RTK survey: the body axes need two or more",
    "mark_residual": ("mark off by {value_mm:.1f} mm ({z:.1f} sigma > [quality] outlier_sigma {limit:.1f}) from where "
                      "the other marks put it: the antenna on another point (the wrong rivet?), a wrong body_m or "
                      "antenna_height_m"),
}


@dataclass(frozen=True)
class Reason:
    """A rejection: ``code`` (a key of :data:`TEMPLATES`) and its values (name -> value)."""

    code: str
    values: tuple[tuple[str, Any], ...] = ()

    def get(self, key, default=None):
        return dict(self.values).get(key, default)

    def __str__(self) -> str:
        return TEMPLATES[self.code].format(**dict(self.values))


def reason(code: str, **values) -> Reason:
    if code not in TEMPLATES:
        raise KeyError(f"unknown reason code {quoted(code)}")
    return Reason(code, tuple(values.items()))


def text(reasons: Iterable[Reason]) -> str | None:
    """The reasons as one sentence list (``"; "``-joined), ``None`` when there is none."""
    out = "; ".join(str(r) for r in reasons)
    return out or None


def damaged_image(damaged_images: dict[str, str], image: str) -> tuple[Reason, ...]:
    """The rejection of a point whose image (a path relative to the session folder) is truncated or corrupt
    (``Session.damaged_images``: path -> what is wrong), ``()`` when it is not listed there."""
    return (reason("damaged_image", file=image, detail=damaged_images[image]),) if image in damaged_images else ()


def has(reasons: Iterable[Reason], code: str, **values) -> bool:
    """True if one of ``reasons`` has ``code`` and the given values."""
    return any(r.code == code and all(r.get(k) == v for k, v in values.items()) for r in reasons)


# -------------------------------------------------------------------------------------------- refusals

_REFUSALS = {
    "no_images": "camera {camera}: no acquisition lists an image for it",
    "no_survey_fix": "camera {camera}: no fixed (Q=1) epoch in its RTK survey {file}",
    "bunched": ("camera {camera}: degenerate geometry: the {n} used points are bunched in the image (rms spread "
                "{along:.3f} deg < [quality] min_point_spread_deg {limit:g} deg): the rotation about the line of "
                "sight is not determined; spread the target positions of acquisitions.csv over the field of view"),
    "collinear": ("camera {camera}: degenerate geometry: the {n} used points are nearly collinear in the image (rms "
                  "spread across their best-fit line {across:.3f} deg = {percent:.1f} % of the {along:.2f} deg along "
                  "it < [quality] min_spread_ratio {limit:g}); add target positions of acquisitions.csv off that line"),
    "singular": ("camera {camera}: degenerate geometry: the lines of sight of its {n} used points do not determine "
                 "the rotation (the GLS normal matrix is singular: every target at one position?); spread the "
                 "target positions of acquisitions.csv over the field of view"),
    "implausible": ("camera {camera}: estimated mounting (yaw {yaw:.2f}, pitch {pitch:.2f}, roll {roll:.2f} deg) is "
                    "{deviation:.1f} deg from session.toml nominal_ypr_deg {nominal} (limit [quality] "
                    "max_nominal_deviation_deg {limit:g} deg): {hint}"),
}
_FRAME_HINT = ("the signature of a unit, declination or frame mistake (heading in radians? magnetic vs true or "
               "declination sign? camera axes?) or a wrong nominal_ypr_deg")


def refusal(code: str, **values) -> SolveError:
    """A :class:`SolveError` for refusal ``code`` (``implausible`` takes ``radians_hint``: the hint when the
    headings look like radians, or None)."""
    if code == "implausible":
        values["hint"] = values.pop("radians_hint", None) or _FRAME_HINT
    return SolveError(_REFUSALS[code].format(**values), camera=values.get("camera"), code=code, values=values)


def too_few_points(camera: str, n_used: int, need: int, points, *, time_scale: str,
                   radians_hint: str | None) -> SolveError:
    """The refusal of a camera with fewer than ``need`` usable points, with the hints its rejected points
    call for. ``points``: the camera's points table (columns ``acquisition``, ``reasons``, ``used``)."""
    msg = f"camera {camera}: only {n_used} usable points (need {need}; [quality] min_points)"
    all_reasons = points["reasons"].tolist()
    n_pred = sum(has(r, "not_found", predicted=True) for r in all_reasons)
    n_moved = sum(has(r, "target_moved") for r in all_reasons)
    n_unexplained = sum(has(r, "not_identified") for r in all_reasons)
    hints = []
    if n_pred and n_pred >= len(points) / 2:
        hints.append(f"the target was not found near the pixel predicted from nominal_ypr_deg in {n_pred} of "
                     f"{len(points)} images: a unit, declination, time or frame mistake, or a wrong "
                     "nominal_ypr_deg")
    if n_moved and n_moved >= len(points) / 2:
        hints.append(f"the target RTK positions move during {n_moved} of {len(points)} windows: acquisitions.csv "
                     f"times and the .pos times do not match (session.toml time_scale = {quoted(time_scale)}?)")
    if n_unexplained and n_unexplained >= len(points) / 2:
        hints.append(f"one rotation explains the candidates of only {len(points) - n_unexplained} of {len(points)} "
                     "images: a unit, declination, time or frame mistake in the GPS/AHRS lines of sight?")
    if radians_hint and (n_pred or n_unexplained):
        hints.append(radians_hint)
    return SolveError("; ".join([msg] + hints) + "; " + rejection_summary(points), camera=camera,
                      code="too_few_points", values={"camera": camera, "n_used": n_used, "need": need})


def rejection_summary(points, limit: int = 4) -> str:
    """One line: the rejected points, grouped by reason (the first ``limit`` reasons in full)."""
    bad = points[~points["used"].astype(bool)]
    if bad.empty:
        return "no point was rejected"
    groups: dict[tuple, list] = {}  # reasons that differ only in their numbers form one group
    for acq, reasons in zip(bad["acquisition"], bad["reasons"]):
        sentence = text(reasons) or "no pixel"
        key = tuple((r.code,) + tuple((k, v) for k, v in r.values if isinstance(v, (str, bool)) and k != "detail")
                    for r in reasons)
        groups.setdefault(key, []).append((str(acq), sentence))
    parts = []
    for members in list(groups.values())[:limit]:
        ids = ", ".join(a for a, _ in members)
        first_id, first_text = members[0]
        parts.append(f"{ids}: {first_text}" if len(members) == 1 else f"{ids}: e.g. {first_id}: {first_text}")
    if len(groups) > limit:
        parts.append(f"and {sum(len(v) for v in list(groups.values())[limit:])} more")
    return f"rejected {len(bad)}: " + "; ".join(parts)
