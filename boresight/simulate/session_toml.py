"""The session.toml of a simulated session (:func:`boresight.simulate.draw.draw_session` calls these, in its
fixed order of draws): the antenna and phase-centre offsets as stated, and the file's dict."""

from __future__ import annotations

import numpy as np

__all__ = ["stated_offsets", "session_toml"]


def stated_offsets(cfg, rng_offsets) -> dict:
    """session.toml's antenna offsets and phase-centre offset: truth + N(0, sigma^2) (exactly the truth when the
    sigma is 0, and then no draw is made)."""
    out = {}
    for c in cfg.cameras:
        off = np.asarray(c.antenna_offset_body_m, float)
        if cfg.antenna_offset_sigma_m:
            off = off + cfg.antenna_offset_sigma_m * rng_offsets.standard_normal(3)
        out[c.id] = [round(float(x), 4) for x in off]
    pc = cfg.phase_centre_offset_m
    if cfg.phase_centre_offset_sigma_m:
        pc = pc + cfg.phase_centre_offset_sigma_m * rng_offsets.standard_normal()
    out["phase_centre"] = round(float(pc), 4)
    return out


def session_toml(cfg, preset, seed, decl_stated, nominal, offsets) -> dict:
    """The session.toml dict of a simulated session: its files, each camera's nominal mounting, the stated
    error sizes and (when the configuration has them) the stated offsets (:func:`stated_offsets`) and the target's
    diameter (``state_diameter``)."""
    toml = {
        "name": f"sim-{preset}-seed{seed}",
        "time_scale": cfg.time_scale,
        "ahrs": {"file": "ahrs.csv", "heading_reference": "magnetic", "declination_deg": decl_stated},
        "target": {"file": "gnss/target.pos"},
        "cameras": [{"id": c.id, "intrinsics": f"intrinsics/{c.id}.yaml", "position": f"gnss/{c.id}.pos",
                     "nominal_ypr_deg": nominal[c.id]} for c in cfg.cameras],
        "errors": {"ahrs_bias_sigma_deg": [float(s) for s in cfg.ahrs_bias_sigma_deg],
                   "declination_sigma_deg": float(cfg.declination_sigma_deg),
                   "pixel_sigma_px": float(cfg.pixel_sigma_px)},
    }
    for entry, c in zip(toml["cameras"], cfg.cameras):
        if any(c.antenna_offset_body_m) or cfg.antenna_offset_sigma_m:
            entry["antenna_offset_body_m"] = offsets[c.id]
            entry["antenna_offset_sigma_m"] = float(cfg.antenna_offset_sigma_m)
    if cfg.state_diameter:
        toml["target"]["diameter_m"] = float(cfg.antenna_diameter_m)
    if cfg.phase_centre_offset_m or cfg.phase_centre_offset_sigma_m:
        toml["target"]["phase_centre_offset_m"] = offsets["phase_centre"]
        toml["target"]["phase_centre_offset_sigma_m"] = float(cfg.phase_centre_offset_sigma_m)
    return toml
