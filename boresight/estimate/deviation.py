"""The AHRS's deviation card from sessions on several headings (issue 34, part 2; ``boresight combine``).

A magnetic AHRS's heading error depends on the heading: ``delta(h) = A + B sin h + C cos h + D sin 2h + E cos 2h``,
``h`` the magnetic heading it reads, ``delta`` = heading read - true heading (of the airframe). A session with
reference marks (result.json ``datum``) measures ``delta`` directly: the AHRS as it read, ``M_ahrs_datum =
M_body_ned @ M_ned_datum``, against the airframe's attitude the marks give. With ``M_body_ned = M321(heading
read, pitch, roll)`` (the session's used windows averaged, declination applied), ``M_datum_ned = (M_body_ned^T
M_ahrs_datum)^T`` and ``delta = heading read (true) - yaw(M_datum_ned)``, with the 1-sigma of ``datum.ahrs``'s
yaw (the marks, the AHRS's in-window noise, the declination); ``h`` = the true heading read minus the
session's declination. The five coefficients are the weighted least-squares fit over the sessions (their
errors independent), given when the sessions' headings take at least five distinct values (5 deg apart)
spanning 180 deg or more and every session has a datum. The card a crew reads is the correction to add to
the heading read, ``-delta(h)``, every 30 deg, with its 1-sigma.

Sessions without marks: :mod:`boresight.estimate.deviation_cameras` (the card from the cameras' common rotation
about the local down, ``A`` null), which ``combine`` also applies to the cameras before combining them.
"""

from __future__ import annotations

import numpy as np

from ..geometry.attitude import M321, circular_mean, euler321_from_matrix, wrap_deg

__all__ = ["MODEL", "COEFFICIENTS", "session_deviation", "headings_span", "heading_deviation", "card_lines"]

MODEL = "delta(h) = A + B sin h + C cos h + D sin 2h + E cos 2h"
COEFFICIENTS = ("A", "B", "C", "D", "E")
MIN_HEADINGS, MIN_SPAN_DEG, DISTINCT_DEG = 5, 180.0, 5.0


def session_deviation(result: dict) -> tuple[float, float, float] | None:
    """(magnetic heading read, delta, its 1-sigma) in deg of one result.json with a datum, else None."""
    ahrs = (result.get("datum") or {}).get("ahrs")
    acq = [a for a in result.get("acquisitions", []) if a.get("used") and a.get("heading_deg") is not None]
    if not ahrs or not acq:
        return None
    h = np.degrees(circular_mean(np.radians([a["heading_deg"] for a in acq])))
    p, r = (float(np.mean([a[k] for a in acq])) for k in ("pitch_deg", "roll_deg"))
    M_body_ned = M321(*np.radians([h, p, r]))
    M_datum_ned = (M_body_ned.T @ np.asarray(ahrs["M_ahrs_datum"], float)).T
    delta = float(wrap_deg(h - np.degrees(euler321_from_matrix(M_datum_ned)[0])))
    decl = float((result.get("declination") or {}).get("deg") or 0.0)
    return float(np.mod(h - decl, 360.0)), delta, float(ahrs["sigma_deg"]["yaw"])


def headings_span(headings_deg) -> bool:
    """At least :data:`MIN_HEADINGS` headings :data:`DISTINCT_DEG` apart, spanning :data:`MIN_SPAN_DEG` or more (the
    largest gap between neighbours at most 360 - span)."""
    h = np.sort(np.mod(np.asarray(headings_deg, float), 360.0))
    distinct: list[float] = []
    for x in h:
        if all(abs(wrap_deg(x - d)) >= DISTINCT_DEG for d in distinct):
            distinct.append(float(x))
    gaps = np.diff(np.concatenate([h, [h[0] + 360.0]]))
    return len(distinct) >= MIN_HEADINGS and 360.0 - gaps.max() >= MIN_SPAN_DEG


def _design(h_deg) -> np.ndarray:
    h = np.radians(np.asarray(h_deg, float))
    return np.stack([np.ones_like(h), np.sin(h), np.cos(h), np.sin(2 * h), np.cos(2 * h)], -1)


def heading_deviation(results: list[dict], names: list[str]) -> dict | None:
    """``ahrs_heading_deviation`` of ``boresight combine`` (module docstring), or None when the sessions do not
    all have a datum or their headings do not span enough."""
    per = [session_deviation(r) for r in results]
    if any(p is None for p in per) or not headings_span([p[0] for p in per]):
        return None
    h, d, s = (np.array(x) for x in zip(*per))
    X = _design(h) / s[:, None]
    cov = np.linalg.inv(X.T @ X)
    coef = cov @ X.T @ (d / s)
    residual = d - _design(h) @ coef
    sig = np.sqrt(np.diag(cov))
    card = []
    for hc in np.arange(0.0, 360.0, 30.0):
        g = _design([hc])[0]
        card.append({"heading_deg": float(hc), "correction_deg": float(-g @ coef),
                     "sigma_deg": float(np.sqrt(g @ cov @ g))})
    return {"model": MODEL, "heading": "magnetic as read", "source": "marks",
            "coefficients_deg": dict(zip(COEFFICIENTS, coef.tolist())),
            "sigma_deg": dict(zip(COEFFICIENTS, sig.tolist())),
            "covariance_deg2": cov.tolist(), "chi2": float(np.sum((residual / s) ** 2)), "dof": int(len(h) - 5),
            "sessions": [{"name": n, "heading_deg": float(a), "deviation_deg": float(b), "sigma_deg": float(c),
                          "residual_deg": float(e)} for n, a, b, c, e in zip(names, h, d, s, residual)],
            "card": card}


def card_lines(dev: dict | None) -> list[str]:
    """The card as a crew reads it: the correction to add to the heading read, every 30 deg, with its 1-sigma."""
    if not dev:
        return []
    c, s = dev["coefficients_deg"], dev["sigma_deg"]
    source = "the cameras; A not told from their mountings, applied to them" if dev.get("source") == "cameras" \
        else "the sessions' marks"
    lines = [f"AHRS deviation card ({dev['model']}, h the magnetic heading read; from {source}):",
             "  " + "  ".join(f"{k} {c[k]:+.3f} +- {s[k]:.3f}" if c[k] is not None else f"{k} null"
                              for k in COEFFICIENTS),
             "  heading read  " + " ".join(f"{e['heading_deg']:>6.0f}" for e in dev["card"]),
             "  add (deg)     " + " ".join(f"{e['correction_deg']:>+6.2f}" for e in dev["card"]),
             "  1-sigma       " + " ".join(f"{e['sigma_deg']:>6.2f}" for e in dev["card"])]
    return lines
