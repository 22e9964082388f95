"""The report's "Aircraft axes" section (session.toml ``[[marks]]``, :mod:`boresight.estimate.datum`): the marks
with their residuals and the AHRS and every camera in the airframe's body axes beside their rotation w.r.t. the
AHRS. Tables ``marks`` (``<tr data-mark=ID>``) and ``datum`` (``<tr data-frame=ID>``, the AHRS as ``ahrs``); an
empty string without marks (the section is not shown)."""

from __future__ import annotations

from ..geometry.attitude import ANGLES
from .html import escape, fmt, table
from .uncertainty_tables import DECIMALS

__all__ = ["datum_html"]

_INTRO = ("<h2 id='aircraft-axes'>Aircraft axes</h2><p>The airframe's own body axes from its reference marks "
          "(session.toml <code>[[marks]]</code>): the marks' RTK positions against their drawing coordinates. "
          "Each camera's <code>M_cam_datum = M_cam_body M_ahrs_datum</code> does not carry the AHRS's heading "
          "bias or the declination's error (they cancel), so its yaw 1-sigma is below the one w.r.t. the AHRS. "
          "The AHRS row is the AHRS as it read in this session (mounting plus this session's bias).</p>")


def datum_html(sol) -> str:
    """The section's HTML (see the module docstring)."""
    datum = getattr(sol, "datum", None)
    if datum is None:
        return ""
    rows = [[("mark", escape(m.id)), ("used", "yes" if m.used else "no"),
             ("residual_mm", fmt(m.residual_mm, 1)), ("reason", escape(m.reason))] for m in datum.marks]
    out = [_INTRO, table("marks", ["mark", "used", "residual (mm)", "reason"], rows,
                         row_attrs=[f'data-mark="{escape(m.id)}"' for m in datum.marks])]
    d, dd = DECIMALS["deg"], DECIMALS["uncertainty"]
    frames = ([("ahrs", "AHRS (as read)", datum.ahrs, None)] if datum.ahrs is not None else [])
    frames += [(cid, cid, a, sol.cameras[cid]) for cid, a in datum.cameras.items()]
    rows, attrs = [], []
    for key, name, a, cam in frames:
        row = [("frame", escape(name))] + [(f"{k}_deg", fmt(v, d)) for k, v in zip(ANGLES, a.ypr_deg)]
        row += [(f"sigma_{k}_deg", fmt(v, dd)) for k, v in zip(ANGLES, a.sigma_deg)]
        s = cam.uncertainty.sigma_deg if cam is not None and cam.uncertainty is not None else {}
        row += [("body_yaw_deg", fmt(cam.ypr_deg[0], d) if cam is not None else ""),
                ("body_sigma_yaw_deg", fmt(s.get("yaw"), dd))]
        rows.append(row)
        attrs.append(f'data-frame="{escape(key)}"')
    header = (["frame", "yaw (deg)", "pitch (deg)", "roll (deg)", "1-sigma yaw", "1-sigma pitch", "1-sigma roll",
               "yaw w.r.t. AHRS", "its 1-sigma"])
    out.append(table("datum", header, rows, row_attrs=attrs))
    notes = [f"Roll from the {escape(datum.roll_from)}."] if datum.roll_from else []
    notes += [f"Warning: {escape(w)}" for w in datum.warnings]
    out += [f"<p class='note'>{n}</p>" for n in notes]
    return "\n".join(out)
